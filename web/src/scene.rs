//! What to draw, as plain vertex data: the static scene of a scenario (ground grid, scale bar,
//! towers and anchors, reflector bowl, focal cap, planned path) and each frame's cables, cabin
//! and trail. The cable curves come from the solver (`CableSolution::curve`) for the frame's
//! `(H, V, L0)` and end points — the viewer re-implements no physics.

use std::collections::VecDeque;

use feedtrack_api::wire::{FrameJson, ScenarioJson};
use feedtrack_solver::System;
use feedtrack_solver::mechanics::cable::CableSolution;
use nalgebra::{UnitQuaternion, Vector3};

use crate::colormap::{ALERT, margin, turbo};
pub use crate::primitives::{MeshVertex, Segment, cube};
pub(crate) use crate::primitives::{cylinder, f3, rgba, seg};

/// Points per cable curve.
pub const CURVE_POINTS: usize = 48;
/// Trail length, frames.
pub const TRAIL: usize = 600;

/// Radius of the cabin's attachment ring (0 for a point mass), m.
pub(crate) fn attachment_ring(system: &System) -> f64 {
    system
        .cables
        .iter()
        .map(|c| c.attachment_m.xy().norm())
        .fold(0.0, f64::max)
}

/// The static part of a scenario's scene.
#[derive(Debug, Clone, Default)]
pub struct StaticScene {
    /// Ribbons: grid, scale bar, towers, focal cap, path.
    pub segments: Vec<Segment>,
    /// Opaque triangles (anchors).
    pub mesh: Vec<MeshVertex>,
    /// Transparent triangles (the reflector bowl).
    pub transparent: Vec<MeshVertex>,
    /// Centre of the scene, m.
    pub center: Vector3<f32>,
    /// Radius of the scene, m.
    pub radius: f32,
    /// Tension range of the colour scale, N: from the cables' tension limits when every cable
    /// has them (fixed, never scaled to outliers), else from the trajectory's tensions.
    pub tension_range_n: (f64, f64),
    /// The tension limits marked on the colour bar `(lowest minimum, highest maximum)`, N.
    pub tension_limits_n: Option<(f64, f64)>,
    /// Height of the ground plane, m.
    pub ground_z: f64,
    /// The planned path (body positions over the trajectory), m.
    pub path: Vec<[f32; 3]>,
    /// Tension-margin range of the focal cap's colours, N.
    pub cap_margin_range_n: (f64, f64),
    /// Scenario time of each path point, s.
    pub path_t: Vec<f64>,
}

impl StaticScene {
    /// What the first view frames: the cable anchors and the cabin wherever the scenario's
    /// path takes it (each path point with the cabin's attachment ring around it), or its home
    /// pose without a path. The reflector and the ground may be cut by the view's edges: the
    /// cables and the cabin are what an operator looks at.
    pub fn framing_points(&self, system: &System) -> Vec<Vector3<f32>> {
        let ring = system
            .cables
            .iter()
            .map(|c| c.attachment_m.norm())
            .fold(0.0, f64::max) as f32;
        let mut pts: Vec<Vector3<f32>> = system
            .cables
            .iter()
            .map(|c| c.anchor_m.cast::<f32>())
            .collect();
        let mut cabin: Vec<Vector3<f32>> = self.path.iter().map(|p| Vector3::from(*p)).collect();
        if cabin.is_empty()
            && let Some(h) = &system.home_pose
        {
            cabin.push(h.position_m.cast::<f32>());
        }
        for c in cabin {
            for d in [
                Vector3::x(),
                -Vector3::x(),
                Vector3::y(),
                -Vector3::y(),
                Vector3::z(),
                -Vector3::z(),
            ] {
                pts.push(c + d * ring);
            }
        }
        pts
    }
}

/// Rounds a tension range outward to 10 kN (or 100 N for light systems).
fn nice_range(lo: f64, hi: f64) -> (f64, f64) {
    let step = if hi > 2e4 {
        1e4
    } else if hi > 2e3 {
        1e3
    } else {
        100.0
    };
    let lo = (lo / step).floor() * step;
    let hi = ((hi / step).ceil() * step).max(lo + step);
    (lo.max(0.0), hi)
}

