//! Request → solver → answer: one function per operation of the API, shared by every front
//! end (the command line, the server, the viewer's offline mode).

mod live;
mod plan;
mod trajectory;

pub use live::{LiveRun, best_track, scenario};
pub use plan::{MAX_KEPT_SAMPLES, plan, plan_sample_count, plan_until};

/// The budgets of one request that a front end may set (the defaults are the constants).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Most samples one request may solve (a trajectory; a plan's tracks and slews).
    pub max_samples: usize,
    /// Most samples a plan may keep in its answer.
    pub max_kept_samples: usize,
}

impl Default for Budget {
    fn default() -> Self {
        Budget {
            max_samples: MAX_TRAJECTORY_SAMPLES,
            max_kept_samples: MAX_KEPT_SAMPLES,
        }
    }
}
pub use trajectory::{TrajectoryStream, trajectory, trajectory_stream, trajectory_stream_within};

use feedtrack_solver::cable::{CableParams, solve_from_horizontal_tension, solve_from_length};
use feedtrack_solver::{ForwardSolver, InverseSolver, SolverError, System, presets};

use crate::error::{ApiError, finite};
use crate::parse::prefixed;
use crate::wire::system::weight;
use crate::wire::{
    CableAnswer, CableRequest, CatalogueEntry, ForwardRequest, InverseRequest, PresetJson,
    SolutionJson, SolveAnswer, SystemJson, TrajectoryJson, WorkspaceJson, WorkspacePoint,
};
use crate::{MAX_CURVE_POINTS, MAX_TRAJECTORY_SAMPLES};

/// The system of a request: a preset by name, or a full description (exactly one).
pub fn resolve(preset: &Option<String>, system: &Option<SystemJson>) -> Result<System, ApiError> {
    match (preset, system) {
        (Some(name), None) => Ok(presets::preset(name)?.system),
        (None, Some(s)) => Ok(s.to_system()?),
        (Some(_), Some(_)) => Err(ApiError::Shape {
            field: Some("preset".into()),
            message: "give either preset or system, not both".into(),
        }),
        (None, None) => Err(ApiError::Shape {
            field: Some("preset".into()),
            message: format!(
                "missing: give preset (one of {}) or a full system",
                presets::NAMES.join(", ")
            ),
        }),
    }
}

pub(crate) fn check_curve_points(n: usize, cables: usize) -> Result<(), ApiError> {
    if n > MAX_CURVE_POINTS {
        return Err(SolverError::invalid(
            "curve_points",
            format!("at most {MAX_CURVE_POINTS}, got {n}"),
        )
        .into());
    }
    let total = n.saturating_mul(cables);
    if total > MAX_CURVE_POINTS * 64 {
        return Err(SolverError::invalid(
            "curve_points",
            format!(
                "{n} points on each of {cables} cables is {total}; at most {} in all",
                MAX_CURVE_POINTS * 64
            ),
        )
        .into());
    }
    Ok(())
}

/// `POST /cable`.
pub fn cable(req: &CableRequest) -> Result<CableAnswer, ApiError> {
    check_curve_points(req.curve_points, 1)?;
    if !(req.gravity_m_s2.is_finite() && req.gravity_m_s2 > 0.0) {
        return Err(SolverError::invalid(
            "gravity_m_s2",
            format!("must be > 0, got {}", req.gravity_m_s2),
        )
        .into());
    }
    let w = weight(
        req.weight_n_per_m,
        req.linear_density_kg_per_m,
        req.gravity_m_s2,
        "weight_n_per_m",
    )?;
    let params = CableParams::new(w, req.ea_n)?;
    let sol = match (req.unstretched_length_m, req.horizontal_tension_n) {
        (Some(l), None) => solve_from_length(req.span_m, req.rise_m, &params, l, None)?,
        (None, Some(h)) => solve_from_horizontal_tension(req.span_m, req.rise_m, &params, h)?,
        (Some(_), Some(_)) => {
            return Err(SolverError::invalid(
                "unstretched_length_m",
                "give unstretched_length_m or horizontal_tension_n, not both",
            )
            .into());
        }
        (None, None) => {
            return Err(SolverError::invalid(
                "unstretched_length_m",
                "missing: give unstretched_length_m or horizontal_tension_n",
            )
            .into());
        }
    };
    finite(CableAnswer::from_solution(&sol, req.curve_points))
}

