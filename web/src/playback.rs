//! Playing a simulation back: the samples of `POST /api/v1/simulate` (or of the same answer
//! computed in the page, [`crate::offline`]) drawn as the solver computed them — the simulated
//! cabin at each sample's pose, every cable as the polyline through its lumped-mass nodes
//! (`points_m`: attachment … nodes … anchor), coloured by its tension, and the commanded
//! equilibrium (the catenary model's static equilibrium for the commanded lengths, the sample's
//! `commanded`) as a ghost. Nothing is solved or integrated here: the viewer only draws.
//!
//! The lumped model's samples give each cable's tension at its two ends only; the colour along a
//! cable goes linearly (in length along the polyline) from the one to the other, and a cable is
//! marked (magenta, wider) when an end tension is zero or beyond the cable's limits.

use std::collections::VecDeque;

use feedtrack_api::wire::PoseJson;
use feedtrack_api::wire::simulate::SimCableJson;
use feedtrack_solver::{Pose, System};
use nalgebra::Vector3;
use serde::Deserialize;

use crate::colormap::{ALERT, turbo};
use crate::scene::{
    DynamicScene, Segment, StaticScene, TRAIL, attachment_ring, cube, cylinder, f3, rgba, seg,
};

/// Colour of the simulated cabin: violet, unlike the live cabin's orange, the parked grey and
/// every colour of the tension map.
pub const SIM_CABIN: [f32; 4] = [0.62, 0.5, 1.0, 1.0];
/// Colour of the commanded equilibrium's ghost (a dashed wire cabin): white.
pub const COMMANDED: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
/// Colour of the simulated cabin's trail.
const SIM_TRAIL: [f32; 3] = [0.75, 0.65, 1.0];
/// Segments of each of the ghost's two rings (every other one drawn: dashed).
pub const COMMANDED_RING_SEGMENTS: usize = 48;
/// Struts of the ghost between its rings.
pub const COMMANDED_STRUTS: usize = 8;

/// The part of a sample the viewer reads (the other fields of the answer are ignored).
#[derive(Debug, Clone, Deserialize)]
struct SampleView {
    t_s: f64,
    pose: PoseJson,
    cables: Vec<SimCableJson>,
    #[serde(default)]
    commanded: Option<PoseJson>,
    /// A closed loop's control part: its `commanded_pose` (the trajectory's) is the ghost.
    #[serde(default)]
    control: Option<ControlView>,
}

#[derive(Debug, Clone, Deserialize)]
struct ControlView {
    commanded_pose: PoseJson,
}

#[derive(Debug, Clone, Deserialize)]
struct AnswerView {
    samples: Vec<SampleView>,
}

/// One cable of a sample, ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct SimCableFrame {
    /// Tension at the cabin, N.
    pub tension_body_n: f64,
    /// Tension at the anchor, N.
    pub tension_anchor_n: f64,
    /// The nodes from the cabin's attachment to the anchor, m.
    pub points: Vec<[f32; 3]>,
}

/// One sample, ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct SimFrame {
    /// Simulated time, s.
    pub t_s: f64,
    /// The simulated cabin.
    pub pose: Pose,
    /// Every cable.
    pub cables: Vec<SimCableFrame>,
    /// The ghost: a closed loop's commanded pose (the trajectory's, `control.commanded_pose`),
    /// else the commanded equilibrium when the answer carries it for this sample.
    pub commanded: Option<Pose>,
}

/// A simulation's samples, loaded for playback.
#[derive(Debug, Clone, Default)]
pub struct Playback {
    /// The samples in time order.
    pub frames: Vec<SimFrame>,
}

