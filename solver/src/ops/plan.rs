//! Observation plans: each observation's track, a slew to the next source between them, and a
//! feasibility report per item.
//!
//! A slew goes in a straight line from where the previous track ended to where the next one
//! starts, rest to rest, with a trapezoidal speed profile ([`trapezoid`]) within
//! [`SlewLimits`]; the orientation is interpolated by slerp with the same law. Each item is
//! solved sample by sample ([`TrajectoryRun`]) and summarised: time with the source beyond the
//! zenith limit, per cable the tension range and the largest winch speed, and the first time
//! each limit is broken ([`Warning`]).

use crate::astro::utc::Utc;
use crate::error::{FieldPath, Result, SolverError, positive};
use crate::mechanics::verdict::ViolationKind;
use crate::ops::trajectory::{Sample, TimedPose, Trajectory, TrajectoryRun};
use crate::system::{Pose, System};

/// Limits of the cabin's motion on a slew.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewLimits {
    /// Largest speed, m/s.
    pub max_speed_m_s: f64,
    /// Largest acceleration, m/s².
    pub max_acceleration_m_s2: f64,
}

impl SlewLimits {
    /// Duration of a rest-to-rest slew over `distance_m`, s.
    pub fn duration_s(&self, distance_m: f64) -> f64 {
        let (v, a) = (self.max_speed_m_s, self.max_acceleration_m_s2);
        if distance_m <= v * v / a {
            2.0 * (distance_m / a).sqrt()
        } else {
            distance_m / v + v / a
        }
    }

    /// The sampling step of a slew: fine enough to resolve the acceleration phases.
    pub fn step_s(&self, plan_step_s: f64) -> f64 {
        plan_step_s
            .min(0.25 * self.max_speed_m_s / self.max_acceleration_m_s2)
            .max(1e-3)
    }
}

/// Most samples one slew is cut into.
pub const MAX_SLEW_SAMPLES: usize = 20_000;

/// Number of sample intervals of a slew of `duration_s` (between 2 and [`MAX_SLEW_SAMPLES`]).
pub fn slew_intervals(duration_s: f64, step_s: f64) -> usize {
    let n = (duration_s / step_s).ceil();
    if n.is_finite() {
        (n as usize).clamp(2, MAX_SLEW_SAMPLES)
    } else {
        MAX_SLEW_SAMPLES
    }
}

/// One observation: a name and its track (a [`Trajectory::Track`]).
#[derive(Debug, Clone)]
pub struct Observation {
    /// Name for display.
    pub name: String,
    /// The track (its start is the observation's start).
    pub track: Trajectory,
    /// Duration, s.
    pub duration_s: f64,
}

/// Options of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanOptions {
    /// Sampling step of the tracks, s (slews: see [`SlewLimits::step_s`]).
    pub step_s: f64,
    /// Slew limits.
    pub slew: SlewLimits,
    /// Largest allowed winch speed `|dL0/dt|`, m/s.
    pub max_winch_speed_m_s: f64,
    /// Keep every solved sample in the items.
    pub keep_samples: bool,
}

/// What an item is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ItemKind {
    /// Tracking a source.
    Observation,
    /// Moving between two observations.
    Slew,
}

/// What a warning is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WarningKind {
    /// The source is beyond the zenith limit.
    NotObservable,
    /// A cable's tension is below its minimum.
    TensionMin,
    /// A cable's tension is above its maximum.
    TensionMax,
    /// A winch would have to run faster than allowed.
    WinchSpeed,
    /// No equilibrium with every cable in tension.
    Infeasible,
    /// The slew does not fit in the gap between the observations.
    NoTime,
    /// A cable or the cabin too close to the reflector or the ground.
    Clearance,
    /// The equilibrium is not stable.
    Unstable,
}

/// A limit broken in an item, at its first time.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    /// What.
    pub kind: WarningKind,
    /// First time, s from the item's start.
    pub t_s: f64,
    /// The same as UTC.
    pub utc: Utc,
    /// The cable to blame (0-based), if one.
    pub cable: Option<usize>,
    /// In words.
    pub message: String,
}

/// Per-cable summary of an item.
#[derive(Debug, Clone, PartialEq)]
pub struct CableSummary {
    /// Smallest tension along the cable (`H` where the sag dips between the ends), N; `None`
    /// when no sample of the item was solved (never a 0 that reads as a slack cable).
    pub tension_min_n: Option<f64>,
    /// Largest tension, N; `None` when nothing was solved.
    pub tension_max_n: Option<f64>,
    /// Its configured limits, N.
    pub tension_limits_n: Option<(f64, f64)>,
    /// Largest `|dL0/dt|`, m/s; `None` when no sample had a winch speed.
    pub max_length_rate_m_s: Option<f64>,
}

