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
//! [`TrajectoryRun`] solves sample after sample warm-started and gives each cable's winch speed
//! `dL0/dt` by second-order differences of the solved lengths (central inside, three-point
//! one-sided at the ends and next to unsolvable samples).

use std::collections::VecDeque;

use nalgebra::{UnitQuaternion, Vector3};

use crate::error::{Result, SolverError, positive};
use crate::inverse::InverseSolver;
use crate::sky::{
    EARTH_RATE_RAD_S, EarthOrientation, Source, Utc, az_zen, celestial_pole, enu, observe,
};
use crate::solution::Solution;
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
        /// UT1−UTC and polar motion.
        eop: EarthOrientation,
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

    /// Checks the parameters; errors name the field under `trajectory.`.
    pub fn validate(&self) -> Result<()> {
        let f = |n: &str| format!("trajectory.{n}");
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
                    crate::error::finite(&f("center_m"), *x)?;
                }
                crate::error::non_negative(&f("radius_m"), *radius_m)?;
                crate::error::finite(&f("angular_velocity_rad_s"), *angular_velocity_rad_s)?;
                crate::error::finite(&f("start_angle_deg"), *start_angle_rad)?;
                crate::error::non_negative(&f("duration_s"), *duration_s)?;
                positive(&f("step_s"), *step_s)?;
            }
            Trajectory::Waypoints { points, step_s } => {
                positive(&f("step_s"), *step_s)?;
                if points.len() < 2 {
                    return Err(SolverError::invalid(
                        f("waypoints"),
                        "needs at least two waypoints",
                    ));
                }
                check_times(points, &f("waypoints"))?;
            }
            Trajectory::Samples { samples } => {
                if samples.is_empty() {
                    return Err(SolverError::invalid(
                        f("samples"),
                        "needs at least one sample",
                    ));
                }
                check_times(samples, &f("samples"))?;
            }
            Trajectory::Track {
                duration_s, step_s, ..
            } => {
                crate::error::non_negative(&f("duration_s"), *duration_s)?;
                positive(&f("step_s"), *step_s)?;
            }
            Trajectory::FocalArc {
                duration_s,
                step_s,
                zenith_start_rad,
                zenith_end_rad,
                azimuth_rad,
                ..
            } => {
                crate::error::finite(&f("azimuth_deg"), *azimuth_rad)?;
                crate::error::finite(&f("zenith_start_deg"), *zenith_start_rad)?;
                crate::error::finite(&f("zenith_end_deg"), *zenith_end_rad)?;
                crate::error::non_negative(&f("duration_s"), *duration_s)?;
                positive(&f("step_s"), *step_s)?;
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
        match self {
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
                let s0 = match observe(site, start.plus_seconds(t), *source, *eop) {
                    Ok((az, el)) => enu(az, el),
                    Err(_) => Vector3::z(),
                };
                let pole = celestial_pole(site);
                let f = |dt: f64| {
                    // The sky turns about the celestial pole at the sidereal rate (westward).
                    let s = UnitQuaternion::from_scaled_axis(pole * (-EARTH_RATE_RAD_S * dt)) * s0;
                    let (az, zen) = az_zen(&s);
                    reflector.focal_pose(az, zen)
                };
                (f(0.0), differentiate(&f, 0.0))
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
                (f(t), differentiate(&f, t))
            }
        }
    }
}

