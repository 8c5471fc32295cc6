//! Stored schedules and the live run's `now` mode, and telemetry: measured cable lengths
//! solved for the pose they hold, beside the pose commanded at that instant.

use feedtrack_solver::astro::Utc;
use feedtrack_solver::ops::schedule::{self, Activity, ScheduleItem, ScheduleRun};
use feedtrack_solver::ops::trajectory::Trajectory;
use feedtrack_solver::{ForwardSolver, Pose, SolverError, fixtures::presets};

use super::Budget;
use super::live::frame_json;
use crate::error::{ApiError, ErrorCode, finite};
use crate::wire::vec::a3;
use crate::wire::{
    FrameJson, FrameScheduleJson, ItemActivityJson, LiveModeJson, MeasuredJson, PlanAnswer,
    PlanRequest, ScenarioJson, ScheduleRequest, SourceJson, SystemJson, TelemetryRequest,
    TimelineItemJson, TimelineJson, TrajectoryJson,
};

/// Most observations of a stored schedule (its timeline is sent to every viewer).
pub const MAX_OBSERVATIONS: usize = 250;

/// A schedule checked for storing: its plan report and its span.
#[derive(Debug, Clone)]
pub struct CheckedSchedule {
    /// The plan's report (as `POST /plan` answers it).
    pub report: PlanAnswer,
    /// Start of the first item.
    pub start_utc: String,
    /// End of the last item.
    pub end_utc: String,
}

fn invalid(field: &str, message: impl Into<String>) -> ApiError {
    ApiError::Other {
        code: ErrorCode::InvalidInput,
        message: message.into(),
        field: Some(field.into()),
    }
}

/// Field paths of a plan's errors, as they sit in a schedule request (`plan.…`).
fn in_plan(e: ApiError) -> ApiError {
    match e {
        ApiError::Solver(s) => ApiError::Solver(s.under("plan")),
        ApiError::Shape { field, message } => ApiError::Shape {
            field: field.map(|f| format!("plan.{f}")),
            message,
        },
        ApiError::TooManySamples {
            requested,
            limit,
            field,
        } => ApiError::TooManySamples {
            requested,
            limit,
            field: format!("plan.{field}"),
        },
        ApiError::Other {
            code,
            message,
            field,
        } => ApiError::Other {
            code,
            message,
            field: field.map(|f| format!("plan.{f}")),
        },
        other => other,
    }
}

/// Validates a schedule and solves its plan (a plan with errors is refused; one with warnings
/// is accepted with them in the report).
pub fn check_schedule(
    req: &ScheduleRequest,
    budget: &Budget,
    keep_going: &(dyn Fn() -> bool + Sync),
) -> Result<CheckedSchedule, ApiError> {
    if let Some(why) = crate::wire::trajectory::display_name_problem(&req.name) {
        return Err(invalid("name", format!("the name {why}")));
    }
    if req.plan.observations.len() > MAX_OBSERVATIONS {
        return Err(invalid(
            "plan.observations",
            format!(
                "a stored schedule has at most {MAX_OBSERVATIONS} observations (its timeline goes \
                 to every viewer), got {}",
                req.plan.observations.len()
            ),
        ));
    }
    if req.plan.include_samples {
        return Err(invalid(
            "plan.include_samples",
            "a stored schedule keeps its report without samples; leave include_samples out",
        ));
    }
    let mut prev_end: Option<Utc> = None;
    for (k, o) in req.plan.observations.iter().enumerate() {
        let field = format!("plan.observations[{k}]");
        if !(o.duration_s.is_finite() && o.duration_s > 0.0) {
            return Err(invalid(
                &format!("{field}.duration_s"),
                "a stored observation lasts more than 0 s",
            ));
        }
        // Dates that do not parse are refused by the plan below, with the same field.
        let Ok(start) = Utc::parse(&o.start_utc, "start_utc") else {
            continue;
        };
        let end = start.plus_seconds(o.duration_s);
        if !end.in_sofa_range() {
            return Err(invalid(
                &format!("{field}.duration_s"),
                format!(
                    "it would end at {}, outside the dates the sky models cover",
                    end.to_iso()
                ),
            ));
        }
        if let Some(p) = prev_end
            && start.seconds_since(&p) < 0.0
        {
            return Err(invalid(
                &format!("{field}.start_utc"),
                format!(
                    "starts at {} before observation {} ends ({}): a stored schedule's \
                     observations are in time order without overlap",
                    start.to_iso(),
                    k - 1,
                    p.to_iso()
                ),
            ));
        }
        prev_end = Some(end);
    }
    let report = super::plan_until(&req.plan, budget, keep_going).map_err(in_plan)?;
    let (mut start, mut end): (Option<Utc>, Option<Utc>) = (None, None);
    for it in &report.items {
        let s = Utc::parse(&it.start_utc, "start_utc")?;
        let e = s.plus_seconds(it.duration_s);
        if start.is_none_or(|a| s.seconds_since(&a) < 0.0) {
            start = Some(s);
        }
        if end.is_none_or(|b| e.seconds_since(&b) > 0.0) {
            end = Some(e);
        }
    }
    let (Some(start), Some(end)) = (start, end) else {
        return Err(invalid("plan.observations", "the plan has no items"));
    };
    Ok(CheckedSchedule {
        report,
        start_utc: start.to_iso(),
        end_utc: end.to_iso(),
    })
}

