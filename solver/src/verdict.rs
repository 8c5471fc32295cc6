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

use crate::cable::point_at;
use crate::solution::{Clearance, Solution, Violation, ViolationKind};
use crate::system::{Reflector, System};

/// Samples along a cable before the refinement.
const SAMPLES: usize = 9;
/// Golden-section steps (the bracket shrinks to 0.618^12 ≈ 0.3 % of two sample spacings).
const REFINE: usize = 12;

/// Fills `solution.violations`, `stability` and `clearances`.
pub(crate) fn judge(system: &System, sol: &mut Solution) {
    for (k, c) in sol.cables.iter().enumerate() {
        if let Some((lo, hi)) = system.cables[k].tension_limits_n {
            let tmin = c.cable.tension_min_n();
            let tmax = c.cable.tension_max_n();
            if tmin < lo {
                sol.violations.push(Violation {
                    kind: ViolationKind::MinTension,
                    cable: Some(k),
                    value: tmin,
                    limit: lo,
                    point_m: None,
                });
            }
            if tmax > hi {
                sol.violations.push(Violation {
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
        for (k, c) in sol.cables.iter().enumerate() {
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
            sol.clearances.push(Clearance {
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
        let centre = sol.pose.position_m;
        sol.clearances.push(Clearance {
            cable: None,
            gap_m: surface_gap(r, &centre) - radius,
            point_m: centre,
        });
        for c in &sol.clearances {
            if c.gap_m < r.clearance_m {
                sol.violations.push(Violation {
                    kind: ViolationKind::Clearance,
                    cable: c.cable,
                    value: c.gap_m,
                    limit: r.clearance_m,
                    point_m: Some(c.point_m),
                });
            }
        }
    }
    sol.stiffness = crate::stiffness::stiffness6(system, sol);
    sol.stable = crate::stiffness::is_stable(&sol.stiffness, sol.length_scale_m, sol.dof);
    if !sol.stable {
        sol.violations.push(Violation {
            kind: ViolationKind::Unstable,
            cable: None,
            value: sol.stability().min_eigenvalue_n_per_m,
            limit: 0.0,
            point_m: None,
        });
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
        crate::cable::hyp(rho - half, d.z + rim_depth)
    };
    if let Some(zg) = r.ground_z_m
        && rho > half
    {
        gap = gap.min(p.z - zg);
    }
    gap
}
