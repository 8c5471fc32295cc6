//! `POST /simulate`: the cabin on its cables in motion (the solver's lumped-mass model), sample
//! by sample, as a stream; and what `POST /modes` shares with it (the elastic-cable check, the
//! segment counts and their bound, the approximations).
//!
//! Every bound is checked before the run's first step: the samples (the request's budget), the
//! least number of integration steps (`duration_s / min(max_step_s, output_step_s)`), the
//! segments (counted from the starting equilibrium, grown by what the winches pay out), the
//! work (segments × least steps) and the answer's size.

use feedtrack_solver::dynamics::build::{Segments, segment_count};
use feedtrack_solver::dynamics::closed_loop::{
    CONTROL_ASSUMPTIONS, ClosedLoopRun, ClosedLoopSpec, ControlMode, ControlSpec, Gains,
    LoopSample, Measurement,
};
use feedtrack_solver::dynamics::integrate::Tolerance;
use feedtrack_solver::dynamics::quasi::{QUASI_STATIC_APPROXIMATIONS, QUASI_STATIC_INTEGRATOR};
use feedtrack_solver::dynamics::servo::{SERVO_ASSUMPTIONS, Servo};
use feedtrack_solver::dynamics::simulate::{
    APPROXIMATIONS, DURATION_MAX_S, LoadSeries, PlantModel, SAMPLES_MAX, STEPS_MAX, SimSample,
    SimulationRun, SimulationSpec, WinchSchedule, start_solution,
};
use feedtrack_solver::dynamics::wind::{WIND_ASSUMPTIONS, Wind};
use feedtrack_solver::{FieldPath, Solution, SolverError, System};
use nalgebra::Vector3;

use super::{Budget, resolve};
use crate::error::{ApiError, ErrorCode, finite};
use crate::wire::simulate::{
    BudgetVerdict, CableModel, ControlModeJson, ErrorStatsJson, LoopSampleJson, LoopWinchJson,
    SimCableJson, SimSampleJson, SimulateRequest, SimulationHeaderJson, SimulationModelJson,
    SimulationSummaryJson, TiltStatsJson, ToleranceJson, TrackingSummaryJson,
};
use crate::wire::{OrientationJson, PoseJson};

mod spec;
use spec::{closed_loop_of, spec_of};

/// Most segments of all cables together in one dynamic model (modes or simulation): twice the
/// fast-like preset's six cables at 200 segments each.
pub const MAX_MODEL_SEGMENTS: usize = 2_400;
/// The default work budget of one simulation: segments × least integration steps (about 15 s
/// of CPU; the fast-like preset at the default segments is 228 segments, 72 000 steps per hour
/// simulated).
pub const MAX_SEGMENT_STEPS: usize = 50_000_000;
/// Largest answer of one simulation, estimated before the run, bytes.
pub const MAX_SIMULATION_BYTES: usize = 256 * 1024 * 1024;
/// What one cable of the quasi-static model costs in the work budget, in segments of the dynamic
/// model (a step evaluates its catenary at 8 stages; a lumped step's Newton iterations cost
/// about as much per segment).
pub const QUASI_STATIC_SEGMENTS: usize = 8;
/// Longest simulated time between two checks that the reader is still there, s: a longer
/// `output_step_s` is run in pieces of at most this (the samples in between are not written).
pub const MAX_CHECK_INTERVAL_S: f64 = 1.0;
/// Most controller updates of one closed-loop run (`duration_s × control.rate_hz`: an hour at
/// 10 Hz; each solves the inverse problem and the cabin's quasi-static modes).
pub const MAX_CONTROL_UPDATES: usize = 36_000;
/// Latest instant of a winch or load series, s.
pub const MAX_SERIES_T_S: f64 = 1e6;
/// The integrator, as the answers name it.
pub const INTEGRATOR: &str =
    "generalised-α (Chung–Hulbert) with Newton, step control on the cabin's local error";
/// What the dynamic modes add to the model's approximations.
pub const LINEARISED: &str = "modes of the lumped-mass model linearised about its own static \
                              equilibrium (which lies within about a millimetre of the catenary \
                              model's); undamped";

/// The approximations of the dynamic modes.
pub fn dynamic_modes_approximations() -> Vec<String> {
    APPROXIMATIONS
        .iter()
        .map(|s| s.to_string())
        .chain(std::iter::once(LINEARISED.to_string()))
        .collect()
}