/// One observation or slew.
#[derive(Debug, Clone)]
pub struct PlanItem {
    /// Observation or slew.
    pub kind: ItemKind,
    /// Observation index; for a slew, the observation it leads to.
    pub index: usize,
    /// Name (a slew: "slew to …").
    pub name: String,
    /// Start.
    pub start: Utc,
    /// Duration, s.
    pub duration_s: f64,
    /// Samples computed.
    pub sample_count: usize,
    /// Samples with an equilibrium.
    pub solved_count: usize,
    /// Time with the source beyond the zenith limit, s: each interval between two samples
    /// counted whole when both are beyond, half when one is (so an item wholly beyond it
    /// reports its duration, and a crossing is placed within half a step).
    pub time_above_zenith_limit_s: f64,
    /// Per cable.
    pub cables: Vec<CableSummary>,
    /// Largest winch speed of any cable, m/s; `None` when no sample had one.
    pub max_winch_speed_m_s: Option<f64>,
    /// Limits broken, each at its first time.
    pub warnings: Vec<Warning>,
    /// The samples (with [`PlanOptions::keep_samples`]).
    pub samples: Vec<Sample>,
}

impl PlanItem {
    /// No warning.
    pub fn ok(&self) -> bool {
        self.warnings.is_empty()
    }
}

/// Distance covered at `t` by a rest-to-rest trapezoidal profile over `d` (speed ≤ `v`,
/// acceleration ≤ `a`).
pub fn trapezoid(t: f64, d: f64, v: f64, a: f64) -> f64 {
    if d <= v * v / a {
        let th = (d / a).sqrt();
        if t <= th {
            0.5 * a * t * t
        } else {
            d - 0.5 * a * (2.0 * th - t).max(0.0).powi(2)
        }
    } else {
        let ta = v / a;
        let tc = d / v - ta;
        if t <= ta {
            0.5 * a * t * t
        } else if t <= ta + tc {
            0.5 * a * ta * ta + v * (t - ta)
        } else {
            let tt = (2.0 * ta + tc - t).max(0.0);
            d - 0.5 * a * tt * tt
        }
    }
}

/// Checks the options (field names as in the wire request).
pub fn check_options(o: &PlanOptions) -> Result<()> {
    positive("step_s", o.step_s)?;
    let slew = |n: &'static str| FieldPath::new("slew").key(n);
    positive(slew("max_speed_m_s"), o.slew.max_speed_m_s)?;
    positive(slew("max_acceleration_m_s2"), o.slew.max_acceleration_m_s2)?;
    positive("max_winch_speed_m_s", o.max_winch_speed_m_s)?;
    Ok(())
}

/// The slew from `from` to `to` as timed poses (rest to rest), and its duration.
pub fn slew_poses(
    from: &Pose,
    to: &Pose,
    slew: &SlewLimits,
    plan_step_s: f64,
) -> (Vec<TimedPose>, f64) {
    let d = (to.position_m - from.position_m).norm();
    let dur = slew.duration_s(d);
    let n = slew_intervals(dur, slew.step_s(plan_step_s));
    let (v, a) = (slew.max_speed_m_s, slew.max_acceleration_m_s2);
    let poses = (0..=n)
        .map(|j| {
            let time = dur * j as f64 / n as f64;
            let frac = if d > 0.0 {
                trapezoid(time, d, v, a) / d
            } else {
                1.0
            };
            TimedPose {
                t_s: time,
                pose: Pose {
                    position_m: from.position_m + (to.position_m - from.position_m) * frac,
                    orientation: from.orientation.slerp(&to.orientation, frac),
                },
            }
        })
        .collect();
    (poses, dur)
}

/// Solves and summarises the plan. Observations must be tracks; errors name the options'
/// fields (`step_s`, `slew.max_speed_m_s`), `observations[k].…` and `system.…`.
pub fn plan(
    system: &System,
    observations: &[Observation],
    opts: &PlanOptions,
) -> Result<Vec<PlanItem>> {
    plan_until(system, observations, opts, &|| true)
}

/// Solves `run` while `keep_going()` says so (asked every 256 samples).
fn solve_run(run: TrajectoryRun, keep_going: &(dyn Fn() -> bool + Sync)) -> Result<Vec<Sample>> {
    let mut out = Vec::with_capacity(run.len().min(1 << 16));
    for s in run {
        if out.len() % 256 == 255 && !keep_going() {
            return Err(SolverError::Stopped {
                reason: "the plan took longer than allowed".into(),
            });
        }
        out.push(s);
    }
    Ok(out)
}

