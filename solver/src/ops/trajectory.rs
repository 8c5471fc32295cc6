//! Trajectories of the body and solving the inverse problem along them.
//!
//! * [`Trajectory::Circle`] — the paper's horizontal circle, with analytic velocity and
//!   (centripetal) acceleration;
//! * [`Trajectory::Waypoints`] — poses at given times joined by a smooth time law (the quintic
//!   `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`: zero velocity and acceleration at every waypoint; orientation
//!   by slerp with the same law), analytic derivatives;
//! * [`Trajectory::Samples`] — poses at given times; velocities and accelerations by central
//!   differences of the samples;
//! * [`Trajectory::FocalArc`] — the feed moving on a reflector's focal sphere at one azimuth
//!   (a sidereal-rate sweep), derivatives by central differences of the pose law.
//!
//! [`TrajectoryRun`] solves sample after sample warm-started and gives each cable's exact winch
//! speed `dL0/dt` from the Newton Jacobian (the implicit function theorem: the equilibrium's
//! sensitivity to the pose times the pose's velocity, plus its sensitivity to the load times
//! the load's rate) — no differences of solved lengths.

use nalgebra::{UnitQuaternion, Vector3};

use crate::astro::iers::EopChoice;
use crate::astro::sky::{EARTH_RATE_RAD_S, Source, az_zen, celestial_pole, enu, observe};
use crate::astro::utc::Utc;
use crate::error::{FieldPath, Result, SolverError, positive};
use crate::mechanics::inverse::InverseSolver;
use crate::mechanics::solution::Solution;
use crate::system::{Motion, Pose, Reflector, Site, System};

/// A pose at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedPose {
    /// Time, s.
    pub t_s: f64,
    /// The pose.
    pub pose: Pose,
}

/// A trajectory of the body with its sampling.
#[derive(Debug, Clone, PartialEq)]
pub enum Trajectory {
    /// Horizontal circle around a vertical axis through `center_m`, at constant angular velocity.
    Circle {
        /// Centre of the circle, m.
        center_m: Vector3<f64>,
        /// Radius, m.
        radius_m: f64,
        /// Angular velocity about +z, rad/s.
        angular_velocity_rad_s: f64,
        /// Angle at `t = 0` from +x, rad.
        start_angle_rad: f64,
        /// Duration, s.
        duration_s: f64,
        /// Sampling step, s.
        step_s: f64,
        /// Fixed orientation of the body.
        orientation: UnitQuaternion<f64>,
    },
    /// Poses at times, joined by a smooth (quintic) time law.
    Waypoints {
        /// At least two waypoints with increasing times.
        points: Vec<TimedPose>,
        /// Sampling step, s.
        step_s: f64,
    },
    /// Poses at times (increasing), used as they are.
    Samples {
        /// The samples.
        samples: Vec<TimedPose>,
    },
    /// The feed tracking a sky source from `start` (the source's direction from IAU SOFA via
    /// `sky::observe`; motion from the sky's rotation about the celestial pole).
    Track {
        /// The reflector.
        reflector: Reflector,
        /// The site.
        site: Site,
        /// The source.
        source: Source,
        /// Start of the track (t = 0).
        start: Utc,
        /// UT1−UTC and polar motion: the IERS table's unless given.
        eop: EopChoice,
        /// Duration, s.
        duration_s: f64,
        /// Sampling step, s.
        step_s: f64,
    },
    /// The feed on the focal sphere of `reflector`, sweeping the zenith angle at constant rate
    /// at one azimuth (tilt as in [`Reflector::focal_pose`]).
    FocalArc {
        /// The reflector.
        reflector: Reflector,
        /// Source azimuth from north through east, rad.
        azimuth_rad: f64,
        /// Zenith angle at the start, rad.
        zenith_start_rad: f64,
        /// Zenith angle at the end, rad.
        zenith_end_rad: f64,
        /// Duration, s.
        duration_s: f64,
        /// Sampling step, s.
        step_s: f64,
    },
}

impl Trajectory {
    /// A [`Trajectory::FocalArc`] on `system`'s reflector (angles in degrees). Panics if the
    /// system has no reflector (only used for built-in presets).
    pub fn focal_arc(
        system: &System,
        azimuth_deg: f64,
        zenith_start_deg: f64,
        zenith_end_deg: f64,
        duration_s: f64,
        step_s: f64,
    ) -> Self {
        Trajectory::FocalArc {
            reflector: system
                .reflector
                .clone()
                .expect("focal_arc needs a reflector"),
            azimuth_rad: azimuth_deg.to_radians(),
            zenith_start_rad: zenith_start_deg.to_radians(),
            zenith_end_rad: zenith_end_deg.to_radians(),
            duration_s,
            step_s,
        }
    }