/// The dynamic model needs every cable elastic: a preset's inelastic cable is the request's
/// `cable_model` to blame, a full system's its `system.cables[i].ea_n`.
pub(crate) fn check_elastic(system: &System, from_preset: bool) -> Result<(), ApiError> {
    let Some(i) = system.cables.iter().position(|c| c.params.ea_n.is_none()) else {
        return Ok(());
    };
    let message = format!(
        "the dynamic cable model (cable_model \"dynamic\", the default) needs elastic cables: \
         cable {} has no ea_n{}",
        i + 1,
        if from_preset {
            format!(
                " in preset {}; ask for cable_model \"quasi_static\"",
                system.name
            )
        } else {
            "; give each cable's ea_n, or ask for cable_model \"quasi_static\"".into()
        }
    );
    let field = if from_preset {
        FieldPath::new("cable_model")
    } else {
        FieldPath::new("system").key("cables").at(i).key("ea_n")
    };
    Err(SolverError::invalid(field, message).into())
}

/// Each cable's segment count for `rule` at the catenary equilibrium `solution` (as the solver
/// counts them when it builds the model).
pub(crate) fn segment_counts(system: &System, solution: &Solution, rule: Segments) -> Vec<usize> {
    system
        .cables
        .iter()
        .zip(&solution.cables)
        .map(|(spec, c)| {
            let mu = spec.params.weight_n_per_m / system.gravity_m_s2;
            segment_count(
                rule,
                c.cable.unstretched_length_m,
                c.cable.tension_min_n(),
                mu,
            )
        })
        .collect()
}

/// `counts` within [`MAX_MODEL_SEGMENTS`] (a refusal names `segments`).
pub(crate) fn check_model_size(counts: &[usize]) -> Result<(), ApiError> {
    let total: usize = counts.iter().sum();
    if total > MAX_MODEL_SEGMENTS {
        return Err(SolverError::invalid(
            "segments",
            format!(
                "the dynamic model would have {total} segments over {} cables; at most \
                 {MAX_MODEL_SEGMENTS} in all (ask for fewer per cable)",
                counts.len()
            ),
        )
        .into());
    }
    Ok(())
}

/// The samples of `duration_s` every `output_step_s` (as the solver counts them), as a float
/// (no overflow).
fn sample_count(duration_s: f64, output_step_s: f64) -> f64 {
    (duration_s / output_step_s * (1.0 + 1e-12)).floor() + 1.0
}

/// The least number of integration steps of a run (every step is at most `max_step_s` and
/// ends at each output instant).
fn least_steps(spec: &SimulationSpec) -> f64 {
    (spec.duration_s
        / spec
            .max_step_s
            .min(spec.output_step_s)
            .min(MAX_CHECK_INTERVAL_S))
    .ceil()
}

/// The longest step a closed loop can take: its winch commands end a step every
/// `min(1/rate_hz, 0.05 s)`.
fn least_step_of_loop(spec: &SimulationSpec, rate_hz: f64) -> f64 {
    (1.0 / rate_hz)
        .min(feedtrack_solver::dynamics::closed_loop::KNOT_MAX_S)
        .min(spec.max_step_s)
}

/// The budget checks that need no solve: samples and steps.
fn check_counts(spec: &SimulationSpec, budget: &Budget) -> Result<(), ApiError> {
    let (d, o) = (spec.duration_s, spec.output_step_s);
    if !(d > 0.0 && d <= DURATION_MAX_S && o > 0.0 && o.is_finite()) {
        // The solver's refusal names the field.
        return Ok(());
    }
    let n = sample_count(d, o);
    let limit = budget.max_samples.min(SAMPLES_MAX);
    if n > limit as f64 {
        return Err(ApiError::TooManySamples {
            requested: n.min(usize::MAX as f64) as usize,
            limit,
            field: "output_step_s".into(),
        });
    }
    let steps = least_steps(spec);
    if steps > STEPS_MAX as f64 {
        let field = if spec.max_step_s <= o {
            "step.max_step_s"
        } else {
            "output_step_s"
        };
        return Err(ApiError::Other {
            code: ErrorCode::TooManySamples,
            field: Some(field.into()),
            message: format!(
                "the run needs at least {steps} integration steps (duration_s / min(max_step_s, \
                 output_step_s)); one run takes at most {STEPS_MAX}"
            ),
        });
    }
    Ok(())
}

