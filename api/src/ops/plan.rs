//! `POST /plan`: an observation schedule, solved and reported.

use feedtrack_solver::ops::plan::{self, Observation, PlanOptions, SlewLimits};
use feedtrack_solver::ops::trajectory::Trajectory;
use feedtrack_solver::{FieldPath, SolverError, System, fixtures::presets};

use serde_json::{Value, json};

use crate::error::{ApiError, ErrorCode};
use crate::wire::plan::{PlanSimulateJson, PlanTrackingJson, WarningKindJson};
use crate::wire::simulate::{BudgetVerdict, SimulateRequest};
use crate::wire::trajectory::{NO_SKY, track};
use crate::wire::{
    Detail, ObservationJson, PlanAnswer, PlanCable, PlanItem, PlanRequest, PlanWarning, SampleJson,
};

use super::simulate::{MAX_CONTROL_UPDATES, SimNext, simulation_stream_within};

fn name_of(o: &ObservationJson) -> String {
    o.source
        .name
        .clone()
        .unwrap_or_else(|| format!("RA {} Dec {}", o.source.ra_deg, o.source.dec_deg))
}

pub(crate) fn options(req: &PlanRequest) -> PlanOptions {
    PlanOptions {
        step_s: req.step_s,
        slew: SlewLimits {
            max_speed_m_s: req.slew.max_speed_m_s,
            max_acceleration_m_s2: req.slew.max_acceleration_m_s2,
        },
        max_winch_speed_m_s: req.max_winch_speed_m_s,
        keep_samples: req.include_samples,
    }
}

/// The plan's tracks, validated (errors name `observations[k].…`).
pub(crate) fn observations(req: &PlanRequest, sys: &System) -> Result<Vec<Observation>, ApiError> {
    plan::check_options(&options(req))?;
    if req.observations.is_empty() {
        return Err(SolverError::invalid("observations", "give at least one observation").into());
    }
    if sys.reflector.is_none() || sys.site.is_none() {
        return Err(SolverError::invalid("preset", NO_SKY).into());
    }
    req.observations
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let t = track(
                sys,
                &o.source,
                &o.start_utc,
                o.duration_s,
                req.step_s,
                None,
                None,
            )
            .map_err(|e| e.under(FieldPath::new("observations").at(k)))?;
            Ok(Observation {
                name: name_of(o),
                track: t,
                duration_s: o.duration_s,
            })
        })
        .collect()
}

/// Where a plan item's samples sit in the request: an observation's track; a slew is no
/// request's.
fn item_field(kind: &plan::ItemKind, index: usize) -> FieldPath {
    match kind {
        plan::ItemKind::Observation => FieldPath::new("observations").at(index),
        plan::ItemKind::Slew => FieldPath::root(),
    }
}

/// Samples the plan will solve, tracks and slews together, counted without overflow before
/// any solving. Every track pose lies on the focal sphere, so a slew covers at most its
/// diameter: that bounds each slew's samples.
pub fn plan_sample_count(req: &PlanRequest) -> Result<usize, ApiError> {
    let sys = presets::preset(&req.preset)?.system;
    let obs = observations(req, &sys)?;
    Ok(count(&obs, &sys, &options(req)))
}

fn count(obs: &[Observation], sys: &System, opts: &PlanOptions) -> usize {
    let tracks = obs
        .iter()
        .fold(0usize, |n, o| n.saturating_add(o.track.len()));
    let diameter = sys
        .reflector
        .as_ref()
        .map_or(0.0, |r| 2.0 * r.focal_sphere_radius_m());
    let per_slew = plan::slew_intervals(
        opts.slew.duration_s(diameter),
        opts.slew.step_s(opts.step_s),
    ) + 1;
    let slews = obs.len().saturating_sub(1).saturating_mul(per_slew);
    tracks.saturating_add(slews)
}

/// Most samples a plan may keep in its answer (`include_samples`): the answer is built in
/// memory (about 1 kB a sample).
pub const MAX_KEPT_SAMPLES: usize = 10_000;

