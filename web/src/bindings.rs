//! What JavaScript sees: `Viewer` (the scene on a canvas, and a simulation's playback on it),
//! `OfflineRun` (the solver running a scenario in the page), `OfflineSimulation` (`POST
//! /simulate` computed in the page, in pieces), `inverse_json`, `presets_json`,
//! `legend_gradient`, `run_bench`.

use std::collections::VecDeque;

use feedtrack_api::ops::{self as api, LiveRun};
use feedtrack_api::wire::{FrameJson, PlanRequest, ScenarioJson, ServerMessage, TrajectoryJson};
use feedtrack_api::{from_value, parse};
use feedtrack_solver::System;
use nalgebra::Vector3;
use wasm_bindgen::prelude::*;

use crate::camera::OrbitCamera;
use crate::offline::ChunkedSimulation;
use crate::playback::{Playback, build_sim_dynamic, without_path};
use crate::render::Renderer;
use crate::scene::{StaticScene, TRAIL, build_dynamic, build_static};

fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map(|p| p.now())
        .unwrap_or(0.0)
}

fn err(e: impl std::fmt::Display) -> JsValue {
    JsValue::from_str(&e.to_string())
}

/// The 3-D view of one canvas.
#[wasm_bindgen]
pub struct Viewer {
    r: Renderer,
    system: Option<System>,
    scenario_id: u64,
    stat: StaticScene,
    camera: OrbitCamera,
    follow: bool,
    trail: VecDeque<[f32; 3]>,
    frame: Option<FrameJson>,
    dirty: bool,
    cpu_ms: f64,
    scenario_ms: f64,
    static_ms: f64,
    /// From the last frame: where the cable numbers go, the cabin's centre and radius.
    labels: Vec<[f32; 3]>,
    cabin: Option<([f32; 3], f32)>,
    /// A simulation being played back: while it is, live frames are kept, not drawn.
    playback: Option<Playback>,
    /// Where the first view looks (following the cabin ends there).
    home_target: Vector3<f32>,
    /// The view is still the first one (untouched): a resize frames it again for the new shape.
    at_home: bool,
}

#[wasm_bindgen]
impl Viewer {
    /// Opens the renderer on `canvas`: `backend` is `webgpu`, `webgl` or `auto` (WebGPU where
    /// the browser has it). A canvas holds one kind of context: to fall back from a failed
    /// WebGPU start, pass a fresh canvas.
    pub async fn create(
        canvas: web_sys::HtmlCanvasElement,
        backend: String,
    ) -> Result<Viewer, JsValue> {
        let webgpu = match backend.as_str() {
            "webgl" | "webgl2" => false,
            "webgpu" => true,
            _ => wgpu::util::is_browser_webgpu_supported().await,
        };
        let r = Renderer::new(canvas, webgpu).await.map_err(err)?;
        Ok(Viewer {
            r,
            system: None,
            scenario_id: 0,
            stat: StaticScene::default(),
            camera: OrbitCamera::new(Vector3::zeros(), 800.0),
            follow: false,
            trail: VecDeque::with_capacity(TRAIL),
            frame: None,
            dirty: true,
            cpu_ms: 0.0,
            scenario_ms: 0.0,
            static_ms: 0.0,
            labels: vec![],
            cabin: None,
            playback: None,
            home_target: Vector3::zeros(),
            at_home: true,
        })
    }

    /// `webgpu` or `webgl2`.
    pub fn backend(&self) -> String {
        self.r.backend.into()
    }

    /// The first GPU error, or an empty string.
    pub fn gpu_error(&self) -> String {
        self.r
            .error
            .lock()
            .ok()
            .and_then(|e| e.clone())
            .unwrap_or_default()
    }

