//! Request → solver → answer: one function per operation of the API, shared by every front
//! end (the command line, the server, the viewer's offline mode).

mod live;
mod plan;
mod schedule;
mod simulate;
mod trajectory;

pub use live::{
    CAP_AZIMUTH_STEP_DEG, CAP_ZENITH_STEP_DEG, LiveRun, LoopClock, MAX_CAP_POINTS, MAX_SCENE_BYTES,
    MIN_STARTUP_TRACK_S, SCENE_PATH_POINTS, SCENE_TRACK_PATH_POINTS, attach_scene, best_track,
    cap_map, check_scenario, scenario, scene, source_pass,
};
pub use plan::{MAX_KEPT_SAMPLES, plan, plan_sample_count, plan_until};
pub use schedule::{
    CheckedSchedule, Commander, MAX_AHEAD_S, MAX_LENGTH_M, MAX_OBSERVATIONS, MAX_TENSION_N,
    Measurement, ScheduleLive, Telemetry, check_schedule,
};

pub use simulate::{
    INTEGRATOR, LINEARISED, MAX_CHECK_INTERVAL_S, MAX_MODEL_SEGMENTS, MAX_SEGMENT_STEPS,
    MAX_SERIES_T_S, MAX_SIMULATION_BYTES, SimNext, SimulationStream, dynamic_modes_approximations,
    simulate, simulation_stream, simulation_stream_within,
};

/// The budgets of one request that a front end may set (the defaults are the constants).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Most samples one request may solve (a trajectory; a plan's tracks and slews; a
    /// simulation's, within the solver's 100 000).
    pub max_samples: usize,
    /// Most samples a plan may keep in its answer.
    pub max_kept_samples: usize,
    /// Most work of one simulation: its segments × its least number of integration steps.
    pub max_segment_steps: usize,
}

impl Default for Budget {
    fn default() -> Self {
        Budget {
            max_samples: MAX_TRAJECTORY_SAMPLES,
            max_kept_samples: MAX_KEPT_SAMPLES,
            max_segment_steps: MAX_SEGMENT_STEPS,
        }
    }
}
pub use trajectory::{TrajectoryStream, trajectory, trajectory_stream, trajectory_stream_within};

use feedtrack_solver::mechanics::cable::{
    CableParams, solve_from_horizontal_tension, solve_from_length,
};
use feedtrack_solver::{
    FieldPath, ForwardSolver, InverseSolver, SolverError, System, fixtures::presets,
};

use crate::error::{ApiError, ErrorCode, finite};
use crate::wire::system::weight;
use crate::wire::{
    CableAnswer, CableRequest, CatalogueEntry, DeflectionJson, Equilibria, ForwardRequest,
    InverseRequest, ModeJson, ModesAnswer, ModesMethod, ModesRequest, PresetJson, SearchJson,
    SolutionJson, Solutions, SolveAnswer, SystemJson, TrajectoryJson, WorkspaceJson,
    WorkspacePoint,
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
    let pose = req.pose.to_pose().map_err(|e| e.under("pose"))?;
    let motion = req.motion.unwrap_or_default().to_motion();
    let assumptions = sys.assumptions.clone();
    let mut solver = InverseSolver::new(sys).map_err(|e| e.under("system"))?;
    if req.solutions == Solutions::All {
        let set = solver.solve_all(&pose, &motion)?;
        let list: Vec<SolutionJson> = set
            .solutions
            .iter()
            .map(|s| SolutionJson::from_solution(s, req.curve_points, None))
            .collect();
        return finite(SolveAnswer {
            solution: list[0].clone(),
            equilibria: None,
            solutions: Some(list),
            search: Some((&set.search).into()),
            assumptions,
        });
    }
    let sol = solver.solve(&pose, &motion)?;
    // Winch speeds for a moving pose: exact for its velocities, the load held steady (a single
    // pose carries no jerk).
    let rates = match req.motion {
        Some(_) => solver.length_rates(&motion, Default::default()),
        None => None,
    };
    finite(SolveAnswer {
        solution: SolutionJson::from_solution(&sol, req.curve_points, rates.as_deref()),
        equilibria: None,
        solutions: None,
        search: Some(solver.last_search().into()),
        assumptions,
    })
}