/// `POST /inverse`.
pub fn inverse(req: &InverseRequest) -> Result<SolveAnswer, ApiError> {
    let sys = resolve(&req.preset, &req.system)?;
    check_curve_points(req.curve_points, sys.cables.len())?;
    let pose = req.pose.to_pose().map_err(|e| prefixed(e, "pose."))?;
    let motion = req.motion.unwrap_or_default().to_motion();
    let assumptions = sys.assumptions.clone();
    let mut solver = InverseSolver::new(sys).map_err(|e| prefixed(e, "system."))?;
    let sol = solver.solve(&pose, &motion)?;
    finite(SolveAnswer {
        solution: SolutionJson::from_solution(&sol, req.curve_points, None),
        assumptions,
    })
}

/// `POST /forward`.
pub fn forward(req: &ForwardRequest) -> Result<SolveAnswer, ApiError> {
    let sys = resolve(&req.preset, &req.system)?;
    check_curve_points(req.curve_points, sys.cables.len())?;
    let init = match &req.initial_pose {
        Some(p) => Some(p.to_pose().map_err(|e| prefixed(e, "initial_pose."))?),
        None => None,
    };
    let assumptions = sys.assumptions.clone();
    let mut solver = ForwardSolver::new(sys).map_err(|e| prefixed(e, "system."))?;
    let sol = solver
        .solve(&req.unstretched_lengths_m, init.as_ref())
        .map_err(|e| prefixed(e, ""))?;
    finite(SolveAnswer {
        solution: SolutionJson::from_solution(&sol, req.curve_points, None),
        assumptions,
    })
}

/// `GET /presets/{name}`.
pub fn preset(name: &str) -> Result<PresetJson, ApiError> {
    let p = presets::preset(name)?;
    Ok(PresetJson {
        name: p.system.name.clone(),
        description: p.system.description.clone(),
        system: SystemJson::from_system(&p.system),
        default_trajectory: TrajectoryJson::from_trajectory(&p.default_trajectory),
        assumptions: p.system.assumptions.clone(),
    })
}

/// `GET /presets`: every preset.
pub fn presets() -> Vec<PresetJson> {
    presets::NAMES
        .iter()
        .filter_map(|n| preset(n).ok())
        .collect()
}

/// `GET /catalogue`: the built-in source catalogue (positions rounded; an assumption to check
/// before real use).
pub fn catalogue() -> Vec<CatalogueEntry> {
    feedtrack_solver::sky::CATALOGUE
        .iter()
        .map(|&(n, ra, dec)| CatalogueEntry {
            name: n.into(),
            ra_deg: ra,
            dec_deg: dec,
        })
        .collect()
}

/// `GET /presets/{name}/workspace`: the tension-feasible region over the focal cap.
pub fn workspace(
    name: &str,
    azimuth_step_deg: f64,
    zenith_step_deg: f64,
) -> Result<WorkspaceJson, ApiError> {
    let p = presets::preset(name)?;
    let n = feedtrack_solver::workspace::grid_size(&p.system, azimuth_step_deg, zenith_step_deg)?;
    if n > MAX_TRAJECTORY_SAMPLES {
        return Err(ApiError::TooManySamples {
            requested: n,
            limit: MAX_TRAJECTORY_SAMPLES,
            field: "azimuth_step_deg".into(),
        });
    }
    let w = feedtrack_solver::workspace::workspace(&p.system, azimuth_step_deg, zenith_step_deg)?;
    let points: Vec<WorkspacePoint> = w
        .points
        .iter()
        .map(|q| WorkspacePoint {
            azimuth_deg: q.azimuth_deg,
            zenith_deg: q.zenith_deg,
            feasible: q.feasible,
            margin_n: q.margin.map(|m| m.0),
            critical_cable: q.margin.map(|m| m.1 + 1),
            error: q.error.as_ref().map(|e| e.to_string()),
        })
        .collect();
    finite(WorkspaceJson {
        preset: p.system.name.clone(),
        azimuth_step_deg: w.azimuth_step_deg,
        zenith_step_deg: w.zenith_step_deg,
        max_zenith_deg: w.max_zenith_deg,
        feasible_points: points.iter().filter(|p| p.feasible).count(),
        points,
        assumptions: p.system.assumptions.clone(),
    })
}
