//! Tracking control closed around the dynamic model (physics.md, "Tracking control"): a
//! trajectory's commanded poses become winch commands — feedforward from the inverse problem
//! with the trajectory's motion (the paper's method), optionally corrected from a measured pose
//! through `ΔL0 = J u`, `J = ∂L0/∂pose` — which servo-driven winches carry out on the lumped
//! model, in wind. [`ClosedLoopRun`] yields samples like [`SimulationRun`] does, each with the
//! commanded pose and the feed's error, and keeps the tracking's totals ([`TrackingSummary`]).
//!
//! The timeline: the controller acts every `1/rate_hz` (a tick), the pose is measured every
//! `1/measurement.rate_hz` and reaches the controller `latency_s` later; between two ticks
//! the servos run on their own ([`Servo::advance`], 1 ms steps) and hand the model their
//! lengths every 0.05 s at most (piecewise linear in between). The feed is the cabin's reference
//! point (the pose's position: [`crate::system::Reflector::focal_pose`] puts it on the focus).

use std::collections::VecDeque;

use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

use crate::dynamics::servo::{Servo, ServoStats, WinchState};
use crate::dynamics::simulate::{SimSample, SimulationRun, SimulationSpec, WinchSchedule};
use crate::dynamics::wind::Wind;
use crate::error::{FieldPath, Result, SolverError};
use crate::mechanics::inverse::InverseSolver;
use crate::mechanics::solution::Solution;
use crate::mechanics::stiffness::{body_stiffness, mass_matrix, modes};
use crate::ops::trajectory::{Trajectory, exact_rates, solve_at};
use crate::system::{Motion, Pose, System};

/// How the winch commands are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlMode {
    /// The inverse problem with the trajectory's motion (the paper's section 2.2) only.
    Feedforward,
    /// Feedforward plus corrections from the measured pose.
    Feedback,
}

/// The feedback law's gains, per quasi-static mode `j` of the cabin at the commanded pose
/// (`ω_j`): proportional `k_p`, integral `r·ω_c·(1 + k_p)` with `ω_c = ω_j√(1 + k_p)`, both
/// through a two-stage low-pass at [`CORRECTION_FILTER_HZ`]; derivative `2ζ√(1 + k_p)/ω_j`
/// (the damping ratio `ζ` the mode would get if the cables were quasi-static), unfiltered
/// but for [`DERIVATIVE_FILTER_HZ`]. A mode whose closed-loop frequency would pass the loop's
/// delay limit gets the highest `k_p` that keeps it below (none when even `k_p = 0` is past
/// it).
///
/// The defaults (`k_p = 1`, `ζ = 0`, `r = 0.1`, tension gain 0.2) are what worked on the
/// fast-like preset in the tests: a winch reaches the cabin through the cables' own transverse
/// modes (≈ 0.2 Hz, the sway's band) and, faster than those, through their axial stiffness
/// (many times the quasi-static), so the pose loop is kept well below them — it removes the
/// wind's mean and slow gusts — and the sway is damped by the tension feedback, collocated at
/// each winch (unstable past a tension gain of about 0.3 at 10 Hz); every derivative gain
/// tried (ζ = ±0.05 … 0.5) made the loop unstable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Fraction of the measured error corrected through the statics (`k_p`, 0 to 10).
    pub proportional: f64,
    /// Damping ratio aimed at per mode (0 to 2).
    pub damping_ratio: f64,
    /// The integral's rate as a fraction of the closed-loop frequency (`r`, 0 to 1).
    pub integral_ratio: f64,
    /// Tension feedback (integral force feedback at each winch, collocated with its anchor's
    /// load cell): each winch pays out at `g_i (T_i − T_ff,i)` (high-passed), with
    /// `g_i = tension_gain · ω₁ / k_i` (`ω₁` the lowest quasi-static mode, `k_i` the cable's
    /// axial stiffness at its ends); 0: off.
    pub tension_gain: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            proportional: 1.0,
            damping_ratio: 0.0,
            integral_ratio: 0.1,
            tension_gain: 0.2,
        }
    }
}

/// The pose measurement (laser trackers / total stations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Measurements per second.
    pub rate_hz: f64,
    /// Standard deviation of each position coordinate's noise, m (each rotation
    /// coordinate's: this over [`TARGET_BASELINE_M`]).
    pub noise_m: f64,
    /// Delay from the measurement to the controller, s.
    pub latency_s: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for Measurement {
    fn default() -> Self {
        Measurement {
            rate_hz: 10.0,
            noise_m: 0.002,
            latency_s: 0.1,
            seed: 0,
        }
    }
}