/// Most cables for `equilibria: "all"` (24 forward solves).
pub const MAX_CABLES_ALL_EQUILIBRIA: usize = 64;

/// `POST /forward`.
pub fn forward(req: &ForwardRequest) -> Result<SolveAnswer, ApiError> {
    let sys = resolve(&req.preset, &req.system)?;
    check_curve_points(req.curve_points, sys.cables.len())?;
    let init = match &req.initial_pose {
        Some(p) => Some(p.to_pose().map_err(|e| e.under("initial_pose"))?),
        None => None,
    };
    let assumptions = sys.assumptions.clone();
    if req.equilibria == Equilibria::All {
        if sys.cables.len() > MAX_CABLES_ALL_EQUILIBRIA {
            return Err(SolverError::invalid(
                "equilibria",
                format!(
                    "\"all\" is for systems of at most {MAX_CABLES_ALL_EQUILIBRIA} cables (this \
                     one has {})",
                    sys.cables.len()
                ),
            )
            .into());
        }
        if init.is_some() {
            return Err(SolverError::invalid(
                "initial_pose",
                "not used with equilibria: \"all\" (the search starts around the home pose)",
            )
            .into());
        }
        let set = feedtrack_solver::solve_forward_set(
            &sys,
            &req.unstretched_lengths_m,
            feedtrack_solver::SearchBudget::default(),
        )?;
        let list: Vec<SolutionJson> = set
            .solutions
            .iter()
            .map(|s| SolutionJson::from_solution(s, req.curve_points, None))
            .collect();
        let found = list.len();
        return finite(SolveAnswer {
            solution: list[0].clone(),
            equilibria: Some(list),
            solutions: None,
            search: Some(SearchJson {
                equilibria_found: found,
                ..(&set.search).into()
            }),
            assumptions,
        });
    }
    let mut solver = ForwardSolver::new(sys).map_err(|e| e.under("system"))?;
    let sol = solver.solve(&req.unstretched_lengths_m, init.as_ref())?;
    finite(SolveAnswer {
        solution: SolutionJson::from_solution(&sol, req.curve_points, None),
        equilibria: None,
        solutions: None,
        search: None,
        assumptions,
    })
}

/// Largest load component `POST /modes` takes, N (the moment's: 100 × this, N·m): far beyond any
/// cabin's weight, where small-motion stiffness means nothing anyway.
pub const MAX_LOAD_N: f64 = 1e9;

