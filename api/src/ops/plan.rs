//! `POST /plan`: an observation schedule, solved and reported.

use feedtrack_solver::ops::plan::{self, Observation, PlanOptions, SlewLimits};
use feedtrack_solver::ops::trajectory::Trajectory;
use feedtrack_solver::{FieldPath, SolverError, System, fixtures::presets};

use crate::error::ApiError;
use crate::wire::trajectory::{NO_SKY, track};
use crate::wire::{
    Detail, ObservationJson, PlanAnswer, PlanCable, PlanItem, PlanRequest, PlanWarning, SampleJson,
};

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
    let items = plan::plan_until(&sys, &obs, &options(req), keep_going)?;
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
