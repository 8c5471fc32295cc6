//! A time-domain simulation of the cabin on its cables: the lumped model started at rest in its
//! equilibrium, driven by the winches' commanded lengths (piecewise linear in time) and external
//! loads on the cabin, integrated with generalised-α steps under error control, sampled at a
//! fixed output step (or the quasi-static model, [`crate::dynamics::quasi`], with explicit
//! Runge–Kutta steps under the same control). Streams: [`SimulationRun`] yields one
//! [`SimSample`] at a time.

use nalgebra::{Vector3, Vector6};

use crate::dynamics::build::{DEFAULT_DAMPING_RATIO, DEFAULT_SEGMENTS, Segments, lumped_at};
use crate::dynamics::integrate::{Alpha, Drive, StepFailure, Tolerance, Work, step};
use crate::dynamics::lumped::Lumped;
use crate::dynamics::modes::{CoupledMode, ModesReport, coupled_modes};
use crate::dynamics::quasi::QuasiStatic;
use crate::error::{FieldPath, Result, SolverError, finite, positive};
use crate::mechanics::forward::ForwardSolver;
use crate::mechanics::inverse::InverseSolver;
use crate::mechanics::solution::Solution;
use crate::system::{Motion, Pose, System};

/// Piecewise-linear winch commands: at `t_s[k]` every cable's commanded unstretched length is
/// `lengths_m[k]` (with a backstay: the span's length at the start's anchor tension); held
/// before the first and after the last instant.
#[derive(Debug, Clone, PartialEq)]
pub struct WinchSchedule {
    /// Instants, s, strictly increasing.
    pub t_s: Vec<f64>,
    /// One row of lengths per instant, one length per cable, m.
    pub lengths_m: Vec<Vec<f64>>,
}

/// A piecewise-linear external load on the cabin (world frame, about its centre of mass).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadSeries {
    /// Instants, s, strictly increasing.
    pub t_s: Vec<f64>,
    /// Force at each instant, N.
    pub force_n: Vec<Vector3<f64>>,
    /// Moment at each instant, N·m.
    pub moment_n_m: Vec<Vector3<f64>>,
}

/// What a simulation is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationSpec {
    /// Where the search for the starting equilibrium begins (default: the system's home pose).
    pub initial_pose: Option<Pose>,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Interval of the samples, s.
    pub output_step_s: f64,
    /// The winches (absent: the lengths of the initial pose's equilibrium, held).
    pub winches: Option<WinchSchedule>,
    /// External load on the cabin.
    pub loads: Option<LoadSeries>,
    /// Damping ratio of the segments' axial modes (structural damping; 0: none).
    pub damping_ratio: f64,
    /// Spectral radius of the integrator at infinite frequency (1: no numerical damping).
    pub rho_inf: f64,
    /// Segment counts.
    pub segments: Segments,
    /// Local error tolerances of the step control.
    pub tolerance: Tolerance,
    /// Largest step, s.
    pub max_step_s: f64,
    /// Whether samples carry every cable's node positions.
    pub curves: bool,
    /// Most integration steps (accepted and rejected) the run may take: past them it stops with
    /// an error (the metered bound of its work; at most [`STEPS_MAX`]).
    pub max_steps: usize,
    /// Whether samples carry the commanded equilibrium: the catenary model's static
    /// equilibrium for the commanded lengths at the sample's instant (the forward problem, warm
    /// from the previous sample; with a backstay, the spans take in `(L_b/EA)(T − T₀)` as in
    /// the dynamic model).
    pub commanded: bool,
    /// The cable model integrated.
    pub model: PlantModel,
}

/// The cable model a run integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlantModel {
    /// The lumped-mass model ([`crate::dynamics::lumped`]): the cables' own dynamics.
    #[default]
    Dynamic,
    /// The cabin on quasi-static catenaries ([`crate::dynamics::quasi`]).
    QuasiStatic,
}

/// The step control's default tolerances: 0.1 mm and 10 µrad of local error per step (the
/// cabin's position then follows a converged run to about a millimetre over minutes: the
/// dynamics tests).
pub const DEFAULT_TOLERANCE: Tolerance = Tolerance {
    position_m: 1e-4,
    rotation_rad: 1e-5,
};