    /// Sets the scenario from a `{"type":"scenario",…}` message (or a bare scenario object):
    /// draws its system and its `scene` data (nothing is solved here).
    pub fn set_scenario(&mut self, json: &str) -> Result<(), JsValue> {
        let t0 = now_ms();
        let scn: ScenarioJson = match serde_json::from_str::<ServerMessage>(json) {
            Ok(ServerMessage::Scenario(s)) => *s,
            _ => serde_json::from_str(json).map_err(err)?,
        };
        let system = scn.system.to_system().map_err(err)?;
        let t1 = now_ms();
        self.stat = build_static(&scn, &system);
        self.static_ms = now_ms() - t1;
        self.r
            .set_static(&self.stat.segments, &self.stat.mesh, &self.stat.transparent);
        if scn.scenario_id != self.scenario_id {
            self.go_home(&system);
            self.trail.clear();
        }
        self.scenario_id = scn.scenario_id;
        self.system = Some(system);
        self.frame = None;
        // A simulation of the last scenario's system is not drawn in another's scene.
        self.playback = None;
        self.dirty = true;
        self.scenario_ms = now_ms() - t0;
        Ok(())
    }

    /// CPU time of the last `set_scenario` (parse, static scene, upload), ms.
    pub fn set_scenario_ms(&self) -> f64 {
        self.scenario_ms
    }

    /// CPU time of the last `set_scenario`'s `build_static` alone, ms.
    pub fn static_scene_ms(&self) -> f64 {
        self.static_ms
    }

    /// Sets the frame to draw from a `{"type":"frame",…}` message; builds the cable curves
    /// (solver) and uploads them. Returns false if the frame is not for the current scenario.
    pub fn set_frame(&mut self, json: &str) -> Result<bool, JsValue> {
        let t0 = now_ms();
        let frame: FrameJson = match serde_json::from_str::<ServerMessage>(json).map_err(err)? {
            ServerMessage::Frame(f) => f,
            _ => return Err(err("not a frame message")),
        };
        let Some(system) = &self.system else {
            return Ok(false);
        };
        if frame.scenario_id != self.scenario_id {
            return Ok(false);
        }
        let p = [
            frame.position_m[0] as f32,
            frame.position_m[1] as f32,
            frame.position_m[2] as f32,
        ];
        // A frame without a solution (parked) adds nothing to the trail.
        let moved = !frame.cables.is_empty()
            && self.trail.back().is_none_or(|q| {
                (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2) > 1e-4
            });
        if moved {
            if self.trail.len() == TRAIL {
                self.trail.pop_front();
            }
            self.trail.push_back(p);
        }
        if self.playback.is_none() {
            let d = build_dynamic(system, &frame, &self.trail, &self.stat);
            self.r.set_dynamic(&d.segments, &d.mesh);
            if self.follow {
                self.camera.target = Vector3::from(d.cabin);
            }
            self.labels = d.cable_labels;
            self.cabin = Some((d.cabin, d.cabin_radius));
            self.dirty = true;
        }
        self.frame = Some(frame);
        self.cpu_ms = now_ms() - t0;
        Ok(true)
    }

    /// Starts playing a simulation of the current scenario's system back: `answer` is the JSON
    /// of `POST /api/v1/simulate` (asked with `curves: true`), or the page's own
    /// (`OfflineSimulation`). Draws its first sample, the live run's planned path hidden;
    /// returns the number of samples. Live frames are kept but not drawn until
    /// `leave_simulation`.
    pub fn load_simulation(&mut self, answer: &str) -> Result<usize, JsValue> {
        let Some(system) = &self.system else {
            return Err(err("no scenario yet: nothing to simulate in"));
        };
        let pb = Playback::from_answer(answer, system.cables.len()).map_err(err)?;
        let n = pb.len();
        self.r.set_static(
            without_path(&self.stat),
            &self.stat.mesh,
            &self.stat.transparent,
        );
        self.playback = Some(pb);
        self.show_sim_sample(0, true)?;
        Ok(n)
    }

    /// Draws the playback's sample `k` (with `ghost`: the commanded equilibrium, when the
    /// sample has it). False when no simulation is loaded or `k` is past its end.
    pub fn show_sim_sample(&mut self, k: usize, ghost: bool) -> Result<bool, JsValue> {
        let t0 = now_ms();
        let (Some(system), Some(pb)) = (&self.system, &self.playback) else {
            return Ok(false);
        };
        if k >= pb.len() {
            return Ok(false);
        }
        let d = build_sim_dynamic(system, pb, k, &self.stat, ghost);
        self.r.set_dynamic(&d.segments, &d.mesh);
        if self.follow {
            self.camera.target = Vector3::from(d.cabin);
        }
        self.labels = d.cable_labels;
        self.cabin = Some((d.cabin, d.cabin_radius));
        self.dirty = true;
        self.cpu_ms = now_ms() - t0;
        Ok(true)
    }

