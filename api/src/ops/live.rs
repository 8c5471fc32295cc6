//! The live run on the wire: a scenario description and its frames, shared by the server's
//! live stream and the viewer's offline mode (so both produce the same frames).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use feedtrack_solver::Pose;
use feedtrack_solver::astro::Utc;
use feedtrack_solver::astro::sky::{self};
use feedtrack_solver::ops::live::{LiveClock, LiveFrame, LiveRun as SolverRun, wrap};
use feedtrack_solver::ops::trajectory::Trajectory;
use feedtrack_solver::{FieldPath, System, fixtures::presets};

use crate::error::{ApiError, WindowJson};
use crate::wire::live::{CapMapJson, SceneJson};
use crate::wire::sky::sky_json;
use crate::wire::vec::a3;
use crate::wire::{
    FrameCableJson, FrameJson, LiveModeJson, ScenarioJson, ScenarioSourceJson, SourceJson, Status,
    SystemJson, TrajectoryJson,
};

/// How far ahead a live track looks for its source's pass and next window, s.
pub const PASS_HORIZON_S: f64 = 24.0 * 3600.0;
/// Time between the points of a scenario's sky pass, s.
pub const PASS_STEP_S: f64 = 300.0;

fn hhmmss(u: &Utc) -> String {
    u.to_iso().get(11..19).unwrap_or("").to_string()
}

/// Minutes in words, in full up to a year and in scientific notation beyond (never a
/// 300-digit echo of an absurd request).
fn minutes(s: f64) -> String {
    let m = s / 60.0;
    if m.abs() < 525_600.0 {
        format!("{m:.0} min")
    } else {
        format!("{m:.3e} min")
    }
}

/// Why a window ends at `t` (s after `start`): the zenith limit, or the end of the dates the
/// Earth-orientation models cover.
fn window_end_reason(start: &Utc, t: f64, limit: f64) -> String {
    if start.plus_seconds(t + 1.0).in_sofa_range() {
        format!("passes the {limit}° zenith limit")
    } else {
        "reaches the end of the dates the Earth-orientation models cover (2099-12-31)".into()
    }
}

fn pass_json(
    site: &feedtrack_solver::Site,
    limit: f64,
    start: Utc,
    src: sky::Source,
    name: &str,
    horizon_s: f64,
) -> (ScenarioSourceJson, sky::SkyPass) {
    let pass = sky::sky_pass(site, start, src, limit, PASS_STEP_S, horizon_s);
    let json = ScenarioSourceJson {
        name: name.to_string(),
        ra_deg: src.ra_deg,
        dec_deg: src.dec_deg,
        zenith_limit_deg: limit,
        from_utc: start.to_iso(),
        step_s: PASS_STEP_S,
        pass: pass
            .points
            .iter()
            .map(|p| p.map(|(az, el)| [az.to_degrees(), el.to_degrees()]))
            .collect(),
        windows: pass
            .windows
            .iter()
            .map(|&(a, b)| WindowJson {
                start_utc: start.plus_seconds(a).to_iso(),
                end_utc: start.plus_seconds(b).to_iso(),
            })
            .collect(),
    };
    (json, pass)
}

/// `source`'s pass over `preset`'s site for `horizon_s` (at most a day) from `from_utc`: where it
/// stands and its windows within the zenith limit (the viewer's plan editor checks each
/// observation with it before the plan is run).
pub fn source_pass(
    preset: &str,
    source: &SourceJson,
    from_utc: &str,
    horizon_s: f64,
) -> Result<ScenarioSourceJson, ApiError> {
    let p = presets::preset(preset)?;
    let (Some(site), Some(refl)) = (&p.system.site, &p.system.reflector) else {
        return Err(ApiError::new(
            crate::error::ErrorCode::InvalidInput,
            format!("preset {preset} has no site and reflector: no sky"),
        ));
    };
    let start = Utc::parse(from_utc, "from_utc")?;
    let horizon = if horizon_s.is_finite() {
        horizon_s.clamp(0.0, PASS_HORIZON_S)
    } else {
        PASS_HORIZON_S
    };
    let finite = source.ra_deg.is_finite() && source.dec_deg.abs() <= 90.0;
    if !start.in_sofa_range() || !finite {
        return Err(ApiError::new(
            crate::error::ErrorCode::InvalidInput,
            "the instant or the source's coordinates are out of range",
        ));
    }
    let src = sky::Source {
        ra_deg: source.ra_deg,
        dec_deg: source.dec_deg,
    };
    let name = source.name.clone().unwrap_or_default();
    Ok(pass_json(site, refl.max_zenith_deg, start, src, &name, horizon).0)
}