/// Per cable, the most segments the run may reach: the start's, grown in proportion to the
/// longest length the winches command (the solver splits a segment paid out past 1.5 nominal).
fn segment_bound(counts: &[usize], start: &Solution, spec: &SimulationSpec) -> Vec<usize> {
    counts
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            let l0 = start.cables[i].cable.unstretched_length_m;
            let longest = spec
                .winches
                .iter()
                .flat_map(|w| w.lengths_m.iter().map(move |r| r[i]))
                .fold(l0, f64::max);
            let grown = (n as f64 * longest / l0).ceil() + 1.0;
            if grown.is_finite() && grown < 1e9 {
                (grown as usize).max(n)
            } else {
                usize::MAX / 1024
            }
        })
        .collect()
}

/// The answer's size estimate: the numbers of a sample, with its curves.
fn answer_bytes(samples: f64, cables: usize, points: usize, curves: bool) -> f64 {
    let per = 450.0 + 120.0 * cables as f64 + if curves { 60.0 * points as f64 } else { 0.0 };
    samples * per
}

/// The budget checks at the starting equilibrium: segments, work, answer size.
fn check_work(
    spec: &SimulationSpec,
    counts: &[usize],
    bound: &[usize],
    budget: &Budget,
) -> Result<(), ApiError> {
    check_model_size(counts)?;
    let most: usize = bound.iter().fold(0usize, |a, b| a.saturating_add(*b));
    if most > MAX_MODEL_SEGMENTS {
        return Err(SolverError::invalid(
            FieldPath::new("winches").key("unstretched_lengths_m"),
            format!(
                "the winches pay out so much that the model could grow to {most} segments; at \
                 most {MAX_MODEL_SEGMENTS} in all"
            ),
        )
        .into());
    }
    let steps = least_steps(spec);
    let work = steps * most as f64;
    if work > budget.max_segment_steps as f64 {
        return Err(ApiError::Other {
            code: ErrorCode::TooManySamples,
            field: Some("duration_s".into()),
            message: format!(
                "the run would take at least {work:.3e} segment-steps ({most} segments × \
                 {steps} integration steps); the limit is {:.3e} per request (a shorter \
                 duration_s, fewer segments, or a longer step.max_step_s)",
                budget.max_segment_steps as f64
            ),
        });
    }
    let n = sample_count(spec.duration_s, spec.output_step_s);
    let points = most + 2 * counts.len();
    let bytes = answer_bytes(n, counts.len(), points, spec.curves);
    if bytes > MAX_SIMULATION_BYTES as f64 {
        let field = if spec.curves
            && answer_bytes(n, counts.len(), points, false) <= MAX_SIMULATION_BYTES as f64
        {
            "curves"
        } else {
            "output_step_s"
        };
        return Err(ApiError::Other {
            code: ErrorCode::TooManySamples,
            field: Some(field.into()),
            message: format!(
                "the answer would be about {:.0} MiB ({n} samples{}); at most {} MiB",
                bytes / 1048576.0,
                if spec.curves {
                    format!(" with up to {points} curve points each")
                } else {
                    String::new()
                },
                MAX_SIMULATION_BYTES >> 20
            ),
        });
    }
    Ok(())
}

/// What [`SimulationStream::next_sample`] gives.
#[derive(Debug)]
pub enum SimNext {
    /// The next sample.
    Sample(Box<SimSampleJson>),
    /// The run failed here (the samples before stand); nothing follows.
    Failed(ApiError),
    /// Every sample has been given.
    Done,
    /// The caller's `go_on` said stop.
    Stopped,
}

/// The run behind a stream: the winches' schedule, or the closed loop.
enum Runner {
    Open(Box<SimulationRun>),
    Closed(Box<ClosedLoopRun>),
}

impl Runner {
    fn sim(&self) -> &SimulationRun {
        match self {
            Runner::Open(r) => r,
            Runner::Closed(c) => c.simulation(),
        }
    }
    fn next(&mut self) -> Option<Result<(SimSample, Option<LoopSample>), SolverError>> {
        match self {
            Runner::Open(r) => r.next().map(|x| x.map(|s| (s, None))),
            Runner::Closed(c) => c.next().map(|x| x.map(|l| (l.sim.clone(), Some(l)))),
        }
    }
}