    /// Whether a simulation is being played back.
    pub fn in_simulation(&self) -> bool {
        self.playback.is_some()
    }

    /// Ends the playback: the live run's path comes back and its latest frame is drawn.
    pub fn leave_simulation(&mut self) {
        if self.playback.take().is_none() {
            return;
        }
        self.r
            .set_static(&self.stat.segments, &self.stat.mesh, &self.stat.transparent);
        match (&self.system, &self.frame) {
            (Some(system), Some(frame)) => {
                let d = build_dynamic(system, frame, &self.trail, &self.stat);
                self.r.set_dynamic(&d.segments, &d.mesh);
                if self.follow {
                    self.camera.target = Vector3::from(d.cabin);
                }
                self.labels = d.cable_labels;
                self.cabin = Some((d.cabin, d.cabin_radius));
            }
            _ => {
                self.r.set_dynamic(&[], &[]);
                self.labels.clear();
                self.cabin = None;
            }
        }
        self.dirty = true;
    }

    /// Follows the cabin from `radii` cabin radii away (within the zoom limits).
    pub fn focus_cabin(&mut self, radii: f32) {
        if let Some((c, r)) = self.cabin {
            self.follow = true;
            self.at_home = false;
            self.camera.target = Vector3::from(c);
            self.camera.distance = radii * r.max(1.0);
            self.camera.zoom(1.0);
            self.dirty = true;
        }
    }

    /// Draws the current frame; returns the CPU time of the draw call, ms.
    pub fn render(&mut self) -> Result<f64, JsValue> {
        let t0 = now_ms();
        let (w, h) = self.r.size();
        let vp = self
            .camera
            .view_proj(w as f32 / h.max(1) as f32, self.stat.radius);
        self.r.draw(vp.into()).map_err(err)?;
        self.dirty = false;
        Ok(now_ms() - t0)
    }

    /// CPU time of the last `set_frame` (parse, cable curves from the solver, upload), ms.
    pub fn set_frame_ms(&self) -> f64 {
        self.cpu_ms
    }

    /// The canvas's drawing size changed (device pixels, device pixel ratio).
    pub fn resize(&mut self, width: u32, height: u32, pixel_ratio: f32) {
        let before = self.r.size();
        self.r.resize(width, height, pixel_ratio);
        if self.at_home
            && self.r.size() != before
            && let Some(system) = self.system.take()
        {
            self.go_home(&system);
            self.system = Some(system);
        }
        self.dirty = true;
    }

    /// A drag of `(dx, dy)` CSS pixels: button 0 rotates, 2 pans.
    pub fn drag(&mut self, dx: f32, dy: f32, button: u32, css_height: f32) {
        if button == 2 {
            self.camera.pan(dx, dy, css_height);
            self.follow = false;
        } else {
            self.camera.rotate(dx, dy);
        }
        self.at_home = false;
        self.dirty = true;
    }

    /// Zoom by `factor` (wheel or pinch).
    pub fn zoom(&mut self, factor: f32) {
        self.camera.zoom(factor);
        self.at_home = false;
        self.dirty = true;
    }

    /// Toggles following the cabin; returns the new state.
    pub fn toggle_follow(&mut self) -> bool {
        self.follow = !self.follow;
        self.at_home = false;
        if !self.follow {
            self.camera.target = self.home_target;
        } else if let Some((c, _)) = self.cabin {
            // The cabin drawn: the frame's, or the simulated one in a playback.
            self.camera.target = Vector3::from(c);
            self.camera.distance = self.camera.distance.min(0.6 * self.stat.radius.max(20.0));
        }
        self.dirty = true;
        self.follow
    }

    /// Back to the scenario's first view (and stop following the cabin).
    pub fn reset_view(&mut self) {
        if let Some(system) = self.system.take() {
            self.go_home(&system);
            self.system = Some(system);
        }
        self.follow = false;
        self.dirty = true;
    }

