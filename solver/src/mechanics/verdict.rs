//! Verdicts on a solved equilibrium (physics.md, "Verdicts"): tension along the whole cable,
//! clearance of every cable's sagging curve and of the cabin above the reflector and the
//! ground, and stability from the tangent stiffness.
//!
//! **Clearance rule.** The reflector is the cap of the sphere of radius `R` about `C` below its
//! centre, inside the aperture `A`. A point `P` whose direction from `C` falls inside the cap's
//! cone is `R − |P − C|` above the surface (negative: behind it); any other point is as far from
//! the cap as from its rim circle. Outside the aperture circle, a ground plane (if given) at
//! `z_g` adds the gap `P_z − z_g`. Along a cable the exact minimum is found piece by piece
//! between the breakpoints where the formula changes (see [`min_along`]); the cabin is a sphere
//! of the largest attachment radius about its centre of mass. A part closer than the reflector's
//! `clearance_m` is a `clearance` violation.

use nalgebra::Vector3;

use crate::mechanics::body::{CableResult, Posed};
use crate::mechanics::cable::point_at;
use crate::mechanics::linalg::M6;
use crate::mechanics::stiffness::{
    Blocks, Stability, end_closure, is_stable, length_scale_m, stability_scaled, stiffness6,
};
use crate::system::{Reflector, System};

/// What an acceptable equilibrium must not do (physics.md, "Verdicts").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViolationKind {
    /// The smallest tension along the cable (`H` at an interior lowest point) below the minimum.
    MinTension,
    /// The largest tension (at an end) above the maximum.
    MaxTension,
    /// A cable or the cabin closer to the reflector or the ground than the clearance margin.
    Clearance,
    /// The equilibrium is not stable: the tangent stiffness is not positive definite.
    Unstable,
}

impl ViolationKind {
    /// Every kind, in the order of [`judge_kinds`]'s answer (`kind as usize`).
    pub const ALL: [ViolationKind; 4] = [
        ViolationKind::MinTension,
        ViolationKind::MaxTension,
        ViolationKind::Clearance,
        ViolationKind::Unstable,
    ];
    /// Name used on the wire.
    pub fn as_str(&self) -> &'static str {
        match self {
            ViolationKind::MinTension => "min_tension",
            ViolationKind::MaxTension => "max_tension",
            ViolationKind::Clearance => "clearance",
            ViolationKind::Unstable => "unstable",
        }
    }
}

/// A broken verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// What is broken.
    pub kind: ViolationKind,
    /// 0-based cable index; `None` for the cabin (clearance) or the whole body (unstable).
    pub cable: Option<usize>,
    /// The quantity compared: tension (N), gap (m, negative inside the surface) or the stiffness's
    /// smallest eigenvalue (N/m).
    pub value: f64,
    /// The limit it is compared with, in the same unit.
    pub limit: f64,
    /// Clearance: the closest point in the world, m.
    pub point_m: Option<Vector3<f64>>,
}

impl Violation {
    /// By how much the limit is broken (positive).
    pub fn by(&self) -> f64 {
        (self.value - self.limit).abs()
    }
}

/// The smallest gap between one part and the reflector or ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// 0-based cable index; `None` for the cabin.
    pub cable: Option<usize>,
    /// Gap above the surface, m (negative: inside it).
    pub gap_m: f64,
    /// The closest point, m.
    pub point_m: Vector3<f64>,
}

/// Samples along a cable that locate its breakpoints and bracket its local minima.
const SAMPLES: usize = 17;
/// Brent's tolerance in arc length, m.
const GAP_TOL_M: f64 = 1e-4;

/// The verdicts of a converged equilibrium (physics.md, "Verdicts").
#[derive(Debug, Clone, PartialEq)]
pub struct Verdicts {
    /// Every verdict broken: tension limits, clearance, stability.
    pub violations: Vec<Violation>,
    /// True when the equilibrium is stable: the tangent stiffness (lengths held) is positive
    /// definite (a Cholesky test; [`Verdicts::stability`] gives the smallest eigenvalue).
    pub stable: bool,
    /// The tangent stiffness (lengths held), 6×6; a point mass fills the translation block
    /// (see [`crate::mechanics::stiffness`]).
    pub stiffness: M6,
    /// Length that scales rotations in [`Verdicts::stability`], m.
    pub length_scale_m: f64,
    /// Degrees of freedom of the body (3 for a point mass, 6 for a rigid body).
    pub dof: usize,
    /// Gaps to the reflector and ground, per cable then the cabin (empty without a reflector).
    pub clearances: Vec<Clearance>,
}