/// A live track checked against its source's pass: refused (with the next window) when the
/// source is not up at the start, ended where it passes the zenith limit (said in `notices`).
fn checked_track(
    system: &System,
    t: &TrajectoryJson,
    notices: &mut Vec<String>,
) -> Result<(TrajectoryJson, Option<ScenarioSourceJson>), ApiError> {
    let TrajectoryJson::Track {
        source,
        start_utc,
        duration_s,
        step_s,
        ..
    } = t
    else {
        return Ok((t.clone(), None));
    };
    let (Some(site), Some(refl)) = (&system.site, &system.reflector) else {
        return Ok((t.clone(), None)); // to_trajectory says what is missing
    };
    let start = Utc::parse(start_utc, FieldPath::new("trajectory").key("start_utc"))?;
    if !(start.in_sofa_range() && source.ra_deg.is_finite() && source.dec_deg.is_finite()) {
        return Ok((t.clone(), None)); // to_trajectory refuses it, naming the field
    }
    let src = sky::Source {
        ra_deg: source.ra_deg,
        dec_deg: source.dec_deg,
    };
    let name = source
        .name
        .clone()
        .unwrap_or_else(|| format!("RA {:.3}° Dec {:.3}°", source.ra_deg, source.dec_deg));
    let limit = refl.max_zenith_deg;
    let (json, pass) = pass_json(site, limit, start, src, &name, PASS_HORIZON_S);
    let up_now = pass.windows.first().filter(|w| w.0 == 0.0);
    let Some(&(_, end)) = up_now else {
        let zen = pass.points[0].map(|(_, el)| 90.0 - el.to_degrees());
        let next = pass.windows.first();
        let message = format!(
            "{name} is not observable at {} UTC{}, beyond the {limit}° zenith limit; {}",
            hhmmss(&start),
            zen.map(|z| format!(" (zenith angle {z:.1}°)"))
                .unwrap_or_default(),
            match next {
                Some(&(a, b)) => format!(
                    "it is next observable {}–{} UTC",
                    hhmmss(&start.plus_seconds(a)),
                    hhmmss(&start.plus_seconds(b))
                ),
                None if !start.plus_seconds(PASS_HORIZON_S).in_sofa_range() => {
                    "it does not come within the limit before the end of the dates the \
                 Earth-orientation models cover (2099-12-31)"
                        .into()
                }
                None => "it does not come within the limit in the next 24 h".into(),
            }
        );
        return Err(ApiError::NotUp {
            message,
            next_window: json.windows.first().cloned().map(Box::new),
        });
    };
    let step = step_s.max(1e-3);
    if end < *duration_s {
        let kept = (end / step).floor() * step;
        let why = window_end_reason(&start, end, limit);
        if kept < step {
            // Not even one step of the track within the limit: nothing to run.
            return Err(ApiError::NotUp {
                message: format!(
                    "{name} {why} at {} UTC, less than one step ({step} s) after the track's \
                     start",
                    hhmmss(&start.plus_seconds(end))
                ),
                next_window: None,
            });
        }
        notices.push(format!(
            "{name} {why} at {} UTC: the track ends there ({} of the {} asked)",
            hhmmss(&start.plus_seconds(end)),
            minutes(kept),
            minutes(*duration_s)
        ));
        let mut trimmed = t.clone();
        if let TrajectoryJson::Track { duration_s, .. } = &mut trimmed {
            *duration_s = kept;
        }
        return Ok((trimmed, Some(json)));
    }
    Ok((t.clone(), Some(json)))
}

/// Checks a scenario's fields without looking at the sky or solving (microseconds); errors
/// name fields as in the live socket's `scenario` op (`trajectory.…`).
pub fn check_scenario(preset: &str, trajectory: Option<&TrajectoryJson>) -> Result<(), ApiError> {
    let p = presets::preset(preset)?;
    if let Some(t) = trajectory {
        t.to_trajectory(&p.system)?;
    }
    Ok(())
}