/// `POST /plan`: each observation's track, then a slew to the next (straight line, trapezoidal
/// speed profile within the slew limits, orientation interpolated), with a feasibility report.
pub fn plan(req: &PlanRequest) -> Result<PlanAnswer, ApiError> {
    plan_until(req, &super::Budget::default(), &|| true)
}

/// [`plan`], stopped (`time_limit`) when `keep_going()` says no.
pub fn plan_until(
    req: &PlanRequest,
    budget: &super::Budget,
    keep_going: &(dyn Fn() -> bool + Sync),
) -> Result<PlanAnswer, ApiError> {
    let sys = presets::preset(&req.preset)?.system;
    let obs = observations(req, &sys)?;
    let n = count(&obs, &sys, &options(req));
    if n > budget.max_samples {
        return Err(ApiError::TooManySamples {
            requested: n,
            limit: budget.max_samples,
            field: "step_s".into(),
        });
    }
    if req.include_samples && n > budget.max_kept_samples {
        return Err(ApiError::TooManySamples {
            requested: n,
            limit: budget.max_kept_samples,
            field: "include_samples".into(),
        });
    }
    if let Some((k, _)) = obs
        .iter()
        .enumerate()
        .find(|(_, o)| !matches!(o.track, Trajectory::Track { .. }))
    {
        return Err(
            SolverError::invalid(FieldPath::new("observations").at(k), "not a track").into(),
        );
    }
    // The closed loop's fields and work checked before anything is solved.
    if let Some(sim) = &req.simulate {
        check_simulate(req, sim, budget)?;
    }
    let items = plan::plan_until(&sys, &obs, &options(req), keep_going)?;
    let mut tracking: Vec<Option<PlanTrackingJson>> = match &req.simulate {
        Some(sim) => {
            let runs = feedtrack_solver::parallel::map(req.observations.len(), |k| {
                predict(req, sim, k, budget, keep_going)
            });
            runs.into_iter()
                .map(|r| r.map(Some))
                .collect::<Result<_, _>>()?
        }
        None => vec![None; req.observations.len()],
    };
    let items: Vec<PlanItem> = items
        .into_iter()
        .map(|it| PlanItem {
            kind: it.kind.into(),
            index: it.index,
            ok: it.ok(),
            name: it.name,
            start_utc: it.start.to_iso(),
            duration_s: it.duration_s,
            sample_count: it.sample_count,
            solved_sample_count: it.solved_count,
            unsolved_reason: (it.solved_count == 0).then(|| {
                let why = it
                    .warnings
                    .first()
                    .map_or("no sample was computed".to_string(), |w| w.message.clone());
                format!(
                    "no sample of this item has an equilibrium, so it has no tensions or winch                      speeds (first: {why})"
                )
            }),
            time_above_zenith_limit_s: it.time_above_zenith_limit_s,
            tracking: match it.kind {
                plan::ItemKind::Observation => {
                    tracking.get_mut(it.index).and_then(Option::take)
                }
                plan::ItemKind::Slew => None,
            },
            cables: it
                .cables
                .iter()
                .enumerate()
                .map(|(i, c)| PlanCable {
                    cable: i + 1,
                    tension_min_n: c.tension_min_n,
                    tension_max_n: c.tension_max_n,
                    tension_limits_n: c.tension_limits_n.map(|(a, b)| [a, b]),
                    max_length_rate_m_s: c.max_length_rate_m_s,
                })
                .collect(),
            max_winch_speed_m_s: it.max_winch_speed_m_s,
            warnings: it
                .warnings
                .iter()
                .map(|w| PlanWarning {
                    kind: w.kind.into(),
                    t_s: w.t_s,
                    utc: w.utc.to_iso(),
                    cable: w.cable.map(|c| c + 1),
                    message: w.message.clone(),
                })
                .collect(),
            samples: {
                let within = item_field(&it.kind, it.index);
                it.samples
                    .iter()
                    .map(|s| SampleJson::from_sample_finite(s, Detail::Compact, 0, &within))
                    .collect()
            },
        })
        .collect();
    let items: Vec<PlanItem> = items.into_iter().map(with_budget_warning).collect();
    let earth_orientation = req.observations.first().and_then(|o| {
        feedtrack_solver::astro::Utc::parse(&o.start_utc, "start_utc")
            .ok()
            .map(|t| {
                crate::wire::sample::EarthOrientationJson::at(
                    &feedtrack_solver::astro::iers::EopChoice::TABLE,
                    t,
                )
            })
    });
    let mut assumptions = sys.assumptions.clone();
    if req.simulate.is_some() {
        assumptions.push(
            "simulate: the servo, wind, drag and measurement defaults of POST /simulate are \
             assumed unless given (its answer's model.approximations lists them)"
                .into(),
        );
    }
    assumptions.push(format!(
        "slew limits {} m/s and {} m/s², winch speed limit {} m/s (defaults assumed unless given)",
        req.slew.max_speed_m_s, req.slew.max_acceleration_m_s2, req.max_winch_speed_m_s
    ));
    crate::error::finite(PlanAnswer {
        items_with_warnings: items.iter().filter(|i| !i.ok).count(),
        items,
        slew: req.slew,
        max_winch_speed_m_s: req.max_winch_speed_m_s,
        earth_orientation,
        assumptions,
    })
}