impl Verdicts {
    /// Stability with the smallest eigenvalue of the scaled stiffness (an eigen-decomposition:
    /// computed when asked, not on every solve).
    pub fn stability(&self) -> Stability {
        stability_scaled(&self.stiffness, self.length_scale_m, self.dof)
    }
}

/// Judges an equilibrium: tension limits, clearance, stability.
pub fn judge(system: &System, eq: &impl Posed) -> Verdicts {
    let cables = eq.cables();
    let mut violations = Vec::new();
    let mut clearances = Vec::new();
    for (k, c) in cables.iter().enumerate() {
        if let Some((lo, hi)) = system.cables[k].tension_limits_n {
            let tmin = c.cable.tension_min_n();
            let tmax = c.cable.tension_max_n();
            if tmin < lo {
                violations.push(Violation {
                    kind: ViolationKind::MinTension,
                    cable: Some(k),
                    value: tmin,
                    limit: lo,
                    point_m: None,
                });
            }
            if tmax > hi {
                violations.push(Violation {
                    kind: ViolationKind::MaxTension,
                    cable: Some(k),
                    value: tmax,
                    limit: hi,
                    point_m: None,
                });
            }
        }
    }
    if let Some(r) = &system.reflector {
        for (k, c) in cables.iter().enumerate() {
            let (gap, point) = cable_gap(r, c);
            clearances.push(Clearance {
                cable: Some(k),
                gap_m: gap,
                point_m: point,
            });
        }
        let (gap, centre) = cabin_gap(system, r, eq);
        clearances.push(Clearance {
            cable: None,
            gap_m: gap,
            point_m: centre,
        });
        for c in &clearances {
            if c.gap_m < r.clearance_m {
                violations.push(Violation {
                    kind: ViolationKind::Clearance,
                    cable: c.cable,
                    value: c.gap_m,
                    limit: r.clearance_m,
                    point_m: Some(c.point_m),
                });
            }
        }
    }
    let length_scale_m = length_scale_m(system);
    let dof = system.body.dof();
    let stiffness = stiffness6(system, eq);
    let stable = is_stable(&stiffness, length_scale_m, dof);
    if !stable {
        violations.push(Violation {
            kind: ViolationKind::Unstable,
            cable: None,
            value: stability_scaled(&stiffness, length_scale_m, dof).min_eigenvalue_n_per_m,
            limit: 0.0,
            point_m: None,
        });
    }
    Verdicts {
        violations,
        stable,
        stiffness,
        length_scale_m,
        dof,
        clearances,
    }
}

/// The exact smallest gap of one cable's sagging curve above the reflector and the ground, with
/// its point (see [`min_along`]).
fn cable_gap(r: &Reflector, c: &CableResult) -> (f64, Vector3<f64>) {
    let cs = &c.cable;
    let at = |s: f64| {
        let (x, z) = point_at(
            &cs.params,
            cs.horizontal_tension_n,
            cs.vertical_force_body_n,
            s,
        );
        c.attachment_world_m + c.direction * x + Vector3::z() * z
    };
    let stretch = 1.0 + cs.tension_max_n() * cs.params.compliance();
    min_along(
        cs.unstretched_length_m,
        stretch,
        at,
        |p| surface_gap(r, p),
        |p| surface_indicators(r, p),
        |ind| surface_region(r, ind),
    )
}

/// The cabin's gap: a sphere of the largest attachment radius about its centre of mass (a
/// point mass: its centre).
fn cabin_gap(system: &System, r: &Reflector, eq: &impl Posed) -> (f64, Vector3<f64>) {
    let centre = eq.pose().position_m;
    (surface_gap(r, &centre) - cabin_radius_m(system), centre)
}

/// The cabin's radius: its largest attachment radius (0 for a point mass).
fn cabin_radius_m(system: &System) -> f64 {
    if system.body.is_point_mass() {
        0.0
    } else {
        system
            .cables
            .iter()
            .map(|c| c.attachment_m.norm())
            .fold(0.0, f64::max)
    }
}