/// Builds the scenario description for a preset and trajectory (default: the preset's own).
/// A track is checked against its source's pass ([`checked_track`]). Errors name fields as in
/// the live socket's `scenario` op (`trajectory.…`).
pub fn scenario(
    scenario_id: u64,
    preset_name: &str,
    trajectory: Option<&TrajectoryJson>,
) -> Result<(ScenarioJson, System, Trajectory), ApiError> {
    let p = presets::preset(preset_name)?;
    let mut notices = Vec::new();
    let (traj, source) = match trajectory {
        Some(t) => {
            // Validated first (every field in range, naming it), then checked against the sky.
            let asked = t.to_trajectory(&p.system)?;
            let (checked, source) = checked_track(&p.system, t, &mut notices)?;
            let traj = if notices.is_empty() {
                asked
            } else {
                checked.to_trajectory(&p.system)?
            };
            (traj, source)
        }
        None => (p.default_trajectory.clone(), None),
    };
    let duration = traj.time(traj.len().saturating_sub(1)) - traj.time(0);
    Ok((
        ScenarioJson {
            scenario_id,
            preset: p.system.name.clone(),
            system: SystemJson::from_system(&p.system),
            trajectory: TrajectoryJson::from_trajectory(&traj),
            duration_s: duration,
            assumptions: p.system.assumptions.clone(),
            mode: LiveModeJson::Replay,
            schedule: None,
            source,
            notices,
            scene: None,
        },
        p.system,
        traj,
    ))
}

/// Most points of a scene's planned path (a track's: [`SCENE_TRACK_PATH_POINTS`]).
pub const SCENE_PATH_POINTS: usize = 200;
/// Most points of a track's planned path (each of its samples costs a full SOFA evaluation; the
/// path is smooth).
pub const SCENE_TRACK_PATH_POINTS: usize = 48;
/// The cap map's azimuth step, deg.
pub const CAP_AZIMUTH_STEP_DEG: f64 = 15.0;
/// The cap map's zenith-angle step, deg.
pub const CAP_ZENITH_STEP_DEG: f64 = 5.0;
/// Most points of a cap map: 24 azimuths × 19 zenith angles (a zenith limit of 90°).
pub const MAX_CAP_POINTS: usize = 24 * 19;
/// Most bytes of a scene's JSON (`scenario.scene`), whatever the trajectory: 200 path points
/// and 456 cap points with every number at its longest (24 characters) make about 35 kB; a
/// preset's own scene is about 9 kB.
pub const MAX_SCENE_BYTES: usize = 40 * 1024;

/// `x` rounded to `1 / per` (the shortest text: 0.235, not 0.23500000000000001; never -0).
fn round_to(x: f64, per: f64) -> f64 {
    let r = (x * per).round() / per + 0.0;
    if r.is_finite() { r } else { x }
}

/// The planned path and the tension range over it: up to [`SCENE_PATH_POINTS`] samples of the
/// trajectory (evenly spread, the first and the last among them), solved in order by one warm
/// solver.
fn path_and_tensions(system: &System, traj: &Trajectory) -> SceneJson {
    let n = traj.len().max(1);
    let most = if matches!(traj, Trajectory::Track { .. }) {
        SCENE_TRACK_PATH_POINTS
    } else {
        SCENE_PATH_POINTS
    };
    let k = most.min(n);
    let mut scene = SceneJson {
        path_m: Vec::with_capacity(k),
        path_t_s: Vec::with_capacity(k),
        tension_range_n: None,
        cap: None,
    };
    let mut solver = feedtrack_solver::InverseSolver::new(system.clone()).ok();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for j in 0..k {
        let idx = if k > 1 { j * (n - 1) / (k - 1) } else { 0 };
        let (time, pose, motion) = traj.sample(idx);
        let p = pose.position_m;
        if !(time.is_finite() && p.iter().all(|x| x.is_finite())) {
            continue;
        }
        scene.path_m.push([p.x, p.y, p.z].map(|x| round_to(x, 1e3)));
        scene.path_t_s.push(round_to(time, 1e3));
        let Some(solver) = solver.as_mut() else {
            continue;
        };
        match solver.solve(&pose, &motion) {
            Ok(sol) => {
                for c in &sol.cables {
                    lo = lo.min(c.cable.tension_body_n().min(c.cable.tension_anchor_n()));
                    hi = hi.max(c.cable.tension_max_n());
                }
            }
            Err(_) => solver.reset(),
        }
    }
    if lo.is_finite() && hi.is_finite() {
        scene.tension_range_n = Some([lo, hi]);
    }
    scene
}

