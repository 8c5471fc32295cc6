//! Verdicts on a solved equilibrium (physics.md, "Verdicts"): tension along the whole cable,
//! clearance of every cable's sagging curve and of the cabin above the reflector and the
//! ground, and stability from the tangent stiffness.
//!
//! **Clearance rule.** The reflector is the cap of the sphere of radius `R` about `C` below its
//! centre, inside the aperture `A`. A point `P` whose direction from `C` falls inside the cap's
//! cone is `R − |P − C|` above the surface (negative: behind it); any other point is as far from
//! the cap as from its rim circle. Outside the aperture circle, a ground plane (if given) at
//! `z_g` adds the gap `P_z − z_g`. Along a cable the gap is sampled at nine points evenly spaced
//! in arc length and refined by golden-section search around the smallest, unless even the
//! worst case between samples stays clear of the margin (then the reported gap is the smallest
//! sample's, within half a sample spacing of the exact one); the cabin is a sphere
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

/// Samples along a cable before the refinement.
const SAMPLES: usize = 9;
/// Golden-section steps (the bracket shrinks to 0.618^12 ≈ 0.3 % of two sample spacings).
const REFINE: usize = 12;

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
            let (gap, point) = min_along(cs.unstretched_length_m, stretch, r.clearance_m, |s| {
                let p = at(s);
                (surface_gap(r, &p), p)
            });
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

/// Smallest of `f(s)` over `s ∈ [0, len]`: samples, then golden-section search around the
/// smallest sample. The search is skipped when even the worst case between every two samples
/// (the gap falls at most as fast as arc length, `stretch` per unstretched metre, so it is at
/// least the two samples' mean less half the stretched spacing) stays clear of `margin`: the
/// answer is then the smallest sample, within half a spacing of the exact minimum and far from
/// any verdict.
fn min_along(
    len: f64,
    stretch: f64,
    margin: f64,
    f: impl Fn(f64) -> (f64, Vector3<f64>),
) -> (f64, Vector3<f64>) {
    let step = len / (SAMPLES - 1) as f64;
    let mut best = (f64::INFINITY, Vector3::zeros(), 0usize);
    // Between samples `i` and `i + 1` the curve is at most `ℓ = step·stretch` long, so the gap
    // there is at least `(g_i + g_{i+1} − ℓ) / 2`.
    let mut bound = f64::INFINITY;
    let mut prev = f64::NAN;
    for i in 0..SAMPLES {
        let (g, p) = f(step * i as f64);
        if g < best.0 {
            best = (g, p, i);
        }
        if i > 0 {
            bound = bound.min(0.5 * (prev + g - step * stretch));
        }
        prev = g;
    }
    if bound > margin {
        return (best.0, best.1);
    }
    let (mut a, mut b) = (
        step * best.2.saturating_sub(1) as f64,
        step * (best.2 + 1).min(SAMPLES - 1) as f64,
    );
    const INV_PHI: f64 = 0.618_033_988_749_895;
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut pc) = f(c);
    let (mut fd, mut pd) = f(d);
    for _ in 0..REFINE {
        if fc < fd {
            b = d;
            (d, fd, pd) = (c, fc, pc);
            c = b - INV_PHI * (b - a);
            (fc, pc) = f(c);
        } else {
            a = c;
            (c, fc, pc) = (d, fd, pd);
            d = a + INV_PHI * (b - a);
            (fd, pd) = f(d);
        }
    }
    for (g, p) in [(fc, pc), (fd, pd)] {
        if g < best.0 {
            best = (g, p, best.2);
        }
    }
    (best.0, best.1)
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