/// Which kinds of verdict an equilibrium breaks, indexed as [`ViolationKind::ALL`]: exactly the
/// kinds of [`judge`]'s violations, without the numbers (see [`Judge`], which this builds for
/// one equilibrium).
pub fn judge_kinds(system: &System, eq: &impl Posed) -> [bool; 4] {
    Judge::new(system).kinds(eq)
}

/// The verdicts' kinds for many equilibria of one system (the Python batch), its constants
/// computed once. Where [`judge`] searches every cable for its exact smallest gap,
/// [`Judge::kinds`] first tries a certified lower bound ([`cable_clear`]) and runs that search
/// only for a cable the bound cannot clear; the tension limits and the stability (the same
/// Cholesky test, no eigenvalues) are [`judge`]'s. So the kinds are exactly those of
/// [`judge`]'s violations (`solver/tests/verdict_kinds.rs`).
#[derive(Debug, Clone)]
pub struct Judge<'a> {
    system: &'a System,
    length_scale_m: f64,
    dof: usize,
    cabin_radius_m: f64,
    bound: Option<(&'a Reflector, Bound)>,
}

impl<'a> Judge<'a> {
    /// The constants of `system`'s verdicts.
    pub fn new(system: &'a System) -> Self {
        Judge {
            system,
            length_scale_m: length_scale_m(system),
            dof: system.body.dof(),
            cabin_radius_m: cabin_radius_m(system),
            bound: system
                .reflector
                .as_ref()
                .map(|r| (r, Bound::new(r, r.clearance_m))),
        }
    }

    /// Which kinds of verdict `eq` breaks, indexed as [`ViolationKind::ALL`].
    pub fn kinds(&self, eq: &impl Posed) -> [bool; 4] {
        let cables = eq.cables();
        let mut kinds = [false; 4];
        for (c, spec) in cables.iter().zip(&self.system.cables) {
            if let Some((lo, hi)) = spec.tension_limits_n {
                kinds[ViolationKind::MinTension as usize] |= c.cable.tension_min_n() < lo;
                kinds[ViolationKind::MaxTension as usize] |= c.cable.tension_max_n() > hi;
            }
        }
        // Every cable's closure at its end, once: the stiffness's flexibility and the curve's
        // far end (six at a time, as the stiffness computes them).
        let mut stiffness = Blocks::zeros();
        let mut near = false;
        for (specs, chunk) in self.system.cables.chunks(6).zip(cables.chunks(6)) {
            let mut ends = [None; 6];
            for (e, c) in ends.iter_mut().zip(chunk) {
                *e = Some(end_closure(c));
            }
            for ((spec, c), end) in specs.iter().zip(chunk).zip(ends.iter().flatten()) {
                stiffness.add_end(self.system, eq, spec, c, end);
                if let Some((r, bound)) = &self.bound
                    && !near
                {
                    near = !bound.clears(c, (end.x, end.z)) && cable_gap(r, c).0 < r.clearance_m;
                }
            }
        }
        if let Some((r, _)) = &self.bound {
            near |= surface_gap(r, &eq.pose().position_m) - self.cabin_radius_m < r.clearance_m;
            kinds[ViolationKind::Clearance as usize] = near;
        }
        kinds[ViolationKind::Unstable as usize] =
            !is_stable(&stiffness.finish(), self.length_scale_m, self.dof);
        kinds
    }
}

/// Margin of the certificate in [`cable_clear`], m: far above the rounding of the points and of
/// the gaps (about 1e-13 m at these sizes) and the closure residual of a converged cable.
const CERTIFICATE_MARGIN_M: f64 = 1e-6;
/// Margin of the cone's side in [`cable_clear`], m.
const CONE_MARGIN_M: f64 = 1e-6;
/// Smallest piece [`cable_clear`] bisects to (a sixty-fourth of the cable) before it leaves the
/// cable to the exact search.
const CERTIFICATE_DEPTH: u32 = 6;