/// Builds the static scene: the system's geometry, and from the scenario's scene data
/// (`scn.scene`, computed once by whoever built the scenario) the planned path, the colour
/// scale's range and the focal cap's colours. Nothing is solved here: a scenario message costs
/// its drawing only.
pub fn build_static(scn: &ScenarioJson, system: &System) -> StaticScene {
    let mut s = StaticScene::default();
    let data = scn.scene.as_ref();
    if let Some(d) = data {
        for (p, &t) in d.path_m.iter().zip(&d.path_t_s) {
            s.path.push(p.map(|x| x as f32));
            s.path_t.push(t);
        }
    }
    let (lo, hi) = match data.and_then(|d| d.tension_range_n) {
        Some([lo, hi]) if lo.is_finite() && hi.is_finite() && lo <= hi => (lo, hi),
        // Nothing solvable along the path (or no data): scale from the weight.
        _ => (0.0, 2.0 * system.body.mass_kg * system.gravity_m_s2),
    };
    let limits: Option<Vec<(f64, f64)>> =
        system.cables.iter().map(|c| c.tension_limits_n).collect();
    s.tension_limits_n = limits.filter(|l| !l.is_empty()).map(|l| {
        (
            l.iter().map(|x| x.0).fold(f64::INFINITY, f64::min),
            l.iter().map(|x| x.1).fold(0.0, f64::max),
        )
    });
    s.tension_range_n = match s.tension_limits_n {
        // Zero to a little past the maximum, so that both limits sit inside the bar.
        Some((_, max)) => nice_range(0.0, 1.15 * max),
        None => {
            let pad = 0.1 * (hi - lo).max(1.0);
            nice_range(lo - pad, hi + pad)
        }
    };

    // Extents.
    let anchors: Vec<Vector3<f64>> = system.cables.iter().map(|c| c.anchor_m).collect();
    let mut min = Vector3::repeat(f64::INFINITY);
    let mut max = Vector3::repeat(f64::NEG_INFINITY);
    let path_points = s
        .path
        .iter()
        .map(|p| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64));
    for a in anchors.iter().copied().chain(path_points) {
        min = min.inf(&a);
        max = max.sup(&a);
    }
    let span = (max - min).xy().norm().max(10.0);
    s.ground_z = match &system.reflector {
        Some(r) => {
            let half = 0.5 * r.aperture_m;
            r.center_m.z - (r.radius_m * r.radius_m - half * half).max(0.0).sqrt()
        }
        None => min.z - 0.15 * span,
    };
    let center = Vector3::new(
        0.5 * (min.x + max.x),
        0.5 * (min.y + max.y),
        0.5 * (s.ground_z + max.z),
    );
    s.center = center.cast::<f32>();
    s.radius = (0.5 * span).max(0.5 * (max.z - s.ground_z)) as f32;

    // Ground grid (50 m, or 10 m for small scenes) and a scale bar.
    let step = if span > 200.0 { 50.0 } else { 10.0 };
    let half = ((0.75 * span) / step).ceil() * step;
    let gz = s.ground_z as f32;
    let grid = [0.55, 0.6, 0.65, 0.35];
    let mut x = -half;
    while x <= half + 1e-9 {
        let (cx, cy) = (center.x, center.y);
        s.segments.push(seg(
            [(cx + x) as f32, (cy - half) as f32, gz],
            [(cx + x) as f32, (cy + half) as f32, gz],
            grid,
            grid,
            1.0,
        ));
        s.segments.push(seg(
            [(cx - half) as f32, (cy + x) as f32, gz],
            [(cx + half) as f32, (cy + x) as f32, gz],
            grid,
            grid,
            1.0,
        ));
        x += step;
    }
    let bar = if span > 200.0 { 100.0 } else { 20.0 };
    let (bx, by) = ((center.x - half) as f32, (center.y - half) as f32);
    let white = [1.0, 1.0, 1.0, 0.9];
    s.segments.push(seg(
        [bx, by, gz],
        [bx + bar as f32, by, gz],
        white,
        white,
        4.0,
    ));
    for t in [0.0, bar as f32] {
        s.segments.push(seg(
            [bx + t, by - 3.0, gz],
            [bx + t, by + 3.0, gz],
            white,
            white,
            2.0,
        ));
    }

    // Towers and anchors.
    let tower = [0.42, 0.45, 0.5, 1.0];
    for a in &anchors {
        let top = f3(a);
        s.segments
            .push(seg([top[0], top[1], gz], top, tower, tower, 6.0));
        cube(&mut s.mesh, top, 0.01 * span as f32, [0.85, 0.85, 0.9, 1.0]);
    }

    // Reflector bowl and the focal sphere's working cap.
    if let Some(r) = &system.reflector {
        let c = r.center_m;
        let theta_max = (0.5 * r.aperture_m / r.radius_m).clamp(0.0, 1.0).asin();
        let (nt, np) = (16usize, 48usize);
        let pt = |i: usize, j: usize| {
            let th = theta_max * i as f64 / nt as f64;
            let ph = std::f64::consts::TAU * j as f64 / np as f64;
            let d = Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), -th.cos());
            (c + d * r.radius_m, -d)
        };
        let bowl = [0.78, 0.82, 0.88, 0.28];
        for i in 0..nt {
            for j in 0..np {
                let q = [pt(i, j), pt(i + 1, j), pt(i + 1, j + 1), pt(i, j + 1)];
                for k in [0, 1, 2, 0, 2, 3] {
                    s.transparent.push(MeshVertex {
                        pos: f3(&q[k].0),
                        normal: f3(&q[k].1),
                        color: bowl,
                    });
                }
            }
        }
        let rf = r.focal_sphere_radius_m();
        // The working cap coloured by tension margin (the scenario's cap map) in the margin map
        // (red: none, blue: ample; magenta where some pose cannot be held).
        let cap = data.and_then(|d| d.cap.as_ref()).filter(|c| {
            let n = c.azimuth_count * c.zenith_count;
            n > 0 && c.feasible.len() == n && c.margin_n.len() == n
        });
        let max_margin = cap.map_or(1.0, |c| c.margin_range_n[1]).max(1.0);
        s.cap_margin_range_n = (0.0, max_margin);
        let cap_color = |zen: f64, az: f64| -> [f32; 4] {
            let Some(c) = cap else {
                return [0.3, 0.9, 0.95, 0.55];
            };
            let (zd, ad) = (zen.to_degrees(), az.to_degrees().rem_euclid(360.0));
            // The nearest grid point (azimuth distances shrink toward the zenith).
            let d = |k: usize| {
                let a = (k / c.zenith_count) as f64 * c.azimuth_step_deg;
                let z = (k % c.zenith_count) as f64 * c.zenith_step_deg;
                let da = (a - ad).abs();
                let da = da.min(360.0 - da);
                (z - zd).powi(2) + (da * zd.to_radians().sin()).powi(2)
            };
            let best = (0..c.feasible.len()).min_by(|&a, &b| d(a).total_cmp(&d(b)));
            match best {
                Some(k) if c.feasible[k] => {
                    let m = c.margin_n[k].unwrap_or(0.0) / max_margin;
                    rgba(margin(m as f32), 0.8)
                }
                _ => rgba(ALERT, 0.9),
            }
        };
        let zmax = r.max_zenith_deg.to_radians();
        let on_cap = |zen: f64, az: f64| {
            let sdir = Vector3::new(zen.sin() * az.sin(), zen.sin() * az.cos(), zen.cos());
            f3(&(c - sdir * rf))
        };
        let rings = 4;
        for k in 1..=rings {
            let zen = zmax * k as f64 / rings as f64;
            for j in 0..72 {
                let a0 = std::f64::consts::TAU * j as f64 / 72.0;
                let a1 = std::f64::consts::TAU * (j + 1) as f64 / 72.0;
                s.segments.push(seg(
                    on_cap(zen, a0),
                    on_cap(zen, a1),
                    cap_color(zen, a0),
                    cap_color(zen, a1),
                    2.0,
                ));
            }
        }
        for m in 0..12 {
            let az = std::f64::consts::TAU * m as f64 / 12.0;
            for j in 0..10 {
                let z0 = zmax * j as f64 / 10.0;
                let z1 = zmax * (j + 1) as f64 / 10.0;
                s.segments.push(seg(
                    on_cap(z0, az),
                    on_cap(z1, az),
                    cap_color(z0, az),
                    cap_color(z1, az),
                    1.5,
                ));
            }
        }
    }

    // Planned path (dim).
    let path_c = [1.0, 1.0, 1.0, 0.25];
    for w in s.path.windows(2) {
        s.segments.push(seg(w[0], w[1], path_c, path_c, 1.5));
    }
    s
}