/// The focal cap's map of `system` on the [`CAP_AZIMUTH_STEP_DEG`] × [`CAP_ZENITH_STEP_DEG`]
/// grid (`None` without a reflector, or when the map cannot be made).
pub fn cap_map(system: &System) -> Option<CapMapJson> {
    let w = feedtrack_solver::ops::workspace::workspace(
        system,
        CAP_AZIMUTH_STEP_DEG,
        CAP_ZENITH_STEP_DEG,
    )
    .ok()?;
    let azimuth_count = (360.0 / w.azimuth_step_deg).round() as usize;
    let zenith_count = w.points.len() / azimuth_count.max(1);
    if w.points.len() != azimuth_count * zenith_count || w.points.len() > MAX_CAP_POINTS {
        return None;
    }
    let margin_n: Vec<Option<f64>> = w
        .points
        .iter()
        .map(|p| p.margin.map(|m| m.0).filter(|m| m.is_finite()))
        .map(|m| m.map(|m| round_to(m, 1.0)))
        .collect();
    let largest = margin_n
        .iter()
        .flatten()
        .copied()
        .reduce(f64::max)
        .unwrap_or(1.0)
        .max(1.0);
    Some(CapMapJson {
        azimuth_step_deg: w.azimuth_step_deg,
        zenith_step_deg: w.zenith_step_deg,
        azimuth_count,
        zenith_count,
        feasible: w.points.iter().map(|p| p.feasible).collect(),
        margin_n,
        margin_range_n: [0.0, largest],
    })
}

/// The cap maps made so far, by preset (a preset's system never changes, so its map is made
/// once per process).
static CAP_MAPS: Mutex<Vec<(String, Option<Arc<CapMapJson>>)>> = Mutex::new(Vec::new());

/// [`cap_map`] of a scenario's system: from [`CAP_MAPS`] when the system is its preset's.
fn cached_cap_map(scn: &ScenarioJson, system: &System) -> Option<Arc<CapMapJson>> {
    system.reflector.as_ref()?;
    let is_preset = presets::preset(&scn.preset)
        .is_ok_and(|p| SystemJson::from_system(&p.system) == scn.system);
    if !is_preset {
        return cap_map(system).map(Arc::new);
    }
    let lock = || CAP_MAPS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, m)) = lock().iter().find(|(name, _)| *name == scn.preset) {
        return m.clone();
    }
    // Made outside the lock (it takes every core for a moment); two first builds at once
    // both make it, and the first one stored is kept.
    let made = cap_map(system).map(Arc::new);
    let mut maps = lock();
    if let Some((_, m)) = maps.iter().find(|(name, _)| *name == scn.preset) {
        return m.clone();
    }
    maps.push((scn.preset.clone(), made.clone()));
    made
}

/// What the viewer draws of `scn` besides its system ([`SceneJson`]): its trajectory's planned
/// path and tension range (up to [`SCENE_PATH_POINTS`] solves), and its system's cap map
/// (a preset's made once per process). Built where the scenario is built (the server's
/// blocking pool, the offline page once per scenario), never per message.
pub fn scene(scn: &ScenarioJson) -> Result<SceneJson, ApiError> {
    let system = scn.system.to_system()?;
    let traj = scn.trajectory.to_trajectory(&system)?;
    let mut scene = path_and_tensions(&system, &traj);
    scene.cap = cached_cap_map(scn, &system).map(|m| (*m).clone());
    Ok(scene)
}

/// Sets `scn.scene` ([`scene`]).
pub fn attach_scene(scn: &mut ScenarioJson) -> Result<(), ApiError> {
    scn.scene = Some(scene(scn)?);
    Ok(())
}

/// A live scenario being run: the solver's [`feedtrack_solver::ops::live::LiveRun`] with its
/// scenario description, giving wire frames.
pub struct LiveRun {
    /// The scenario description (sent to clients).
    pub scenario: ScenarioJson,
    run: SolverRun,
    seq: u64,
}

impl LiveRun {
    /// Runs `preset` along `trajectory` (default: the preset's own); errors name fields as in
    /// the live socket's `scenario` op (`trajectory.…`, see [`scenario`]).
    pub fn new(
        scenario_id: u64,
        preset: &str,
        trajectory: Option<&TrajectoryJson>,
    ) -> Result<Self, ApiError> {
        let (scenario, system, trajectory) = scenario(scenario_id, preset, trajectory)?;
        Ok(Self {
            scenario,
            run: SolverRun::new(system, trajectory)?,
            seq: 0,
        })
    }

