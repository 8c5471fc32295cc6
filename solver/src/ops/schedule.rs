//! A schedule run at the wall clock ("now" mode): a plan's observations and the slews between
//! them, each solved at the instant asked for; before the first item, in a gap and after the
//! last, the cabin holds its last pose (idle).
//!
//! The items are the same as [`crate::ops::plan::plan`]'s: a slew starts where the previous track
//! ends (its pose at its end) when that track ends and goes rest to rest to the next track's
//! first pose. A slew that does not fit its gap (the plan warns `no_time`) runs to its end
//! before the next track is followed: the cabin cannot jump.

use crate::astro::utc::Utc;
use crate::error::Result;
use crate::mechanics::inverse::InverseSolver;
use crate::ops::live::{LiveFrame, LiveRun};
use crate::ops::plan::{Observation, PlanOptions, slew_poses};
use crate::ops::trajectory::Trajectory;
use crate::system::{Motion, Pose, System};

/// What the cabin is doing at an instant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activity {
    /// Following an observation's track.
    Track,
    /// Slewing to the next observation.
    Slew,
    /// Holding its last pose (before, between or after the items).
    Idle,
}

/// One item of a schedule.
#[derive(Debug, Clone)]
pub struct ScheduleItem {
    /// Track or slew.
    pub activity: Activity,
    /// The observation's name (a slew: the one it leads to).
    pub source_name: String,
    /// Start.
    pub start: Utc,
    /// Duration, s.
    pub duration_s: f64,
    /// Its motion from `t = 0` (a track, or a slew's timed poses).
    pub trajectory: Trajectory,
}

impl ScheduleItem {
    /// End of the item.
    pub fn end(&self) -> Utc {
        self.start.plus_seconds(self.duration_s)
    }
    fn contains(&self, utc: &Utc) -> bool {
        let t = utc.seconds_since(&self.start);
        (0.0..self.duration_s).contains(&t)
    }
}

/// Where in the schedule an instant falls.
#[derive(Debug, Clone, PartialEq)]
pub struct Position {
    /// The item running (for idle: the last item that ran, if any).
    pub item_index: Option<usize>,
    /// What the cabin does.
    pub activity: Activity,
    /// The source being tracked or slewed to (idle: the next one, else the last one).
    pub source_name: Option<String>,
    /// Start of the next item, if any.
    pub next_item: Option<Utc>,
    /// Seconds into the item (0 when idle).
    pub t_s: f64,
}

/// The items of a plan (no solving): each observation's track and the slews between them.
pub fn items(observations: &[Observation], opts: &PlanOptions) -> Vec<ScheduleItem> {
    let mut out = Vec::with_capacity(observations.len() * 2);
    let mut last_end: Option<(Utc, Pose)> = None;
    for o in observations {
        let Trajectory::Track { start, .. } = &o.track else {
            continue;
        };
        let (_, first, _) = o.track.sample(0);
        if let Some((end_utc, end_pose)) = last_end.take() {
            let (poses, dur) = slew_poses(&end_pose, &first, &opts.slew, opts.step_s);
            if dur > 0.0 && poses.len() >= 2 {
                out.push(ScheduleItem {
                    activity: Activity::Slew,
                    source_name: o.name.clone(),
                    start: end_utc,
                    duration_s: dur,
                    trajectory: Trajectory::Samples { samples: poses },
                });
            }
        }
        last_end = Some((start.plus_seconds(o.duration_s), o.track.at(o.duration_s).0));
        out.push(ScheduleItem {
            activity: Activity::Track,
            source_name: o.name.clone(),
            start: *start,
            duration_s: o.duration_s,
            trajectory: o.track.clone(),
        });
    }
    out
}

