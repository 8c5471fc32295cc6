//! Building the lumped model of a [`System`] at an equilibrium of the continuum (catenary)
//! model: the segment count of each cable from a convergence criterion, the nodes on the
//! catenary, then the lumped model's own equilibrium (which differs from the catenary's by the
//! discretisation: millimetres).

use nalgebra::Vector3;

use crate::dynamics::integrate::settle;
use crate::dynamics::lumped::{BodyState, Lumped, LumpedCable};
use crate::error::{FieldPath, Result, SolverError};
use crate::mechanics::body::Posed;
use crate::system::System;

/// How many segments each cable gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segments {
    /// The same number for every cable.
    Fixed(usize),
    /// From the dispersion of a lumped string: a chain of segments `Δ` carries a transverse
    /// wave of wavenumber `k` at `sin(kΔ/2)/(kΔ/2) ≈ 1 − (kΔ)²/24` of its true frequency, so
    /// `Δ ≤ √(24 ε) c / (2π f)` keeps the frequency error at most `ε` for every wave up to
    /// `f`, where `c = √(T_min/μ)` is the slowest wave speed along the cable.
    Converged {
        /// Highest frequency of interest, Hz.
        max_frequency_hz: f64,
        /// Largest relative frequency error of the discretisation there.
        tolerance: f64,
    },
}

/// The default criterion: frequencies up to 0.5 Hz within 0.2 % (about 9 m segments at the
/// fast-like zenith; the cabin's modes, at a third of that, are far closer).
pub const DEFAULT_SEGMENTS: Segments = Segments::Converged {
    max_frequency_hz: 0.5,
    tolerance: 0.002,
};

/// Fewest and most segments per cable.
pub const SEGMENTS_MIN: usize = 4;
/// Most segments per cable (the bound of every request's work).
pub const SEGMENTS_MAX: usize = 200;

/// Structural damping ratio of the segments' axial modes by default (MoorDyn's `BA = −ζ`).
pub const DEFAULT_DAMPING_RATIO: f64 = 0.8;

/// The segment count of a cable of unstretched length `l0` whose smallest tension is `t_min`.
pub fn segment_count(rule: Segments, l0: f64, t_min: f64, mu: f64) -> usize {
    let n = match rule {
        Segments::Fixed(n) => n,
        Segments::Converged {
            max_frequency_hz,
            tolerance,
        } => {
            let c = (t_min.max(1.0) / mu).sqrt();
            let d = (24.0 * tolerance).sqrt() * c / (2.0 * std::f64::consts::PI * max_frequency_hz);
            (l0 / d).ceil() as usize
        }
    };
    n.clamp(SEGMENTS_MIN, SEGMENTS_MAX)
}

/// The lumped model of `system` at the continuum equilibrium `solution`, settled into its own
/// equilibrium (backstays then set to hold that state's anchor tensions).
pub fn lumped_at(
    system: &System,
    solution: &impl Posed,
    rule: Segments,
    damping_ratio: f64,
) -> Result<Lumped> {
    let g = system.gravity_m_s2;
    let mut cables = Vec::with_capacity(system.cables.len());
    for (i, (spec, c)) in system.cables.iter().zip(solution.cables()).enumerate() {
        let Some(ea) = spec.params.ea_n else {
            return Err(SolverError::invalid(
                FieldPath::new("system").key("cables").at(i).key("ea_n"),
                "the dynamic model needs an elastic cable: give ea_n",
            ));
        };
        let mu = spec.params.weight_n_per_m / g;
        let l0 = c.cable.unstretched_length_m;
        let n = segment_count(rule, l0, c.cable.tension_min_n(), mu);
        let dl = l0 / n as f64;
        let x: Vec<Vector3<f64>> = (1..n)
            .map(|j| {
                let (sx, sz) = crate::mechanics::cable::point_at(
                    &c.cable.params,
                    c.cable.horizontal_tension_n,
                    c.cable.vertical_force_body_n,
                    dl * j as f64,
                );
                c.attachment_world_m + c.direction * sx + Vector3::z() * sz
            })
            .collect();
        cables.push(LumpedCable {
            anchor: spec.anchor_m,
            attachment: if system.body.is_point_mass() {
                Vector3::zeros()
            } else {
                spec.attachment_m
            },
            mu,
            ea,
            damping_n_s: damping_ratio * dl * (ea * mu).sqrt(),
            nominal_m: dl,
            seg: vec![dl; n],
            v: vec![Vector3::zeros(); x.len()],
            a: vec![Vector3::zeros(); x.len()],
            x,
            backstay: None,
        });
    }
    let pose = solution.pose();
    let mut model = Lumped {
        g,
        mass: system.body.mass_kg,
        inertia: system.body.inertia_kg_m2,
        cables,
        body: BodyState {
            p: pose.position_m,
            q: pose.orientation,
            v: Vector3::zeros(),
            w: Vector3::zeros(),
            a: Vector3::zeros(),
            alpha: Vector3::zeros(),
        },
    };
    settle(&mut model).map_err(|_| SolverError::NoConvergence {
        reason: "the lumped-mass model did not settle into an equilibrium near the catenary \
                 model's"
            .into(),
        iterations: 200,
        residual: 0.0,
    })?;
    // Backstays hold the settled anchor tensions.
    let cfg = model.config();
    let forces = model.evaluate(&cfg, false, None);
    for ((c, spec), t) in model
        .cables
        .iter_mut()
        .zip(&system.cables)
        .zip(&forces.tension)
    {
        if let Some(lb) = spec.backstay_length_m {
            c.backstay = Some((lb, *t.last().unwrap_or(&0.0)));
        }
    }
    Ok(model)
}