/// Baseline between the measured targets on the cabin, m (assumed): a rotation is measured with
/// the position noise over it.
pub const TARGET_BASELINE_M: f64 = 5.0;
/// Corner frequency of the derivative's low-pass filter, Hz.
pub const DERIVATIVE_FILTER_HZ: f64 = 1.0;
/// The loop's phase budget: the delay limit of the closed-loop frequency is this over the
/// loop's total delay, rad.
pub const DELAY_PHASE_RAD: f64 = 0.6;
/// Corner frequency of the corrections' two-stage low-pass, Hz: well below the cables' own
/// transverse modes (≈ 0.2 Hz), through which a winch's length reaches the cabin.
pub const CORRECTION_FILTER_HZ: f64 = 0.05;

/// Corner of the tension feedback's high-pass, Hz.
pub const TENSION_HIGHPASS_HZ: f64 = 0.02;
/// Time over which a tension feedback's pay-out leaks away, s.
pub const PAYOUT_LEAK_S: f64 = 50.0;

/// Longest interval between two length commands handed to the model, s.
pub const KNOT_MAX_S: f64 = 0.05;
/// Highest controller or measurement rate, Hz.
pub const RATE_MAX_HZ: f64 = 100.0;

/// The controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSpec {
    /// Feedforward only, or with feedback.
    pub mode: ControlMode,
    /// Controller updates per second.
    pub rate_hz: f64,
    /// Feedback gains.
    pub gains: Gains,
    /// Every winch's servo.
    pub servo: Servo,
    /// The pose measurement.
    pub measurement: Measurement,
    /// Largest correction of one cable's length, m (past it the correction is clamped and the
    /// integral held: anti-windup).
    pub max_correction_m: f64,
}

impl Default for ControlSpec {
    fn default() -> Self {
        ControlSpec {
            mode: ControlMode::Feedback,
            rate_hz: 10.0,
            gains: Gains::default(),
            servo: Servo::default(),
            measurement: Measurement::default(),
            max_correction_m: 0.5,
        }
    }
}

/// The closed loop's assumptions, for answers.
pub const CONTROL_ASSUMPTIONS: [&str; 3] = [
    "the feed is the cabin's reference point (the pose's position); its error is the distance \
     between the model's cabin and the commanded pose, taken at every controller update",
    "feedback: pose error → quasi-static modes at the commanded pose → PID per mode → length \
     corrections ΔL0 = J·u (J = ∂L0/∂pose of the inverse problem), clamped with the integral \
     held (anti-windup); tension feedback: each winch pays out in proportion to its anchor \
     tension's excess over the feedforward's (high-passed at 0.02 Hz), the load cells read \
     exactly at every controller update",
    "the measured pose: Gaussian noise on each position coordinate, on each rotation \
     coordinate the same over an assumed 5 m target baseline; the derivative low-passed at 1 Hz",
];

/// A closed-loop simulation.
#[derive(Debug, Clone)]
pub struct ClosedLoopSpec {
    /// The trajectory the cabin is to follow (from its t = 0).
    pub trajectory: Trajectory,
    /// The controller, servos and measurement.
    pub control: ControlSpec,
    /// Wind on the cabin.
    pub wind: Option<Wind>,
    /// The feed error budget, m (the verdict: the largest error within it).
    pub budget_m: f64,
    /// The simulation: duration, output step, damping, segments, step control, loads (its
    /// `winches` and `initial_pose` are the loop's: ignored).
    pub sim: SimulationSpec,
}

