//! Benchmark cases, timed with a clock the caller supplies (`std::time::Instant` natively,
//! `performance.now()` in a browser), so the same cases run everywhere.
//!
//! Each case prepares its inputs, then runs warm, timed batches until its time budget is spent;
//! it reports the median time per solve over the batches (robust to a busy machine) as
//! `solves_per_s`, and the mean Newton iterations.

use std::hint::black_box;

use crate::cable::solve_from_length;
use crate::error::{Result, SolverError};
use crate::forward::ForwardSolver;
use crate::inverse::InverseSolver;
use crate::presets::{fast_like, paper_3_cable};
use crate::system::{Motion, Pose};
use crate::trajectory::Trajectory;

/// The cases, in the order `feedtrack bench` runs them.
pub const CASES: [(&str, &str); 6] = [
    (
        "cable",
        "one elastic 300 m cable of the fast-like preset, (H, V) from its length, cold start",
    ),
    (
        "paper-3-cable-inverse",
        "paper example (3 cables, point mass, inextensible) along its circle, warm",
    ),
    (
        "fast-like-inverse",
        "fast-like (6 elastic cables, rigid body) along a 1 s sidereal tracking arc, warm",
    ),
    (
        "fast-like-forward",
        "fast-like pose from 6 cable lengths along the same arc, warm",
    ),
    (
        "fast-like-modes",
        "fast-like tangent stiffness, mass matrix and 6 modes at a solved pose of the arc",
    ),
    (
        "fast-like-workspace-1deg",
        "fast-like 1° × 1° map of the 40° cap (14 760 poses: verdicts, clearance, lowest mode)",
    ),
];

/// The outcome of one case.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// Case name.
    pub case: &'static str,
    /// What it does.
    pub description: &'static str,
    /// Solves per second (from the median time per solve).
    pub solves_per_s: f64,
    /// Median time per solve, ns.
    pub median_ns: f64,
    /// Mean Newton iterations per solve.
    pub mean_iterations: f64,
    /// Solves timed.
    pub solves: usize,
}

/// Poses along the fast-like bench arc: source at azimuth 150°, zenith 5° → 35° at the sidereal
/// rate (15°/h), sampled every second.
fn fast_arc(n: usize) -> (crate::system::System, Vec<(Pose, Motion)>) {
    let p = fast_like();
    let arc = Trajectory::focal_arc(&p.system, 150.0, 5.0, 35.0, 7200.0, 1.0);
    let poses = (0..n.min(arc.len())).map(|k| {
        let (_, pose, motion) = arc.sample(k);
        (pose, motion)
    });
    (p.system.clone(), poses.collect())
}