    /// Checks the parameters; errors name the field within the trajectory (`step_s`,
    /// `waypoints[2].t_s`): its caller says where the trajectory sits.
    pub fn validate(&self) -> Result<()> {
        match self {
            Trajectory::Circle {
                center_m,
                radius_m,
                angular_velocity_rad_s,
                start_angle_rad,
                duration_s,
                step_s,
                ..
            } => {
                for x in center_m.iter() {
                    crate::error::finite("center_m", *x)?;
                }
                crate::error::non_negative("radius_m", *radius_m)?;
                crate::error::finite("angular_velocity_rad_s", *angular_velocity_rad_s)?;
                crate::error::finite("start_angle_deg", *start_angle_rad)?;
                crate::error::non_negative("duration_s", *duration_s)?;
                positive("step_s", *step_s)?;
            }
            Trajectory::Waypoints { points, step_s } => {
                positive("step_s", *step_s)?;
                if points.len() < 2 {
                    return Err(SolverError::invalid(
                        "waypoints",
                        "needs at least two waypoints",
                    ));
                }
                check_times(points, "waypoints")?;
            }
            Trajectory::Samples { samples } => {
                if samples.is_empty() {
                    return Err(SolverError::invalid("samples", "needs at least one sample"));
                }
                check_times(samples, "samples")?;
            }
            Trajectory::Track {
                duration_s, step_s, ..
            } => {
                crate::error::non_negative("duration_s", *duration_s)?;
                positive("step_s", *step_s)?;
            }
            Trajectory::FocalArc {
                duration_s,
                step_s,
                zenith_start_rad,
                zenith_end_rad,
                azimuth_rad,
                ..
            } => {
                crate::error::finite("azimuth_deg", *azimuth_rad)?;
                crate::error::finite("zenith_start_deg", *zenith_start_rad)?;
                crate::error::finite("zenith_end_deg", *zenith_end_rad)?;
                crate::error::non_negative("duration_s", *duration_s)?;
                positive("step_s", *step_s)?;
            }
        }
        Ok(())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        match self {
            Trajectory::Circle {
                duration_s, step_s, ..
            }
            | Trajectory::Track {
                duration_s, step_s, ..
            }
            | Trajectory::FocalArc {
                duration_s, step_s, ..
            } => count(*duration_s, *step_s),
            Trajectory::Waypoints { points, step_s } => {
                let d =
                    points.last().map_or(0.0, |p| p.t_s) - points.first().map_or(0.0, |p| p.t_s);
                count(d, *step_s)
            }
            Trajectory::Samples { samples } => samples.len(),
        }
    }

    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time of sample `k`, s.
    pub fn time(&self, k: usize) -> f64 {
        match self {
            Trajectory::Circle { step_s, .. }
            | Trajectory::Track { step_s, .. }
            | Trajectory::FocalArc { step_s, .. } => k as f64 * step_s,
            Trajectory::Waypoints { points, step_s } => {
                let t0 = points[0].t_s;
                let t1 = points[points.len() - 1].t_s;
                (t0 + k as f64 * step_s).min(t1)
            }
            Trajectory::Samples { samples } => samples[k].t_s,
        }
    }

    /// [`Trajectory::sample`] with a track's sky at it (see [`Trajectory::at_sky`]).
    pub fn sample_sky(&self, k: usize) -> (f64, Pose, Motion, Option<SkyAt>) {
        let t = self.time(k);
        match self {
            Trajectory::Samples { samples } => {
                let (pose, motion) = sampled_motion(samples, k);
                (t, pose, motion, None)
            }
            _ => {
                let (p, m, sky) = self.at_sky(t);
                (t, p, m, sky)
            }
        }
    }

    /// Pose and motion of sample `k`.
    pub fn sample(&self, k: usize) -> (f64, Pose, Motion) {
        let t = self.time(k);
        match self {
            Trajectory::Samples { samples } => {
                let (pose, motion) = sampled_motion(samples, k);
                (t, pose, motion)
            }
            _ => {
                let (p, m) = self.at(t);
                (t, p, m)
            }
        }
    }