impl ClosedLoopSpec {
    /// Checks the loop's numbers (errors name the field).
    pub fn validate(&self) -> Result<()> {
        let c = &self.control;
        let rate = |at: FieldPath, x: f64| {
            if x.is_finite() && x > 0.0 && x <= RATE_MAX_HZ {
                Ok(())
            } else {
                Err(SolverError::invalid(
                    at,
                    format!("must be > 0 and at most {RATE_MAX_HZ} Hz, got {x}"),
                ))
            }
        };
        let ctl = FieldPath::new("control");
        rate(ctl.clone().key("rate_hz"), c.rate_hz)?;
        let g = ctl.clone().key("gains");
        let within = |at: FieldPath, x: f64, hi: f64| {
            if x.is_finite() && (0.0..=hi).contains(&x) {
                Ok(())
            } else {
                Err(SolverError::invalid(
                    at,
                    format!("must be from 0 to {hi}, got {x}"),
                ))
            }
        };
        within(g.clone().key("proportional"), c.gains.proportional, 10.0)?;
        within(g.clone().key("damping_ratio"), c.gains.damping_ratio, 2.0)?;
        within(g.clone().key("integral_ratio"), c.gains.integral_ratio, 1.0)?;
        within(g.key("tension_gain"), c.gains.tension_gain, 10.0)?;
        c.servo.validate(&ctl.clone().key("winch"))?;
        let d = FieldPath::new("disturbances").key("measurement");
        rate(d.clone().key("rate_hz"), c.measurement.rate_hz)?;
        within(
            d.clone().key("noise_mm"),
            c.measurement.noise_m * 1e3,
            1000.0,
        )?;
        within(d.key("latency_s"), c.measurement.latency_s, 10.0)?;
        if !(c.max_correction_m.is_finite()
            && c.max_correction_m > 0.0
            && c.max_correction_m <= 100.0)
        {
            return Err(SolverError::invalid(
                ctl.key("max_correction_m"),
                format!("must be > 0 and at most 100 m, got {}", c.max_correction_m),
            ));
        }
        if let Some(w) = &self.wind {
            w.validate(&FieldPath::new("disturbances").key("wind"))?;
        }
        if !(self.budget_m.is_finite() && self.budget_m > 0.0 && self.budget_m <= 1e3) {
            return Err(SolverError::invalid(
                FieldPath::new("budget").key("feed_error_mm"),
                format!(
                    "must be > 0 and at most 1e6 mm, got {}",
                    self.budget_m * 1e3
                ),
            ));
        }
        Ok(())
    }

    /// Controller updates of the run.
    pub fn ticks(&self) -> usize {
        (self.sim.duration_s * self.control.rate_hz * (1.0 + 1e-12)).floor() as usize + 1
    }
}

/// One sample of a closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopSample {
    /// The model's state.
    pub sim: SimSample,
    /// The trajectory's pose at the sample's instant.
    pub commanded_pose: Pose,
    /// Distance of the feed from its commanded position, m.
    pub feed_error_m: f64,
    /// Angle between the cabin's and the commanded attitude, rad.
    pub tilt_error_rad: f64,
    /// Per winch, the length the controller commands (feedforward + correction; the
    /// commanded-length convention of [`WinchSchedule`]), m.
    pub commanded_lengths_m: Vec<f64>,
    /// Per winch, the length its drum has reached, m.
    pub winch_lengths_m: Vec<f64>,
    /// Per winch, its speed, m/s.
    pub winch_speeds_m_s: Vec<f64>,
    /// Per winch, the feedback's part of its command, m.
    pub corrections_m: Vec<f64>,
}

/// The tracking's totals over the controller's updates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrackingSummary {
    /// Controller updates counted.
    pub ticks: usize,
    /// RMS of the feed error, m.
    pub feed_error_rms_m: f64,
    /// Largest feed error, m.
    pub feed_error_max_m: f64,
    /// 95th percentile of the feed error, m.
    pub feed_error_p95_m: f64,
    /// RMS of the tilt error, rad.
    pub tilt_error_rms_rad: f64,
    /// Largest tilt error, rad.
    pub tilt_error_max_rad: f64,
    /// Per winch, the largest |speed|, m/s.
    pub winch_peak_speed_m_s: Vec<f64>,
    /// Per winch, the largest |acceleration|, m/s².
    pub winch_peak_acceleration_m_s2: Vec<f64>,
    /// Per winch, time at its speed limit, s.
    pub at_speed_limit_s: Vec<f64>,
    /// Per winch, time at its acceleration limit, s.
    pub at_acceleration_limit_s: Vec<f64>,
    /// Updates at which the trajectory had no inverse solution (the last command held), and
    /// the first such instant, s.
    pub held: usize,
    /// The first update without a solution, s, and why.
    pub first_held: Option<(f64, String)>,
    /// Updates at which a correction was clamped.
    pub clamped: usize,
    /// The budget, m.
    pub budget_m: f64,
    /// True when the largest feed error is within the budget.
    pub within_budget: bool,
}

/// A measured pose waiting for its latency.
#[derive(Debug, Clone)]
struct Measured {
    /// When it was taken, s.
    t_s: f64,
    /// The commanded pose minus the measured one (position, then rotation vector), m and rad.
    error: DVector<f64>,
}

/// The feedback law's gain matrices at a commanded pose (pose coordinates: `u = G e`).
#[derive(Debug, Clone)]
struct GainMatrices {
    p: DMatrix<f64>,
    i: DMatrix<f64>,
    d: DMatrix<f64>,
}