    /// [`LiveRun::new`] with the scenario's [`SceneJson`] attached ([`attach_scene`]): what a
    /// viewer is sent.
    pub fn with_scene(
        scenario_id: u64,
        preset: &str,
        trajectory: Option<&TrajectoryJson>,
    ) -> Result<Self, ApiError> {
        let mut run = Self::new(scenario_id, preset, trajectory)?;
        attach_scene(&mut run.scenario)?;
        Ok(run)
    }

    /// Scenario time of the trajectory's first sample, s.
    pub fn start_s(&self) -> f64 {
        self.run.start_s()
    }

    /// `t` folded into the trajectory's time span (the run loops).
    pub fn wrap(&self, t: f64) -> f64 {
        self.run.wrap(t)
    }

    /// Solves the scenario at time `t` (folded) and builds the frame.
    pub fn frame(&mut self, t: f64, wall_ms: f64, speed: f64, paused: bool) -> FrameJson {
        self.frame_posed(t, wall_ms, speed, paused).0
    }

    /// [`LiveRun::frame`] with the pose it shows (the command a measurement is compared
    /// with), so that nobody turns the wire frame back into a pose.
    pub fn frame_posed(
        &mut self,
        t: f64,
        wall_ms: f64,
        speed: f64,
        paused: bool,
    ) -> (FrameJson, Pose) {
        let f = self.run.frame(t);
        self.seq += 1;
        let json = frame_json(
            &f,
            self.seq,
            self.scenario.scenario_id,
            wall_ms,
            speed,
            paused,
        );
        (json, f.pose)
    }

    /// Scenario duration, s (the run loops over `[start_s, start_s + duration_s)`).
    pub fn duration_s(&self) -> f64 {
        self.scenario.duration_s
    }
}

/// The live run's one looping clock: scenario time from a monotonic instant (`Duration` since
/// any fixed origin), with a speed factor, pause and seek, folded into the scenario's span
/// `[start_s, start_s + duration_s)` (the run loops).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopClock {
    clock: LiveClock,
    start_s: f64,
    duration_s: f64,
}

impl LoopClock {
    /// A running clock at `start_s` at monotonic instant `at`.
    pub fn new(start_s: f64, duration_s: f64, speed: f64, at: Duration) -> Self {
        Self {
            clock: LiveClock::new(start_s, at.as_secs_f64(), speed),
            start_s,
            duration_s,
        }
    }

    /// Scenario time at `at`, folded into the span.
    pub fn t_s(&self, at: Duration) -> f64 {
        wrap(
            self.clock.now(at.as_secs_f64()),
            self.start_s,
            self.duration_s,
        )
    }

    /// A new span (another scenario), from its start at `at`; speed and pause are kept.
    pub fn restart(&mut self, start_s: f64, duration_s: f64, at: Duration) {
        self.start_s = start_s;
        self.duration_s = duration_s;
        self.clock.seek(start_s, at.as_secs_f64());
    }

    /// Back to the span's start at `at`.
    pub fn rewind(&mut self, at: Duration) {
        self.clock.seek(self.start_s, at.as_secs_f64());
    }

    /// Shows `t_s` from `at` on; `t_s` must be within the span (the caller checks it with
    /// [`LoopClock::contains`]).
    pub fn seek(&mut self, t_s: f64, at: Duration) {
        self.clock
            .seek(wrap(t_s, self.start_s, self.duration_s), at.as_secs_f64());
    }

    /// True when `t_s` is within `[start_s, start_s + duration_s]`.
    pub fn contains(&self, t_s: f64) -> bool {
        t_s.is_finite() && t_s >= self.start_s && t_s <= self.start_s + self.duration_s
    }

    /// Stops or restarts the clock at `at`, keeping the time shown.
    pub fn set_paused(&mut self, paused: bool, at: Duration) {
        let (s, d) = (self.start_s, self.duration_s);
        self.clock
            .set_paused(paused, at.as_secs_f64(), |t| wrap(t, s, d));
    }

    /// Changes the speed factor at `at`, keeping the time shown.
    pub fn set_speed(&mut self, speed: f64, at: Duration) {
        let (s, d) = (self.start_s, self.duration_s);
        self.clock
            .set_speed(speed, at.as_secs_f64(), |t| wrap(t, s, d));
    }