/// Seconds of observation `k` the closed loop simulates.
fn simulated_s(req: &PlanRequest, sim: &PlanSimulateJson, k: usize) -> f64 {
    sim.duration_s.min(req.observations[k].duration_s)
}

/// The `POST /simulate` request of observation `k`'s closed loop (`trajectory`: its track
/// from its start; `None`: a probe at the zenith, for checking the fields alone).
fn simulate_request(
    req: &PlanRequest,
    sim: &PlanSimulateJson,
    trajectory: Value,
    duration_s: f64,
) -> Result<SimulateRequest, ApiError> {
    let mut v = json!({
        "preset": req.preset, "duration_s": duration_s, "output_step_s": duration_s,
        "cable_model": sim.cable_model, "trajectory": trajectory,
    });
    let put = |v: &mut Value, key: &str, x: Result<Value, serde_json::Error>| match x {
        Ok(x) if !x.is_null() => {
            v[key] = x;
            Ok(())
        }
        Ok(_) => Ok(()),
        Err(e) => Err(ApiError::new(ErrorCode::Internal, e.to_string())),
    };
    put(&mut v, "control", serde_json::to_value(sim.control))?;
    put(
        &mut v,
        "disturbances",
        serde_json::to_value(sim.disturbances),
    )?;
    put(&mut v, "budget", serde_json::to_value(sim.budget))?;
    serde_json::from_value(v).map_err(|e| ApiError::Shape {
        field: Some("simulate".into()),
        message: e.to_string(),
    })
}

/// An error of the closed loop's request, named as the plan names it: `simulate.…` for its
/// own fields, `observations[k]` for the track's.
fn in_plan(e: ApiError, k: Option<usize>) -> ApiError {
    let field = e.field().map(|f| match (f.split(['.', '[']).next(), k) {
        (Some("trajectory"), Some(k)) => format!("observations[{k}]"),
        (Some("duration_s" | "output_step_s"), _) => "simulate.duration_s".into(),
        (Some("preset"), _) => "preset".into(),
        _ => format!("simulate.{f}"),
    });
    ApiError::Other {
        code: e.code(),
        message: e.to_string(),
        field,
    }
}