/// A closed-loop run in progress: an iterator of samples.
pub struct ClosedLoopRun {
    run: SimulationRun,
    spec: ClosedLoopSpec,
    system: System,
    inverse: InverseSolver,
    dof: usize,
    /// Per cable, `(L_b/EA, T₀)` of its backstay.
    backstay: Vec<Option<(f64, f64)>>,
    winches: Vec<WinchState>,
    stats: Vec<ServoStats>,
    rng: ChaCha8Rng,
    pending: VecDeque<Measured>,
    last_used: Option<Measured>,
    integral: DVector<f64>,
    derivative: DVector<f64>,
    /// The correction's two low-pass stages (pose coordinates).
    smooth: [DVector<f64>; 2],
    feedforward_m: Vec<f64>,
    corrections_m: Vec<f64>,
    /// Tension feedback: per winch its pay-out and the low-passed tension error.
    payout_m: Vec<f64>,
    tension_lp_n: Vec<Option<f64>>,
    tick: usize,
    measurement: usize,
    next_out: usize,
    outputs: usize,
    errors: Vec<f64>,
    summary: TrackingSummary,
    failed: bool,
    delay_limit_rad_s: f64,
}

impl std::fmt::Debug for ClosedLoopRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoopRun")
            .field("t", &self.run.time())
            .field("tick", &self.tick)
            .finish_non_exhaustive()
    }
}

/// `q_a q_b⁻¹` as a rotation vector (world), rad.
fn rotation_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> Vector3<f64> {
    (a * b.inverse()).scaled_axis()
}

/// The commanded lengths (winch convention) of an inverse `solution`: with a backstay
/// `(L_b/EA, T₀)`, the span's `L0` less `(L_b/EA)(T_anchor − T₀)`.
fn winch_lengths(solution: &Solution, backstay: &[Option<(f64, f64)>]) -> Vec<f64> {
    solution
        .cables
        .iter()
        .zip(backstay)
        .map(|(c, b)| {
            let l0 = c.cable.unstretched_length_m;
            match b {
                Some((flex, t0)) => l0 - flex * (c.cable.tension_anchor_n() - t0),
                None => l0,
            }
        })
        .collect()
}

/// Sets the model moving as the trajectory does at t = 0 (a run started at rest under a moving
/// command would ring in its undamped modes ever after): the cabin at the trajectory's
/// velocity and angular velocity, each cable node at the rate of its material point
/// (`s = jΔL` from the cabin) on the catenaries of the trajectory's poses 0.5 s before and
/// after. Left at rest where either pose has no solution.
fn start_in_motion(system: &System, trajectory: &Trajectory, run: &mut SimulationRun) {
    const DT: f64 = 0.5;
    let (_, motion) = trajectory.at(0.0);
    run.set_body_motion(motion.velocity_m_s, motion.angular_velocity_rad_s);
    // The quasi-static model's cables have no state of their own.
    let Some(lumped) = run.model() else {
        return;
    };
    let segs: Vec<Vec<f64>> = lumped.cables.iter().map(|c| c.seg.clone()).collect();
    let Ok(mut solver) = InverseSolver::new(system.clone()) else {
        return;
    };
    let mut shape = |t: f64| -> Option<Vec<Vec<Vector3<f64>>>> {
        let (pose, _) = trajectory.at(t);
        let sol = solver.solve(&pose, &Motion::default()).ok()?;
        Some(
            sol.cables
                .iter()
                .zip(&segs)
                .map(|(c, seg)| {
                    (1..seg.len())
                        .map(|j| {
                            let s: f64 = seg[..j].iter().sum();
                            let (sx, sz) = crate::mechanics::cable::point_at(
                                &c.cable.params,
                                c.cable.horizontal_tension_n,
                                c.cable.vertical_force_body_n,
                                s,
                            );
                            c.attachment_world_m + c.direction * sx + Vector3::z() * sz
                        })
                        .collect()
                })
                .collect(),
        )
    };
    let (Some(before), Some(after)) = (shape(-DT), shape(DT)) else {
        return;
    };
    let Some(m) = run.model_mut() else {
        return;
    };
    for ((c, a), b) in m.cables.iter_mut().zip(&after).zip(&before) {
        for ((v, xa), xb) in c.v.iter_mut().zip(a).zip(b) {
            *v = (xa - xb) / (2.0 * DT);
        }
    }
}