/// The per-frame part: cables, cabin, attachments, axis, trail, path ahead.
#[derive(Debug, Clone, Default)]
pub struct DynamicScene {
    /// Ribbons.
    pub segments: Vec<Segment>,
    /// Opaque triangles.
    pub mesh: Vec<MeshVertex>,
    /// Where each cable's number is written: on its curve, a third of the way from the anchor.
    pub cable_labels: Vec<[f32; 3]>,
    /// The cabin's drawn centre (the parked pose when there is no solution), m.
    pub cabin: [f32; 3],
    /// The cabin's drawn radius, m.
    pub cabin_radius: f32,
}

/// Builds a frame's geometry. `trail` holds the last body positions (newest last).
pub fn build_dynamic(
    system: &System,
    frame: &FrameJson,
    trail: &VecDeque<[f32; 3]>,
    stat: &StaticScene,
) -> DynamicScene {
    let mut d = DynamicScene::default();
    let (lo, hi) = stat.tension_range_n;
    for (k, c) in frame.cables.iter().enumerate() {
        let Some(spec) = system.cables.get(k) else {
            continue;
        };
        let p = Vector3::new(c.attachment_m[0], c.attachment_m[1], c.attachment_m[2]);
        let a = spec.anchor_m;
        let dd = a - p;
        let span = dd.xy().norm();
        let u = if span > 1e-9 {
            Vector3::new(dd.x / span, dd.y / span, 0.0)
        } else {
            Vector3::x()
        };
        let sol = CableSolution {
            span_m: span,
            rise_m: dd.z,
            params: spec.params,
            unstretched_length_m: c.unstretched_length_m,
            horizontal_tension_n: c.horizontal_tension_n,
            vertical_force_body_n: c.vertical_force_body_n,
            iterations: 0,
        };
        let alert = !c.within_limits || c.horizontal_tension_n <= 0.0;
        let pts: Vec<[f32; 3]> = sol
            .curve(CURVE_POINTS)
            .into_iter()
            .map(|(x, z)| f3(&(p + u * x + Vector3::z() * z)))
            .collect();
        d.cable_labels.push(pts[(2 * (pts.len() - 1)) / 3]);
        let w = spec.params.weight_n_per_m;
        let color_at = |s: f64| {
            if alert {
                rgba(ALERT, 1.0)
            } else {
                let t = c
                    .horizontal_tension_n
                    .hypot(c.vertical_force_body_n + w * s);
                rgba(turbo(((t - lo) / (hi - lo)) as f32), 1.0)
            }
        };
        let ds = c.unstretched_length_m / (CURVE_POINTS - 1) as f64;
        for (j, win) in pts.windows(2).enumerate() {
            d.segments.push(seg(
                win[0],
                win[1],
                color_at(j as f64 * ds),
                color_at((j + 1) as f64 * ds),
                if alert { 7.0 } else { 4.0 },
            ));
        }
        // The attachment: small beside the cabin (it must not hide the cabin when zoomed in).
        let ring = system
            .cables
            .iter()
            .map(|c| c.attachment_m.xy().norm())
            .fold(0.0, f64::max);
        let size = if ring > 0.5 {
            (0.08 * ring as f32).min(0.006 * stat.radius.max(10.0))
        } else {
            0.006 * stat.radius.max(10.0)
        };
        cube(&mut d.mesh, f3(&p), size, [0.95, 0.95, 0.95, 1.0]);
    }
    // The cabin: a cylinder through the attachment ring (or a small box for a point mass).
    let pos = Vector3::new(
        frame.position_m[0],
        frame.position_m[1],
        frame.position_m[2],
    );
    let q = frame.quaternion_wxyz;
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    let ring = system
        .cables
        .iter()
        .map(|c| c.attachment_m.xy().norm())
        .fold(0.0, f64::max);
    // No solution at this instant (a source beyond the zenith limit, a failed solve): the
    // requested pose is never drawn as if held. The cabin is shown parked at the home pose,
    // grey; the page marks it in words.
    let parked = frame.cables.is_empty();
    let (pos, rot) = if parked {
        let home = system.default_pose();
        (home.position_m, home.orientation)
    } else {
        (pos, rot)
    };
    let cabin = if parked {
        PARKED
    } else {
        [0.98, 0.66, 0.25, 1.0]
    };
    d.cabin = f3(&pos);
    d.cabin_radius = if system.body.is_point_mass() || ring < 0.5 {
        0.012 * stat.radius.max(10.0)
    } else {
        ring as f32
    };
    if system.body.is_point_mass() || ring < 0.5 {
        cube(&mut d.mesh, f3(&pos), 0.012 * stat.radius.max(10.0), cabin);
    } else {
        cylinder(&mut d.mesh, &pos, &rot, ring, 4.0, cabin);
    }
    // The measured cabin (telemetry), a ghost: a ring a little wider than the cabin at the
    // measured pose and a line from the commanded centre to it, in its own colour.
    if let Some(m) = &frame.measured {
        ghost(&mut d, m, ring.max(0.01 * stat.radius as f64));
    }
    // Axis of the cabin (body z), 4 ring radii long.
    let axis_len = if ring > 0.5 {
        4.0 * ring
    } else {
        0.05 * stat.radius as f64
    };
    let tip = pos + rot * Vector3::z() * axis_len;
    let axis_c = [1.0, 0.9, 0.3, 1.0];
    d.segments
        .push(seg(f3(&pos), f3(&tip), axis_c, axis_c, 3.0));
    // The planned path ahead (the next tenth of the trajectory), brighter than the rest.
    if parked {
        return d;
    }
    if let (Some(&t0), Some(&t1)) = (stat.path_t.first(), stat.path_t.last()) {
        let horizon = 0.1 * (t1 - t0);
        let ahead = [0.55, 0.95, 1.0, 0.8];
        for (k, w) in stat.path.windows(2).enumerate() {
            let (ta, tb) = (stat.path_t[k], stat.path_t[k + 1]);
            if tb > frame.t_s && ta < frame.t_s + horizon {
                d.segments.push(seg(w[0], w[1], ahead, ahead, 2.5));
            }
        }
    }
    // Trail, fading.
    let n = trail.len();
    for (j, w) in trail.iter().collect::<Vec<_>>().windows(2).enumerate() {
        let a0 = 0.9 * j as f32 / n.max(1) as f32;
        let a1 = 0.9 * (j + 1) as f32 / n.max(1) as f32;
        d.segments.push(seg(
            *w[0],
            *w[1],
            [1.0, 0.85, 0.4, a0],
            [1.0, 0.85, 0.4, a1],
            3.0,
        ));
    }
    d
}