fn activity(a: Activity) -> ItemActivityJson {
    match a {
        Activity::Track => ItemActivityJson::Track,
        Activity::Slew => ItemActivityJson::Slew,
        Activity::Idle => ItemActivityJson::Idle,
    }
}

/// The live run in `now` mode: a stored schedule solved at wall-clock instants.
pub struct ScheduleLive {
    id: i64,
    /// The `scenario` message of this mode (with the timeline).
    pub scenario: ScenarioJson,
    run: ScheduleRun,
    start: Utc,
    seq: u64,
}

/// The items of a stored plan (its tracks and slews, not solved).
fn plan_items(
    plan: &PlanRequest,
) -> Result<(feedtrack_solver::System, Vec<ScheduleItem>), ApiError> {
    let sys = presets::preset(&plan.preset)?.system;
    let obs = super::plan::observations(plan, &sys)?;
    Ok((sys, schedule::items(&obs, &super::plan::options(plan))))
}

impl ScheduleLive {
    /// Runs stored schedule `id` (`name`, `plan`) as scenario `scenario_id`.
    pub fn new(
        id: i64,
        name: &str,
        plan: &PlanRequest,
        scenario_id: u64,
    ) -> Result<Self, ApiError> {
        let (sys, items) = plan_items(plan)?;
        let Some(first) = plan.observations.first() else {
            return Err(invalid("plan.observations", "the plan has no items"));
        };
        let start = items
            .first()
            .map(|i| i.start)
            .ok_or_else(|| invalid("plan.observations", "the plan has no items"))?;
        let end = items
            .iter()
            .map(ScheduleItem::end)
            .fold(start, |a, e| if e.seconds_since(&a) > 0.0 { e } else { a });
        let timeline = TimelineJson {
            id,
            name: name.to_string(),
            items: items
                .iter()
                .map(|i| TimelineItemJson {
                    kind: activity(i.activity),
                    source_name: i.source_name.clone(),
                    start_utc: i.start.to_iso(),
                    end_utc: i.end().to_iso(),
                    source: match &i.trajectory {
                        Trajectory::Track { source, .. } if i.activity == Activity::Track => {
                            Some(SourceJson {
                                ra_deg: source.ra_deg,
                                dec_deg: source.dec_deg,
                                // Named by `source_name` already (the message is bounded).
                                name: None,
                            })
                        }
                        _ => None,
                    },
                })
                .collect(),
        };
        let scenario = ScenarioJson {
            scenario_id,
            preset: sys.name.clone(),
            system: SystemJson::from_system(&sys),
            trajectory: TrajectoryJson::Track {
                source: SourceJson {
                    ra_deg: first.source.ra_deg,
                    dec_deg: first.source.dec_deg,
                    name: first.source.name.clone(),
                },
                start_utc: first.start_utc.clone(),
                duration_s: first.duration_s,
                step_s: plan.step_s,
                ut1_minus_utc_s: None,
                polar_motion_arcsec: None,
            },
            duration_s: end.seconds_since(&start),
            assumptions: sys.assumptions.clone(),
            mode: LiveModeJson::Now,
            source: None,
            notices: vec![],
            schedule: Some(timeline),
            // Attached where its message is built (`super::live::attach_scene`).
            scene: None,
        };
        Ok(Self {
            id,
            scenario,
            run: ScheduleRun::new(sys, items)?,
            start,
            seq: 0,
        })
    }