impl Playback {
    /// Reads a simulation's answer (`{"model", "start", "samples": [...], "summary"}`) for a
    /// system of `cables` cables. Refused: no samples, a sample without its cables' points
    /// (the request needs `curves: true`), a cable count other than the system's, a bad pose.
    pub fn from_answer(json: &str, cables: usize) -> Result<Playback, String> {
        let a: AnswerView =
            serde_json::from_str(json).map_err(|e| format!("not a simulation answer: {e}"))?;
        if a.samples.is_empty() {
            return Err("the simulation answer has no samples".into());
        }
        let mut frames = Vec::with_capacity(a.samples.len());
        for (k, s) in a.samples.into_iter().enumerate() {
            if s.cables.len() != cables {
                return Err(format!(
                    "sample {k} has {} cables, the system {cables}",
                    s.cables.len()
                ));
            }
            let pose = s
                .pose
                .to_pose()
                .map_err(|e| format!("sample {k}: pose: {e}"))?;
            let commanded = match s
                .control
                .as_ref()
                .map(|c| &c.commanded_pose)
                .or(s.commanded.as_ref())
            {
                Some(p) => Some(
                    p.to_pose()
                        .map_err(|e| format!("sample {k}: commanded: {e}"))?,
                ),
                None => None,
            };
            let mut list = Vec::with_capacity(cables);
            for (i, c) in s.cables.into_iter().enumerate() {
                let points: Vec<[f32; 3]> = match c.points_m {
                    Some(p) if p.len() >= 2 => p
                        .iter()
                        .map(|q| [q[0] as f32, q[1] as f32, q[2] as f32])
                        .collect(),
                    _ => {
                        return Err(format!(
                            "sample {k}, cable {}: no points_m (ask with curves: true)",
                            i + 1
                        ));
                    }
                };
                list.push(SimCableFrame {
                    tension_body_n: c.tension_body_n,
                    tension_anchor_n: c.tension_anchor_n,
                    points,
                });
            }
            frames.push(SimFrame {
                t_s: s.t_s,
                pose,
                cables: list,
                commanded,
            });
        }
        Ok(Playback { frames })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The sample shown at time `t_s`: the last one at or before it (samples are never
    /// interpolated: what is drawn was computed).
    pub fn index_at(&self, t_s: f64) -> usize {
        self.frames
            .partition_point(|f| f.t_s <= t_s + 1e-9)
            .saturating_sub(1)
    }
}

/// The cumulative length along a polyline, from its first point.
fn arc_lengths(points: &[[f32; 3]]) -> Vec<f64> {
    let mut s = Vec::with_capacity(points.len());
    let mut acc = 0.0f64;
    for (j, p) in points.iter().enumerate() {
        if j > 0 {
            let q = points[j - 1];
            acc += (0..3)
                .map(|i| (p[i] as f64 - q[i] as f64).powi(2))
                .sum::<f64>()
                .sqrt();
        }
        s.push(acc);
    }
    s
}

/// Whether a simulated cable is marked: an end slack or beyond its limits.
pub fn cable_alert(c: &SimCableFrame, limits: Option<(f64, f64)>) -> bool {
    let (lo, hi) = (
        c.tension_body_n.min(c.tension_anchor_n),
        c.tension_body_n.max(c.tension_anchor_n),
    );
    lo <= 0.0 || limits.is_some_and(|(min, max)| lo < min || hi > max)
}

/// The dashed wire cabin of the commanded equilibrium, and the line from it to the simulated
/// cabin's centre (the tracking error).
fn commanded_ghost(d: &mut DynamicScene, at: &Pose, cabin: &Vector3<f64>, radius: f64, h: f64) {
    let r = 1.12 * radius;
    let rot = at.orientation;
    let pos = at.position_m;
    let ring = |k: usize, z: f64| {
        let a = std::f64::consts::TAU * k as f64 / COMMANDED_RING_SEGMENTS as f64;
        f3(&(pos + rot * Vector3::new(r * a.cos(), r * a.sin(), z)))
    };
    let (zb, zt) = (-0.5 * h, 0.5 * h);
    for z in [zb, zt] {
        for k in (0..COMMANDED_RING_SEGMENTS).step_by(2) {
            d.segments
                .push(seg(ring(k, z), ring(k + 1, z), COMMANDED, COMMANDED, 2.5));
        }
    }
    for j in 0..COMMANDED_STRUTS {
        let k = j * COMMANDED_RING_SEGMENTS / COMMANDED_STRUTS;
        d.segments
            .push(seg(ring(k, zb), ring(k, zt), COMMANDED, COMMANDED, 2.0));
    }
    d.segments
        .push(seg(f3(&pos), f3(cabin), COMMANDED, COMMANDED, 2.0));
}

/// Builds sample `k`'s geometry: the cables through their nodes, the simulated cabin, its axis
/// and trail (the samples before it), and with `ghost` the commanded equilibrium when the
/// sample has one.
pub fn build_sim_dynamic(
    system: &System,
    pb: &Playback,
    k: usize,
    stat: &StaticScene,
    ghost: bool,
) -> DynamicScene {
    let mut d = DynamicScene::default();
    let Some(f) = pb.frames.get(k) else {
        return d;
    };
    let (lo, hi) = stat.tension_range_n;
    let ring = attachment_ring(system);
    for (i, c) in f.cables.iter().enumerate() {
        let limits = system.cables.get(i).and_then(|s| s.tension_limits_n);
        let alert = cable_alert(c, limits);
        let s = arc_lengths(&c.points);
        let total = s.last().copied().unwrap_or(0.0).max(1e-9);
        let color_at = |j: usize| {
            if alert {
                rgba(ALERT, 1.0)
            } else {
                let u = s[j] / total;
                let t = c.tension_body_n + (c.tension_anchor_n - c.tension_body_n) * u;
                rgba(turbo(((t - lo) / (hi - lo)) as f32), 1.0)
            }
        };
        for j in 0..c.points.len() - 1 {
            d.segments.push(seg(
                c.points[j],
                c.points[j + 1],
                color_at(j),
                color_at(j + 1),
                if alert { 7.0 } else { 4.0 },
            ));
        }
        d.cable_labels
            .push(c.points[(2 * (c.points.len() - 1)) / 3]);
        let size = if ring > 0.5 {
            (0.08 * ring as f32).min(0.006 * stat.radius.max(10.0))
        } else {
            0.006 * stat.radius.max(10.0)
        };
        cube(&mut d.mesh, c.points[0], size, [0.95, 0.95, 0.95, 1.0]);
    }
    let pos = f.pose.position_m;
    let rot = f.pose.orientation;
    let point_mass = system.body.is_point_mass() || ring < 0.5;
    d.cabin = f3(&pos);
    d.cabin_radius = if point_mass {
        0.012 * stat.radius.max(10.0)
    } else {
        ring as f32
    };
    let height = 4.0;
    if point_mass {
        cube(&mut d.mesh, f3(&pos), d.cabin_radius, SIM_CABIN);
    } else {
        cylinder(&mut d.mesh, &pos, &rot, ring, height, SIM_CABIN);
    }
    if ghost && let Some(c) = &f.commanded {
        let h = if point_mass {
            2.0 * d.cabin_radius as f64
        } else {
            height
        };
        let radius = d.cabin_radius as f64;
        commanded_ghost(&mut d, c, &pos, radius, h);
    }
    let axis_len = if ring > 0.5 {
        4.0 * ring
    } else {
        0.05 * stat.radius as f64
    };
    let tip = pos + rot * Vector3::z() * axis_len;
    let axis_c = [1.0, 0.9, 0.3, 1.0];
    d.segments
        .push(seg(f3(&pos), f3(&tip), axis_c, axis_c, 3.0));
    // The simulated cabin's trail: the samples before this one, fading.
    let from = k.saturating_sub(TRAIL - 1);
    let trail: VecDeque<[f32; 3]> = pb.frames[from..=k]
        .iter()
        .map(|f| f3(&f.pose.position_m))
        .collect();
    let n = trail.len();
    for j in 1..n {
        let a0 = 0.9 * (j - 1) as f32 / n as f32;
        let a1 = 0.9 * j as f32 / n as f32;
        d.segments.push(seg(
            trail[j - 1],
            trail[j],
            rgba(SIM_TRAIL, a0),
            rgba(SIM_TRAIL, a1),
            3.0,
        ));
    }
    d
}

/// The static scene's ribbons without the live run's planned path (a playback draws no path
/// it did not simulate).
pub fn without_path(stat: &StaticScene) -> &[Segment] {
    let n = stat.path.len().saturating_sub(1);
    &stat.segments[..stat.segments.len().saturating_sub(n)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::build_static;
    use feedtrack_api::ops::LiveRun;
    use serde_json::json;

    /// A made-up answer of two samples for `system` (straight cables of three nodes; the
    /// second sample moved 0.3 m east, with the commanded equilibrium at the first's pose).
    fn answer(system: &System, commanded: bool) -> String {
        let home = system.default_pose();
        let at = |dx: f64| {
            let p = home.position_m + Vector3::new(dx, 0.0, 0.0);
            json!({"position_m": [p.x, p.y, p.z], "orientation": {"quaternion_wxyz": [1.0, 0.0, 0.0, 0.0]}})
        };
        let cables = |dx: f64| -> Vec<serde_json::Value> {
            system
                .cables
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let a = home.position_m + c.attachment_m + Vector3::new(dx, 0.0, 0.0);
                    let b = c.anchor_m;
                    let m = 0.5 * (a + b) - Vector3::new(0.0, 0.0, 5.0);
                    json!({"cable": i + 1, "unstretched_length_m": 300.0,
                           "tension_body_n": 100e3, "tension_anchor_n": 150e3,
                           "points_m": [[a.x, a.y, a.z], [m.x, m.y, m.z], [b.x, b.y, b.z]]})
                })
                .collect()
        };
        let sample = |t: f64, dx: f64| {
            let mut s = json!({"t_s": t, "pose": at(dx), "velocity_m_s": [0, 0, 0],
                               "angular_velocity_rad_s": [0, 0, 0], "cables": cables(dx)});
            if commanded {
                s["commanded"] = at(0.0);
            }
            s
        };
        json!({"model": {}, "start": at(0.0), "samples": [sample(0.0, 0.0), sample(0.1, 0.3)],
               "summary": {}})
        .to_string()
    }

    fn setup() -> (System, StaticScene) {
        let run = LiveRun::with_scene(1, "fast-like", None).unwrap();
        let system = run.scenario.system.to_system().unwrap();
        let stat = build_static(&run.scenario, &system);
        (system, stat)
    }

    #[test]
    fn cables_are_drawn_through_the_simulated_nodes_coloured_from_their_end_tensions() {
        let (system, stat) = setup();
        let pb = Playback::from_answer(&answer(&system, false), system.cables.len()).unwrap();
        assert_eq!(pb.len(), 2);
        let d = build_sim_dynamic(&system, &pb, 1, &stat, true);
        let (lo, hi) = stat.tension_range_n;
        let col = |t: f64| rgba(turbo(((t - lo) / (hi - lo)) as f32), 1.0);
        for (i, c) in pb.frames[1].cables.iter().enumerate() {
            let a = d.segments[2 * i];
            let b = d.segments[2 * i + 1];
            assert_eq!(a.p0, c.points[0]);
            assert_eq!(a.p1, c.points[1]);
            assert_eq!(b.p1, c.points[2]);
            // The body's tension at the attachment, the anchor's at the anchor.
            assert_eq!(a.c0, col(100e3));
            assert_eq!(b.c1, col(150e3));
        }
        // The simulated cabin in its own colour, at the sample's pose; no ghost without
        // `commanded`.
        let cabin: Vec<&crate::scene::MeshVertex> =
            d.mesh.iter().filter(|v| v.color == SIM_CABIN).collect();
        assert!(!cabin.is_empty());
        let mean_x = cabin.iter().map(|v| v.pos[0] as f64).sum::<f64>() / cabin.len() as f64;
        assert!((mean_x - 0.3).abs() < 1e-3, "{mean_x}");
        assert!(!d.segments.iter().any(|s| s.c0 == COMMANDED));
        assert_eq!(d.cabin, f3(&pb.frames[1].pose.position_m));
        // The trail from the first sample to this one.
        assert!(
            d.segments
                .iter()
                .any(|s| s.p0 == f3(&pb.frames[0].pose.position_m)
                    && s.p1 == f3(&pb.frames[1].pose.position_m))
        );
    }

    #[test]
    fn the_commanded_equilibrium_is_a_dashed_wire_cabin_at_its_pose() {
        let (system, stat) = setup();
        let pb = Playback::from_answer(&answer(&system, true), system.cables.len()).unwrap();
        let d = build_sim_dynamic(&system, &pb, 1, &stat, true);
        let ghost: Vec<&Segment> = d.segments.iter().filter(|s| s.c0 == COMMANDED).collect();
        assert_eq!(
            ghost.len(),
            COMMANDED_RING_SEGMENTS + COMMANDED_STRUTS + 1,
            "two dashed rings, the struts, the line to the cabin"
        );
        let rings = &ghost[..COMMANDED_RING_SEGMENTS];
        let home = system.default_pose().position_m;
        let mean: Vec<f64> = (0..3)
            .map(|i| rings.iter().map(|s| s.p0[i] as f64).sum::<f64>() / rings.len() as f64)
            .collect();
        // Centred on the commanded pose (the first sample's), not on the cabin 0.3 m east.
        for i in 0..3 {
            assert!((mean[i] - home[i]).abs() < 0.05, "{mean:?} vs {home:?}");
        }
        // Hidden on request.
        let plain = build_sim_dynamic(&system, &pb, 1, &stat, false);
        assert_eq!(plain.segments.len() + ghost.len(), d.segments.len());
    }

    #[test]
    fn a_closed_loops_ghost_is_its_commanded_pose() {
        let (system, stat) = setup();
        // A closed loop's sample: `control.commanded_pose` 2 m north (not the cabin, not the
        // commanded equilibrium at home).
        let mut a: serde_json::Value = serde_json::from_str(&answer(&system, true)).unwrap();
        let home = system.default_pose().position_m;
        for s in a["samples"].as_array_mut().unwrap() {
            s["control"] = json!({"commanded_pose": {"position_m": [home.x, home.y + 2.0, home.z]},
                                  "feed_error_mm": 300.0, "tilt_error_deg": 0.0, "winches": []});
        }
        let pb = Playback::from_answer(&a.to_string(), system.cables.len()).unwrap();
        let d = build_sim_dynamic(&system, &pb, 1, &stat, true);
        let rings: Vec<&Segment> = d
            .segments
            .iter()
            .filter(|s| s.c0 == COMMANDED)
            .take(COMMANDED_RING_SEGMENTS)
            .collect();
        let mean_y = rings.iter().map(|s| s.p0[1] as f64).sum::<f64>() / rings.len() as f64;
        assert!((mean_y - (home.y + 2.0)).abs() < 0.05, "{mean_y}");
    }

    #[test]
    fn samples_are_shown_as_computed_and_bad_answers_refused() {
        let (system, _) = setup();
        let pb = Playback::from_answer(&answer(&system, false), system.cables.len()).unwrap();
        assert_eq!(pb.index_at(-1.0), 0);
        assert_eq!(pb.index_at(0.05), 0);
        assert_eq!(pb.index_at(0.1), 1);
        assert_eq!(pb.index_at(99.0), 1);
        let n = system.cables.len();
        let no_points = answer(&system, false).replace("\"points_m\"", "\"other\"");
        assert!(
            Playback::from_answer(&no_points, n)
                .unwrap_err()
                .contains("curves: true")
        );
        assert!(
            Playback::from_answer(&answer(&system, false), n + 1)
                .unwrap_err()
                .contains("cables")
        );
        assert!(Playback::from_answer(r#"{"samples": []}"#, n).is_err());
        assert!(Playback::from_answer("{", n).is_err());
    }

    #[test]
    fn a_slack_or_over_limit_cable_is_marked() {
        let mut c = SimCableFrame {
            tension_body_n: 100e3,
            tension_anchor_n: 150e3,
            points: vec![[0.0; 3], [1.0; 3]],
        };
        let lim = Some((20e3, 800e3));
        assert!(!cable_alert(&c, lim));
        c.tension_body_n = 0.0;
        assert!(cable_alert(&c, None));
        c.tension_body_n = 10e3;
        assert!(cable_alert(&c, lim));
        c.tension_body_n = 100e3;
        c.tension_anchor_n = 900e3;
        assert!(cable_alert(&c, lim));
    }

    #[test]
    fn the_playback_static_scene_drops_the_live_path_only() {
        let (_, stat) = setup();
        let n = stat.path.len();
        assert!(n > 2);
        assert_eq!(without_path(&stat).len(), stat.segments.len() - (n - 1));
    }
}