/// Longest simulated time, s.
pub const DURATION_MAX_S: f64 = 3600.0;
/// Most samples of one run.
pub const SAMPLES_MAX: usize = 100_000;
/// Smallest step the control may take, s (below it the run stops with an error).
pub const STEP_MIN_S: f64 = 1e-5;
/// Points of a quasi-static cable's curve in a sample (with `curves`).
pub const QUASI_CURVE_POINTS: usize = 33;
/// Most integration steps of one run (the bound of its work).
pub const STEPS_MAX: usize = 2_000_000;

impl SimulationSpec {
    /// The defaults around `duration_s` and `output_step_s`.
    pub fn new(duration_s: f64, output_step_s: f64) -> Self {
        SimulationSpec {
            initial_pose: None,
            duration_s,
            output_step_s,
            winches: None,
            loads: None,
            damping_ratio: DEFAULT_DAMPING_RATIO,
            rho_inf: 0.9,
            segments: DEFAULT_SEGMENTS,
            tolerance: DEFAULT_TOLERANCE,
            max_step_s: 0.05,
            curves: false,
            max_steps: STEPS_MAX,
            commanded: false,
            model: PlantModel::Dynamic,
        }
    }

    /// Number of samples (the first at 0, the last at or just before the end).
    pub fn sample_count(&self) -> usize {
        (self.duration_s / self.output_step_s * (1.0 + 1e-12)).floor() as usize + 1
    }

    /// Checks every number against `system` (errors name the field).
    pub fn validate(&self, system: &System) -> Result<()> {
        positive("duration_s", self.duration_s)?;
        if self.duration_s > DURATION_MAX_S {
            return Err(SolverError::invalid(
                "duration_s",
                format!("at most {DURATION_MAX_S} s"),
            ));
        }
        positive("output_step_s", self.output_step_s)?;
        if self.duration_s / self.output_step_s > (SAMPLES_MAX - 1) as f64 {
            return Err(SolverError::invalid(
                "output_step_s",
                format!("gives more than {SAMPLES_MAX} samples over duration_s"),
            ));
        }
        let n = system.cables.len();
        if let Some(w) = &self.winches {
            let at = FieldPath::new("winches");
            series_times(&w.t_s, at.clone().key("t_s"))?;
            if w.lengths_m.len() != w.t_s.len() {
                return Err(SolverError::invalid(
                    at.key("unstretched_lengths_m"),
                    format!("needs one row per instant of t_s ({})", w.t_s.len()),
                ));
            }
            for (k, row) in w.lengths_m.iter().enumerate() {
                let f = at.clone().key("unstretched_lengths_m").at(k);
                if row.len() != n {
                    return Err(SolverError::invalid(
                        f,
                        format!("needs one length per cable ({n})"),
                    ));
                }
                for (i, l) in row.iter().enumerate() {
                    positive(f.clone().at(i), *l)?;
                }
            }
        }
        if let Some(l) = &self.loads {
            let at = FieldPath::new("loads");
            series_times(&l.t_s, at.clone().key("t_s"))?;
            for (name, len) in [
                ("force_n", l.force_n.len()),
                ("moment_n_m", l.moment_n_m.len()),
            ] {
                if len != l.t_s.len() {
                    return Err(SolverError::invalid(
                        at.clone().key(name),
                        format!("needs one vector per instant of t_s ({})", l.t_s.len()),
                    ));
                }
            }
            for (k, v) in l.force_n.iter().chain(&l.moment_n_m).enumerate() {
                if !v.iter().all(|x| x.is_finite() && x.abs() <= 1e9) {
                    let (name, i) = if k < l.force_n.len() {
                        ("force_n", k)
                    } else {
                        ("moment_n_m", k - l.force_n.len())
                    };
                    return Err(SolverError::invalid(
                        at.key(name).at(i),
                        "must hold finite numbers of at most 1e9",
                    ));
                }
            }
        }
        let d = FieldPath::new("damping");
        finite(d.clone().key("structural_ratio"), self.damping_ratio)?;
        if !(0.0..=10.0).contains(&self.damping_ratio) {
            return Err(SolverError::invalid(
                d.key("structural_ratio"),
                "must lie in [0, 10]",
            ));
        }
        if !(0.0..=1.0).contains(&self.rho_inf) {
            return Err(SolverError::invalid(
                d.key("numerical_rho_inf"),
                "must lie in [0, 1]",
            ));
        }
        let step = FieldPath::new("step");
        positive(step.clone().key("max_step_s"), self.max_step_s)?;
        if self.max_step_s > 1.0 {
            return Err(SolverError::invalid(step.key("max_step_s"), "at most 1 s"));
        }
        positive(
            step.clone().key("position_tolerance_m"),
            self.tolerance.position_m,
        )?;
        positive(
            step.clone().key("rotation_tolerance_rad"),
            self.tolerance.rotation_rad,
        )?;
        if let Segments::Converged {
            max_frequency_hz,
            tolerance,
        } = self.segments
        {
            let seg = FieldPath::new("segments");
            positive(seg.clone().key("max_frequency_hz"), max_frequency_hz)?;
            positive(seg.key("tolerance"), tolerance)?;
        }
        Ok(())
    }
}