/// Runs one case for about `budget_s` seconds of the `clock` (which returns seconds).
pub fn run_case(name: &str, budget_s: f64, clock: &mut dyn FnMut() -> f64) -> Result<BenchResult> {
    let Some(&(case, description)) = CASES.iter().find(|(n, _)| *n == name) else {
        return Err(SolverError::Unknown {
            kind: "bench case",
            name: name.into(),
            known: CASES.map(|c| c.0).join(", "),
        });
    };
    // Each closure runs one batch of `batch` solves and returns the total iterations.
    let mut work: Box<dyn FnMut(usize) -> Result<usize>> = match case {
        "cable" => {
            let sys = fast_like().system;
            let params = sys.cables[0].params;
            let lengths: Vec<f64> = (0..64).map(|k| 300.0 + 0.5 * k as f64).collect();
            let mut k = 0usize;
            Box::new(move |batch| {
                let mut it = 0;
                for _ in 0..batch {
                    let l = lengths[k % lengths.len()];
                    k += 1;
                    let s = solve_from_length(
                        black_box(295.0),
                        black_box(130.0),
                        &params,
                        black_box(l + 30.0),
                        None,
                    )?;
                    it += s.iterations;
                    black_box(s);
                }
                Ok(it)
            })
        }
        "paper-3-cable-inverse" => {
            let p = paper_3_cable();
            let mut solver = InverseSolver::new(p.system.clone())?;
            let traj = p.default_trajectory.clone();
            let n = traj.len();
            let samples: Vec<(Pose, Motion)> = (0..n)
                .map(|k| {
                    let (_, a, b) = traj.sample(k);
                    (a, b)
                })
                .collect();
            let mut k = 0usize;
            Box::new(move |batch| {
                let mut it = 0;
                for _ in 0..batch {
                    let (pose, motion) = &samples[k % samples.len()];
                    k += 1;
                    it += solver.solve_state(black_box(pose), motion)?;
                }
                Ok(it)
            })
        }
        "fast-like-inverse" => {
            let (sys, samples) = fast_arc(7201);
            let mut solver = InverseSolver::new(sys)?;
            let mut k = 0usize;
            Box::new(move |batch| {
                let mut it = 0;
                for _ in 0..batch {
                    if k.is_multiple_of(samples.len()) {
                        solver.reset();
                    }
                    let (pose, motion) = &samples[k % samples.len()];
                    k += 1;
                    it += solver.solve_state(black_box(pose), motion)?;
                }
                Ok(it)
            })
        }
        "fast-like-modes" => {
            let (sys, samples) = fast_arc(64);
            let mut inv = InverseSolver::new(sys.clone())?;
            let mut sols = Vec::with_capacity(samples.len());
            for (pose, motion) in &samples {
                sols.push(inv.solve(pose, motion)?);
            }
            let mut k = 0usize;
            Box::new(move |batch| {
                for _ in 0..batch {
                    let s = &sols[k % sols.len()];
                    k += 1;
                    let (kk, m) = crate::stiffness::stiffness_mass6(&sys, black_box(s));
                    black_box(crate::stiffness::mode_set(&kk, &m));
                }
                Ok(0)
            })
        }
        "fast-like-workspace-1deg" => {
            let sys = fast_like().system;
            Box::new(move |batch| {
                let mut n = 0;
                for _ in 0..batch {
                    n += crate::workspace::workspace(&sys, 1.0, 1.0)?.points.len();
                }
                Ok(n)
            })
        }
        _ => {
            let (sys, samples) = fast_arc(2000);
            let mut inv = InverseSolver::new(sys.clone())?;
            let mut lengths = Vec::with_capacity(samples.len());
            for (pose, _) in &samples {
                lengths.push(inv.solve(pose, &Motion::default())?.unstretched_lengths_m());
            }
            let mut fwd = ForwardSolver::new(sys)?;
            let mut k = 0usize;
            Box::new(move |batch| {
                let mut it = 0;
                for _ in 0..batch {
                    if k.is_multiple_of(lengths.len()) {
                        fwd.reset();
                        fwd.solve(&lengths[0], Some(&samples[0].0))?;
                    }
                    let l = &lengths[k % lengths.len()];
                    k += 1;
                    it += fwd.solve(black_box(l), None)?.iterations;
                }
                Ok(it)
            })
        }
    };
    // Warm up, then size batches to about 10 ms (a whole map per batch for the workspace).
    let slow = case == "fast-like-workspace-1deg";
    let t0 = clock();
    work(if slow { 1 } else { 100 })?;
    let per = ((clock() - t0) / if slow { 1.0 } else { 100.0 }).max(1e-9);
    let batch = if slow {
        1
    } else {
        ((0.01 / per) as usize).clamp(10, 1_000_000)
    };
    let mut per_solve = Vec::new();
    let mut iterations = 0usize;
    let mut solves = 0usize;
    let start = clock();
    while clock() - start < budget_s || per_solve.len() < 5 {
        let t = clock();
        iterations += work(batch)?;
        let dt = clock() - t;
        per_solve.push(dt / batch as f64);
        solves += batch;
    }
    per_solve.sort_by(|a, b| a.total_cmp(b));
    let median = per_solve[per_solve.len() / 2];
    Ok(BenchResult {
        case,
        description,
        solves_per_s: 1.0 / median,
        median_ns: median * 1e9,
        mean_iterations: iterations as f64 / solves as f64,
        solves,
    })
}