    /// Speed factor.
    pub fn speed(&self) -> f64 {
        self.clock.speed
    }

    /// Paused?
    pub fn paused(&self) -> bool {
        self.clock.paused
    }

    /// The span `(start_s, end_s)`.
    pub fn span(&self) -> (f64, f64) {
        (self.start_s, self.start_s + self.duration_s)
    }
}

impl LiveRun {
    /// A frame that says the solve at `t` failed with `message` (for a failure outside the
    /// solver's own errors, e.g. a panic caught by the caller).
    pub fn error_frame(
        &mut self,
        t: f64,
        wall_ms: f64,
        speed: f64,
        paused: bool,
        message: String,
    ) -> FrameJson {
        self.seq += 1;
        let t = self.run.wrap(t);
        let (pose, _) = self.run.trajectory().at(t);
        let q = pose.orientation;
        FrameJson {
            mode: LiveModeJson::Replay,
            schedule: None,
            measured: None,
            seq: self.seq,
            scenario_id: self.scenario.scenario_id,
            t_s: t,
            wall_ms,
            speed,
            paused,
            status: Status::Error,
            error: Some(message),
            position_m: if pose.position_m.iter().all(|x| x.is_finite()) {
                a3(&pose.position_m)
            } else {
                [0.0; 3]
            },
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
            cables: vec![],
            utc: None,
            sky: None,
        }
    }
}

pub(crate) fn frame_json(
    f: &LiveFrame,
    seq: u64,
    scenario_id: u64,
    wall_ms: f64,
    speed: f64,
    paused: bool,
) -> FrameJson {
    let q = f.pose.orientation;
    let cables = match &f.result {
        Ok(sol) => sol
            .cables
            .iter()
            .map(|c| FrameCableJson {
                unstretched_length_m: c.cable.unstretched_length_m,
                length_rate_m_s: f.length_rates_m_s.get(c.index).copied().unwrap_or(0.0),
                horizontal_tension_n: c.cable.horizontal_tension_n,
                vertical_force_body_n: c.cable.vertical_force_body_n,
                vertical_force_anchor_n: c.cable.vertical_force_anchor_n(),
                anchor_azimuth_deg: c.azimuth_deg(),
                tension_body_n: c.cable.tension_body_n(),
                tension_anchor_n: c.cable.tension_anchor_n(),
                attachment_m: a3(&c.attachment_world_m),
                within_limits: !sol
                    .verdicts
                    .violations
                    .iter()
                    .any(|v| v.cable == Some(c.index)),
            })
            .collect(),
        Err(_) => vec![],
    };
    FrameJson {
        mode: LiveModeJson::Replay,
        schedule: None,
        measured: None,
        seq,
        scenario_id,
        t_s: f.t_s,
        wall_ms,
        speed,
        paused,
        status: Status::of(&f.result),
        error: f.result.as_ref().err().map(|e| e.to_string()),
        position_m: a3(&f.pose.position_m),
        quaternion_wxyz: [q.w, q.i, q.j, q.k],
        cables,
        utc: f.utc.map(|u| u.to_iso()),
        sky: f.sky.map(|(az, el)| sky_json(az, el, &f.pose)),
    }
}

/// The least time a startup track must have before its source passes the zenith limit, s.
pub const MIN_STARTUP_TRACK_S: f64 = 600.0;

