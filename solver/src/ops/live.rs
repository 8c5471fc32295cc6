//! The live run: a scenario (system + trajectory) solved at the instants a clock gives.
//!
//! [`LiveClock`] turns wall-clock seconds into scenario time (speed factor, pause, seek) and
//! [`LiveRun`] solves the trajectory at that time, warm-started from the previous frame, with
//! each cable's exact winch speed at that instant. The clock is fed by the caller (the
//! server's monotonic clock, or the browser's), so this module holds no time source of its own.

use crate::astro::utc::Utc;
use crate::error::{Result, SolverError};
use crate::mechanics::inverse::InverseSolver;
use crate::mechanics::solution::Solution;
use crate::ops::trajectory::{Trajectory, solve_at};
use crate::system::{Pose, System};

/// Scenario time from wall-clock time: `t = t0 + (wall − wall0) · speed` unless paused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveClock {
    /// Scenario time at `wall0_s`, s.
    pub t0_s: f64,
    /// Wall-clock time of the last rebase, s (any origin).
    pub wall0_s: f64,
    /// Scenario seconds per wall-clock second.
    pub speed: f64,
    /// True while stopped.
    pub paused: bool,
}

impl LiveClock {
    /// A running clock showing `t0_s` at wall time `wall_s`.
    pub fn new(t0_s: f64, wall_s: f64, speed: f64) -> Self {
        Self {
            t0_s,
            wall0_s: wall_s,
            speed,
            paused: false,
        }
    }

    /// Scenario time at wall time `wall_s` (not folded into the trajectory).
    pub fn now(&self, wall_s: f64) -> f64 {
        if self.paused {
            self.t0_s
        } else {
            self.t0_s + (wall_s - self.wall0_s) * self.speed
        }
    }

    /// Restarts the clock from `t_s` at `wall_s` (seek).
    pub fn seek(&mut self, t_s: f64, wall_s: f64) {
        self.t0_s = t_s;
        self.wall0_s = wall_s;
    }

    /// Stops (`true`) or restarts (`false`) the clock at `wall_s`, keeping the time shown.
    pub fn set_paused(&mut self, paused: bool, wall_s: f64, fold: impl Fn(f64) -> f64) {
        self.seek(fold(self.now(wall_s)), wall_s);
        self.paused = paused;
    }

    /// Changes the speed factor at `wall_s`, keeping the time shown.
    pub fn set_speed(&mut self, speed: f64, wall_s: f64, fold: impl Fn(f64) -> f64) {
        self.seek(fold(self.now(wall_s)), wall_s);
        self.speed = speed;
    }
}

/// `t` folded into `[start_s, start_s + duration_s)` (the run loops); `start_s` when the
/// duration is not positive.
pub fn wrap(t: f64, start_s: f64, duration_s: f64) -> f64 {
    if duration_s > 0.0 && t.is_finite() {
        start_s + (t - start_s).rem_euclid(duration_s)
    } else {
        start_s
    }
}

/// One solved instant of a live run.
#[derive(Debug, Clone)]
pub struct LiveFrame {
    /// Scenario time, s (folded).
    pub t_s: f64,
    /// The pose asked for.
    pub pose: Pose,
    /// The solution, or why there is none.
    pub result: std::result::Result<Solution, SolverError>,
    /// Each cable's exact winch speed at this instant, m/s (empty without a solution).
    pub length_rates_m_s: Vec<f64>,
    /// For a track: the source's azimuth and elevation, rad.
    pub sky: Option<(f64, f64)>,
    /// For a track: the frame's instant as UTC.
    pub utc: Option<Utc>,
}

/// A trajectory solved at clock-given instants.
pub struct LiveRun {
    trajectory: Trajectory,
    solver: InverseSolver,
    start_s: f64,
    duration_s: f64,
}

impl LiveRun {
    /// Runs `trajectory` for `system`; errors name the argument (`trajectory.step_s`,
    /// `system.cables[2].ea_n`).
    pub fn new(system: System, trajectory: Trajectory) -> Result<Self> {
        trajectory.validate().map_err(|e| e.under("trajectory"))?;
        let start_s = trajectory.time(0);
        let duration_s = trajectory.time(trajectory.len().saturating_sub(1)) - start_s;
        Ok(Self {
            trajectory,
            solver: InverseSolver::new(system).map_err(|e| e.under("system"))?,
            start_s,
            duration_s,
        })
    }

    /// Scenario time of the first sample, s.
    pub fn start_s(&self) -> f64 {
        self.start_s
    }

    /// Duration of the trajectory, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The trajectory being run.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// `t` folded into the trajectory's span.
    pub fn wrap(&self, t: f64) -> f64 {
        wrap(t, self.start_s, self.duration_s)
    }

    /// Solves the trajectory at `t` (folded with [`LiveRun::wrap`]).
    pub fn frame(&mut self, t: f64) -> LiveFrame {
        let t = self.wrap(t);
        let (pose, motion, sky) = self.trajectory.at_sky(t);
        let (result, sky) = solve_at(&mut self.solver, &self.trajectory, &pose, &motion, sky);
        // Exact rates at this instant (also when paused: the motion of the shown instant).
        let rates = match &result {
            Ok(_) => {
                crate::ops::trajectory::exact_rates(&self.solver, &self.trajectory, t, &motion)
                    .unwrap_or_default()
            }
            Err(_) => Vec::new(),
        };
        let utc = match (&sky, &self.trajectory) {
            (Some(_), Trajectory::Track { start, .. }) => Some(start.plus_seconds(t)),
            _ => None,
        };
        LiveFrame {
            t_s: t,
            pose,
            result,
            length_rates_m_s: rates,
            sky,
            utc,
        }
    }
}