fn series_times(t: &[f64], at: FieldPath) -> Result<()> {
    if t.is_empty() {
        return Err(SolverError::invalid(at, "needs at least one instant"));
    }
    for (k, x) in t.iter().enumerate() {
        finite(at.clone().at(k), *x)?;
        if k > 0 && *x <= t[k - 1] {
            return Err(SolverError::invalid(at.at(k), "instants must increase"));
        }
    }
    Ok(())
}

/// Where `t` falls in `ts`: `(k, f)` with the value `(1 − f) y[k] + f y[k+1]` (held outside).
fn locate(ts: &[f64], t: f64) -> (usize, f64) {
    let n = ts.len();
    if n == 1 || t <= ts[0] {
        return (0, 0.0);
    }
    if t >= ts[n - 1] {
        return (n - 1, 0.0);
    }
    let k = ts.partition_point(|&x| x <= t).saturating_sub(1).min(n - 2);
    (k, (t - ts[k]) / (ts[k + 1] - ts[k]))
}

/// The winches and loads of a spec as a [`Drive`].
#[derive(Debug)]
struct Schedule {
    winches: WinchSchedule,
    loads: Option<LoadSeries>,
    /// A second load added to `loads` (the closed loop's wind).
    extra: Option<LoadSeries>,
}

impl Schedule {
    /// The first instant after `t` (by more than a nanosecond) where a winch command or a load
    /// changes slope: steps end there, so that no pulse falls between two steps.
    fn next_knot(&self, t: f64) -> Option<f64> {
        let after = |ts: &[f64]| {
            let k = ts.partition_point(|&x| x <= t + 1e-9);
            ts.get(k).copied()
        };
        [
            after(&self.winches.t_s),
            self.loads.as_ref().and_then(|l| after(&l.t_s)),
            self.extra.as_ref().and_then(|l| after(&l.t_s)),
        ]
        .into_iter()
        .flatten()
        .reduce(f64::min)
    }
}

/// The value of the piecewise-linear `series` at `t` (force, moment).
fn series_at(l: &LoadSeries, t: f64) -> Vector6<f64> {
    let mut out = Vector6::zeros();
    let (k, f) = locate(&l.t_s, t);
    let k1 = (k + 1).min(l.t_s.len() - 1);
    let force = l.force_n[k] * (1.0 - f) + l.force_n[k1] * f;
    let moment = l.moment_n_m[k] * (1.0 - f) + l.moment_n_m[k1] * f;
    out.fixed_rows_mut::<3>(0).copy_from(&force);
    out.fixed_rows_mut::<3>(3).copy_from(&moment);
    out
}

impl Drive for Schedule {
    fn winches(&self, t: f64, lengths: &mut [f64]) {
        let w = &self.winches;
        let (k, f) = locate(&w.t_s, t);
        for i in 0..lengths.len() {
            let a = w.lengths_m[k][i];
            let b = w.lengths_m.get(k + 1).map_or(a, |r| r[i]);
            lengths[i] = a + (b - a) * f;
        }
    }
    fn load(&self, t: f64) -> Vector6<f64> {
        let mut out = Vector6::zeros();
        for l in self.loads.iter().chain(&self.extra) {
            out += series_at(l, t);
        }
        out
    }
}