/// True when every point of the cable's curve is provably at least `limit` above the surface
/// (so [`min_along`] would find no gap below it, since what it reports is the gap at a point
/// of the curve); false when this cannot be shown (then the exact search decides).
///
/// On a piece of the cable between arc lengths `s_a < s_b` the curve is a convex plane arc
/// (its slope `(V + w s)/H` grows with `s`) turning by less than 180°, so it lies in the
/// triangle of its end points and the meeting point of its end tangents. Over a convex
/// polygon the gap is bounded below by functions whose minimum is at a vertex:
///
/// - `R − |P − C|` (concave) everywhere: it is the gap wherever the cap's formula holds, and
///   below the rim's distance inside the sphere (the rim lies on it) and any positive gap
///   outside it; with a ground plane, `P_z − z_g` too (linear), unless every vertex is inside
///   the aperture's cylinder (convex), where the ground is not counted;
/// - `P_z − max(z_rim, z_g)` (linear) outside the cap's cone, where the gap is the rim's
///   distance (at least the height above the rim's plane) or the ground's, whichever is less
///   (`P_z − z_rim` alone inside the cylinder).
///
/// The triangle is cleared by the first over all of it, or cut by the cone's tangent plane at
/// the piece's azimuth (the cone is convex and lies on one side) into a part on the cone's
/// side, cleared by the first, and a part beyond, cleared by the second. A triangle neither
/// clears is cut in two at the middle of its arc, down to [`CERTIFICATE_DEPTH`]. The
/// comparisons keep [`CERTIFICATE_MARGIN_M`] and [`CONE_MARGIN_M`] of room for rounding.
pub fn cable_clear(r: &Reflector, c: &CableResult, limit: f64) -> bool {
    let cs = &c.cable;
    let end = point_at(
        &cs.params,
        cs.horizontal_tension_n,
        cs.vertical_force_body_n,
        cs.unstretched_length_m,
    );
    Bound::new(r, limit).clears(c, end)
}

/// The constants of [`cable_clear`] for one reflector and margin.
#[derive(Debug, Clone, Copy)]
struct Bound {
    /// The margin plus [`CERTIFICATE_MARGIN_M`]; NaN when the margin is not finite.
    limit: f64,
    center: Vector3<f64>,
    /// `R − limit`: the sphere's term clears a vertex with `|P − C| ≤ reach`.
    reach: f64,
    /// The aperture's radius less the margin of the cylinder's test.
    inner: f64,
    ground_z_m: Option<f64>,
    /// `max(z_rim, z_g)`.
    z_plane: f64,
    /// The rim's plane.
    z_rim: f64,
    /// The cap's cone: `sin α = A / 2R`.
    sin_a: f64,
    cos_a: f64,
}

impl Bound {
    fn new(r: &Reflector, limit: f64) -> Self {
        let limit = if limit.is_finite() {
            limit + CERTIFICATE_MARGIN_M
        } else {
            f64::NAN
        };
        let half = 0.5 * r.aperture_m;
        let rim_depth = (r.radius_m * r.radius_m - half * half).max(0.0).sqrt();
        let z_rim = r.center_m.z - rim_depth;
        let sin_a = (half / r.radius_m).min(1.0);
        Bound {
            limit,
            center: r.center_m,
            reach: r.radius_m - limit,
            inner: (half - CERTIFICATE_MARGIN_M).max(0.0),
            ground_z_m: r.ground_z_m,
            z_plane: r.ground_z_m.map_or(z_rim, |zg| zg.max(z_rim)),
            z_rim,
            sin_a,
            cos_a: (1.0 - sin_a * sin_a).max(0.0).sqrt(),
        }
    }