/// A simulation being run, sample by sample (for streaming).
pub struct SimulationStream {
    run: Runner,
    header: SimulationHeaderJson,
    /// Internal samples per output sample (> 1 for an output step over
    /// [`MAX_CHECK_INTERVAL_S`]).
    every: usize,
    output_step_s: f64,
    samples: usize,
    emitted: usize,
    internal: usize,
    ended: bool,
    failed: bool,
    start_m: Vector3<f64>,
    tension_range_n: Vec<[f64; 2]>,
    max_displacement_m: f64,
    /// Per cable its limits, and (first time, worst value) above the maximum, below the
    /// minimum (any segment) and slack (a segment at 0 N).
    limits: Vec<Option<(f64, f64)>>,
    above: Vec<Option<(f64, f64)>>,
    below: Vec<Option<(f64, f64)>>,
    slack: Vec<Option<(f64, f64)>>,
}

/// Keeps the first time and the worst value (`worse(new, old)`) of an event.
fn note(slot: &mut Option<(f64, f64)>, t: f64, v: f64, worse: fn(f64, f64) -> bool) {
    match slot {
        None => *slot = Some((t, v)),
        Some((_, w)) if worse(v, *w) => *w = v,
        _ => {}
    }
}

impl SimulationStream {
    /// The header (model, start, assumptions).
    pub fn header(&self) -> &SimulationHeaderJson {
        &self.header
    }

    /// Number of samples of the whole run.
    pub fn len(&self) -> usize {
        self.samples
    }

    /// True when it has none (never: the first is at 0).
    pub fn is_empty(&self) -> bool {
        self.samples == 0
    }

    /// Number of cables.
    pub fn cables(&self) -> usize {
        self.tension_range_n.len()
    }

    /// The next sample; `go_on` is asked before every piece of integration (at most
    /// [`MAX_CHECK_INTERVAL_S`] of simulated time), and [`SimNext::Stopped`] given when it says
    /// no.
    pub fn next_sample(&mut self, go_on: &mut dyn FnMut() -> bool) -> SimNext {
        if self.ended || self.emitted >= self.samples {
            return SimNext::Done;
        }
        loop {
            if !go_on() {
                return SimNext::Stopped;
            }
            let (s, control) = match self.run.next() {
                Some(Ok(s)) => s,
                Some(Err(e)) => return self.fail(e.into()),
                None => {
                    return self.fail(ApiError::new(
                        ErrorCode::Internal,
                        "the simulation ended before its last sample",
                    ));
                }
            };
            let k = self.internal;
            self.internal += 1;
            if !k.is_multiple_of(self.every) {
                continue;
            }
            let t_s = self.emitted as f64 * self.output_step_s;
            let json = match finite(sample_json(&s, control.as_ref(), t_s)) {
                Ok(j) => j,
                Err(e) => return self.fail(e),
            };
            self.count(&s, t_s);
            self.emitted += 1;
            return SimNext::Sample(Box::new(json));
        }
    }

    fn fail(&mut self, e: ApiError) -> SimNext {
        self.ended = true;
        self.failed = true;
        let t = self.emitted.saturating_sub(1) as f64 * self.output_step_s;
        let message = format!(
            "the simulation stopped after the sample at t = {t} s ({} of {} samples): {e}",
            self.emitted, self.samples
        );
        SimNext::Failed(match e {
            ApiError::Solver(s) => ApiError::Other {
                code: ErrorCode::of_solver(&s),
                message,
                field: None,
            },
            other => ApiError::Other {
                code: other.code(),
                message,
                field: other.field(),
            },
        })
    }

    fn count(&mut self, s: &SimSample, t: f64) {
        for (i, c) in s.cables.iter().enumerate() {
            let hi = c.tension_body_n.max(c.tension_anchor_n);
            let lo = c.min_segment_tension_n;
            if lo <= 0.0 {
                note(&mut self.slack[i], t, lo, |a, b| a < b);
            }
            if let Some(Some((min, max))) = self.limits.get(i) {
                if hi > *max {
                    note(&mut self.above[i], t, hi, |a, b| a > b);
                }
                if lo < *min {
                    note(&mut self.below[i], t, lo, |a, b| a < b);
                }
            }
        }
        for (r, c) in self.tension_range_n.iter_mut().zip(&s.cables) {
            let (lo, hi) = (
                c.tension_body_n.min(c.tension_anchor_n),
                c.tension_body_n.max(c.tension_anchor_n),
            );
            r[0] = r[0].min(lo);
            r[1] = r[1].max(hi);
        }
        self.max_displacement_m = self
            .max_displacement_m
            .max((s.pose.position_m - self.start_m).norm());
    }