    /// Pose and motion at time `t` (for `Samples`, the nearest sample at or before `t`).
    pub fn at(&self, t: f64) -> (Pose, Motion) {
        let (p, m, _) = self.at_sky(t);
        (p, m)
    }

    /// [`Trajectory::at`] and, for a `Track`, where its source is at `t` (azimuth, elevation,
    /// rad; or why the sky models give none): the sky observed once for the pose, its motion
    /// and the verdict on the zenith limit.
    pub fn at_sky(&self, t: f64) -> (Pose, Motion, Option<SkyAt>) {
        let (p, m) = match self {
            Trajectory::Circle {
                center_m,
                radius_m,
                angular_velocity_rad_s: w,
                start_angle_rad,
                orientation,
                ..
            } => {
                let th = start_angle_rad + w * t;
                let (s, c) = th.sin_cos();
                let r = *radius_m;
                (
                    Pose {
                        position_m: center_m + Vector3::new(r * c, r * s, 0.0),
                        orientation: *orientation,
                    },
                    Motion {
                        velocity_m_s: Vector3::new(-r * w * s, r * w * c, 0.0),
                        acceleration_m_s2: Vector3::new(-r * w * w * c, -r * w * w * s, 0.0),
                        ..Motion::default()
                    },
                )
            }
            Trajectory::Waypoints { points, .. } => waypoint_motion(points, t),
            Trajectory::Samples { samples } => {
                let k = samples.partition_point(|s| s.t_s <= t).saturating_sub(1);
                sampled_motion(samples, k)
            }
            Trajectory::Track {
                reflector,
                site,
                source,
                start,
                eop,
                ..
            } => {
                let sky = observe(
                    site,
                    start.plus_seconds(t),
                    *source,
                    eop.at(start.plus_seconds(t)).0,
                );
                let s0 = match &sky {
                    Ok((az, el)) => enu(*az, *el),
                    Err(_) => Vector3::z(),
                };
                let pole = celestial_pole(site);
                let f = |dt: f64| {
                    // The sky turns about the celestial pole at the sidereal rate (westward).
                    let s = UnitQuaternion::from_scaled_axis(pole * (-EARTH_RATE_RAD_S * dt)) * s0;
                    let (az, zen) = az_zen(&s);
                    reflector.focal_pose(az, zen)
                };
                let (p, m) = pose_and_motion_within(&f, 0.0, f64::NEG_INFINITY, f64::INFINITY);
                return (p, m, Some(sky));
            }
            Trajectory::FocalArc {
                reflector,
                azimuth_rad,
                zenith_start_rad,
                zenith_end_rad,
                duration_s,
                ..
            } => {
                let rate = if *duration_s > 0.0 {
                    (zenith_end_rad - zenith_start_rad) / duration_s
                } else {
                    0.0
                };
                let f = |t: f64| reflector.focal_pose(*azimuth_rad, zenith_start_rad + rate * t);
                // Inside the arc's time span only: the pose law is not smooth across zenith 0
                // (the tilt's axis turns there), so never difference across the start.
                (f(t), differentiate_within(&f, t, 0.0, *duration_s))
            }
        };
        (p, m, None)
    }
}

impl Trajectory {
    /// Rate of change of the d'Alembert load at `t` (force, moment per second), for the exact
    /// winch speeds: from the analytic motion law (the circle, waypoints, a focal arc) by
    /// central differences over 1 ms; zero for `Samples` (their motion is itself differenced)
    /// and for a `Track` (at the sidereal rate it is below 10⁻⁵ N/s for a 30 t cabin).
    pub fn load_rate(&self, system: &System, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Trajectory::Samples { .. } | Trajectory::Track { .. } => {
                (Vector3::zeros(), Vector3::zeros())
            }
            _ => {
                let h = 1e-3;
                let load = |t: f64| {
                    let (p, m) = self.at(t);
                    crate::mechanics::body::external_load(system, &p, &m)
                };
                let (a, b) = (load(t + h), load(t - h));
                ((a.0 - b.0) / (2.0 * h), (a.1 - b.1) / (2.0 * h))
            }
        }
    }
}

fn count(duration_s: f64, step_s: f64) -> usize {
    if !(duration_s >= 0.0 && step_s > 0.0) {
        return 0;
    }
    let n = (duration_s / step_s * (1.0 + 1e-12)).floor();
    if n >= 1e15 {
        usize::MAX
    } else {
        n as usize + 1
    }
}