/// Where `utc` falls in `items` (in order; an overrunning slew keeps precedence).
pub fn locate(items: &[ScheduleItem], utc: &Utc) -> Position {
    let next = |from: usize| {
        items[from..]
            .iter()
            .map(|i| i.start)
            .find(|s| s.seconds_since(utc) > 0.0)
    };
    if let Some((k, it)) = items.iter().enumerate().find(|(_, i)| i.contains(utc)) {
        return Position {
            item_index: Some(k),
            activity: it.activity,
            source_name: Some(it.source_name.clone()),
            next_item: next(k + 1),
            t_s: utc.seconds_since(&it.start),
        };
    }
    let last = items
        .iter()
        .enumerate()
        .rev()
        .find(|(_, i)| i.end().seconds_since(utc) <= 0.0)
        .map(|(k, _)| k);
    let upcoming = next(0);
    let name = items
        .iter()
        .find(|i| i.start.seconds_since(utc) > 0.0)
        .or(last.map(|k| &items[k]))
        .map(|i| i.source_name.clone());
    Position {
        item_index: last,
        activity: Activity::Idle,
        source_name: name,
        next_item: upcoming,
        t_s: 0.0,
    }
}

/// The pose a schedule commands at `utc` (idle: the pose held), without solving.
pub fn commanded_pose(items: &[ScheduleItem], utc: &Utc) -> Option<Pose> {
    let p = locate(items, utc);
    match (p.activity, p.item_index) {
        (Activity::Idle, Some(k)) => Some(items[k].trajectory.at(items[k].duration_s).0),
        (Activity::Idle, None) => items.first().map(|i| i.trajectory.at(0.0).0),
        (_, Some(k)) => Some(items[k].trajectory.at(p.t_s).0),
        _ => None,
    }
}

/// A schedule solved at wall-clock instants.
pub struct ScheduleRun {
    system: System,
    items: Vec<ScheduleItem>,
    runs: Vec<Option<LiveRun>>,
    hold: InverseSolver,
}

impl ScheduleRun {
    /// Runs `items` for `system`.
    pub fn new(system: System, items: Vec<ScheduleItem>) -> Result<Self> {
        Ok(Self {
            hold: InverseSolver::new(system.clone())?,
            runs: items.iter().map(|_| None).collect(),
            system,
            items,
        })
    }

    /// The items.
    pub fn items(&self) -> &[ScheduleItem] {
        &self.items
    }

