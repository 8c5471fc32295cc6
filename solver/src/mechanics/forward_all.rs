//! Every equilibrium of the forward problem for one set of unstretched lengths
//! (`equilibria: "all"`): deflated Newton from a deterministic grid of starts, within a budget.
//!
//! **Starts.** Around each *centre* — the equilibrium the forward problem reaches from the home
//! pose (when it does), and the home pose itself — the body is turned to every yaw in
//! [`YAW_STEP_DEG`] steps over 0–360°, level and tilted by each of [`TILTS_DEG`] about the yawed
//! body's x and y axes (36 × 5 = 180 orientations per centre). A point mass starts at the centre
//! and at 8 points around it (a fifth of the largest anchor distance, alternately 0.5 of that
//! above and below). Each start is moved onto the set where every cable can span its chord
//! (`ForwardSolver::reachable`) and every cable closed at its length.
//!
//! **Deflation.** From each start Newton runs on the *deflated* residual `M(x) F(x)`, where
//! `M(x) = Π_j (1/‖x − x_j‖² + 1)` over every equilibrium `x_j` found so far (Farrell,
//! Birkisson and Funke, SIAM J. Sci. Comput. 37(4), 2015): `M` is infinite at the known roots,
//! so Newton is repelled from them and converges to another root or fails. After each new root
//! the same start is run again, deflated by it too, up to [`SearchBudget::deflations_per_start`]
//! times. Undeflated Newton (the plain forward problem) then polishes each root, so what is
//! returned is an equilibrium of the undeflated problem to the solver's tolerance.
//!
//! **Budget.** At most [`SearchBudget::max_iterations`] Newton iterations in all (deflated runs
//! stop after [`DEFLATED_ITER`] each): a request cannot run forever. The answer's
//! [`SearchReport`] says how many starts, deflated runs and iterations were used, and whether
//! the budget ran out before every start was tried.

use nalgebra::{UnitQuaternion, Vector3};

use crate::error::{Result, SolverError};
use crate::mechanics::forward::{Deflation, ForwardSolver};
use crate::mechanics::solution::Solution;
use crate::system::{Pose, System};

/// Yaw step of the starts, degrees.
pub const YAW_STEP_DEG: f64 = 10.0;
/// Tilts of the starts besides level, degrees (each about the yawed body's x and y axes).
pub const TILTS_DEG: [f64; 3] = [15.0, 30.0, 45.0];
/// Deflated runs start from every start that reached a new equilibrium, and from every
/// `DEFLATE_EVERY`-th start.
pub const DEFLATE_EVERY: usize = 4;
/// Most Newton iterations of one deflated run.
pub const DEFLATED_ITER: usize = 40;

/// Bounds of the all-equilibria search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SearchBudget {
    /// Most Newton iterations over the whole search.
    pub max_iterations: usize,
    /// Most new equilibria one start may find (each found one is deflated and the start rerun).
    pub deflations_per_start: usize,
}

impl Default for SearchBudget {
    /// 60 000 iterations (about 0.3 s for six cables on one core), 4 roots per start.
    fn default() -> Self {
        Self {
            max_iterations: 60_000,
            deflations_per_start: 4,
        }
    }
}

/// How the set was searched.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchReport {
    /// Starts in the grid.
    pub starts: usize,
    /// Starts tried before the search ended.
    pub starts_tried: usize,
    /// Distinct equilibria reached by the plain forward problem from a start.
    pub connected: usize,
    /// Deflated Newton runs (one per start, plus one per root found from it).
    pub runs: usize,
    /// Roots deflated (distinct equilibria found by the deflated runs).
    pub deflations: usize,
    /// Newton iterations used.
    pub iterations: usize,
    /// The budget.
    pub budget: SearchBudget,
    /// True when the budget ran out before every start was tried.
    pub exhausted: bool,
}

/// Every distinct equilibrium found, and how they were searched.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardSet {
    /// Stable ones first, then by decreasing smallest stiffness eigenvalue.
    pub solutions: Vec<Solution>,
    /// The search.
    pub search: SearchReport,
}

/// Two equilibria are the same when positions agree to 1 µm and orientations to 1 µrad.
fn same(system: &System, a: &Pose, b: &Pose) -> bool {
    (a.position_m - b.position_m).norm() < 1e-6
        && (system.body.is_point_mass() || a.orientation.angle_to(&b.orientation) < 1e-6)
}

/// The starts of the search around `centres` (see the module's documentation).
pub fn starts(system: &System, centres: &[Pose]) -> Vec<Pose> {
    let mut out = Vec::new();
    for c in centres {
        if system.body.is_point_mass() {
            let spread = system
                .cables
                .iter()
                .map(|k| (k.anchor_m - c.position_m).norm())
                .fold(0.0, f64::max)
                * 0.2;
            out.push(c.clone());
            for k in 0..8 {
                let a = k as f64 * std::f64::consts::FRAC_PI_4;
                let dz = if k % 2 == 0 { 0.5 } else { -0.5 };
                out.push(Pose::at(
                    c.position_m + Vector3::new(a.cos(), a.sin(), dz) * spread,
                ));
            }
            continue;
        }
        let steps = (360.0 / YAW_STEP_DEG).round() as usize;
        let mut tilts = vec![UnitQuaternion::identity()];
        for t in TILTS_DEG {
            for axis in [Vector3::x(), Vector3::y()] {
                tilts.push(UnitQuaternion::from_scaled_axis(axis * t.to_radians()));
            }
        }
        for t in &tilts {
            for k in 0..steps {
                let yaw = UnitQuaternion::from_scaled_axis(
                    Vector3::z() * (k as f64 * YAW_STEP_DEG).to_radians(),
                );
                out.push(Pose {
                    position_m: c.position_m,
                    orientation: yaw * t * c.orientation,
                });
            }
        }
    }
    out
}