    /// Where the page writes its overlay, in CSS pixels from the canvas's top left (`null`
    /// behind the camera): `{"anchors": [[x, y]…], "cables": [[x, y]…], "cabin": [x, y],
    /// "cabin_px": radius on screen, "north": [dx, dy] (unit, screen), "px_per_m": at the
    /// point looked at}`.
    pub fn overlay(&self, css_width: f32, css_height: f32) -> String {
        let Some(system) = &self.system else {
            return "{}".into();
        };
        let aspect = css_width / css_height.max(1.0);
        let r = self.stat.radius;
        let px = |p: Vector3<f32>| {
            self.camera.project(p, aspect, r).map(|[x, y]| {
                [
                    (0.5 * (x + 1.0) * css_width).round(),
                    (0.5 * (1.0 - y) * css_height).round(),
                ]
            })
        };
        let anchors: Vec<_> = system
            .cables
            .iter()
            .map(|c| px(c.anchor_m.cast::<f32>()))
            .collect();
        let cables: Vec<_> = self.labels.iter().map(|&p| px(Vector3::from(p))).collect();
        let t = self.camera.target;
        let (north, px_per_m) = match (px(t), px(t + Vector3::y()), px(t + self.camera.right())) {
            (Some(a), Some(b), Some(c)) => {
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let n = dx.hypot(dy);
                let north = if n > 1e-6 {
                    [dx / n, dy / n]
                } else {
                    [0.0, -1.0]
                };
                // One metre across the screen at the target (right is perpendicular to the view).
                let scale = ((c[0] - a[0]).powi(2) + (c[1] - a[1]).powi(2)).sqrt();
                (north, scale)
            }
            _ => ([0.0, -1.0], 0.0),
        };
        let (cabin, cabin_px) = match self.cabin {
            Some((c, radius)) => {
                let at = px(Vector3::from(c));
                let edge = px(Vector3::from(c) + self.camera.right() * radius);
                let rpx = match (at, edge) {
                    (Some(a), Some(b)) => (b[0] - a[0]).hypot(b[1] - a[1]),
                    _ => 0.0,
                };
                (at, rpx)
            }
            None => (None, 0.0),
        };
        serde_json::json!({
            "anchors": anchors, "cables": cables, "cabin": cabin, "cabin_px": cabin_px,
            "north": north, "px_per_m": px_per_m,
        })
        .to_string()
    }

    /// The colour scale's range `[lo, hi]`, N.
    pub fn tension_range(&self) -> Vec<f64> {
        vec![self.stat.tension_range_n.0, self.stat.tension_range_n.1]
    }

    /// The tension limits marked on the colour bar `[min, max]`, N (empty without limits).
    pub fn tension_limits(&self) -> Vec<f64> {
        self.stat
            .tension_limits_n
            .map_or(vec![], |(lo, hi)| vec![lo, hi])
    }

    /// The focal cap's tension-margin colour range `[lo, hi]`, N (`[0, 0]` without a cap).
    pub fn cap_margin_range(&self) -> Vec<f64> {
        vec![
            self.stat.cap_margin_range_n.0,
            self.stat.cap_margin_range_n.1,
        ]
    }

    /// The planned path as a flat `[x, y, z, …]` list (for the CSV of the trajectory).
    pub fn path(&self) -> Vec<f32> {
        self.stat.path.iter().flatten().copied().collect()
    }
}

impl Viewer {
    /// Back to the first view.
    fn go_home(&mut self, system: &System) {
        self.camera = self.home_camera(system);
        self.home_target = self.camera.target;
        self.at_home = true;
    }

    /// The scenario's first view: the anchors and the cabin along its path framed to fill the
    /// canvas (`StaticScene::framing_points`), looking north from the south, down 26°; with
    /// zoom limits: never nearer than three cabin radii (the camera stays outside the cabin),
    /// never farther than twenty scene radii.
    fn home_camera(&self, system: &System) -> OrbitCamera {
        let ring = system
            .cables
            .iter()
            .map(|c| c.attachment_m.xy().norm())
            .fold(0.0, f64::max) as f32;
        let r = self.stat.radius;
        let (w, h) = self.r.size();
        let mut cam = OrbitCamera::new(self.stat.center, 2.6 * r);
        cam.yaw = std::f32::consts::FRAC_PI_2;
        cam.framed(
            &self.stat.framing_points(system),
            w as f32 / h.max(1) as f32,
            0.94,
        )
        .with_limits((3.0 * ring).max(0.02 * r), 20.0 * r)
    }
}

