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

use crate::mechanics::body::Posed;
use crate::mechanics::cable::point_at;
use crate::mechanics::linalg::M6;
use crate::mechanics::stiffness::{
    Stability, is_stable, length_scale_m, stability_scaled, stiffness6,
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
            let (gap, point) = min_along(
                cs.unstretched_length_m,
                stretch,
                at,
                |p| surface_gap(r, p),
                |p| surface_indicators(r, p),
                |ind| surface_region(r, ind),
            );
            clearances.push(Clearance {
                cable: Some(k),
                gap_m: gap,
                point_m: point,
            });
        }
        let radius = if system.body.is_point_mass() {
            0.0
        } else {
            system
                .cables
                .iter()
                .map(|c| c.attachment_m.norm())
                .fold(0.0, f64::max)
        };
        let centre = eq.pose().position_m;
        clearances.push(Clearance {
            cable: None,
            gap_m: surface_gap(r, &centre) - radius,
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