/// Where the source of a `Track` is at time `t`: `(azimuth, elevation, zenith limit)`, rad.
pub fn track_sky(t: &Trajectory, time_s: f64) -> Option<(f64, f64, f64)> {
    match t {
        Trajectory::Track {
            reflector,
            site,
            source,
            start,
            eop,
            ..
        } => observe(site, start.plus_seconds(time_s), *source, *eop)
            .ok()
            .map(|(az, el)| (az, el, reflector.max_zenith_deg.to_radians())),
        _ => None,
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

fn check_times(points: &[TimedPose], field: &str) -> Result<()> {
    for (k, p) in points.iter().enumerate() {
        crate::error::finite(&format!("{field}[{k}].t_s"), p.t_s)?;
        p.pose.validate(&format!("{field}[{k}]"))?;
        if k > 0 && p.t_s <= points[k - 1].t_s {
            return Err(SolverError::invalid(
                format!("{field}[{k}].t_s"),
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

/// Central differences over the samples (one-sided at the ends; zero motion for one sample).
fn sampled_motion(samples: &[TimedPose], k: usize) -> (Pose, Motion) {
    let n = samples.len();
    let pose = samples[k].pose.clone();
    if n < 2 {
        return (pose, Motion::default());
    }
    let (i0, i1) = if k == 0 {
        (0, 1)
    } else if k == n - 1 {
        (n - 2, n - 1)
    } else {
        (k - 1, k + 1)
    };
    let (a, b) = (&samples[i0], &samples[i1]);
    let dt = b.t_s - a.t_s;
    let vel = (b.pose.position_m - a.pose.position_m) / dt;
    let omega = (b.pose.orientation * a.pose.orientation.inverse()).scaled_axis() / dt;
    let (acc, alpha) = if n >= 3 {
        let c = k.clamp(1, n - 2);
        let (p, q, r) = (&samples[c - 1], &samples[c], &samples[c + 1]);
        let h1 = q.t_s - p.t_s;
        let h2 = r.t_s - q.t_s;
        let acc = 2.0
            * ((r.pose.position_m - q.pose.position_m) / h2
                - (q.pose.position_m - p.pose.position_m) / h1)
            / (h1 + h2);
        let w1 = (q.pose.orientation * p.pose.orientation.inverse()).scaled_axis() / h1;
        let w2 = (r.pose.orientation * q.pose.orientation.inverse()).scaled_axis() / h2;
        (acc, 2.0 * (w2 - w1) / (h1 + h2))
    } else {
        (Vector3::zeros(), Vector3::zeros())
    };
    (
        pose,
        Motion {
            velocity_m_s: vel,
            acceleration_m_s2: acc,
            angular_velocity_rad_s: omega,
            angular_acceleration_rad_s2: alpha,
        },
    )
}

/// Motion of a pose law `f(t)` by central differences (step 1 ms … scaled to the law).
pub(crate) fn differentiate(f: &dyn Fn(f64) -> Pose, t: f64) -> Motion {
    let h = 0.5;
    let (a, b, c) = (f(t - h), f(t), f(t + h));
    let vel = (c.position_m - a.position_m) / (2.0 * h);
    let acc = (c.position_m - 2.0 * b.position_m + a.position_m) / (h * h);
    let w1 = (b.orientation * a.orientation.inverse()).scaled_axis() / h;
    let w2 = (c.orientation * b.orientation.inverse()).scaled_axis() / h;
    Motion {
        velocity_m_s: vel,
        acceleration_m_s2: acc,
        angular_velocity_rad_s: 0.5 * (w1 + w2),
        angular_acceleration_rad_s2: (w2 - w1) / h,
    }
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
    /// Each cable's `dL0/dt`, m/s (second-order differences; `None` where no neighbour was solved).
    pub length_rates_m_s: Option<Vec<f64>>,
    /// For a `Track`: the source's azimuth (from north through east) and elevation, rad.
    pub sky: Option<(f64, f64)>,
}

/// Solves a trajectory sample by sample (an iterator holding only a few samples: two behind,
/// two ahead, for the winch speeds).
pub struct TrajectoryRun {
    solver: InverseSolver,
    trajectory: Trajectory,
    next: usize,
    behind: VecDeque<(f64, Vec<f64>)>,
    ahead: VecDeque<Sample>,
}

impl TrajectoryRun {
    /// Starts solving `trajectory` for `system`.
    pub fn new(system: System, trajectory: Trajectory) -> Result<Self> {
        trajectory.validate()?;
        let solver = InverseSolver::new(system)?;
        Ok(Self {
            solver,
            trajectory,
            next: 0,
            behind: VecDeque::new(),
            ahead: VecDeque::new(),
        })
    }

    /// Number of samples in all.
    pub fn len(&self) -> usize {
        self.trajectory.len()
    }

    /// True when the trajectory has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn solve_next(&mut self) -> Option<Sample> {
        if self.next >= self.trajectory.len() {
            return None;
        }
        let k = self.next;
        self.next += 1;
        let (t, pose, motion) = self.trajectory.sample(k);
        let (result, sky) = solve_at(&mut self.solver, &self.trajectory, t, &pose, &motion);
        Some(Sample {
            index: k,
            t_s: t,
            pose,
            motion,
            result,
            length_rates_m_s: None,
            sky,
        })
    }
}

/// Solves `trajectory` at time `t` (its pose and motion given): a track's source beyond the
/// zenith limit is `NotObservable` (nothing extrapolated); a failure resets the warm start.
/// Also returns a track's source azimuth and elevation, rad.
pub fn solve_at(
    solver: &mut InverseSolver,
    trajectory: &Trajectory,
    t: f64,
    pose: &Pose,
    motion: &Motion,
) -> (
    std::result::Result<Solution, SolverError>,
    Option<(f64, f64)>,
) {
    let sky = track_sky(trajectory, t);
    if let (
        None,
        Trajectory::Track {
            site,
            start,
            source,
            eop,
            ..
        },
    ) = (&sky, trajectory)
    {
        // No sky position (a date the models refuse): an error, never the zenith pose.
        let e = observe(site, start.plus_seconds(t), *source, *eop)
            .err()
            .unwrap_or_else(|| SolverError::invalid("start_utc", "no sky position at this time"));
        solver.reset();
        return (Err(e), None);
    }
    let result = match sky {
        Some((_, el, limit)) if std::f64::consts::FRAC_PI_2 - el > limit => {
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
    (result, sky.map(|(az, el, _)| (az, el)))
}

fn lengths(s: &Sample) -> Option<Vec<f64>> {
    s.result.as_ref().ok().map(|r| r.unstretched_lengths_m())
}

/// Derivative at `t` of the parabola through three points (second order, any spacing).
fn derivative3(t: f64, p: [(f64, &[f64]); 3]) -> Vec<f64> {
    let [(ta, fa), (tb, fb), (tc, fc)] = p;
    let ca = (2.0 * t - tb - tc) / ((ta - tb) * (ta - tc));
    let cb = (2.0 * t - ta - tc) / ((tb - ta) * (tb - tc));
    let cc = (2.0 * t - ta - tb) / ((tc - ta) * (tc - tb));
    (0..fa.len())
        .map(|i| ca * fa[i] + cb * fb[i] + cc * fc[i])
        .collect()
}

impl Iterator for TrajectoryRun {
    type Item = Sample;

    fn next(&mut self) -> Option<Sample> {
        while self.ahead.len() < 3 {
            match self.solve_next() {
                Some(s) => self.ahead.push_back(s),
                None => break,
            }
        }
        let mut cur = self.ahead.pop_front()?;
        if let Some(here) = lengths(&cur) {
            // Neighbours that were solved: up to two behind and two ahead.
            let back: Vec<(f64, &[f64])> = self
                .behind
                .iter()
                .rev()
                .map(|(t, l)| (*t, l.as_slice()))
                .collect();
            let fwd_l: Vec<(f64, Vec<f64>)> = self
                .ahead
                .iter()
                .take(2)
                .map_while(|s| lengths(s).map(|l| (s.t_s, l)))
                .collect();
            let fwd: Vec<(f64, &[f64])> = fwd_l.iter().map(|(t, l)| (*t, l.as_slice())).collect();
            let h = (cur.t_s, here.as_slice());
            cur.length_rates_m_s = match (back.len(), fwd.len()) {
                (b, f) if b >= 1 && f >= 1 => Some(derivative3(cur.t_s, [back[0], h, fwd[0]])),
                (_, 2) => Some(derivative3(cur.t_s, [h, fwd[0], fwd[1]])),
                (2, _) => Some(derivative3(cur.t_s, [back[1], back[0], h])),
                (_, 1) => Some(
                    here.iter()
                        .zip(fwd[0].1)
                        .map(|(a, b)| (b - a) / (fwd[0].0 - cur.t_s))
                        .collect(),
                ),
                (1, _) => Some(
                    here.iter()
                        .zip(back[0].1)
                        .map(|(a, b)| (a - b) / (cur.t_s - back[0].0))
                        .collect(),
                ),
                _ => None,
            };
            self.behind.push_back((cur.t_s, here));
            if self.behind.len() > 2 {
                self.behind.pop_front();
            }
        } else {
            // A failed sample breaks the chain: no differences across it.
            self.behind.clear();
        }
        Some(cur)
    }
}
