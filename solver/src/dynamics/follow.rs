//! A simulated plant that follows winch commands as they come (physics.md, "A plant for the
//! live demo"): the cabin on its cables (either cable model), each winch a [`Servo`] chasing
//! the latest commanded length, fed forward at the commands' own rate, and an optional wind on
//! the cabin. What `feedtrack simulate-telemetry --plant` runs against a server's live frames,
//! so that the measured cabin moves like a real one; time is the caller's (each call says how
//! far to go), so the same commands at the same instants give the same plant everywhere.

use crate::dynamics::servo::{Servo, ServoStats, WinchState};
use crate::dynamics::simulate::{
    DURATION_MAX_S, LoadSeries, PlantModel, SimSample, SimulationRun, SimulationSpec,
    WinchSchedule, start_solution,
};
use crate::dynamics::wind::Wind;
use crate::error::{Result, SolverError};
use crate::system::System;

/// Longest interval between two commands handed to the model, s (as the closed loop's).
const KNOT_MAX_S: f64 = 0.05;
/// Longest interval one [`Follower::follow`] call may cover, s (a caller that fell behind
/// restarts the plant rather than integrating minutes in one call).
pub const FOLLOW_MAX_S: f64 = 10.0;

/// The plant and its winches.
#[derive(Debug)]
pub struct Follower {
    run: SimulationRun,
    servo: Servo,
    winches: Vec<WinchState>,
    /// The last target and when it was given (its rate is the speed fed forward).
    target: Option<(f64, Vec<f64>)>,
    speeds: Vec<f64>,
    stats: Vec<ServoStats>,
}

impl Follower {
    /// At rest in the equilibrium of `lengths` (the forward problem from the system's home
    /// pose), the winches at those lengths; `wind` `(wind, horizon_s)` blows over
    /// `[0, horizon_s]` (at most [`DURATION_MAX_S`]; then calm; its gusts are synthesised
    /// here, before the first step).
    pub fn new(
        system: &System,
        lengths: &[f64],
        model: PlantModel,
        servo: Servo,
        wind: Option<(Wind, f64)>,
    ) -> Result<Follower> {
        system.validate()?;
        servo.validate(&crate::error::FieldPath::new("winch"))?;
        if lengths.len() != system.cables.len() || !lengths.iter().all(|l| *l > 0.0) {
            return Err(SolverError::invalid(
                "unstretched_lengths_m",
                format!(
                    "needs {} positive lengths, got {lengths:?}",
                    system.cables.len()
                ),
            ));
        }
        let mut spec = SimulationSpec::new(DURATION_MAX_S, DURATION_MAX_S);
        spec.model = model;
        if model == PlantModel::QuasiStatic {
            spec.damping_ratio = 0.0;
        }
        spec.winches = Some(WinchSchedule {
            t_s: vec![0.0],
            lengths_m: vec![lengths.to_vec()],
        });
        spec.validate(system)?;
        let start = start_solution(system, &spec)?;
        let mut run = SimulationRun::from_start(system, spec, &start)?;
        if let Some((w, horizon)) = wind {
            w.validate(&crate::error::FieldPath::new("wind"))?;
            let horizon = if horizon > 0.0 {
                horizon.min(DURATION_MAX_S)
            } else {
                DURATION_MAX_S
            };
            let drag: LoadSeries = w.drag(horizon);
            run = run.with_extra_load(drag);
        }
        let winches = lengths
            .iter()
            .map(|&l| WinchState {
                length_m: l,
                ..Default::default()
            })
            .collect();
        Ok(Follower {
            run,
            servo,
            winches,
            target: None,
            speeds: vec![0.0; lengths.len()],
            stats: vec![ServoStats::default(); lengths.len()],
        })
    }

    /// The plant's time, s.
    pub fn time(&self) -> f64 {
        self.run.time()
    }

    /// Sets the winches' target to `target` now and runs the plant on to `t` (at most
    /// [`FOLLOW_MAX_S`] ahead): each winch's servo chases it, the target moving on at the rate
    /// the last two targets set (the command's speed, fed forward).
    pub fn follow(&mut self, t: f64, target: &[f64]) -> Result<()> {
        let now = self.run.time();
        if target.len() != self.winches.len() || !target.iter().all(|l| l.is_finite()) {
            return Err(SolverError::invalid(
                "unstretched_lengths_m",
                format!("needs {} finite lengths", self.winches.len()),
            ));
        }
        if !(t >= now && t - now <= FOLLOW_MAX_S) {
            return Err(SolverError::invalid(
                "t_s",
                format!(
                    "must lie from the plant's time {now} s to {FOLLOW_MAX_S} s after it, got {t}"
                ),
            ));
        }
        if let Some((t0, last)) = &self.target {
            let dt = now - t0;
            if dt > 1e-6 {
                for ((v, a), b) in self.speeds.iter_mut().zip(target).zip(last) {
                    *v = ((a - b) / dt).clamp(-self.servo.max_speed_m_s, self.servo.max_speed_m_s);
                }
            }
        }
        self.target = Some((now, target.to_vec()));
        let dt = t - now;
        if dt <= 1e-9 {
            return Ok(());
        }
        let knots = (dt / KNOT_MAX_S).ceil().max(1.0) as usize;
        let h = dt / knots as f64;
        let mut lengths = vec![0.0; self.winches.len()];
        for k in 1..=knots {
            for (i, w) in self.winches.iter_mut().enumerate() {
                let goal = target[i] + self.speeds[i] * ((k - 1) as f64 * h);
                self.servo
                    .advance(w, goal, self.speeds[i], h, &mut self.stats[i]);
                lengths[i] = w.length_m;
            }
            self.run.command(now + k as f64 * h, &lengths)?;
        }
        self.run.advance_to(t)?;
        self.run.forget_commands_before(t);
        Ok(())
    }

    /// The winches' encoder readings, m.
    pub fn encoders(&self) -> Vec<f64> {
        self.winches
            .iter()
            .map(|w| self.servo.encoder(w.length_m))
            .collect()
    }

    /// The plant now: the cabin's pose and motion, each cable's tensions.
    pub fn snapshot(&mut self) -> SimSample {
        self.run.snapshot()
    }

    /// Degrees of freedom of the model.
    pub fn dof(&self) -> usize {
        self.run.dof()
    }
}