    /// True when the triangle `p` (the far end of its piece last) is provably at least `limit`
    /// above the surface. The cap's cone lies on one side of its tangent plane at the far
    /// vertex's azimuth (`σ = n·(P − C) ≥ 0`, `n = −(cos α ρ̂, sin α)`); the triangle is cut
    /// by the plane `σ = −2 µm`: the part beyond it is outside the cone (the rim's plane
    /// bounds it), the rest is bounded by the sphere. Each part is convex, so each bound's
    /// minimum over it is at one of its vertices (the triangle's and the cut's).
    #[inline]
    fn clears_triangle(&self, p: [Vector3<f64>; 3]) -> bool {
        let Bound {
            limit,
            center,
            reach,
            inner,
            z_plane,
            z_rim,
            sin_a,
            cos_a,
            ..
        } = *self;
        let d = p.map(|p| p - center);
        let far = d[2].xy();
        let rho = far.norm();
        let (ux, uy) = if rho > 0.0 {
            (far.x / rho, far.y / rho)
        } else {
            (1.0, 0.0)
        };
        let sigma = d.map(|d| -cos_a * (ux * d.x + uy * d.y) - sin_a * d.z);
        let cut = -2.0 * CONE_MARGIN_M;
        // The sphere's bound over a set of vertices: each within `reach` of the centre, and
        // inside the aperture's cylinder or above the ground (when there is one).
        #[derive(Clone, Copy)]
        struct Sphere {
            within: bool,
            in_cylinder: bool,
            above_ground: bool,
        }
        let see = |f: &mut Sphere, d: &Vector3<f64>| {
            f.within &= d.norm_squared() <= reach * reach;
            f.in_cylinder &= d.xy().norm_squared() < inner * inner;
            if let Some(zg) = self.ground_z_m {
                f.above_ground &= d.z + center.z - zg >= limit;
            }
        };
        let holds = |f: &Sphere| f.within && (f.in_cylinder || f.above_ground);
        let fresh = Sphere {
            within: reach >= 0.0,
            in_cylinder: true,
            above_ground: true,
        };
        // The whole triangle, and the part on the cone's side of the cut.
        let (mut whole, mut near) = (fresh, fresh);
        // Beyond the cut, outside the cone: above the rim's plane and the ground's, or above
        // the rim's alone where every vertex is inside the aperture's cylinder (no ground
        // counted there).
        let (mut above_plane, mut above_rim, mut beyond_in_cylinder) = (true, true, true);
        let mut beyond = |d: &Vector3<f64>| {
            let z = d.z + center.z;
            above_plane &= z - z_plane >= limit;
            above_rim &= z - z_rim >= limit;
            beyond_in_cylinder &= d.xy().norm_squared() < inner * inner;
        };
        for i in 0..3 {
            let j = (i + 1) % 3;
            see(&mut whole, &d[i]);
            if sigma[i] >= cut {
                see(&mut near, &d[i]);
            }
            if sigma[i] <= cut {
                beyond(&d[i]);
            }
            if (sigma[i] - cut) * (sigma[j] - cut) < 0.0 {
                let q = d[i] + (d[j] - d[i]) * ((sigma[i] - cut) / (sigma[i] - sigma[j]));
                see(&mut near, &q);
                beyond(&q);
            }
        }
        holds(&whole) || (holds(&near) && (above_plane || (above_rim && beyond_in_cylinder)))
    }

    /// [`cable_clear`] with these constants, the curve's far end `end` = `(x, z)` at `L0` given
    /// (as the closure computes it).
    fn clears(&self, c: &CableResult, end: (f64, f64)) -> bool {
        let cs = &c.cable;
        let (h, v, len) = (
            cs.horizontal_tension_n,
            cs.vertical_force_body_n,
            cs.unstretched_length_m,
        );
        let w = cs.params.weight_n_per_m;
        if !(h > 0.0 && w > 0.0 && len > 0.0 && self.limit.is_finite()) {
            return false;
        }
        let world = |x: f64, z: f64| c.attachment_world_m + c.direction * x + Vector3::z() * z;
        // Pieces (s, x, z) of the curve still to clear, with their depth.
        type Node = (f64, f64, f64);
        let mut todo: [(Node, Node, u32); CERTIFICATE_DEPTH as usize + 1] =
            [((0.0, 0.0, 0.0), (len, end.0, end.1), 0); CERTIFICATE_DEPTH as usize + 1];
        let mut count = 1;
        while count > 0 {
            count -= 1;
            let (a, b, depth) = todo[count];
            // The end tangents (H, V + w s) meet at a + λ t_a, λ = ((b − a) × t_b) / (t_a × t_b),
            // t_a × t_b = H w (s_b − s_a) > 0.
            let (ta, tb) = (v + w * a.0, v + w * b.0);
            let lambda = ((b.1 - a.1) * tb - (b.2 - a.2) * h) / (h * w * (b.0 - a.0));
            let apex = (a.1 + lambda * h, a.2 + lambda * ta);
            let cleared = lambda.is_finite()
                && lambda >= 0.0
                && self.clears_triangle([world(a.1, a.2), world(apex.0, apex.1), world(b.1, b.2)]);
            if !cleared {
                if depth == CERTIFICATE_DEPTH {
                    return false;
                }
                let s = 0.5 * (a.0 + b.0);
                let (x, z) = point_at(&cs.params, h, v, s);
                let m = (s, x, z);
                // Depth first, the anchor's half on top: at most one pending piece per depth.
                todo[count] = (a, m, depth + 1);
                todo[count + 1] = (m, b, depth + 1);
                count += 2;
            }
        }
        true
    }
}