/// `POST /modes`: stiffness, modes and deflection at a pose; the modes of the coupled
/// cabin–cable system (`cable_model: dynamic`, the default) or the quasi-static estimate.
pub fn modes(req: &ModesRequest) -> Result<ModesAnswer, ApiError> {
    use crate::wire::CableModel;
    use crate::wire::modes::{DEFAULT_MODE_COUNT, MAX_MODE_COUNT};
    use feedtrack_solver::mechanics::stiffness;
    let sys = resolve(&req.preset, &req.system)?;
    let pose = req.pose.to_pose().map_err(|e| e.under("pose"))?;
    // The dynamic model's bounds, before anything is solved.
    let dynamic = match req.cable_model {
        CableModel::QuasiStatic => {
            for (name, given) in [
                ("count", req.count.is_some()),
                ("segments", req.segments.is_some()),
                ("method", req.method.is_some()),
            ] {
                if given {
                    return Err(SolverError::invalid(
                        name,
                        "is for cable_model \"dynamic\" (the quasi-static estimate gives one \
                         mode per degree of freedom of the body)",
                    )
                    .into());
                }
            }
            None
        }
        CableModel::Dynamic => {
            if req.motion.is_some() {
                return Err(SolverError::invalid(
                    "motion",
                    "the dynamic model's modes are about a static equilibrium: give no motion, \
                     or ask for cable_model \"quasi_static\"",
                )
                .into());
            }
            let count = req.count.unwrap_or(DEFAULT_MODE_COUNT);
            if !(1..=MAX_MODE_COUNT).contains(&count) {
                return Err(SolverError::invalid(
                    "count",
                    format!("must be from 1 to {MAX_MODE_COUNT}, got {count}"),
                )
                .into());
            }
            let rule = match req.segments {
                Some(s) => s.to_segments(&FieldPath::new("segments"))?,
                None => feedtrack_solver::dynamics::build::DEFAULT_SEGMENTS,
            };
            simulate::check_elastic(&sys, req.preset.is_some())?;
            Some((count, rule, req.method.unwrap_or_default()))
        }
    };
    let motion = req.motion.unwrap_or_default().to_motion();
    let mut solver = InverseSolver::new(sys.clone()).map_err(|e| e.under("system"))?;
    let sol = solver.solve(&pose, &motion)?;
    let k = stiffness::body_stiffness(&sys, &sol);
    let m = stiffness::mass_matrix(&sys, &sol);
    let dof = k.nrows();
    let rows = |a: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..a.nrows())
            .map(|i| a.row(i).iter().copied().collect())
            .collect()
    };
    let (modes, dynamic_model) = match dynamic {
        None => (
            stiffness::modes(&k, &m)
                .ok_or_else(|| {
                    ApiError::new(ErrorCode::NoEquilibrium, "the mass matrix is singular")
                })?
                .into_iter()
                .map(|md| ModeJson {
                    frequency_hz: md.frequency_hz,
                    period_s: md.frequency_hz.map(|f| 1.0 / f),
                    eigenvalue_s2: md.eigenvalue_s2,
                    unstable: md.unstable,
                    shape: md.shape,
                    dominant: stiffness::DOF_NAMES[md.dominant].into(),
                    cable_energy_share: None,
                })
                .collect::<Vec<_>>(),
            None,
        ),
        Some((count, rule, method)) => {
            // Bounded by the lumped model's segments (never fewer than the elements).
            simulate::check_model_size(&simulate::segment_counts(&sys, &sol, rule))?;
            let (list, report, segments) = match method {
                ModesMethod::DynamicStiffness => {
                    feedtrack_solver::dynamics::dynstiff::modes_by_dynamic_stiffness(
                        &sys, &sol, count, rule,
                    )?
                }
                ModesMethod::LumpedSubspace => {
                    feedtrack_solver::dynamics::simulate::modes_at(&sys, &sol, count, rule)?
                }
            };
            let modes = list
                .iter()
                .map(|md| {
                    let f = md.frequency_hz.filter(|f| f.is_finite() && *f > 0.0);
                    ModeJson {
                        frequency_hz: f,
                        period_s: f.map(|f| 1.0 / f),
                        eigenvalue_s2: md.eigenvalue_s2,
                        unstable: f.is_none(),
                        shape: md.body_shape[..dof].to_vec(),
                        dominant: stiffness::DOF_NAMES[md.dominant.min(dof - 1)].into(),
                        cable_energy_share: Some(md.cable_energy_share),
                    }
                })
                .collect();
            (
                modes,
                Some(crate::wire::DynamicModelJson {
                    segments,
                    dof: report.dof,
                    sturm_count: report.sturm_count,
                    iterations: report.iterations,
                    approximations: match method {
                        ModesMethod::DynamicStiffness => {
                            feedtrack_solver::dynamics::dynstiff::APPROXIMATIONS
                                .iter()
                                .map(|s| s.to_string())
                                .collect()
                        }
                        ModesMethod::LumpedSubspace => simulate::dynamic_modes_approximations(),
                    },
                }),
            )
        }
    };
    let deflection = match &req.load {
        None => None,
        Some(l) => {
            for (name, v, max) in [
                ("force_n", l.force_n, MAX_LOAD_N),
                ("moment_nm", l.moment_nm, MAX_LOAD_N * 100.0),
            ] {
                for x in v {
                    if !(x.is_finite() && x.abs() <= max) {
                        return Err(SolverError::invalid(
                            FieldPath::new("load").key(name),
                            format!("each component must be within ±{max:e}, got {x}"),
                        )
                        .into());
                    }
                }
            }
            let mut w = l.force_n.to_vec();
            if dof == 6 {
                w.extend_from_slice(&l.moment_nm);
            }
            // Solved for the load's direction, then scaled: a huge load gives an infinite
            // deflection (reported), never an overflow inside the solve.
            let scale = w.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let unit: Vec<f64> = w
                .iter()
                .map(|x| if scale > 0.0 { x / scale } else { 0.0 })
                .collect();
            let d = stiffness::deflection(&k, &unit)
                .map(|d| d.iter().map(|x| x * scale).collect::<Vec<f64>>())
                .ok_or_else(|| {
                    ApiError::new(
                        ErrorCode::NoEquilibrium,
                        "the stiffness is singular at this pose: no static deflection",
                    )
                })?;
            if d.iter().any(|x| !x.is_finite()) {
                return Err(ApiError::Other {
                    code: ErrorCode::NotFinite,
                    field: Some("load".into()),
                    message: "the deflection under this load is not a finite number (the load \
                              is far beyond anything linear stiffness describes)"
                        .into(),
                });
            }
            Some(DeflectionJson {
                translation_mm: [d[0] * 1e3, d[1] * 1e3, d[2] * 1e3],
                rotation_deg: (dof == 6)
                    .then(|| [d[3].to_degrees(), d[4].to_degrees(), d[5].to_degrees()]),
            })
        }
    };
    let s = SolutionJson::from_solution(&sol, 0, None);
    let locked = "small motions about the equilibrium with the unstretched lengths held (winches \
                  locked); no damping";
    let mut approximations = match req.cable_model {
        CableModel::QuasiStatic => vec![
            locked.to_string(),
            "each cable's own mass enters the modes as if the cable kept its static shape \
             while its end moves (Rayleigh's quasi-static estimate, the sag changing with the \
             end); the cables' own transverse modes are not modelled"
                .to_string(),
        ],
        CableModel::Dynamic => vec![
            locked.to_string(),
            match req.method.unwrap_or_default() {
                ModesMethod::DynamicStiffness => {
                    "modes: the cables' own inertia and transverse motion included — each \
                     cable linearised about the catenary equilibrium and condensed onto the \
                     cabin as a function of ω² (dynamic stiffness); undamped \
                     (dynamic_model.approximations)"
                        .to_string()
                }
                ModesMethod::LumpedSubspace => format!(
                    "modes: the cables' own inertia and transverse motion included — \
                     {LINEARISED} (dynamic_model.approximations)"
                ),
            },
            "stiffness, mass_matrix and deflection: the catenary model's, the mass_matrix with \
             each cable's quasi-static mass (Rayleigh's estimate), which the modes do not use"
                .to_string(),
        ],
    };
    if sys.cables.iter().any(|c| c.backstay_length_m.is_some()) {
        approximations.push(
            "each backstay (pulley to winch) stretches in series with its span, first order in \
             the tension change; no pulley friction"
                .into(),
        );
    }
    finite(ModesAnswer {
        pose: s.pose.clone(),
        dofs: stiffness::DOF_NAMES[..dof]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        stiffness: rows(&k),
        mass_matrix: rows(&m),
        cable_model: req.cable_model,
        modes,
        dynamic_model,
        method: (req.cable_model == CableModel::Dynamic).then(|| req.method.unwrap_or_default()),
        stability: s.stability,
        feasible: s.feasible,
        violations: s.violations,
        deflection,
        approximations,
        assumptions: sys.assumptions.clone(),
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
    feedtrack_solver::astro::sky::CATALOGUE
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
    let n =
        feedtrack_solver::ops::workspace::grid_size(&p.system, azimuth_step_deg, zenith_step_deg)?;
    if n > MAX_TRAJECTORY_SAMPLES {
        return Err(ApiError::TooManySamples {
            requested: n,
            limit: MAX_TRAJECTORY_SAMPLES,
            field: "azimuth_step_deg".into(),
        });
    }
    let w =
        feedtrack_solver::ops::workspace::workspace(&p.system, azimuth_step_deg, zenith_step_deg)?;
    let points: Vec<WorkspacePoint> = w
        .points
        .iter()
        .map(|q| WorkspacePoint {
            azimuth_deg: q.azimuth_deg,
            zenith_deg: q.zenith_deg,
            feasible: q.feasible,
            margin_n: q.margin.map(|m| m.0),
            critical_cable: q.margin.map(|m| m.1 + 1),
            clearance_m: q.clearance_m,
            min_frequency_hz: q.min_frequency_hz,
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