    /// The totals over the samples given so far.
    pub fn summary(&self) -> SimulationSummaryJson {
        let st = self.run.sim().stats();
        let tracking = match &self.run {
            Runner::Closed(c) => Some(tracking_json(c)),
            Runner::Open(_) => None,
        };
        let mut warnings = self.warnings();
        if let Some(t) = &tracking
            && t.verdict == BudgetVerdict::OverBudget
        {
            warnings.push(format!(
                "the feed left its {:.0} mm budget: up to {:.1} mm",
                t.budget_mm, t.feed_error_mm.max
            ));
        }
        SimulationSummaryJson {
            sample_count: self.emitted,
            completed: !self.failed && self.emitted == self.samples,
            steps: st.steps,
            rejected_steps: st.rejected,
            newton_iterations: st.newton_iterations,
            min_step_s: st.min_step_s,
            max_step_s: st.max_step_s,
            max_error: st.max_error,
            tension_range_n: self
                .tension_range_n
                .iter()
                .map(|r| if r[0].is_finite() { *r } else { [0.0, 0.0] })
                .collect(),
            max_displacement_m: self.max_displacement_m,
            warnings,
            tracking,
        }
    }

    fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        for i in 0..self.limits.len() {
            let kn = |v: f64| v / 1000.0;
            if let (Some((t, v)), Some((_, max))) = (self.above[i], self.limits[i]) {
                out.push(format!(
                    "cable {}: tension above its {:.0} kN limit from t = {t} s (up to {:.1} kN)",
                    i + 1,
                    kn(max),
                    kn(v)
                ));
            }
            if let (Some((t, v)), Some((min, _))) = (self.below[i], self.limits[i])
                && v > 0.0
            {
                out.push(format!(
                    "cable {}: a segment below its {:.0} kN minimum from t = {t} s (down to \
                     {:.1} kN)",
                    i + 1,
                    kn(min),
                    kn(v)
                ));
            }
            if let Some((t, _)) = self.slack[i] {
                out.push(format!(
                    "cable {}: slack (a segment without tension) from t = {t} s",
                    i + 1
                ));
            }
        }
        out
    }
}

impl Iterator for SimulationStream {
    type Item = Result<SimSampleJson, ApiError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self.next_sample(&mut || true) {
            SimNext::Sample(s) => Some(Ok(*s)),
            SimNext::Failed(e) => Some(Err(e)),
            SimNext::Done | SimNext::Stopped => None,
        }
    }
}

/// The closed loop's totals as the answer gives them.
fn tracking_json(c: &ClosedLoopRun) -> TrackingSummaryJson {
    let t = c.summary();
    let deg = |r: f64| r.to_degrees();
    TrackingSummaryJson {
        mode: match c.spec().control.mode {
            ControlMode::Feedforward => ControlModeJson::Feedforward,
            ControlMode::Feedback => ControlModeJson::Feedback,
        },
        updates: t.ticks,
        feed_error_mm: ErrorStatsJson {
            rms: t.feed_error_rms_m * 1e3,
            max: t.feed_error_max_m * 1e3,
            p95: t.feed_error_p95_m * 1e3,
        },
        tilt_error_deg: TiltStatsJson {
            rms: deg(t.tilt_error_rms_rad),
            max: deg(t.tilt_error_max_rad),
        },
        winch_peak_speed_m_s: t.winch_peak_speed_m_s,
        winch_peak_acceleration_m_s2: t.winch_peak_acceleration_m_s2,
        at_speed_limit_s: t.at_speed_limit_s,
        at_acceleration_limit_s: t.at_acceleration_limit_s,
        held_updates: t.held,
        clamped_updates: t.clamped,
        budget_mm: t.budget_m * 1e3,
        verdict: if t.within_budget {
            BudgetVerdict::WithinBudget
        } else {
            BudgetVerdict::OverBudget
        },
    }
}