/// The CSS gradient of the tension colormap (for the legend).
#[wasm_bindgen]
pub fn legend_gradient() -> String {
    crate::colormap::css_gradient(12)
}

/// The plan's default largest winch speed, m/s (assumed; the winch-speed plot's limit lines).
#[wasm_bindgen]
pub fn default_max_winch_speed_m_s() -> f64 {
    feedtrack_api::wire::plan::default_winch()
}

/// The CSS gradient of the margin colormap (the focal cap's own legend).
#[wasm_bindgen]
pub fn margin_gradient() -> String {
    crate::colormap::margin_css_gradient(7)
}

/// `POST /api/v1/trajectory`'s CSV for `request` (`{"preset", "trajectory"}`), solved in the
/// page: the viewer's CSV download offline (the same columns as the server's).
#[wasm_bindgen]
pub fn trajectory_csv(request: &str) -> Result<String, JsValue> {
    let req: feedtrack_api::wire::TrajectoryRequest =
        parse(request.as_bytes()).map_err(|e| err(e.body().error.message))?;
    let stream = api::trajectory_stream(&req).map_err(|e| err(e.body().error.message))?;
    let mut out = Vec::new();
    feedtrack_api::encode::write_trajectory(
        stream,
        feedtrack_api::encode::TrajectoryFormat::Csv,
        usize::MAX,
        &mut |b| {
            out.extend_from_slice(&b);
            true
        },
    );
    String::from_utf8(out).map_err(err)
}

/// A source's pass over `preset`'s site for `horizon_s` from `from_utc` (see
/// `feedtrack_api::ops::source_pass`): `{"name", …, "pass", "windows"}`.
#[wasm_bindgen]
pub fn source_pass_json(
    preset: &str,
    ra_deg: f64,
    dec_deg: f64,
    from_utc: &str,
    horizon_s: f64,
) -> Result<String, JsValue> {
    let src = feedtrack_api::wire::SourceJson {
        ra_deg,
        dec_deg,
        name: None,
    };
    let p = api::source_pass(preset, &src, from_utc, horizon_s)
        .map_err(|e| err(e.body().error.message))?;
    serde_json::to_string(&p).map_err(err)
}

/// Plans observations in the page, as `POST /api/v1/plan` answers (the offline mode).
#[wasm_bindgen]
pub fn plan_json(request: &str) -> Result<String, JsValue> {
    let req: PlanRequest = parse(request.as_bytes()).map_err(|e| err(e.body().error.message))?;
    let p = api::plan(&req).map_err(|e| err(e.body().error.message))?;
    serde_json::to_string(&p).map_err(err)
}

/// The built-in source catalogue, as `GET /api/v1/catalogue` answers.
#[wasm_bindgen]
pub fn catalogue_json() -> String {
    serde_json::to_string(&api::catalogue()).unwrap_or_else(|_| "[]".into())
}

/// Every preset, as `GET /api/v1/presets` answers.
#[wasm_bindgen]
pub fn presets_json() -> String {
    serde_json::to_string(&api::presets()).unwrap_or_else(|_| "[]".into())
}

/// A scenario solved in the page, frame by frame (the offline mode): the same code as the
/// server's live run.
#[wasm_bindgen]
pub struct OfflineRun {
    run: LiveRun,
}

#[wasm_bindgen]
impl OfflineRun {
    /// Runs `preset` along `trajectory_json` (`""` for the preset's own trajectory).
    #[wasm_bindgen(constructor)]
    pub fn new(preset: &str, trajectory_json: &str) -> Result<OfflineRun, JsValue> {
        let traj: Option<TrajectoryJson> = if trajectory_json.trim().is_empty() {
            None
        } else {
            Some(
                from_value(
                    serde_json::from_str(trajectory_json).map_err(err)?,
                    "trajectory.",
                )
                .map_err(|e| err(e.body().error.message))?,
            )
        };
        // Refused: the error body as JSON (code, message, field, next_window), as the server
        // sends it on the live socket. The scene (path, tension range, cap map) is computed
        // here, once per scenario load, as the server does on its pool: the viewer only draws.
        let run = LiveRun::with_scene(1, preset, traj.as_ref())
            .map_err(|e| err(serde_json::to_string(&e.body()).unwrap_or_default()))?;
        Ok(OfflineRun { run })
    }