fn check_times(points: &[TimedPose], field: &'static str) -> Result<()> {
    let at = |k: usize| FieldPath::new(field).at(k);
    for (k, p) in points.iter().enumerate() {
        if !p.t_s.is_finite() {
            crate::error::finite(at(k).key("t_s"), p.t_s)?;
        }
        p.pose.validate(at(k))?;
        if k > 0 && p.t_s <= points[k - 1].t_s {
            return Err(SolverError::invalid(
                at(k).key("t_s"),
                "times must increase strictly",
            ));
        }
    }
    Ok(())
}

/// Quintic smooth step and its first two derivatives with respect to τ.
fn smooth(tau: f64) -> (f64, f64, f64) {
    let t2 = tau * tau;
    let t3 = t2 * tau;
    (
        t3 * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - tau) * (1.0 - tau),
        60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
    )
}

fn waypoint_motion(points: &[TimedPose], t: f64) -> (Pose, Motion) {
    let first = &points[0];
    let last = &points[points.len() - 1];
    if t <= first.t_s {
        return (first.pose.clone(), Motion::default());
    }
    if t >= last.t_s {
        return (last.pose.clone(), Motion::default());
    }
    // Times increase (validated): the segment by binary search, not a scan per sample.
    let j = points
        .partition_point(|p| p.t_s <= t)
        .saturating_sub(1)
        .min(points.len() - 2);
    let (a, b) = (&points[j], &points[j + 1]);
    let dur = b.t_s - a.t_s;
    let (s, ds, dds) = smooth((t - a.t_s) / dur);
    let (ds, dds) = (ds / dur, dds / (dur * dur));
    let dp = b.pose.position_m - a.pose.position_m;
    // Relative rotation in a's body frame, and its axis in the world.
    let rel = a.pose.orientation.inverse() * b.pose.orientation;
    let phi = rel.scaled_axis();
    let phi_world = a.pose.orientation * phi;
    (
        Pose {
            position_m: a.pose.position_m + dp * s,
            orientation: a.pose.orientation * UnitQuaternion::from_scaled_axis(phi * s),
        },
        Motion {
            velocity_m_s: dp * ds,
            acceleration_m_s2: dp * dds,
            angular_velocity_rad_s: phi_world * ds,
            angular_acceleration_rad_s2: phi_world * dds,
        },
    )
}

/// Motion at sample `k` from the parabola through three neighbouring samples (central inside,
/// one-sided second order at the ends, so a motion starting from rest starts at zero speed);
/// two samples give a constant velocity, one sample no motion.
fn sampled_motion(samples: &[TimedPose], k: usize) -> (Pose, Motion) {
    let n = samples.len();
    let pose = samples[k].pose.clone();
    if n < 2 {
        return (pose, Motion::default());
    }
    if n == 2 {
        let (a, b) = (&samples[0], &samples[1]);
        let dt = b.t_s - a.t_s;
        return (
            pose,
            Motion {
                velocity_m_s: (b.pose.position_m - a.pose.position_m) / dt,
                angular_velocity_rad_s: (b.pose.orientation * a.pose.orientation.inverse())
                    .scaled_axis()
                    / dt,
                ..Motion::default()
            },
        );
    }
    let c = k.clamp(1, n - 2);
    let (p, q, r) = (&samples[c - 1], &samples[c], &samples[c + 1]);
    let (ta, tb, tc, t) = (p.t_s, q.t_s, r.t_s, samples[k].t_s);
    // Lagrange weights of the first and second derivatives at t.
    let d1 = [
        (2.0 * t - tb - tc) / ((ta - tb) * (ta - tc)),
        (2.0 * t - ta - tc) / ((tb - ta) * (tb - tc)),
        (2.0 * t - ta - tb) / ((tc - ta) * (tc - tb)),
    ];
    let d2 = [
        2.0 / ((ta - tb) * (ta - tc)),
        2.0 / ((tb - ta) * (tb - tc)),
        2.0 / ((tc - ta) * (tc - tb)),
    ];
    let pos = [p.pose.position_m, q.pose.position_m, r.pose.position_m];
    // Rotations as vectors relative to the middle sample.
    let rot = [
        (p.pose.orientation * q.pose.orientation.inverse()).scaled_axis(),
        Vector3::zeros(),
        (r.pose.orientation * q.pose.orientation.inverse()).scaled_axis(),
    ];
    let mix = |v: &[Vector3<f64>; 3], w: &[f64; 3]| v[0] * w[0] + v[1] * w[1] + v[2] * w[2];
    (
        pose,
        Motion {
            velocity_m_s: mix(&pos, &d1),
            acceleration_m_s2: mix(&pos, &d2),
            angular_velocity_rad_s: mix(&rot, &d1),
            angular_acceleration_rad_s2: mix(&rot, &d2),
        },
    )
}

