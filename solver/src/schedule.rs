//! A schedule run at the wall clock ("now" mode): a plan's observations and the slews between
//! them, each solved at the instant asked for; before the first item, in a gap and after the
//! last, the cabin holds its last pose (idle).
//!
//! The items are the same as [`crate::plan::plan`]'s: a slew starts where the previous track
//! ends (its pose at its end) when that track ends and goes rest to rest to the next track's
//! first pose. A slew that does not fit its gap (the plan warns `no_time`) runs to its end
//! before the next track is followed: the cabin cannot jump.

use crate::error::Result;
use crate::inverse::InverseSolver;
use crate::live::{LiveFrame, LiveRun};
use crate::plan::{Observation, PlanOptions, slew_poses};
use crate::sky::Utc;
use crate::system::{Motion, Pose, System};
use crate::trajectory::Trajectory;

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