/// Smallest of `f(s)` over `s ∈ [0, len]`, where `f` is smooth except where `region(s)`
/// changes (the aperture's edge, the cap's cone: there the gap may jump, and each side's
/// infimum counts). Samples locate the breakpoints (the indicator that changed sign solved for its root to a micrometre); on
/// each smooth piece every sampled local minimum, the piece's ends included, is refined by
/// Brent's method (golden-section and parabolic steps) to 0.1 mm of arc. On one piece the gap is the distance from a
/// convex plane curve (the catenary) to a sphere, a circle or a plane: a minimum the samples
/// miss would need a dip narrower than two sample spacings (an eighth of the cable), which
/// these shapes do not make (checked against 20 001-point references in
/// `solver/tests/clearance_exact.rs`).
fn min_along(
    len: f64,
    stretch: f64,
    at: impl Fn(f64) -> Vector3<f64>,
    gap: impl Fn(&Vector3<f64>) -> f64,
    indicators: impl Fn(&Vector3<f64>) -> [f64; 2],
    region: impl Fn(&[f64; 2]) -> u8,
) -> (f64, Vector3<f64>) {
    let f = |s: f64| {
        let p = at(s);
        (gap(&p), p)
    };
    let step = len / (SAMPLES - 1) as f64;
    // (s, gap, point) at the samples, cut into smooth pieces at every change of region: the
    // indicator that changed sign is solved for its root (Illinois' regula falsi, to a
    // micrometre), each side's end evaluated on its side.
    let mut pieces: Vec<Vec<(f64, f64, Vector3<f64>)>> = vec![Vec::new()];
    let p0 = at(0.0);
    let mut prev = (0.0, gap(&p0), p0, indicators(&p0));
    pieces[0].push((prev.0, prev.1, prev.2));
    for i in 1..SAMPLES {
        let si = step * i as f64;
        let p = at(si);
        let (g, ind) = (gap(&p), indicators(&p));
        let mut from = prev;
        // Each indicator whose sign differs: a breakpoint (at most two per interval).
        for _ in 0..2 {
            let (ra, rb) = (region(&from.3), region(&ind));
            if ra == rb {
                break;
            }
            // The indicator to solve: the first whose side differs.
            let k = (0..2)
                .find(|&k| {
                    let mut x = from.3;
                    x[k] = ind[k];
                    region(&x) != ra
                })
                .unwrap_or(0);
            let (lo, hi) = root_bracket(from.0, from.3[k], si, ind[k], |s| indicators(&at(s))[k]);
            let (pl, ph) = (at(lo), at(hi));
            if let Some(piece) = pieces.last_mut() {
                piece.push((lo, gap(&pl), pl));
            }
            pieces.push(vec![(hi, gap(&ph), ph)]);
            from = (hi, gap(&ph), ph, indicators(&ph));
        }
        if let Some(piece) = pieces.last_mut()
            && piece.last().is_none_or(|l| l.0 < si)
        {
            piece.push((si, g, p));
        }
        prev = (si, g, p, ind);
    }
    let mut best = (f64::INFINITY, Vector3::zeros());
    for pts in &pieces {
        for (_, g, p) in pts {
            if *g < best.0 {
                best = (*g, *p);
            }
        }
    }
    // Brent's method around every sampled local minimum, lowest first; one whose bracket
    // cannot hold anything below the best found (every point of it is within half a spacing
    // of a sample no lower than its own, and the gap falls at most as fast as the stretched
    // arc length) is skipped.
    let mut minima: Vec<(f64, f64, f64)> = Vec::new();
    for pts in &pieces {
        for k in 0..pts.len() {
            let left = if k > 0 { pts[k - 1].1 } else { f64::INFINITY };
            let right = pts.get(k + 1).map_or(f64::INFINITY, |x| x.1);
            if pts[k].1 <= left && pts[k].1 <= right {
                let lo = if k > 0 { pts[k - 1].0 } else { pts[k].0 };
                let hi = pts.get(k + 1).map_or(pts[k].0, |x| x.0);
                minima.push((pts[k].1, lo, hi));
            }
        }
    }
    minima.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (g, lo, hi) in minima {
        if g - 0.5 * (hi - lo) * stretch > best.0 {
            continue;
        }
        if hi > lo {
            let (gr, pr) = brent(lo, hi, &f);
            if gr < best.0 {
                best = (gr, pr);
            }
        }
    }
    best
}