/// Colour of a parked cabin (no solution at this instant).
pub const PARKED: [f32; 4] = [0.5, 0.5, 0.55, 1.0];

/// Colour of the measured (ghost) cabin: pink, outside the tension colour map and unlike the
/// magenta of a cable over its limit.
pub const GHOST: [f32; 4] = [1.0, 0.45, 0.75, 1.0];
/// Segments of the ghost's ring.
pub const GHOST_SEGMENTS: usize = 32;

fn ghost(d: &mut DynamicScene, m: &feedtrack_api::wire::MeasuredJson, ring: f64) {
    let pos = Vector3::new(m.position_m[0], m.position_m[1], m.position_m[2]);
    let q = m.quaternion_wxyz;
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    let r = 1.25 * ring;
    let at = |k: usize| {
        let a = std::f64::consts::TAU * k as f64 / GHOST_SEGMENTS as f64;
        f3(&(pos + rot * Vector3::new(r * a.cos(), r * a.sin(), 0.0)))
    };
    for k in 0..GHOST_SEGMENTS {
        d.segments.push(seg(at(k), at(k + 1), GHOST, GHOST, 3.0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use feedtrack_api::ops::LiveRun;

    #[test]
    fn cable_ribbons_run_from_attachment_to_anchor() {
        let mut run = LiveRun::with_scene(1, "fast-like", None).unwrap();
        let system = run.scenario.system.to_system().unwrap();
        let frame = run.frame(100.0, 0.0, 1.0, false);
        let stat = build_static(&run.scenario, &system);
        // The colour scale comes from the limits (20–800 kN), not from the trajectory.
        assert_eq!(stat.tension_limits_n, Some((20_000.0, 800_000.0)));
        assert_eq!(stat.tension_range_n, (0.0, 920_000.0));
        let dynamic = build_dynamic(&system, &frame, &VecDeque::new(), &stat);
        let per = CURVE_POINTS - 1;
        for (k, c) in frame.cables.iter().enumerate() {
            let first = dynamic.segments[k * per];
            let last = dynamic.segments[k * per + per - 1];
            for i in 0..3 {
                assert!((first.p0[i] as f64 - c.attachment_m[i]).abs() < 1e-3);
                assert!(
                    (last.p1[i] as f64 - system.cables[k].anchor_m[i]).abs() < 1e-2,
                    "{last:?}"
                );
            }
            // Coloured by tension, increasing toward the anchor (the cable's weight).
            assert!(first.c0 != last.c1);
        }
        assert!(!stat.transparent.is_empty(), "the reflector bowl");
        assert!(stat.path.len() > 10);
    }

    #[test]
    fn the_measured_cabin_is_drawn_as_a_ghost_ring_at_its_pose() {
        let mut run = LiveRun::with_scene(1, "fast-like", None).unwrap();
        let system = run.scenario.system.to_system().unwrap();
        let mut frame = run.frame(100.0, 0.0, 1.0, false);
        let stat = build_static(&run.scenario, &system);
        let plain = build_dynamic(&system, &frame, &VecDeque::new(), &stat);
        let mut p = frame.position_m;
        p[0] += 3.0;
        frame.measured = Some(Box::new(feedtrack_api::wire::MeasuredJson {
            utc: "2026-12-15T00:00:00Z".into(),
            position_m: p,
            quaternion_wxyz: frame.quaternion_wxyz,
            deviation_mm: 3000.0,
            tilt_deviation_deg: 0.0,
            tension_residual_n: None,
            age_s: 0.1,
            feasible: Some(true),
            violations: vec![],
            stability: None,
        }));
        let d = build_dynamic(&system, &frame, &VecDeque::new(), &stat);
        let ghost: Vec<&Segment> = d.segments.iter().filter(|s| s.c0 == GHOST).collect();
        assert_eq!(ghost.len(), GHOST_SEGMENTS);
        assert_eq!(d.segments.len(), plain.segments.len() + GHOST_SEGMENTS);
        // The ring is centred on the measured position.
        let mean: Vec<f64> = (0..3)
            .map(|i| ghost.iter().map(|s| s.p0[i] as f64).sum::<f64>() / GHOST_SEGMENTS as f64)
            .collect();
        for i in 0..3 {
            assert!((mean[i] - p[i]).abs() < 1e-3, "{mean:?} vs {p:?}");
        }
    }

    #[test]
    fn an_over_limit_cable_is_marked() {
        let mut run = LiveRun::with_scene(1, "paper-3-cable", None).unwrap();
        let system = run.scenario.system.to_system().unwrap();
        let mut frame = run.frame(0.0, 0.0, 1.0, false);
        frame.cables[1].within_limits = false;
        let stat = build_static(&run.scenario, &system);
        let d = build_dynamic(&system, &frame, &VecDeque::new(), &stat);
        let per = CURVE_POINTS - 1;
        assert_eq!(d.segments[per].c0, rgba(ALERT, 1.0));
        assert!(d.segments[per].width > d.segments[0].width);
        assert_ne!(d.segments[0].c0, rgba(ALERT, 1.0));
    }

    #[test]
    fn an_instant_without_a_solution_is_drawn_parked_not_at_the_requested_pose() {
        let mut run = LiveRun::with_scene(1, "fast-like", None).unwrap();
        let system = run.scenario.system.to_system().unwrap();
        let stat = build_static(&run.scenario, &system);
        let mut frame = run.frame(100.0, 0.0, 1.0, false);
        // As a track's frame when its source is beyond the zenith limit: no cables, a pose
        // far outside the dish.
        frame.cables.clear();
        frame.status = feedtrack_api::wire::Status::NotObservable;
        frame.position_m = [0.0, 400.0, 160.0];
        let d = build_dynamic(&system, &frame, &VecDeque::new(), &stat);
        let cabin: Vec<&MeshVertex> = d.mesh.iter().filter(|v| v.color == PARKED).collect();
        assert!(
            !cabin.is_empty(),
            "the parked cabin is drawn in its own colour"
        );
        let home = system.default_pose().position_m;
        let far = cabin
            .iter()
            .map(|v| {
                (0..3)
                    .map(|i| (v.pos[i] as f64 - home[i]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        assert!(far < 20.0, "every vertex near the home pose ({far} m)");
        // No cables and no path ahead: only the cabin's axis, from the parked pose.
        assert_eq!(d.segments.len(), 1);
        let a = d.segments[0].p0;
        assert!(
            (0..3).all(|i| (a[i] as f64 - home[i]).abs() < 1e-3),
            "{a:?}"
        );
    }

    #[test]
    fn the_static_scene_is_drawn_from_the_scenario_data_and_nothing_is_solved() {
        // A scenario carrying made-up scene data, with a system nothing can be solved for (a
        // negative mass): whatever solved here would fail or disagree with the data.
        let run = LiveRun::new(1, "fast-like", None).unwrap();
        let mut scn = run.scenario.clone();
        let mut system = scn.system.to_system().unwrap();
        system.body.mass_kg = -1.0;
        for c in &mut system.cables {
            c.tension_limits_n = None; // the colour scale then comes from the data's range
        }
        assert!(feedtrack_solver::InverseSolver::new(system.clone()).is_err());
        assert!(feedtrack_solver::ops::workspace::workspace(&system, 15.0, 5.0).is_err());
        let (na, nz) = (24, 9);
        scn.scene = Some(feedtrack_api::wire::SceneJson {
            path_m: vec![
                [0.0, 0.0, -150.0],
                [10.0, 0.0, -150.0],
                [10.0, 10.0, -150.0],
            ],
            path_t_s: vec![0.0, 1.0, 2.0],
            tension_range_n: Some([1000.0, 2000.0]),
            cap: Some(feedtrack_api::wire::CapMapJson {
                azimuth_step_deg: 15.0,
                zenith_step_deg: 5.0,
                azimuth_count: na,
                zenith_count: nz,
                feasible: vec![true; na * nz],
                margin_n: vec![Some(500.0); na * nz],
                margin_range_n: [0.0, 1000.0],
            }),
        });
        let stat = build_static(&scn, &system);
        assert_eq!(
            stat.path,
            vec![
                [0.0, 0.0, -150.0],
                [10.0, 0.0, -150.0],
                [10.0, 10.0, -150.0]
            ]
        );
        assert_eq!(stat.path_t, vec![0.0, 1.0, 2.0]);
        // 1–2 kN padded by a tenth of the span and rounded outward to 1 kN.
        assert_eq!(stat.tension_range_n, (0.0, 3000.0));
        assert_eq!(stat.cap_margin_range_n, (0.0, 1000.0));
        // Every cap ribbon (4 rings of 72, 12 meridians of 10) in the colour of half the range.
        let half = rgba(margin(0.5), 0.8);
        let cap = stat
            .segments
            .iter()
            .filter(|s| s.c0 == half && s.c1 == half);
        assert_eq!(cap.count(), 4 * 72 + 12 * 10);
        assert!(!stat.segments.iter().any(|s| s.c0 == rgba(ALERT, 0.9)));
        // The path's two ribbons, last.
        let n = stat.segments.len();
        assert_eq!(stat.segments[n - 2].p0, [0.0, 0.0, -150.0]);
        assert_eq!(stat.segments[n - 1].p1, [10.0, 10.0, -150.0]);

        // Without scene data: the system and an uncoloured cap, no path, nothing solved.
        scn.scene = None;
        let bare = build_static(&scn, &system);
        assert!(bare.path.is_empty());
        assert!(!bare.transparent.is_empty(), "the reflector bowl");
        assert_eq!(bare.segments.len(), stat.segments.len() - 2);
    }
}