/// Every equilibrium the search of this module finds for `lengths_m`, within `budget`.
/// Errors on invalid input, or when no start reaches an equilibrium.
pub fn solve_forward_set(
    system: &System,
    lengths_m: &[f64],
    budget: SearchBudget,
) -> Result<ForwardSet> {
    let mut solver = ForwardSolver::new(system.clone())?;
    let home = system.default_pose();
    // The plain forward problem from home (validates the lengths, and is the first centre).
    let first = solver.solve(lengths_m, Some(&home));
    let mut centres = Vec::new();
    let mut roots: Vec<Pose> = Vec::new();
    let mut solutions: Vec<Solution> = Vec::new();
    let mut iterations = 0;
    let mut first_err = None;
    match first {
        Ok(s) => {
            iterations += s.iterations;
            centres.push(s.pose.clone());
            roots.push(s.pose.clone());
            solutions.push(s);
        }
        Err(e @ SolverError::InvalidInput { .. }) => return Err(e),
        Err(e) => first_err = Some(e),
    }
    // Home is a second centre when it is far from the first (1 m, or 3°).
    if !centres.iter().any(|c| {
        (c.position_m - home.position_m).norm() < 1.0
            && (system.body.is_point_mass() || c.orientation.angle_to(&home.orientation) < 0.05)
    }) {
        centres.push(home);
    }
    let grid = starts(system, &centres);
    let mut report = SearchReport {
        starts: grid.len(),
        starts_tried: 0,
        connected: 0,
        runs: 0,
        deflations: 0,
        iterations: 0,
        budget,
        exhausted: false,
    };
    let ell = crate::mechanics::stiffness::length_scale_m(system);
    'starts: for start in &grid {
        if iterations >= budget.max_iterations {
            report.exhausted = true;
            break;
        }
        report.starts_tried += 1;
        // The equilibrium connected to the start (the forward problem's own path: Newton, then
        // continuation in the lengths from those that hold the body at the start, then the
        // release), then deflated runs from the start for the others.
        solver.reset();
        let mut fresh = false;
        if let Ok(s) = solver.solve(lengths_m, Some(start)) {
            iterations += s.iterations;
            if !roots.iter().any(|r| same(system, r, &s.pose)) {
                roots.push(s.pose.clone());
                solutions.push(s);
                report.connected += 1;
                fresh = true;
            }
        }
        // Deflated runs where the start led somewhere new, and from every DEFLATE_EVERY-th start.
        if !fresh && report.starts_tried % DEFLATE_EVERY != 1 {
            continue;
        }
        let Ok(st0) = solver.closed_start(start, lengths_m) else {
            continue;
        };
        for _ in 0..budget.deflations_per_start {
            if iterations >= budget.max_iterations {
                report.exhausted = true;
                break 'starts;
            }
            let deflation = Deflation {
                roots: roots.clone(),
                ell,
                point_mass: system.body.is_point_mass(),
            };
            let mut st = st0.clone();
            report.runs += 1;
            let it = match solver.newton_with(
                &mut st,
                lengths_m,
                (!roots.is_empty()).then_some(&deflation),
                DEFLATED_ITER,
            ) {
                Ok(it) => it,
                Err(SolverError::NoConvergence { iterations: it, .. }) => {
                    iterations += it;
                    break;
                }
                Err(_) => break,
            };
            iterations += it;
            // Polish without deflation: an equilibrium of the plain problem.
            let Ok(polish) = solver.polish(&mut st, lengths_m) else {
                break;
            };
            iterations += polish;
            if roots.iter().any(|r| same(system, r, &st.pose)) {
                break;
            }
            report.deflations += 1;
            roots.push(st.pose.clone());
            solutions.push(solver.finish(st, lengths_m, it + polish));
        }
    }
    report.iterations = iterations;
    if solutions.is_empty() {
        return Err(first_err.unwrap_or(SolverError::NoConvergence {
            reason: format!(
                "no start of {} reached an equilibrium ({} Newton iterations)",
                report.starts, iterations
            ),
            residual: f64::NAN,
            iterations,
        }));
    }
    solutions.sort_by(|a, b| {
        b.stable().cmp(&a.stable()).then(
            b.stability()
                .min_eigenvalue_n_per_m
                .total_cmp(&a.stability().min_eigenvalue_n_per_m),
        )
    });
    Ok(ForwardSet {
        solutions,
        search: report,
    })
}

/// Every distinct equilibrium of [`solve_forward_set`] with the default budget (stable ones
/// first, then by decreasing smallest stiffness eigenvalue). Errors only on invalid input or
/// when no start reaches an equilibrium.
pub fn solve_forward_all(system: &System, lengths_m: &[f64]) -> Result<Vec<Solution>> {
    Ok(solve_forward_set(system, lengths_m, SearchBudget::default())?.solutions)
}