/// A tight bracket `(lo, hi)` of the sign change of `phi` between `a` (value `fa`) and `b`
/// (value `fb`, of the other sign): Illinois' regula falsi until the bracket is below a
/// micrometre (or 60 steps), `lo` on `a`'s side.
fn root_bracket(a: f64, fa: f64, b: f64, fb: f64, phi: impl Fn(f64) -> f64) -> (f64, f64) {
    let (mut lo, mut flo, mut hi, mut fhi) = (a, fa, b, fb);
    let mut side = 0i8;
    for _ in 0..60 {
        if hi - lo <= 1e-6 {
            break;
        }
        let mut x = (lo * fhi - hi * flo) / (fhi - flo);
        if !(x > lo && x < hi) {
            x = 0.5 * (lo + hi);
        }
        let fx = phi(x);
        if (fx >= 0.0) == (flo >= 0.0) {
            (lo, flo) = (x, fx);
            if side == -1 {
                fhi *= 0.5;
            }
            side = -1;
        } else {
            (hi, fhi) = (x, fx);
            if side == 1 {
                flo *= 0.5;
            }
            side = 1;
        }
    }
    (lo, hi)
}

/// Brent's minimisation of `f` on `[a, b]` (golden-section steps, parabolic ones where they
/// are safe), to [`GAP_TOL_M`] in `s`: the gap's error is then of its square.
fn brent(a: f64, b: f64, f: &impl Fn(f64) -> (f64, Vector3<f64>)) -> (f64, Vector3<f64>) {
    const CGOLD: f64 = 0.381_966_011_250_105;
    let (mut a, mut b) = (a.min(b), a.max(b));
    let mut x = a + CGOLD * (b - a);
    let (mut w, mut v) = (x, x);
    let (mut fx, mut px) = f(x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..100 {
        let xm = 0.5 * (a + b);
        let tol1 = 1e-9 * x.abs() + GAP_TOL_M;
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden_step = true;
        if e.abs() > tol1 {
            // A parabola through x, w, v.
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if xm >= x { tol1 } else { -tol1 };
                }
                golden_step = false;
            }
        }
        if golden_step {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else if d >= 0.0 {
            x + tol1
        } else {
            x - tol1
        };
        let (fu, pu) = f(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx, px) = (u, fu, pu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (fx, px)
}

/// The two smooth functions whose signs say which formula of [`surface_gap`] holds at `p`:
/// `[min(−d_z, a·|d| − ρ R), ρ − a]` (`d = p − C`, `a` half the aperture): the first is ≥ 0
/// inside the cap's cone, the second > 0 beyond the aperture (over the ground, when there is
/// one). The gap is smooth while neither changes sign.
pub fn surface_indicators(r: &Reflector, p: &Vector3<f64>) -> [f64; 2] {
    let d = p - r.center_m;
    let half = 0.5 * r.aperture_m;
    let rho = d.xy().norm();
    [(-d.z).min(half * d.norm() - rho * r.radius_m), rho - half]
}

/// The formula's region from [`surface_indicators`]: bit 0 inside the cone, bit 1 over the
/// ground.
fn surface_region(r: &Reflector, ind: &[f64; 2]) -> u8 {
    u8::from(ind[0] >= 0.0) | (u8::from(r.ground_z_m.is_some() && ind[1] > 0.0) << 1)
}

/// Signed gap of `p` above the reflector (and the ground outside the aperture), m.
pub fn surface_gap(r: &Reflector, p: &Vector3<f64>) -> f64 {
    let d = p - r.center_m;
    let half = 0.5 * r.aperture_m;
    let rho = d.xy().norm();
    let dist = d.norm();
    let rim_depth = (r.radius_m * r.radius_m - half * half).max(0.0).sqrt();
    let mut gap = if d.z < 0.0 && rho * r.radius_m <= half * dist {
        r.radius_m - dist
    } else {
        // Nearest point of the rim circle.
        crate::mechanics::cable::hyp(rho - half, d.z + rim_depth)
    };
    if let Some(zg) = r.ground_z_m
        && rho > half
    {
        gap = gap.min(p.z - zg);
    }
    gap
}