    /// The stored schedule's id.
    pub fn id(&self) -> i64 {
        self.id
    }

    /// The frame at wall-clock instant `utc` (`t_s`: seconds since the schedule's start).
    pub fn frame(&mut self, utc: Utc, wall_ms: f64) -> FrameJson {
        self.frame_posed(utc, wall_ms).0
    }

    /// [`ScheduleLive::frame`] with the pose it shows.
    pub fn frame_posed(&mut self, utc: Utc, wall_ms: f64) -> (FrameJson, Pose) {
        let (f, pos) = self.run.frame(&utc);
        self.seq += 1;
        let mut fj = frame_json(&f, self.seq, self.scenario.scenario_id, wall_ms, 1.0, false);
        fj.mode = LiveModeJson::Now;
        fj.t_s = utc.seconds_since(&self.start);
        fj.utc = Some(utc.to_iso());
        fj.schedule = Some(Box::new(FrameScheduleJson {
            id: self.id,
            item_index: pos.item_index,
            item_kind: activity(pos.activity),
            source_name: pos.source_name,
            next_item_utc: pos.next_item.map(|u| u.to_iso()),
        }));
        (fj, f.pose)
    }

    /// The pose commanded at `utc` (without solving).
    pub fn commanded(&self, utc: &Utc) -> Option<Pose> {
        schedule::commanded_pose(self.run.items(), utc)
    }

    /// The schedule's items without its solver: the commanded pose at any instant, for
    /// telemetry (shared, cheap to ask, never solves).
    pub fn commander(&self) -> Commander {
        Commander {
            items: self.run.items().to_vec(),
            start: self.start,
        }
    }

    /// Start of the first item.
    pub fn start(&self) -> Utc {
        self.start
    }

    /// End of the last item.
    pub fn end(&self) -> Utc {
        self.start.plus_seconds(self.scenario.duration_s)
    }
}

/// A schedule's commanded pose at any instant (its items, not solved).
#[derive(Debug, Clone)]
pub struct Commander {
    items: Vec<ScheduleItem>,
    start: Utc,
}

impl Commander {
    /// The pose commanded at `utc`.
    pub fn commanded(&self, utc: &Utc) -> Option<Pose> {
        schedule::commanded_pose(&self.items, utc)
    }

    /// Start of the first item.
    pub fn start(&self) -> Utc {
        self.start
    }
}

/// Most seconds a measurement's instant may be ahead of the receiver's clock.
pub const MAX_AHEAD_S: f64 = 5.0;

/// Longest cable length a measurement may give, m.
pub const MAX_LENGTH_M: f64 = 100_000.0;
/// Largest tension a measurement may give, N.
pub const MAX_TENSION_N: f64 = 1e9;

/// Telemetry of one system: each measurement's forward problem, warm from the previous one.
pub struct Telemetry {
    solver: ForwardSolver,
}

/// A measurement's values, checked.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Its instant.
    pub utc: Utc,
    /// The encoders' lengths, m.
    pub lengths_m: Vec<f64>,
    /// The load cells' tensions, N.
    pub tensions_n: Option<Vec<f64>>,
}

impl Telemetry {
    /// Telemetry of `preset`'s system.
    pub fn new(preset: &str) -> Result<Self, ApiError> {
        Ok(Self {
            solver: ForwardSolver::new(presets::preset(preset)?.system)?,
        })
    }