fn sample_json(s: &SimSample, control: Option<&LoopSample>, t_s: f64) -> SimSampleJson {
    let q = s.pose.orientation;
    let a3 = |v: &Vector3<f64>| [v.x, v.y, v.z];
    SimSampleJson {
        t_s,
        pose: PoseJson {
            position_m: a3(&s.pose.position_m),
            orientation: Some(OrientationJson {
                quaternion_wxyz: Some([q.w, q.i, q.j, q.k]),
                ..Default::default()
            }),
        },
        velocity_m_s: a3(&s.velocity_m_s),
        angular_velocity_rad_s: a3(&s.angular_velocity_rad_s),
        cables: s
            .cables
            .iter()
            .enumerate()
            .map(|(i, c)| SimCableJson {
                cable: i + 1,
                unstretched_length_m: c.unstretched_length_m,
                tension_body_n: c.tension_body_n,
                tension_anchor_n: c.tension_anchor_n,
                points_m: c.points_m.as_ref().map(|p| p.iter().map(a3).collect()),
            })
            .collect(),
        commanded: s.commanded.as_ref().map(PoseJson::from_pose),
        control: control.map(|l| LoopSampleJson {
            commanded_pose: PoseJson::from_pose(&l.commanded_pose),
            feed_error_mm: l.feed_error_m * 1e3,
            tilt_error_deg: l.tilt_error_rad.to_degrees(),
            winches: (0..l.winch_lengths_m.len())
                .map(|i| LoopWinchJson {
                    cable: i + 1,
                    commanded_length_m: l.commanded_lengths_m[i],
                    length_m: l.winch_lengths_m[i],
                    speed_m_s: l.winch_speeds_m_s[i],
                    correction_m: l.corrections_m[i],
                })
                .collect(),
        }),
    }
}

/// Starts `POST /simulate` within the default budget.
pub fn simulation_stream(req: &SimulateRequest) -> Result<SimulationStream, ApiError> {
    simulation_stream_within(req, &Budget::default())
}