/// Motion of a pose law `f(t)` by central differences (step 0.5 s: the laws differenced here
/// move at sidereal rates), using only times within `[lo, hi]`: one-sided (second order) at
/// the ends.
pub(crate) fn differentiate_within(f: &dyn Fn(f64) -> Pose, t: f64, lo: f64, hi: f64) -> Motion {
    pose_and_motion_within(f, t, lo, hi).1
}

/// The pose `f(t)` and its motion ([`differentiate_within`]), `f` evaluated three times.
pub(crate) fn pose_and_motion_within(
    f: &dyn Fn(f64) -> Pose,
    t: f64,
    lo: f64,
    hi: f64,
) -> (Pose, Motion) {
    let h = 0.5;
    if hi - lo >= 2.0 * h && (t - h < lo || t + h > hi) {
        let (s, t0) = if t - h < lo { (1.0, t) } else { (-1.0, t) };
        let (a, b, c) = (f(t0), f(t0 + s * h), f(t0 + s * 2.0 * h));
        let vel = (-3.0 * a.position_m + 4.0 * b.position_m - c.position_m) / (2.0 * h * s);
        let acc = (c.position_m - 2.0 * b.position_m + a.position_m) / (h * h);
        let w1 = (b.orientation * a.orientation.inverse()).scaled_axis() / (s * h);
        let w2 = (c.orientation * b.orientation.inverse()).scaled_axis() / (s * h);
        let m = Motion {
            velocity_m_s: vel,
            acceleration_m_s2: acc,
            angular_velocity_rad_s: 1.5 * w1 - 0.5 * w2,
            angular_acceleration_rad_s2: (w2 - w1) / (s * h),
        };
        return (a, m);
    }
    let (a, b, c) = (f(t - h), f(t), f(t + h));
    let vel = (c.position_m - a.position_m) / (2.0 * h);
    let acc = (c.position_m - 2.0 * b.position_m + a.position_m) / (h * h);
    let w1 = (b.orientation * a.orientation.inverse()).scaled_axis() / h;
    let w2 = (c.orientation * b.orientation.inverse()).scaled_axis() / h;
    let m = Motion {
        velocity_m_s: vel,
        acceleration_m_s2: acc,
        angular_velocity_rad_s: 0.5 * (w1 + w2),
        angular_acceleration_rad_s2: (w2 - w1) / h,
    };
    (b, m)
}

/// One solved sample of a trajectory.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Index of the sample.
    pub index: usize,
    /// Time, s.
    pub t_s: f64,
    /// Pose.
    pub pose: Pose,
    /// Motion.
    pub motion: Motion,
    /// The inverse solution, or why there is none at this sample.
    pub result: std::result::Result<Solution, SolverError>,
    /// Each cable's `dL0/dt`, m/s: exact, from the Newton Jacobian (implicit function theorem)
    /// and the motion; `None` where the sample has no solution.
    pub length_rates_m_s: Option<Vec<f64>>,
    /// For a `Track`: the source's azimuth (from north through east) and elevation, rad.
    pub sky: Option<(f64, f64)>,
    /// Lowest natural frequency, Hz (when asked for with [`TrajectoryRun::with_modes`]; `None`
    /// also where the equilibrium has a direction without restoring stiffness).
    pub min_frequency_hz: Option<f64>,
}

/// Solves a trajectory sample by sample, warm-started (an iterator).
pub struct TrajectoryRun {
    solver: InverseSolver,
    trajectory: Trajectory,
    next: usize,
    modes: bool,
}

impl TrajectoryRun {
    /// Starts solving `trajectory` for `system`; errors name the argument (`trajectory.step_s`,
    /// `system.cables[2].ea_n`). A sample's error names fields within the trajectory (a
    /// track's `start_utc`).
    pub fn new(system: System, trajectory: Trajectory) -> Result<Self> {
        trajectory.validate().map_err(|e| e.under("trajectory"))?;
        let solver = InverseSolver::new(system).map_err(|e| e.under("system"))?;
        Ok(Self {
            solver,
            trajectory,
            next: 0,
            modes: false,
        })
    }

    /// Also computes each sample's lowest natural frequency.
    pub fn with_modes(mut self, modes: bool) -> Self {
        self.modes = modes;
        self
    }