    /// Checks a measurement's fields (no solving); `now` is the receiver's clock.
    pub fn check(&self, req: &TelemetryRequest, now: Utc) -> Result<Measurement, ApiError> {
        let utc = Utc::parse(&req.utc, "utc")?;
        if !utc.in_sofa_range() {
            return Err(invalid("utc", format!("'{}' is out of range", req.utc)));
        }
        let ahead = utc.seconds_since(&now);
        if ahead > MAX_AHEAD_S {
            return Err(invalid(
                "utc",
                format!(
                    "'{}' is {ahead:.1} s ahead of this server's clock (at most {MAX_AHEAD_S} s: \
                     check the sender's clock)",
                    req.utc
                ),
            ));
        }
        let n = self.solver.system().cables.len();
        if req.unstretched_lengths_m.len() != n {
            return Err(invalid(
                "unstretched_lengths_m",
                format!(
                    "give {n} lengths (one per cable), got {}",
                    req.unstretched_lengths_m.len()
                ),
            ));
        }
        for (k, l) in req.unstretched_lengths_m.iter().enumerate() {
            if !(l.is_finite() && *l > 0.0 && *l <= MAX_LENGTH_M) {
                return Err(invalid(
                    &format!("unstretched_lengths_m[{k}]"),
                    format!("must be in (0, {MAX_LENGTH_M}] m, got {l}"),
                ));
            }
        }
        if let Some(t) = &req.tensions_n {
            if t.len() != n {
                return Err(invalid(
                    "tensions_n",
                    format!("give {n} tensions (one per cable), got {}", t.len()),
                ));
            }
            for (k, v) in t.iter().enumerate() {
                if !(v.is_finite() && (0.0..=MAX_TENSION_N).contains(v)) {
                    return Err(invalid(
                        &format!("tensions_n[{k}]"),
                        format!("must be in [0, {MAX_TENSION_N}] N, got {v}"),
                    ));
                }
            }
        }
        Ok(Measurement {
            utc,
            lengths_m: req.unstretched_lengths_m.clone(),
            tensions_n: req.tensions_n.clone(),
        })
    }

    /// Solves a checked measurement: the pose its lengths hold (warm from the previous
    /// measurement; from `commanded` if that fails), compared with `commanded`, at `now`.
    pub fn measure(
        &mut self,
        m: &Measurement,
        commanded: Option<&Pose>,
        now: Utc,
    ) -> Result<MeasuredJson, ApiError> {
        let sol = match self.solver.solve(&m.lengths_m, None) {
            Ok(s) => s,
            Err(_) => {
                self.solver.reset();
                self.solver.solve(&m.lengths_m, commanded).map_err(|e| {
                    self.solver.reset();
                    ApiError::Solver(match e {
                        SolverError::InvalidInput { reason, .. } => {
                            SolverError::invalid("unstretched_lengths_m", reason)
                        }
                        other => other,
                    })
                })?
            }
        };
        let (deviation_mm, tilt_deg) = match commanded {
            Some(c) => (
                (sol.pose.position_m - c.position_m).norm() * 1e3,
                sol.pose.orientation.angle_to(&c.orientation).to_degrees(),
            ),
            None => (0.0, 0.0),
        };
        let q = sol.pose.orientation;
        let residual = m.tensions_n.as_ref().map(|t| {
            sol.cables
                .iter()
                .map(|c| t[c.index] - c.cable.tension_anchor_n())
                .collect()
        });
        finite(MeasuredJson {
            utc: m.utc.to_iso(),
            position_m: a3(&sol.pose.position_m),
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
            deviation_mm,
            tilt_deviation_deg: tilt_deg,
            tension_residual_n: residual,
            age_s: now.seconds_since(&m.utc),
            feasible: Some(sol.feasible()),
            violations: sol
                .verdicts
                .violations
                .iter()
                .map(crate::wire::ViolationJson::from)
                .collect(),
            stability: Some((&sol.stability()).into()),
        })
    }
}