/// A track of the catalogue source best placed at `now` (up now, and for longest, at least
/// [`MIN_STARTUP_TRACK_S`]) for a preset with a site and a reflector, for as long as it stays
/// observable (at most `max_s`). `None` when the
/// preset has no site, or no catalogue source is up.
pub fn best_track(
    preset_name: &str,
    now: Utc,
    max_s: f64,
    step_s: f64,
) -> Option<(String, TrajectoryJson)> {
    let p = presets::preset(preset_name).ok()?;
    let (site, refl) = (p.system.site.as_ref()?, p.system.reflector.as_ref()?);
    // Of the catalogue sources up now, the one that stays up longest (at least
    // MIN_STARTUP_TRACK_S: a run that ends within minutes would loop a source about to set).
    let limit = refl.max_zenith_deg - 0.5;
    let (name, src, dur) = sky::CATALOGUE
        .iter()
        .filter_map(|&(name, ra_deg, dec_deg)| {
            let src = sky::Source { ra_deg, dec_deg };
            let d = sky::observable_for(site, now, src, limit, 300.0, max_s);
            (d >= MIN_STARTUP_TRACK_S.min(max_s)).then_some((name, src, d))
        })
        .max_by(|a, b| a.2.total_cmp(&b.2))?;
    let dur = (dur / step_s).floor() * step_s;
    Some((
        name.to_string(),
        TrajectoryJson::Track {
            source: SourceJson {
                ra_deg: src.ra_deg,
                dec_deg: src.dec_deg,
                name: Some(name.to_string()),
            },
            start_utc: now.to_iso(),
            duration_s: dur.max(step_s),
            step_s,
            ut1_minus_utc_s: None,
            polar_motion_arcsec: None,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_holds_the_path_the_tensions_and_the_cap_map() {
        let run = LiveRun::with_scene(1, "fast-like", None).unwrap();
        let s = run.scenario.scene.as_ref().unwrap();
        assert_eq!(s.path_m.len(), SCENE_PATH_POINTS);
        assert_eq!(s.path_t_s.len(), SCENE_PATH_POINTS);
        assert!(s.path_t_s.windows(2).all(|w| w[0] < w[1]));
        // The first point is the trajectory's first pose, to the millimetre.
        let (p0, _) = run.run.trajectory().at(run.start_s());
        for i in 0..3 {
            assert!((s.path_m[0][i] - p0.position_m[i]).abs() <= 5e-4);
        }
        let [lo, hi] = s.tension_range_n.unwrap();
        assert!(0.0 < lo && lo < hi && hi < 800_000.0, "{lo} {hi}");
        let cap = s.cap.as_ref().unwrap();
        // 15° × 5° over the 40° cap.
        assert_eq!((cap.azimuth_count, cap.zenith_count), (24, 9));
        assert_eq!(cap.feasible.len(), 24 * 9);
        assert_eq!(cap.margin_n.len(), 24 * 9);
        assert!(cap.feasible.iter().filter(|f| **f).count() > 100);
        let largest = cap.margin_n.iter().flatten().copied().fold(0.0, f64::max);
        assert_eq!(cap.margin_range_n, [0.0, largest.max(1.0)]);
        let bytes = serde_json::to_string(s).unwrap().len();
        assert!(bytes < 12_000, "{bytes} bytes");

        // No reflector, no cap.
        let paper = LiveRun::with_scene(1, "paper-3-cable", None).unwrap();
        let s = paper.scenario.scene.as_ref().unwrap();
        assert!(s.cap.is_none());
        assert_eq!(s.path_m.len(), SCENE_PATH_POINTS);
        assert!(s.tension_range_n.is_some());
    }

    #[test]
    fn a_presets_cap_map_is_made_once() {
        let a = LiveRun::new(1, "fast-like", None).unwrap();
        let system = a.scenario.system.to_system().unwrap();
        let first = cached_cap_map(&a.scenario, &system).unwrap();
        let b = LiveRun::new(2, "fast-like", None).unwrap();
        let again = cached_cap_map(&b.scenario, &system).unwrap();
        assert!(
            Arc::ptr_eq(&first, &again),
            "the second scenario reuses the map"
        );
        // A system that is not its preset's is mapped for itself.
        let mut other = a.scenario.clone();
        other.system.body.mass_kg *= 1.5;
        let heavier = other.system.to_system().unwrap();
        let own = cached_cap_map(&other, &heavier).unwrap();
        assert!(!Arc::ptr_eq(&first, &own));
    }

    #[test]
    fn a_scene_is_bounded_whatever_its_numbers() {
        // Every number at its longest JSON text (24 characters), every list at its longest.
        let x = -2.225_073_858_507_201_4e-308;
        let s = SceneJson {
            path_m: vec![[x; 3]; SCENE_PATH_POINTS],
            path_t_s: vec![x; SCENE_PATH_POINTS],
            tension_range_n: Some([x, x]),
            cap: Some(CapMapJson {
                azimuth_step_deg: x,
                zenith_step_deg: x,
                azimuth_count: usize::MAX,
                zenith_count: usize::MAX,
                feasible: vec![false; MAX_CAP_POINTS],
                margin_n: vec![Some(x); MAX_CAP_POINTS],
                margin_range_n: [x, x],
            }),
        };
        let bytes = serde_json::to_string(&s).unwrap().len();
        assert!(bytes <= MAX_SCENE_BYTES, "{bytes} bytes");
    }
}