impl ClosedLoopRun {
    /// Validates, solves the trajectory's first pose (the run starts at rest in the dynamic
    /// model's equilibrium for its lengths) and builds the model. The wind's drag series is
    /// synthesised here (its work: [`Wind::synthesis_work`]).
    pub fn new(system: &System, spec: ClosedLoopSpec) -> Result<Self> {
        system.validate()?;
        spec.validate()?;
        spec.trajectory
            .validate()
            .map_err(|e| e.under("trajectory"))?;
        let mut sim = spec.sim.clone();
        sim.initial_pose = None;
        sim.commanded = false;
        sim.winches = None;
        sim.validate(system)?;
        let mut inverse = InverseSolver::new(system.clone()).map_err(|e| e.under("system"))?;
        let (pose, _, sky) = spec.trajectory.at_sky(0.0);
        let (start, _) = solve_at(
            &mut inverse,
            &spec.trajectory,
            &pose,
            &Motion::default(),
            sky,
        );
        // No equilibrium at the first pose: its own error (not observable, infeasible, …).
        let start = start.map_err(|e| e.under("trajectory"))?;
        let lengths = start.unstretched_lengths_m();
        sim.winches = Some(WinchSchedule {
            t_s: vec![0.0],
            lengths_m: vec![lengths.clone()],
        });
        let mut run = SimulationRun::from_start(system, sim, &start)?;
        if let Some(w) = &spec.wind {
            run = run.with_extra_load(w.drag(spec.sim.duration_s));
        }
        start_in_motion(system, &spec.trajectory, &mut run);
        // The model's backstays hold its settled anchor tensions (T₀).
        let backstay: Vec<Option<(f64, f64)>> = run.backstays().to_vec();
        // The winches already turning at the trajectory's first speeds (as the model moves).
        let (pose0, motion0, sky0) = spec.trajectory.at_sky(0.0);
        let speeds = match solve_at(&mut inverse, &spec.trajectory, &pose0, &motion0, sky0).0 {
            Ok(_) => exact_rates(&inverse, &spec.trajectory, 0.0, &motion0),
            Err(_) => None,
        };
        // (Within the servo's limit: a faster start is the servo's to catch up with.)
        let vmax = spec.control.servo.max_speed_m_s;
        let speeds: Vec<f64> = speeds
            .unwrap_or_else(|| vec![0.0; lengths.len()])
            .iter()
            .map(|v| v.clamp(-vmax, vmax))
            .collect();
        let dof = system.body.dof();
        let n = system.cables.len();
        let c = &spec.control;
        let m = &c.measurement;
        let delay = m.latency_s
            + 0.5 / m.rate_hz
            + 0.5 / c.rate_hz
            + 1.0 / (2.0 * std::f64::consts::PI * c.servo.bandwidth_hz);
        let summary = TrackingSummary {
            budget_m: spec.budget_m,
            ..Default::default()
        };
        let outputs = spec.sim.sample_count();
        Ok(ClosedLoopRun {
            rng: ChaCha8Rng::seed_from_u64(m.seed),
            delay_limit_rad_s: DELAY_PHASE_RAD / delay,
            winches: lengths
                .iter()
                .zip(&speeds)
                .map(|(&l, &v)| WinchState {
                    length_m: l,
                    speed_m_s: v,
                    ..Default::default()
                })
                .collect(),
            stats: vec![ServoStats::default(); n],
            pending: VecDeque::new(),
            last_used: None,
            integral: DVector::zeros(dof),
            derivative: DVector::zeros(dof),
            smooth: [DVector::zeros(dof), DVector::zeros(dof)],
            feedforward_m: lengths,
            corrections_m: vec![0.0; n],
            payout_m: vec![0.0; n],
            tension_lp_n: vec![None; n],
            tick: 0,
            measurement: 0,
            next_out: 0,
            outputs,
            errors: Vec::with_capacity(spec.ticks()),
            summary,
            failed: false,
            backstay,
            dof,
            inverse,
            system: system.clone(),
            run,
            spec,
        })
    }

    /// The underlying simulation (its model, statistics, start and segments).
    pub fn simulation(&self) -> &SimulationRun {
        &self.run
    }

    /// The spec.
    pub fn spec(&self) -> &ClosedLoopSpec {
        &self.spec
    }

    /// Number of samples the run yields.
    pub fn len(&self) -> usize {
        self.outputs
    }

    /// True when it yields none (never: the first sample is at 0).
    pub fn is_empty(&self) -> bool {
        self.outputs == 0
    }