    /// The `{"type":"scenario",…}` message.
    pub fn scenario_json(&self) -> String {
        serde_json::to_string(&ServerMessage::Scenario(Box::new(
            self.run.scenario.clone(),
        )))
        .unwrap_or_default()
    }

    /// Trajectory start, s.
    pub fn start_s(&self) -> f64 {
        self.run.start_s()
    }

    /// Trajectory duration, s.
    pub fn duration_s(&self) -> f64 {
        self.run.scenario.duration_s
    }

    /// Solves at scenario time `t_s` and returns the `{"type":"frame",…}` message.
    pub fn frame_json(&mut self, t_s: f64, wall_ms: f64, speed: f64, paused: bool) -> String {
        let f = self.run.frame(t_s, wall_ms, speed, paused);
        serde_json::to_string(&ServerMessage::Frame(f)).unwrap_or_default()
    }
}

/// Runs a solver bench case (see `feedtrack bench`) for `seconds` with the page's clock;
/// returns `{"case", "solves_per_s", "median_ns", "mean_iterations", "solves"}`.
#[wasm_bindgen]
pub fn run_bench(case: &str, seconds: f64) -> Result<String, JsValue> {
    let mut clock = || now_ms() / 1000.0;
    let r = feedtrack_solver::fixtures::bench::run_case(case, seconds, &mut clock).map_err(err)?;
    Ok(serde_json::json!({
        "case": r.case,
        "solves_per_s": r.solves_per_s,
        "median_ns": r.median_ns,
        "mean_iterations": r.mean_iterations,
        "solves": r.solves,
    })
    .to_string())
}

/// `POST /api/v1/inverse` in the page (the offline mode): the answer's JSON, or the error body's
/// JSON as the thrown value.
#[wasm_bindgen]
pub fn inverse_json(request: &str) -> Result<String, JsValue> {
    let body =
        |e: feedtrack_api::ApiError| err(serde_json::to_string(&e.body()).unwrap_or_default());
    let req: feedtrack_api::wire::InverseRequest = parse(request.as_bytes()).map_err(body)?;
    let a = api::inverse(&req).map_err(body)?;
    serde_json::to_string(&a).map_err(err)
}

/// `POST /api/v1/simulate` computed in the page, in pieces (the offline mode): the same code
/// and the same JSON answer as the server's, so that live and offline share one playback.
#[wasm_bindgen]
pub struct OfflineSimulation {
    sim: Option<ChunkedSimulation>,
}

#[wasm_bindgen]
impl OfflineSimulation {
    /// Checks `request` and builds the model (refused: the error body's JSON, as the server
    /// sends it).
    #[wasm_bindgen(constructor)]
    pub fn new(request: &str) -> Result<OfflineSimulation, JsValue> {
        let sim = ChunkedSimulation::new(request)
            .map_err(|b| err(serde_json::to_string(&b).unwrap_or_default()))?;
        Ok(OfflineSimulation { sim: Some(sim) })
    }

    /// Computes for about `budget_ms` of the page's time; returns whether the run has ended.
    pub fn advance(&mut self, budget_ms: f64) -> bool {
        let Some(sim) = &mut self.sim else {
            return true;
        };
        let deadline = now_ms() + budget_ms;
        sim.advance(&mut || now_ms() < deadline)
    }

    /// Samples computed so far.
    pub fn samples_done(&self) -> usize {
        self.sim.as_ref().map_or(0, ChunkedSimulation::emitted)
    }

    /// Samples of the whole run.
    pub fn samples_total(&self) -> usize {
        self.sim.as_ref().map_or(0, ChunkedSimulation::total)
    }

    /// The answer's JSON (once the run has ended; the run is then released).
    pub fn answer_json(&mut self) -> Result<String, JsValue> {
        match self.sim.take() {
            Some(s) if s.is_done() => Ok(s.finish()),
            Some(s) => {
                self.sim = Some(s);
                Err(err("the simulation has not ended yet"))
            }
            None => Err(err("the answer was already taken")),
        }
    }
}