/// One cable in a sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SimCable {
    /// The span's unstretched length, m (with a backstay: including what the pulley fed).
    pub unstretched_length_m: f64,
    /// Tension at the cabin, N.
    pub tension_body_n: f64,
    /// Tension at the anchor, N.
    pub tension_anchor_n: f64,
    /// Smallest tension of any of its segments, N (0: slack somewhere along the cable).
    pub min_segment_tension_n: f64,
    /// Node positions from the cabin to the anchor, when asked for.
    pub points_m: Option<Vec<Vector3<f64>>>,
}

/// One sample of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSample {
    /// Time, s.
    pub t_s: f64,
    /// The cabin's pose.
    pub pose: Pose,
    /// Its velocity, m/s.
    pub velocity_m_s: Vector3<f64>,
    /// Its angular velocity, world, rad/s.
    pub angular_velocity_rad_s: Vector3<f64>,
    /// Every cable.
    pub cables: Vec<SimCable>,
    /// The commanded equilibrium at this instant, when asked for (`None` also when the forward
    /// problem found none: the commanded lengths hold no equilibrium near the last one).
    pub commanded: Option<Pose>,
}

/// How the run went so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunStats {
    /// Accepted steps.
    pub steps: usize,
    /// Steps rejected by the error control or for want of convergence.
    pub rejected: usize,
    /// Newton iterations over all accepted steps.
    pub newton_iterations: usize,
    /// Smallest and largest accepted step, s.
    pub min_step_s: f64,
    /// Largest accepted step, s.
    pub max_step_s: f64,
    /// Largest scaled local error estimate accepted (≤ 1).
    pub max_error: f64,
}

/// A simulation in progress: an iterator of samples.
#[derive(Debug)]
pub struct SimulationRun {
    plant: Plant,
    drive: Schedule,
    spec: SimulationSpec,
    t: f64,
    h: f64,
    next: usize,
    samples: usize,
    stats: RunStats,
    failed: bool,
    forward: Option<ForwardSolver>,
    /// Every cable's backstay `(L_b/EA, T₀)`.
    backstays: Vec<Option<(f64, f64)>>,
    /// The starting equilibrium's pose (the lumped model's own).
    pub start: Pose,
    /// Segment count of every cable at the start (empty for the quasi-static model).
    pub segments: Vec<usize>,
}

/// The model a run integrates, and its integrator's state.
#[derive(Debug)]
enum Plant {
    Lumped {
        model: Box<Lumped>,
        alpha: Alpha,
        work: Box<Work>,
    },
    Quasi(Box<QuasiStatic>),
}

/// The stated approximations of the dynamic model (for answers).
pub const APPROXIMATIONS: [&str; 6] = [
    "cables as chains of lumped masses joined by axial spring-dampers that carry no \
     compression (no bending or torsional stiffness), gravity on every node; no air drag or \
     added mass",
    "segment damping on the strain rate of the stretched length, B = ζ·ΔL·√(EA·μ) (MoorDyn's \
     BA = −ζ), none while slack",
    "a winch changes the anchor segment's unstretched length; the segment is split past 1.5 \
     and merged below 0.5 nominal lengths; material fed in enters at rest (its momentum flux \
     is neglected)",
    "a backstay is a massless spring in series with the anchor segment: a commanded length is \
     the span's unstretched length at the start's anchor tension",
    "the cabin is a rigid body carrying the half segment at each attachment; within a step its \
     rotation is a rotation vector about the step's start attitude (error of order h²·|ω|²)",
    "generalised-α time steps (second order) with Newton on every step and step control on \
     the cabin's local position and rotation error (Zienkiewicz–Xie estimate)",
];