    /// The tracking's totals so far.
    pub fn summary(&self) -> TrackingSummary {
        let mut s = self.summary.clone();
        let n = self.errors.len();
        if n > 0 {
            let mut sorted = self.errors.clone();
            sorted.sort_by(f64::total_cmp);
            let k = ((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1;
            s.feed_error_p95_m = sorted[k];
            s.feed_error_rms_m = (s.feed_error_rms_m / n as f64).sqrt();
            s.tilt_error_rms_rad = (s.tilt_error_rms_rad / n as f64).sqrt();
        }
        s.ticks = n;
        s.winch_peak_speed_m_s = self.stats.iter().map(|x| x.peak_speed_m_s).collect();
        s.winch_peak_acceleration_m_s2 = self
            .stats
            .iter()
            .map(|x| x.peak_acceleration_m_s2)
            .collect();
        s.at_speed_limit_s = self.stats.iter().map(|x| x.at_speed_limit_s).collect();
        s.at_acceleration_limit_s = self
            .stats
            .iter()
            .map(|x| x.at_acceleration_limit_s)
            .collect();
        s.within_budget = s.feed_error_max_m <= s.budget_m;
        s
    }

    /// The commanded pose at `t`.
    fn commanded(&self, t: f64) -> Pose {
        self.spec.trajectory.at(t).0
    }

    /// The pose error (commanded − actual) as position and rotation vector.
    fn error(&self, cmd: &Pose, actual: &Pose) -> DVector<f64> {
        let dp = cmd.position_m - actual.position_m;
        let mut e = DVector::zeros(self.dof);
        for i in 0..3 {
            e[i] = dp[i];
        }
        if self.dof == 6 {
            let r = rotation_between(&cmd.orientation, &actual.orientation);
            for i in 0..3 {
                e[3 + i] = r[i];
            }
        }
        e
    }

    /// A standard normal number (Box–Muller on ChaCha8, `libm`: the same everywhere).
    fn normal(&mut self) -> f64 {
        let u = |r: &mut ChaCha8Rng| ((r.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let (a, b) = (u(&mut self.rng), u(&mut self.rng));
        libm::sqrt(-2.0 * libm::log(a)) * libm::cos(2.0 * std::f64::consts::PI * b)
    }

    /// Takes a measurement of the model now.
    fn measure(&mut self, t: f64) {
        let s = self.run.snapshot();
        let noise = self.spec.control.measurement.noise_m;
        let mut p = s.pose.position_m;
        for i in 0..3 {
            p[i] += noise * self.normal();
        }
        let mut q = s.pose.orientation;
        if self.dof == 6 {
            let r = Vector3::new(self.normal(), self.normal(), self.normal())
                * (noise / TARGET_BASELINE_M);
            q = UnitQuaternion::from_scaled_axis(r) * q;
        }
        let measured = Pose {
            position_m: p,
            orientation: q,
        };
        let cmd = self.commanded(t);
        let error = self.error(&cmd, &measured);
        self.pending.push_back(Measured { t_s: t, error });
    }

    /// The feedback's gain matrices at the inverse `solution` (quasi-static modes).
    fn gains(&self, solution: &Solution) -> Option<GainMatrices> {
        let k = body_stiffness(&self.system, solution);
        let m = mass_matrix(&self.system, solution);
        let modes = modes(&k, &m)?;
        let g = self.spec.control.gains;
        let d = self.dof;
        let (mut p, mut i, mut dm) = (
            DMatrix::zeros(d, d),
            DMatrix::zeros(d, d),
            DMatrix::zeros(d, d),
        );
        let cap = self.delay_limit_rad_s;
        for mode in &modes {
            let Some(f) = mode.frequency_hz else {
                continue;
            };
            let w = 2.0 * std::f64::consts::PI * f;
            let phi = DVector::from_column_slice(&mode.shape);
            let mphi = &m * &phi;
            let norm = phi.dot(&mphi);
            if norm.is_nan() || norm <= 0.0 {
                continue;
            }
            // Projector on the mode: φ (φᵀ M e) / (φᵀ M φ).
            let proj = &phi * mphi.transpose() / norm;
            let kp = if w * w * (1.0 + g.proportional) <= cap * cap {
                g.proportional
            } else {
                (cap * cap / (w * w) - 1.0).max(0.0)
            };
            let wc = (w * (1.0 + kp).sqrt()).min(cap);
            let kd = 2.0 * g.damping_ratio * (1.0 + kp).sqrt() / w;
            let ki = g.integral_ratio * wc * (1.0 + kp);
            p += &proj * kp;
            i += &proj * ki;
            dm += &proj * kd;
        }
        Some(GainMatrices { p, i, d: dm })
    }

    /// Tension feedback over the next `dt`: each winch pays out in proportion to its anchor
    /// tension's excess over the feedforward's (high-passed at [`TENSION_HIGHPASS_HZ`]; the
    /// pay-out itself leaks away over [`PAYOUT_LEAK_S`]), measured now.
    fn tension_feedback(&mut self, sol: &Solution, now: &SimSample, dt: f64) {
        let k = body_stiffness(&self.system, sol);
        let m = mass_matrix(&self.system, sol);
        let Some(w1) = modes(&k, &m)
            .and_then(|ms| ms.first().and_then(|m| m.frequency_hz))
            .map(|f| 2.0 * std::f64::consts::PI * f)
        else {
            return;
        };
        let a = 1.0 - libm::exp(-2.0 * std::f64::consts::PI * TENSION_HIGHPASS_HZ * dt);
        let g = self.spec.control.gains.tension_gain;
        for (i, c) in sol.cables.iter().enumerate() {
            let cab = &c.cable;
            let d = 1e-3;
            let Ok(longer) = crate::mechanics::cable::solve_from_length(
                cab.span_m,
                cab.rise_m,
                &cab.params,
                cab.unstretched_length_m + d,
                Some((cab.horizontal_tension_n, cab.vertical_force_body_n)),
            ) else {
                continue;
            };
            let mut flex = d / (cab.tension_anchor_n() - longer.tension_anchor_n()).max(1e-9);
            if let Some((b, _)) = self.backstay[i] {
                flex += b;
            }
            let err = now.cables[i].tension_anchor_n - cab.tension_anchor_n();
            let lp = self.tension_lp_n[i].get_or_insert(err);
            *lp += (err - *lp) * a;
            let hp = err - *lp;
            let p = &mut self.payout_m[i];
            *p += dt * (g * w1 * flex * hp - *p / PAYOUT_LEAK_S);
            *p = p.clamp(
                -self.spec.control.max_correction_m,
                self.spec.control.max_correction_m,
            );
        }
    }

    /// `J = ∂L0/∂pose` at the inverse solver's last solution (N × dof).
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let n = self.system.cables.len();
        let mut j = DMatrix::zeros(n, self.dof);
        for c in 0..self.dof {
            let mut m = Motion::default();
            if c < 3 {
                m.velocity_m_s[c] = 1.0;
            } else {
                m.angular_velocity_rad_s[c - 3] = 1.0;
            }
            let col = self
                .inverse
                .length_rates(&m, (Vector3::zeros(), Vector3::zeros()))?;
            for r in 0..n {
                j[(r, c)] = col[r];
            }
        }
        Some(j)
    }

    /// One controller update at `t`: scores the model against the command, makes the next
    /// interval's winch commands and runs the servos over it.
    fn update(&mut self, t: f64) -> Result<()> {
        // The last interval ends with the run.
        let dt = (1.0 / self.spec.control.rate_hz).min(self.spec.sim.duration_s - t);
        // The score: the true cabin against the trajectory.
        let now = self.run.snapshot();
        let (pose, motion, sky) = self.spec.trajectory.at_sky(t);
        let e = (now.pose.position_m - pose.position_m).norm();
        let tilt = rotation_between(&pose.orientation, &now.pose.orientation).norm();
        self.errors.push(e);
        let s = &mut self.summary;
        s.feed_error_rms_m += e * e;
        s.feed_error_max_m = s.feed_error_max_m.max(e);
        s.tilt_error_rms_rad += tilt * tilt;
        s.tilt_error_max_rad = s.tilt_error_max_rad.max(tilt);
        // Feedforward: the inverse problem with the trajectory's motion.
        let (sol, _) = solve_at(
            &mut self.inverse,
            &self.spec.trajectory,
            &pose,
            &motion,
            sky,
        );
        let mut speeds = vec![0.0; self.feedforward_m.len()];
        let mut gains = None;
        match sol {
            Ok(sol) => {
                self.feedforward_m = winch_lengths(&sol, &self.backstay);
                if let Some(r) = exact_rates(&self.inverse, &self.spec.trajectory, t, &motion) {
                    speeds = r;
                }
                if self.spec.control.mode == ControlMode::Feedback {
                    gains = self.gains(&sol).zip(self.jacobian());
                    if self.spec.control.gains.tension_gain > 0.0 {
                        self.tension_feedback(&sol, &now, dt);
                    }
                }
            }
            Err(e) => {
                self.summary.held += 1;
                if self.summary.first_held.is_none() {
                    self.summary.first_held = Some((t, e.to_string()));
                }
            }
        }
        // Feedback from the newest measurement that has arrived.
        let latency = self.spec.control.measurement.latency_s;
        let mut newest = None;
        while let Some(m) = self.pending.front() {
            if m.t_s + latency <= t + 1e-9 {
                newest = self.pending.pop_front();
            } else {
                break;
            }
        }
        if let (Some(m), Some((g, j))) = (newest, gains) {
            let h = match &self.last_used {
                Some(prev) => m.t_s - prev.t_s,
                None => 0.0,
            };
            if h > 0.0 {
                let prev = self.last_used.as_ref().map_or(&m.error, |p| &p.error);
                let raw = (&m.error - prev) / h;
                let a = 1.0 - libm::exp(-2.0 * std::f64::consts::PI * DERIVATIVE_FILTER_HZ * h);
                self.derivative += (raw - &self.derivative) * a;
            }
            let saturated = self
                .stats
                .iter()
                .zip(&self.winches)
                .any(|(_, w)| w.speed_m_s.abs() >= self.spec.control.servo.max_speed_m_s);
            let step = &m.error * h.max(0.0);
            let integral = if saturated {
                self.integral.clone()
            } else {
                &self.integral + &step
            };
            let raw = &g.p * &m.error + &g.i * &integral;
            // Two first-order low-pass stages at the correction's corner frequency.
            let fc = CORRECTION_FILTER_HZ;
            let a = 1.0 - libm::exp(-2.0 * std::f64::consts::PI * fc * h.max(0.0));
            self.smooth[0] += (&raw - &self.smooth[0]) * a;
            let first = self.smooth[0].clone();
            self.smooth[1] += (first - &self.smooth[1]) * a;
            let u = self.smooth[1].clone() + &g.d * &self.derivative;
            let mut dl = &j * u;
            let big = dl.amax();
            let max = self.spec.control.max_correction_m;
            if big > max {
                dl *= max / big;
                self.summary.clamped += 1;
            } else {
                self.integral = integral;
            }
            self.corrections_m = dl.iter().copied().collect();
            self.last_used = Some(m);
        }
        // The servos over the interval, their lengths handed to the model.
        if dt <= 1e-9 {
            return Ok(());
        }
        let knots = (dt / KNOT_MAX_S).ceil().max(1.0) as usize;
        let h = dt / knots as f64;
        let servo = self.spec.control.servo;
        let mut lengths = vec![0.0; self.winches.len()];
        for k in 1..=knots {
            for (i, w) in self.winches.iter_mut().enumerate() {
                // The target moves on at the feedforward speed through the interval.
                let target = self.feedforward_m[i]
                    + self.corrections_m[i]
                    + self.payout_m[i]
                    + speeds[i] * ((k - 1) as f64 * h);
                servo.advance(w, target, speeds[i], h, &mut self.stats[i]);
                lengths[i] = w.length_m;
            }
            self.run.command(t + k as f64 * h, &lengths)?;
        }
        Ok(())
    }

    /// Runs the loop up to `t_out` (measurements and updates due on the way, a measurement
    /// before an update at the same instant).
    fn advance(&mut self, t_out: f64) -> Result<()> {
        let eps = 1e-9 * t_out.abs().max(1.0);
        let rate = self.spec.control.rate_hz;
        let meas = self.spec.control.measurement.rate_hz;
        let feedback = self.spec.control.mode == ControlMode::Feedback;
        loop {
            let t_tick = self.tick as f64 / rate;
            let t_meas = if feedback {
                self.measurement as f64 / meas
            } else {
                f64::INFINITY
            };
            let t = t_tick.min(t_meas);
            if t > t_out + eps || t > self.spec.sim.duration_s + eps {
                break;
            }
            self.run.advance_to(t)?;
            if t_meas <= t_tick + eps {
                self.measure(t);
                self.measurement += 1;
            } else {
                self.update(t)?;
                self.tick += 1;
            }
        }
        self.run.advance_to(t_out)
    }
}

impl Iterator for ClosedLoopRun {
    type Item = Result<LoopSample>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.failed || self.next_out >= self.outputs {
            return None;
        }
        let t = self.next_out as f64 * self.spec.sim.output_step_s;
        if let Err(e) = self.advance(t) {
            self.failed = true;
            return Some(Err(e));
        }
        self.next_out += 1;
        let sim = self.run.snapshot();
        let cmd = self.commanded(t);
        let feed_error_m = (sim.pose.position_m - cmd.position_m).norm();
        let tilt_error_rad = rotation_between(&cmd.orientation, &sim.pose.orientation).norm();
        Some(Ok(LoopSample {
            feed_error_m,
            tilt_error_rad,
            commanded_pose: cmd,
            commanded_lengths_m: self
                .feedforward_m
                .iter()
                .zip(&self.corrections_m)
                .map(|(a, b)| a + b)
                .collect(),
            winch_lengths_m: self.winches.iter().map(|w| w.length_m).collect(),
            winch_speeds_m_s: self.winches.iter().map(|w| w.speed_m_s).collect(),
            corrections_m: self.corrections_m.clone(),
            sim,
        }))
    }
}