    /// Solves the schedule at `utc`: the frame (its `t_s` is seconds into the item) and where
    /// it falls.
    pub fn frame(&mut self, utc: &Utc) -> (LiveFrame, Position) {
        let pos = locate(&self.items, utc);
        if let (Activity::Track | Activity::Slew, Some(k)) = (pos.activity, pos.item_index) {
            if self.runs[k].is_none() {
                self.runs[k] =
                    LiveRun::new(self.system.clone(), self.items[k].trajectory.clone()).ok();
            }
            if let Some(run) = self.runs[k].as_mut() {
                let mut f = run.frame(pos.t_s);
                f.utc = Some(*utc);
                // Only the running item keeps a solver warm.
                for (j, r) in self.runs.iter_mut().enumerate() {
                    if j != k {
                        *r = None;
                    }
                }
                return (f, pos);
            }
        }
        let pose = commanded_pose(&self.items, utc).unwrap_or_else(|| Pose {
            position_m: nalgebra::Vector3::zeros(),
            orientation: nalgebra::UnitQuaternion::identity(),
        });
        let result = self.hold.solve(&pose, &Motion::default());
        if result.is_err() {
            self.hold.reset();
        }
        let n = self.system.cables.len();
        let rates = if result.is_ok() { vec![0.0; n] } else { vec![] };
        (
            LiveFrame {
                t_s: 0.0,
                pose,
                result,
                length_rates_m_s: rates,
                sky: None,
                utc: Some(*utc),
            },
            pos,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::astro::sky::Source;
    use crate::fixtures::presets::fast_like;
    use crate::ops::plan::SlewLimits;

    fn obs(name: &str, start: Utc, dur: f64, ra: f64) -> Observation {
        let p = fast_like().system;
        Observation {
            name: name.into(),
            track: Trajectory::Track {
                reflector: p.reflector.clone().unwrap(),
                site: p.site.clone().unwrap(),
                source: Source {
                    ra_deg: ra,
                    dec_deg: 25.0,
                },
                start,
                eop: crate::astro::iers::EopChoice::TABLE,
                duration_s: dur,
                step_s: 10.0,
            },
            duration_s: dur,
        }
    }

    #[test]
    fn idle_before_between_and_after_and_a_slew_that_overruns_keeps_precedence() {
        let t0 = Utc::parse("2026-12-15T12:00:00Z", "t").unwrap();
        let opts = PlanOptions {
            step_s: 10.0,
            slew: SlewLimits {
                max_speed_m_s: 0.2,
                max_acceleration_m_s2: 0.01,
            },
            max_winch_speed_m_s: 1.0,
            keep_samples: false,
        };
        // B starts 60 s after A ends, but the slew between them (tens of metres at 0.2 m/s) is
        // longer: it runs into B's time.
        let items = items(
            &[
                obs("A", t0, 600.0, 30.0),
                obs("B", t0.plus_seconds(660.0), 600.0, 60.0),
            ],
            &opts,
        );
        assert_eq!(
            items.iter().map(|i| i.activity).collect::<Vec<_>>(),
            [Activity::Track, Activity::Slew, Activity::Track]
        );
        let slew = &items[1];
        assert!(
            slew.duration_s > 80.0 && slew.duration_s < 500.0,
            "{}",
            slew.duration_s
        );
        let at = |s: f64| locate(&items, &t0.plus_seconds(s));
        let before = at(-5.0);
        assert_eq!(
            (
                before.activity,
                before.item_index,
                before.source_name.as_deref()
            ),
            (Activity::Idle, None, Some("A"))
        );
        assert_eq!(before.next_item, Some(t0));
        let a = at(100.0);
        assert_eq!((a.activity, a.item_index), (Activity::Track, Some(0)));
        assert!((a.t_s - 100.0).abs() < 1e-6);
        // 30 s into the slew: still slewing toward B, B is next.
        let s = at(630.0);
        assert_eq!(
            (s.activity, s.item_index, s.source_name.as_deref()),
            (Activity::Slew, Some(1), Some("B"))
        );
        // Inside B's time but the slew is not done: the slew keeps precedence.
        let over = at(670.0);
        assert_eq!(over.activity, Activity::Slew);
        let b = at(600.0 + slew.duration_s + 10.0);
        assert_eq!((b.activity, b.item_index), (Activity::Track, Some(2)));
        let after = at(2000.0);
        assert_eq!(
            (after.activity, after.item_index, after.next_item),
            (Activity::Idle, Some(2), None)
        );
        // Idle holds the last pose: B's end pose after the schedule, A's start before it.
        let end = items[2].trajectory.at(600.0).0;
        let held = commanded_pose(&items, &t0.plus_seconds(2000.0)).unwrap();
        assert!((held.position_m - end.position_m).norm() < 1e-9);
        let first = items[0].trajectory.at(0.0).0;
        let held = commanded_pose(&items, &t0.plus_seconds(-5.0)).unwrap();
        assert!((held.position_m - first.position_m).norm() < 1e-9);
        // The slew starts where A ends and ends where B starts.
        let s0 = items[1].trajectory.at(0.0).0;
        assert!((s0.position_m - items[0].trajectory.at(600.0).0.position_m).norm() < 1e-6);
    }

    #[test]
    fn a_schedule_run_solves_the_instant_and_holds_when_idle() {
        let t0 = Utc::parse("2026-12-15T12:00:00Z", "t").unwrap();
        let opts = PlanOptions {
            step_s: 10.0,
            slew: SlewLimits {
                max_speed_m_s: 0.5,
                max_acceleration_m_s2: 0.05,
            },
            max_winch_speed_m_s: 1.0,
            keep_samples: false,
        };
        let items = items(&[obs("A", t0, 600.0, 30.0)], &opts);
        let mut run = ScheduleRun::new(fast_like().system, items).unwrap();
        let (f, p) = run.frame(&t0.plus_seconds(100.0));
        assert_eq!(p.activity, Activity::Track);
        let want = run.items()[0].trajectory.at(100.0).0;
        assert!((f.pose.position_m - want.position_m).norm() < 1e-9);
        let (f, p) = run.frame(&t0.plus_seconds(5000.0));
        assert_eq!(p.activity, Activity::Idle);
        if let Ok(sol) = &f.result {
            assert!(sol.cables.len() == 6);
            assert!(
                f.length_rates_m_s.iter().all(|r| *r == 0.0),
                "holding: no winch moves"
            );
        }
        assert_eq!(f.utc, Some(t0.plus_seconds(5000.0)));
    }
}