/// The catenary model's equilibrium a run starts from: the forward problem for the first
/// commanded lengths from `initial_pose` (default the system's home pose); without winches, the
/// inverse problem at `initial_pose`. A system's own refusals name `system`, the forward
/// problem's `winches`.
pub fn start_solution(system: &System, spec: &SimulationSpec) -> Result<Solution> {
    let pose = spec
        .initial_pose
        .clone()
        .unwrap_or_else(|| system.default_pose());
    match &spec.winches {
        Some(w) => ForwardSolver::new(system.clone())
            .map_err(|e| e.under("system"))?
            .solve(&w.lengths_m[0], Some(&pose))
            .map_err(|e| e.under("winches")),
        None => InverseSolver::new(system.clone())
            .map_err(|e| e.under("system"))?
            .solve(&pose, &Motion::default()),
    }
}

impl SimulationRun {
    /// Validates `spec`, finds the starting equilibrium ([`start_solution`]) and builds the
    /// model.
    pub fn new(system: &System, spec: SimulationSpec) -> Result<Self> {
        system.validate()?;
        spec.validate(system)?;
        let solution = start_solution(system, &spec)?;
        Self::from_start(system, spec, &solution)
    }

    /// [`SimulationRun::new`] from the catenary equilibrium `solution` that
    /// [`start_solution`] found for `system` and `spec` (both already validated): for a caller
    /// that needed the start first (to bound the work).
    pub fn from_start(system: &System, spec: SimulationSpec, solution: &Solution) -> Result<Self> {
        let winches = spec.winches.clone().unwrap_or_else(|| WinchSchedule {
            t_s: vec![0.0],
            lengths_m: vec![solution.unstretched_lengths_m()],
        });
        let (plant, start, segments, backstays) = match spec.model {
            PlantModel::Dynamic => {
                let model = lumped_at(system, solution, spec.segments, spec.damping_ratio)?;
                let start = Pose {
                    position_m: model.body.p,
                    orientation: model.body.q,
                };
                let segments = model.cables.iter().map(|c| c.seg.len()).collect();
                let backstays = model
                    .cables
                    .iter()
                    .map(|c| c.backstay.map(|(lb, t0)| (lb / c.ea, t0)))
                    .collect();
                let plant = Plant::Lumped {
                    model: Box::new(model),
                    alpha: Alpha::new(spec.rho_inf),
                    work: Box::default(),
                };
                (plant, start, segments, backstays)
            }
            PlantModel::QuasiStatic => {
                let q = QuasiStatic::at_rest(system, solution);
                let backstays = q.backstays();
                (
                    Plant::Quasi(Box::new(q)),
                    solution.pose.clone(),
                    Vec::new(),
                    backstays,
                )
            }
        };
        let forward = if spec.commanded {
            let mut f = ForwardSolver::new(system.clone())?;
            f.solve(&winches.lengths_m[0], Some(&solution.pose))?;
            Some(f)
        } else {
            None
        };
        let samples = spec.sample_count();
        Ok(SimulationRun {
            drive: Schedule {
                winches,
                loads: spec.loads.clone(),
                extra: None,
            },
            h: spec.max_step_s.min(0.01),
            spec,
            plant,
            t: 0.0,
            next: 0,
            samples,
            stats: RunStats::default(),
            failed: false,
            forward,
            backstays,
            start,
            segments,
        })
    }

    /// The lumped model now (`None`: the run integrates the quasi-static model).
    pub fn model(&self) -> Option<&Lumped> {
        match &self.plant {
            Plant::Lumped { model, .. } => Some(model),
            Plant::Quasi(_) => None,
        }
    }

    /// The quasi-static model now (`None`: the run integrates the lumped model).
    pub fn quasi_static(&self) -> Option<&QuasiStatic> {
        match &self.plant {
            Plant::Quasi(q) => Some(q),
            Plant::Lumped { .. } => None,
        }
    }

    /// Degrees of freedom of the model integrated.
    pub fn dof(&self) -> usize {
        match &self.plant {
            Plant::Lumped { model, .. } => {
                6 + 3 * model.cables.iter().map(|c| c.x.len()).sum::<usize>()
            }
            Plant::Quasi(q) => {
                if q.rigid() {
                    6
                } else {
                    3
                }
            }
        }
    }

    /// Every cable's backstay `(L_b/EA, T₀)` (the anchor tension it was settled at).
    pub fn backstays(&self) -> &[Option<(f64, f64)>] {
        &self.backstays
    }