/// The closed loop's fields (on a probe at the zenith, whose equilibrium every preset with a
/// reflector has) and its work: every observation's simulated seconds at `control.rate_hz`
/// together within [`MAX_CONTROL_UPDATES`].
fn check_simulate(
    req: &PlanRequest,
    sim: &PlanSimulateJson,
    budget: &super::Budget,
) -> Result<(), ApiError> {
    if !(sim.duration_s > 0.0 && sim.duration_s <= 3600.0) {
        return Err(SolverError::invalid(
            FieldPath::new("simulate").key("duration_s"),
            format!("must be > 0 and at most 3600 s, got {}", sim.duration_s),
        )
        .into());
    }
    let probe = json!({"type": "focal_arc", "azimuth_deg": 0, "zenith_start_deg": 0,
        "zenith_end_deg": 0, "duration_s": 1, "step_s": 1});
    simulation_stream_within(&simulate_request(req, sim, probe, 1.0)?, budget)
        .map_err(|e| in_plan(e, None))?;
    let rate = sim.control.map_or(10.0, |c| c.rate_hz);
    let seconds: f64 = (0..req.observations.len())
        .map(|k| simulated_s(req, sim, k))
        .sum();
    let updates = seconds * rate;
    if updates > MAX_CONTROL_UPDATES as f64 {
        return Err(ApiError::Other {
            code: ErrorCode::TooManySamples,
            field: Some("simulate.duration_s".into()),
            message: format!(
                "the plan's closed loops would make {updates:.0} controller updates ({seconds:.0} \
                 s of observations at {rate} Hz); at most {MAX_CONTROL_UPDATES} per plan (a \
                 shorter simulate.duration_s simulates each observation's first seconds only)"
            ),
        });
    }
    Ok(())
}

/// Observation `k`'s closed loop: its track's first seconds, run to the end; a track without
/// an equilibrium at its start, or a run that fails, is a reason rather than an error.
fn predict(
    req: &PlanRequest,
    sim: &PlanSimulateJson,
    k: usize,
    budget: &super::Budget,
    keep_going: &(dyn Fn() -> bool + Sync),
) -> Result<PlanTrackingJson, ApiError> {
    let o = &req.observations[k];
    let d = simulated_s(req, sim, k);
    let source = serde_json::to_value(&o.source)
        .map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))?;
    let traj = json!({"type": "track", "source": source, "start_utc": o.start_utc,
        "duration_s": d, "step_s": req.step_s});
    // `simulated_s`: the seconds actually simulated (0 when the loop could not start).
    let unsimulated = |simulated_s: f64, why: String| PlanTrackingJson {
        simulated_s,
        summary: None,
        unsimulated_reason: Some(why),
    };
    let mut stream = match simulation_stream_within(&simulate_request(req, sim, traj, d)?, budget) {
        Ok(s) => s,
        // The fields were checked on the probe: what remains is the track's (its start not
        // observable, without an equilibrium, …).
        Err(e) => return Ok(unsimulated(0.0, format!("no closed loop: {e}"))),
    };
    let mut reached_s = 0.0;
    loop {
        match stream.next_sample(&mut || keep_going()) {
            SimNext::Sample(s) => reached_s = s.t_s,
            SimNext::Done => break,
            SimNext::Failed(e) => return Ok(unsimulated(reached_s, e.to_string())),
            SimNext::Stopped => {
                return Err(SolverError::Stopped {
                    reason: "the plan took longer than allowed".into(),
                }
                .into());
            }
        }
    }
    Ok(PlanTrackingJson {
        simulated_s: d,
        summary: stream.summary().tracking,
        unsimulated_reason: None,
    })
}

/// An observation whose predicted feed error is over its budget gets a `tracking_budget`
/// warning (at the update of its largest error is not known: at its start) and is not ok.
fn with_budget_warning(mut it: PlanItem) -> PlanItem {
    if let Some(t) = it.tracking.as_ref().and_then(|t| t.summary.as_ref())
        && t.verdict == BudgetVerdict::OverBudget
    {
        it.warnings.push(PlanWarning {
            kind: WarningKindJson::TrackingBudget,
            t_s: 0.0,
            utc: it.start_utc.clone(),
            cable: None,
            message: format!(
                "the closed loop's feed error reaches {:.1} mm (RMS {:.1} mm), over its {:.0} mm \
                 budget",
                t.feed_error_mm.max, t.feed_error_mm.rms, t.budget_mm
            ),
        });
        it.ok = false;
    }
    it
}