/// Starts `POST /simulate` within `budget`: checks every field and bound, finds the starting
/// equilibrium and builds the model (milliseconds); the run itself goes as the stream is read.
pub fn simulation_stream_within(
    req: &SimulateRequest,
    budget: &Budget,
) -> Result<SimulationStream, ApiError> {
    let sys = resolve(&req.preset, &req.system)?;
    let mut spec = spec_of(req)?;
    check_counts(&spec, budget)?;
    // Its errors name the request's fields (duration_s, winches.…, loads.…, damping.…).
    spec.validate(&sys)?;
    let quasi = spec.model == PlantModel::QuasiStatic;
    if !quasi {
        check_elastic(&sys, req.preset.is_some())?;
    }
    let closed = closed_loop_of(req, &sys, &spec)?;
    let start = match &closed {
        Some(c) => {
            let mut inv =
                feedtrack_solver::InverseSolver::new(sys.clone()).map_err(|e| e.under("system"))?;
            let (pose, _, sky) = c.trajectory.at_sky(0.0);
            let (sol, _) = feedtrack_solver::ops::trajectory::solve_at(
                &mut inv,
                &c.trajectory,
                &pose,
                &feedtrack_solver::Motion::default(),
                sky,
            );
            sol.map_err(|e| e.under("trajectory"))?
        }
        None => {
            // The home pose is the system's (from its anchors), not a field sent: beyond
            // floating range it is the magnitudes' fault, not an invalid pose.
            let home = sys.default_pose();
            if spec.initial_pose.is_none()
                && !(home.position_m.iter().all(|x| x.is_finite())
                    && home.orientation.coords.iter().all(|x| x.is_finite()))
            {
                return Err(ApiError::Other {
                    code: ErrorCode::NotFinite,
                    field: Some("system".into()),
                    message: "the system's home pose (from its anchors) is not a finite number: \
                              the anchors are beyond what the solver can represent (check their \
                              magnitudes, or give initial_pose)"
                        .into(),
                });
            }
            start_solution(&sys, &spec)?
        }
    };
    // The quasi-static model's cables are priced as QUASI_STATIC_SEGMENTS segments each.
    let counts = if quasi {
        vec![QUASI_STATIC_SEGMENTS; sys.cables.len()]
    } else {
        segment_counts(&sys, &start, spec.segments)
    };
    // A closed loop's winches follow its trajectory: priced as if every cable could double.
    let bound = match &closed {
        _ if quasi => counts.clone(),
        Some(_) => counts.iter().map(|n| 2 * n + 1).collect(),
        None => segment_bound(&counts, &start, &spec),
    };
    let mut priced = spec.clone();
    if let Some(c) = &closed {
        // The knots of the winch commands end steps too.
        priced.max_step_s = priced
            .max_step_s
            .min(least_step_of_loop(&spec, c.control.rate_hz));
    }
    check_work(&priced, &counts, &bound, budget)?;
    // The work is metered too: the step control may need more steps than the least count
    // priced above (tight tolerances, fast loads); past the budget's steps the run stops with
    // an error at the end of its stream.
    let most = bound
        .iter()
        .fold(0usize, |a, b| a.saturating_add(*b))
        .max(1);
    spec.max_steps = ((budget.max_segment_steps as f64 / most as f64).floor() as usize)
        .clamp(1, feedtrack_solver::dynamics::simulate::STEPS_MAX);
    // An output step longer than the check interval is run in pieces.
    let output_step_s = spec.output_step_s;
    let samples = spec.sample_count();
    let every = (output_step_s / MAX_CHECK_INTERVAL_S).ceil().max(1.0) as usize;
    spec.output_step_s = output_step_s / every as f64;
    let plant: &[&str] = if quasi {
        &QUASI_STATIC_APPROXIMATIONS
    } else {
        &APPROXIMATIONS
    };
    let mut approximations: Vec<String> = plant.iter().map(|s| s.to_string()).collect();
    let run = match closed {
        Some(mut c) => {
            c.sim = spec;
            approximations.extend(
                CONTROL_ASSUMPTIONS
                    .iter()
                    .chain(&SERVO_ASSUMPTIONS)
                    .chain(if c.wind.is_some() {
                        &WIND_ASSUMPTIONS[..]
                    } else {
                        &[]
                    })
                    .map(|s| s.to_string()),
            );
            Runner::Closed(Box::new(ClosedLoopRun::new(&sys, c)?))
        }
        None => Runner::Open(Box::new(SimulationRun::from_start(&sys, spec, &start)?)),
    };
    let sim = run.sim();
    let spec = sim.spec();
    let header = SimulationHeaderJson {
        model: SimulationModelJson {
            cable_model: req.cable_model,
            segments: sim.segments.clone(),
            dof: sim.dof(),
            integrator: if quasi {
                QUASI_STATIC_INTEGRATOR
            } else {
                INTEGRATOR
            }
            .into(),
            rho_inf: spec.rho_inf,
            structural_damping_ratio: spec.damping_ratio,
            max_step_s: spec.max_step_s,
            tolerance: ToleranceJson {
                position_m: spec.tolerance.position_m,
                rotation_rad: spec.tolerance.rotation_rad,
            },
            approximations,
        },
        start: PoseJson::from_pose(&sim.start),
        assumptions: sys.assumptions.clone(),
    };
    let header = finite(header)?;
    let start_m = run.sim().start.position_m;
    Ok(SimulationStream {
        run,
        header,
        every,
        output_step_s,
        samples,
        emitted: 0,
        internal: 0,
        ended: false,
        failed: false,
        start_m,
        tension_range_n: vec![[f64::INFINITY, 0.0]; sys.cables.len()],
        max_displacement_m: 0.0,
        limits: sys.cables.iter().map(|c| c.tension_limits_n).collect(),
        above: vec![None; sys.cables.len()],
        below: vec![None; sys.cables.len()],
        slack: vec![None; sys.cables.len()],
    })
}

/// `POST /simulate`, the whole JSON answer at once (as a JSON value); a run that fails mid-way
/// is its error.
pub fn simulate(req: &SimulateRequest) -> Result<serde_json::Value, ApiError> {
    let stream = simulation_stream(req)?;
    let mut bytes = Vec::new();
    let outcome = crate::encode::simulate::write_simulation(
        stream,
        crate::encode::TrajectoryFormat::Json,
        usize::MAX,
        &mut |b| {
            bytes.extend_from_slice(&b);
            true
        },
    );
    if let Some(e) = outcome.error {
        return Err(e);
    }
    serde_json::from_slice(&bytes).map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))
}