    /// The run's statistics so far.
    pub fn stats(&self) -> RunStats {
        self.stats
    }

    /// Number of samples the run yields.
    pub fn len(&self) -> usize {
        self.samples
    }

    /// True when it yields none (never: the first sample is at 0).
    pub fn is_empty(&self) -> bool {
        self.samples == 0
    }

    /// The spec.
    pub fn spec(&self) -> &SimulationSpec {
        &self.spec
    }

    /// The lumped model, to set its state before the first step (a run that starts in motion;
    /// `None` for the quasi-static model: [`SimulationRun::set_body_motion`]).
    pub fn model_mut(&mut self) -> Option<&mut Lumped> {
        match &mut self.plant {
            Plant::Lumped { model, .. } => Some(model),
            Plant::Quasi(_) => None,
        }
    }

    /// Sets the cabin's velocity and angular velocity (world) before the first step.
    pub fn set_body_motion(&mut self, v: Vector3<f64>, w: Vector3<f64>) {
        match &mut self.plant {
            Plant::Lumped { model, .. } => {
                model.body.v = v;
                if model.rigid() {
                    model.body.w = w;
                }
            }
            Plant::Quasi(q) => {
                q.v = v;
                if q.rigid() {
                    q.w = w;
                }
            }
        }
    }

    /// The simulated time reached, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Adds `load` to the spec's loads (a second piecewise-linear series: the closed loop's
    /// wind; its instants end steps as the spec's do).
    pub fn with_extra_load(mut self, load: LoadSeries) -> Self {
        self.drive.extra = Some(load);
        self
    }

    /// Commands every winch to `lengths` at `t` (after the last commanded instant: later
    /// than it by more than a nanosecond, else `Err`), linearly from the last command: for a
    /// caller that decides the commands as the run goes (the closed loop). Commands must be
    /// given ahead of [`SimulationRun::advance_to`].
    pub fn command(&mut self, t: f64, lengths: &[f64]) -> Result<()> {
        let w = &mut self.drive.winches;
        let last = w.t_s.last().copied().unwrap_or(f64::NEG_INFINITY);
        if t.is_nan() || t <= last + 1e-9 || lengths.len() != self.backstays.len() {
            return Err(SolverError::invalid(
                "winches",
                format!("a command at t = {t} s must follow the last one (t = {last} s)"),
            ));
        }
        if !lengths.iter().all(|l| l.is_finite() && *l > 0.0) {
            return Err(SolverError::invalid(
                "winches",
                format!("commanded lengths must be positive at t = {t} s"),
            ));
        }
        w.t_s.push(t);
        w.lengths_m.push(lengths.to_vec());
        Ok(())
    }

    /// Drops the winch commands no step from `t` on needs (all before the last one at or
    /// before `t`): a caller commanding as it goes ([`SimulationRun::command`]) keeps the
    /// schedule short over a long run.
    pub fn forget_commands_before(&mut self, t: f64) {
        let w = &mut self.drive.winches;
        let keep_from = w.t_s.partition_point(|&x| x <= t).saturating_sub(1);
        if keep_from > 0 {
            w.t_s.drain(..keep_from);
            w.lengths_m.drain(..keep_from);
        }
    }

    /// Integrates up to `t` (at or after [`SimulationRun::time`]); after an error the run
    /// stays failed.
    pub fn advance_to(&mut self, t: f64) -> Result<()> {
        if self.failed {
            return Err(SolverError::Stopped {
                reason: "the simulation failed earlier".into(),
            });
        }
        let r = self.advance(t);
        if r.is_err() {
            self.failed = true;
        } else {
            self.t = t.max(self.t);
        }
        r
    }

    /// The sample of the current state (for a caller stepping with
    /// [`SimulationRun::advance_to`]).
    pub fn snapshot(&mut self) -> SimSample {
        self.sample()
    }