/// [`plan`], stopped with [`SolverError::Stopped`] as soon as `keep_going()` says no (a
/// time limit of the caller's). The tracks are solved first, on every core
/// ([`crate::parallel`]), then the slews between them (each starts where its track's last solved
/// sample is), so the answer is the one an in-order solve gives.
pub fn plan_until(
    system: &System,
    observations: &[Observation],
    opts: &PlanOptions,
    keep_going: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<PlanItem>> {
    check_options(opts)?;
    if observations.is_empty() {
        return Err(SolverError::invalid(
            "observations",
            "give at least one observation",
        ));
    }
    let mut starts = Vec::with_capacity(observations.len());
    for (k, o) in observations.iter().enumerate() {
        let at = || FieldPath::new("observations").at(k);
        let Trajectory::Track { start, .. } = &o.track else {
            return Err(SolverError::invalid(
                at(),
                "an observation is a track of a source",
            ));
        };
        o.track.validate().map_err(|e| e.under(at()))?;
        starts.push(*start);
    }
    // Each track solved and summarised at once (only its item and its end are kept).
    let tracks: Vec<Result<(PlanItem, Pose)>> = crate::parallel::map(observations.len(), |k| {
        let o = &observations[k];
        let samples = solve_run(
            TrajectoryRun::new(system.clone(), o.track.clone())?,
            keep_going,
        )?;
        // Where the track ends: its last solved sample's pose (its first pose if none solved).
        let end = samples
            .iter()
            .rev()
            .find(|s| s.result.is_ok())
            .map(|s| s.pose.clone())
            .unwrap_or_else(|| o.track.sample(0).1);
        let item = summarise(
            ItemKind::Observation,
            k,
            o.name.clone(),
            starts[k],
            o.duration_s,
            system,
            samples,
            opts,
        );
        Ok((item, end))
    });
    let tracks: Vec<(PlanItem, Pose)> = tracks.into_iter().collect::<Result<_>>()?;
    let ends: Vec<(Utc, &Pose)> = observations
        .iter()
        .zip(&tracks)
        .zip(&starts)
        .map(|((o, (_, end)), start)| (start.plus_seconds(o.duration_s), end))
        .collect();
    let slews: Vec<Result<PlanItem>> =
        crate::parallel::map(observations.len().saturating_sub(1), |j| {
            let k = j + 1;
            let o = &observations[k];
            let (end_utc, end_pose) = &ends[j];
            let (_, first_pose, _) = o.track.sample(0);
            let gap = starts[k].seconds_since(end_utc);
            let (poses, dur) = slew_poses(end_pose, &first_pose, &opts.slew, opts.step_s);
            let samples: Vec<Sample> =
                match TrajectoryRun::new(system.clone(), Trajectory::Samples { samples: poses }) {
                    Ok(run) => solve_run(run, keep_going)?,
                    Err(_) => vec![],
                };
            let mut item = summarise(
                ItemKind::Slew,
                k,
                format!("slew to {}", o.name),
                *end_utc,
                dur,
                system,
                samples,
                opts,
            );
            if dur > gap {
                let d = (first_pose.position_m - end_pose.position_m).norm();
                item.warnings.push(Warning {
                kind: WarningKind::NoTime,
                t_s: gap.max(0.0),
                utc: end_utc.plus_seconds(gap.max(0.0)),
                cable: None,
                message: format!(
                    "the slew of {d:.1} m needs {dur:.0} s within the limits; the gap is {gap:.0} s"
                ),
            });
            }
            Ok(item)
        });
    let mut slews = slews.into_iter();
    let mut items = Vec::with_capacity(observations.len() * 2);
    for (k, (item, _)) in tracks.into_iter().enumerate() {
        if k > 0
            && let Some(slew) = slews.next()
        {
            items.push(slew?);
        }
        items.push(item);
    }
    Ok(items)
}

/// Summarises the solved samples of one item.
#[allow(clippy::too_many_arguments)]
fn summarise(
    kind: ItemKind,
    index: usize,
    name: String,
    start: Utc,
    duration_s: f64,
    system: &System,
    samples: Vec<Sample>,
    opts: &PlanOptions,
) -> PlanItem {
    let max_winch = opts.max_winch_speed_m_s;
    let mut cables: Vec<CableSummary> = system
        .cables
        .iter()
        .map(|c| CableSummary {
            tension_min_n: None,
            tension_max_n: None,
            tension_limits_n: c.tension_limits_n,
            max_length_rate_m_s: None,
        })
        .collect();
    let mut warnings: Vec<Warning> = Vec::new();
    let mut warn = |kind: WarningKind, t: f64, cable: Option<usize>, message: String| {
        if !warnings.iter().any(|w| w.kind == kind && w.cable == cable) {
            warnings.push(Warning {
                kind,
                t_s: t,
                utc: start.plus_seconds(t),
                cable,
                message,
            });
        }
    };
    let t0 = samples.first().map_or(0.0, |s| s.t_s);
    let beyond = |s: &Sample| matches!(s.result, Err(SolverError::NotObservable { .. }));
    let above = match samples.as_slice() {
        [] => 0.0,
        [one] => {
            if beyond(one) {
                duration_s
            } else {
                0.0
            }
        }
        many => many
            .windows(2)
            .map(|w| {
                let both = f64::from(u8::from(beyond(&w[0])) + u8::from(beyond(&w[1])));
                0.5 * both * (w[1].t_s - w[0].t_s)
            })
            .sum(),
    };
    let mut solved = 0;
    for s in &samples {
        let t = s.t_s - t0;
        match &s.result {
            Ok(sol) => {
                solved += 1;
                for c in &sol.cables {
                    let pc = &mut cables[c.index];
                    let tmin = c.cable.tension_min_n();
                    let tmax = c.cable.tension_max_n();
                    pc.tension_min_n = Some(pc.tension_min_n.map_or(tmin, |x| x.min(tmin)));
                    pc.tension_max_n = Some(pc.tension_max_n.map_or(tmax, |x| x.max(tmax)));
                    if let Some(r) = s.length_rates_m_s.as_ref().map(|r| r[c.index]) {
                        pc.max_length_rate_m_s =
                            Some(pc.max_length_rate_m_s.map_or(r.abs(), |x| x.max(r.abs())));
                        if r.abs() > max_winch {
                            warn(
                                WarningKind::WinchSpeed,
                                t,
                                Some(c.index),
                                format!(
                                    "cable {} winch speed {:.4} m/s exceeds {max_winch} m/s",
                                    c.index + 1,
                                    r.abs()
                                ),
                            );
                        }
                    }
                }
                for v in &sol.verdicts.violations {
                    let (kind, message) = match v.kind {
                        ViolationKind::MinTension | ViolationKind::MaxTension => (
                            if v.kind == ViolationKind::MinTension {
                                WarningKind::TensionMin
                            } else {
                                WarningKind::TensionMax
                            },
                            format!(
                                "cable {} tension {:.0} N beyond its {} limit {:.0} N",
                                v.cable.map_or(0, |k| k + 1),
                                v.value,
                                if v.kind == ViolationKind::MinTension {
                                    "min"
                                } else {
                                    "max"
                                },
                                v.limit
                            ),
                        ),
                        ViolationKind::Clearance => (
                            WarningKind::Clearance,
                            format!(
                                "{} only {:.2} m above the reflector or ground (margin {} m)",
                                match v.cable {
                                    Some(k) => format!("cable {}", k + 1),
                                    None => "the cabin".to_string(),
                                },
                                v.value,
                                v.limit
                            ),
                        ),
                        ViolationKind::Unstable => (
                            WarningKind::Unstable,
                            format!(
                                "the equilibrium is unstable (stiffness eigenvalue {:.3e} N/m)",
                                v.value
                            ),
                        ),
                    };
                    warn(kind, t, v.cable, message);
                }
            }
            Err(SolverError::NotObservable {
                zenith_deg,
                limit_deg,
            }) => {
                warn(
                    WarningKind::NotObservable,
                    t,
                    None,
                    format!(
                        "the source is {zenith_deg:.2}° from the zenith, beyond the {limit_deg}° limit"
                    ),
                );
            }
            Err(e) => warn(WarningKind::Infeasible, t, None, e.to_string()),
        }
    }
    let max_winch_seen = cables
        .iter()
        .filter_map(|c| c.max_length_rate_m_s)
        .reduce(f64::max);
    PlanItem {
        kind,
        index,
        name,
        start,
        duration_s,
        sample_count: samples.len(),
        solved_count: solved,
        time_above_zenith_limit_s: above,
        cables,
        max_winch_speed_m_s: max_winch_seen,
        warnings,
        samples: if opts.keep_samples { samples } else { vec![] },
    }
}