    /// Number of samples in all.
    pub fn len(&self) -> usize {
        self.trajectory.len()
    }

    /// True when the trajectory has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The exact winch speeds at the solver's last solution for `trajectory` at `t`.
pub fn exact_rates(
    solver: &InverseSolver,
    trajectory: &Trajectory,
    t: f64,
    motion: &Motion,
) -> Option<Vec<f64>> {
    solver.length_rates(motion, trajectory.load_rate(solver.system(), t))
}

/// Where a track's source is at an instant (azimuth, elevation, rad), or why the sky models
/// give no position.
pub type SkyAt = Result<(f64, f64)>;

/// Solves `trajectory` at time `t` (its pose, motion and, for a track, its sky from
/// [`Trajectory::at_sky`]: observed once): a track's source beyond the zenith limit is
/// `NotObservable` (nothing extrapolated); a failure resets the warm start. A date the sky
/// models refuse names the track's `start_utc` (within the trajectory). Also returns a track's
/// source azimuth and elevation, rad.
pub fn solve_at(
    solver: &mut InverseSolver,
    trajectory: &Trajectory,
    pose: &Pose,
    motion: &Motion,
    sky: Option<SkyAt>,
) -> (
    std::result::Result<Solution, SolverError>,
    Option<(f64, f64)>,
) {
    let sky = match sky {
        None => None,
        Some(Ok(azel)) => Some(azel),
        Some(Err(e)) => {
            // No sky position (a date the models refuse): an error, never the zenith pose.
            // The sky names no field (it only has the instant): it is the track's start.
            solver.reset();
            return (Err(e.under("start_utc")), None);
        }
    };
    let limit = match trajectory {
        Trajectory::Track { reflector, .. } => Some(reflector.max_zenith_deg.to_radians()),
        _ => None,
    };
    let result = match (sky, limit) {
        (Some((_, el)), Some(limit)) if std::f64::consts::FRAC_PI_2 - el > limit => {
            Err(SolverError::NotObservable {
                zenith_deg: (std::f64::consts::FRAC_PI_2 - el).to_degrees(),
                limit_deg: limit.to_degrees(),
            })
        }
        _ => solver.solve(pose, motion),
    };
    if result.is_err() {
        solver.reset();
    }
    (result, sky)
}

impl Iterator for TrajectoryRun {
    type Item = Sample;

    fn next(&mut self) -> Option<Sample> {
        if self.next >= self.trajectory.len() {
            return None;
        }
        let k = self.next;
        self.next += 1;
        let (t, pose, motion, sky) = self.trajectory.sample_sky(k);
        let (result, sky) = solve_at(&mut self.solver, &self.trajectory, &pose, &motion, sky);
        let length_rates_m_s = match &result {
            Ok(_) => exact_rates(&self.solver, &self.trajectory, t, &motion),
            Err(_) => None,
        };
        let min_frequency_hz = match (&result, self.modes) {
            (Ok(sol), true) => {
                crate::mechanics::stiffness::lowest_frequency_hz(self.solver.system(), sol)
            }
            _ => None,
        };
        Some(Sample {
            index: k,
            t_s: t,
            pose,
            motion,
            result,
            length_rates_m_s,
            sky,
            min_frequency_hz,
        })
    }
}

#[cfg(test)]
mod once {
    use super::*;
    use crate::astro::sky::OBSERVED;

    #[test]
    fn a_track_sample_observes_its_source_once() {
        let sys = crate::fixtures::presets::fast_like().system;
        let (site, reflector) = (sys.site.clone().unwrap(), sys.reflector.clone().unwrap());
        let start = crate::astro::Utc::parse("2026-12-12T17:00:00Z", "t").unwrap();
        let track = Trajectory::Track {
            reflector,
            site,
            // The Crab, up in the evening at FAST.
            source: Source {
                ra_deg: 83.633,
                dec_deg: 22.0145,
            },
            start,
            duration_s: 60.0,
            step_s: 6.0,
            eop: crate::astro::iers::EopChoice::default(),
        };
        let before = OBSERVED.with(|n| n.get());
        let run = TrajectoryRun::new(sys, track).unwrap();
        let samples: Vec<Sample> = run.collect();
        assert_eq!(samples.len(), 11);
        assert!(samples.iter().all(|s| s.result.is_ok() && s.sky.is_some()));
        // Pose, motion and the zenith verdict from one observation per sample.
        assert_eq!(OBSERVED.with(|n| n.get()) - before, samples.len());
    }
}