    /// The sample of the current state.
    fn sample(&mut self) -> SimSample {
        let commanded = match self.forward.as_mut() {
            Some(f) => {
                let mut l = vec![0.0; self.backstays.len()];
                self.drive.winches(self.t, &mut l);
                commanded_equilibrium(f, &self.backstays, &l)
            }
            None => None,
        };
        let (pose, velocity_m_s, angular_velocity_rad_s, cables) = match &mut self.plant {
            Plant::Lumped { model, .. } => {
                let m = &**model;
                let cfg = m.config();
                let forces = m.evaluate(&cfg, self.spec.damping_ratio > 0.0, None);
                let levers = m.levers(&m.body.q);
                let cables = m
                    .cables
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        let t = &forces.tension[i];
                        let ta = *t.last().unwrap_or(&0.0);
                        SimCable {
                            unstretched_length_m: c.unstretched_length_m(ta),
                            tension_body_n: t[0],
                            tension_anchor_n: ta,
                            min_segment_tension_n: t.iter().fold(f64::INFINITY, |m, x| m.min(*x)),
                            points_m: self.spec.curves.then(|| {
                                let mut pts = Vec::with_capacity(c.x.len() + 2);
                                pts.push(m.body.p + levers[i]);
                                pts.extend(c.x.iter().copied());
                                pts.push(c.anchor);
                                pts
                            }),
                        }
                    })
                    .collect();
                let pose = Pose {
                    position_m: m.body.p,
                    orientation: m.body.q,
                };
                (pose, m.body.v, m.body.w, cables)
            }
            Plant::Quasi(q) => {
                // The state was reached by a step whose stages solved these cables: they solve.
                let solved = q.cables_at(self.t, &self.drive).unwrap_or_default();
                let cables = solved
                    .iter()
                    .map(|c| SimCable {
                        unstretched_length_m: c.cable.unstretched_length_m,
                        tension_body_n: c.cable.tension_body_n(),
                        tension_anchor_n: c.cable.tension_anchor_n(),
                        min_segment_tension_n: c.cable.tension_min_n(),
                        points_m: self.spec.curves.then(|| c.curve_world(QUASI_CURVE_POINTS)),
                    })
                    .collect();
                (q.pose(), q.v, q.w, cables)
            }
        };
        SimSample {
            t_s: self.t,
            pose,
            velocity_m_s,
            angular_velocity_rad_s,
            cables,
            commanded,
        }
    }

    /// Integrates up to `t_end`.
    fn advance(&mut self, t_end: f64) -> Result<()> {
        let damping = self.spec.damping_ratio > 0.0;
        let cap = self.spec.max_steps.min(STEPS_MAX);
        // Within a nanosecond (relative to the instant) is on it: no sliver steps, whose
        // β h² would turn rounding into accelerations.
        let eps = 1e-9 * t_end.abs().max(1.0);
        // The order of the local error estimate (the step's growth with the error).
        let order = match self.plant {
            Plant::Lumped { .. } => 3.0,
            Plant::Quasi(_) => 5.0,
        };
        while t_end - self.t > eps {
            if self.stats.steps + self.stats.rejected >= cap {
                return Err(SolverError::Stopped {
                    reason: format!(
                        "the step control needed more than {cap} steps by t = {:.3} s (looser \
                         step tolerances, a shorter duration_s or fewer segments)",
                        self.t
                    ),
                });
            }
            let remaining = t_end - self.t;
            let mut h = self.h.min(self.spec.max_step_s);
            // Steps end at the inputs' knots, and never leave a sliver before an instant.
            // (A gap just over one step is split in two rather than leaving a sliver.)
            let fit = |h: f64, gap: f64| {
                if gap <= h {
                    gap
                } else if gap < 1.1 * h {
                    0.5 * gap
                } else {
                    h
                }
            };
            if let Some(k) = self.drive.next_knot(self.t)
                && k < t_end - eps
            {
                h = fit(h, k - self.t);
            }
            h = fit(h, remaining);
            let r = match &mut self.plant {
                Plant::Lumped { model, alpha, work } => step(
                    model,
                    self.t,
                    h,
                    alpha,
                    &self.drive,
                    damping,
                    &self.spec.tolerance,
                    work,
                ),
                Plant::Quasi(q) => q.step(self.t, h, &self.drive, &self.spec.tolerance),
            };
            match r {
                Ok(rep) if rep.error <= 1.0 => {
                    self.t += h;
                    if (t_end - self.t).abs() <= eps {
                        self.t = t_end;
                    }
                    let s = &mut self.stats;
                    s.steps += 1;
                    s.newton_iterations += rep.iterations;
                    s.min_step_s = if s.steps == 1 { h } else { s.min_step_s.min(h) };
                    s.max_step_s = s.max_step_s.max(h);
                    s.max_error = s.max_error.max(rep.error);
                    // Grow by at most 2 (a step cut short by an output instant keeps the old h).
                    let grow = if rep.error > 0.0 {
                        (0.9 * rep.error.powf(-1.0 / order)).min(2.0)
                    } else {
                        2.0
                    };
                    self.h = (self.h.max(h) * grow.max(1.0)).min(self.spec.max_step_s);
                    if rep.error > 0.5 {
                        self.h = h * grow;
                    }
                }
                Ok(rep) => {
                    // Error too large: the step was undone; retried shorter.
                    self.stats.rejected += 1;
                    self.h = h * (0.9 * rep.error.powf(-1.0 / order)).max(0.2);
                    if self.h < STEP_MIN_S {
                        return Err(SolverError::NoConvergence {
                            reason: format!(
                                "the simulation's error control needed a step below \
                                 {STEP_MIN_S} s at t = {:.4} s",
                                self.t
                            ),
                            residual: rep.error,
                            iterations: self.stats.steps,
                        });
                    }
                }
                Err(StepFailure::NoConvergence) | Err(StepFailure::NotFinite) => {
                    self.stats.rejected += 1;
                    self.h = h * 0.25;
                    if self.h < STEP_MIN_S {
                        return Err(SolverError::NoConvergence {
                            reason: format!(
                                "the simulation's step did not converge at t = {:.4} s even \
                                 with a {STEP_MIN_S} s step",
                                self.t
                            ),
                            residual: 0.0,
                            iterations: self.stats.steps,
                        });
                    }
                }
            }
        }
        Ok(())
    }
}

/// The forward problem's equilibrium for commanded lengths `cmd`: with backstays, the spans'
/// lengths `cmd + (L_b/EA)(T_anchor − T₀)` by fixed-point iteration on the anchor tensions
/// (`L_b/EA` is about 10⁻⁶ per kN: three or four solves).
fn commanded_equilibrium(
    f: &mut ForwardSolver,
    backstays: &[Option<(f64, f64)>],
    cmd: &[f64],
) -> Option<Pose> {
    let mut lengths = cmd.to_vec();
    let mut pose = None;
    for _ in 0..8 {
        let sol = f.solve(&lengths, None).ok()?;
        let mut change: f64 = 0.0;
        for (i, b) in backstays.iter().enumerate() {
            if let Some((cb, t0)) = *b {
                let l = cmd[i] + cb * (sol.cables[i].cable.tension_anchor_n() - t0);
                change = change.max((l - lengths[i]).abs());
                lengths[i] = l;
            }
        }
        pose = Some(sol.pose);
        if change < 1e-7 {
            break;
        }
    }
    pose
}

impl Iterator for SimulationRun {
    type Item = Result<SimSample>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.failed || self.next >= self.samples {
            return None;
        }
        let t_out = self.next as f64 * self.spec.output_step_s;
        if let Err(e) = self.advance(t_out) {
            self.failed = true;
            return Some(Err(e));
        }
        self.t = t_out;
        self.next += 1;
        Some(Ok(self.sample()))
    }
}

/// The coupled modes of `system` at the equilibrium `solution` with the lumped model.
pub fn modes_at(
    system: &System,
    solution: &impl crate::mechanics::body::Posed,
    count: usize,
    segments: Segments,
) -> Result<(Vec<CoupledMode>, ModesReport, Vec<usize>)> {
    let model = lumped_at(system, solution, segments, 0.0)?;
    let segs = model.cables.iter().map(|c| c.seg.len()).collect();
    let (modes, report) =
        coupled_modes(&model, count).ok_or_else(|| SolverError::NoConvergence {
            reason: "the dynamic model's modes did not converge".into(),
            residual: 0.0,
            iterations: 300,
        })?;
    Ok((modes, report, segs))
}
