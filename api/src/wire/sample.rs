//! Trajectory samples on the wire (compact or full), and the totals after them.

use feedtrack_solver::ops::trajectory::Sample;
use feedtrack_solver::{FieldPath, Segment, Solution, SolverError};
use serde::{Deserialize, Serialize};

use super::pose::{MotionJson, OrientationJson, PoseJson};
use super::sky::{SkyJson, sky_json};
use super::solution::{SolutionJson, Status, ViolationJson};
use super::trajectory::Detail;
use super::vec::a3;
use crate::error::{ApiError, ErrorDetail};

/// One cable of a compact trajectory sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SampleCableJson {
    /// Cable number, from 1.
    pub cable: usize,
    /// Unstretched length, m.
    pub unstretched_length_m: f64,
    /// Winch speed `dL0/dt`, m/s (exact, from the equilibrium's sensitivity to the motion).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_rate_m_s: Option<f64>,
    /// Horizontal tension (= horizontal force on the anchor), N.
    pub horizontal_tension_n: f64,
    /// Vertical force on the body, up positive, N.
    pub vertical_force_body_n: f64,
    /// Vertical force on the anchor, down positive, N.
    #[serde(alias = "anchor_vertical_force_n")]
    pub vertical_force_anchor_n: f64,
    /// Azimuth of the horizontal force (paper's α), deg.
    pub anchor_azimuth_deg: f64,
    /// Largest tension along the cable (at one of its ends), N.
    pub tension_max_n: f64,
}

/// The compact solution of a trajectory sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CompactSolutionJson {
    /// Pose: position and `quaternion_wxyz`.
    pub pose: PoseJson,
    /// Motion of the sample.
    pub motion: MotionJson,
    /// Every cable.
    pub cables: Vec<SampleCableJson>,
    /// Force balance residual, N.
    pub residual_n: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// True when no verdict is broken (tension limits along the whole cable, clearance,
    /// stability).
    pub feasible: bool,
    /// Verdicts broken.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub violations: Vec<ViolationJson>,
}

/// What a sample carries besides its time and status.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(untagged)]
pub enum SampleBody {
    /// `detail: compact`.
    Compact(CompactSolutionJson),
    /// `detail: full`.
    Full(SolutionJson),
    /// No solution at this sample.
    Failed {
        /// The pose asked for (absent when it is not a finite pose).
        #[serde(skip_serializing_if = "Option::is_none")]
        pose_requested: Option<PoseJson>,
        /// Why there is no solution.
        error: ErrorDetail,
    },
}

/// One sample of a trajectory answer. A sample that cannot be solved carries its own `status`
/// and `error` instead of failing the request.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SampleJson {
    /// Time, s.
    pub t_s: f64,
    /// For a `track`: the sample's instant (RFC 3339 UTC).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub utc: Option<String>,
    /// What this sample is.
    pub status: Status,
    /// For a `track`: where the source is and how the cabin follows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sky: Option<SkyJson>,
    /// Lowest natural frequency at this sample, Hz (with `modes: true`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_frequency_hz: Option<f64>,
    /// The solution or the error.
    #[serde(flatten)]
    pub body: SampleBody,
}

impl SampleJson {
    /// The wire form of a solved sample of the trajectory that sits at `within` in the
    /// request (`trajectory`, `observations[2]`; the empty path when it is no request's).
    pub fn from_sample(
        s: &Sample,
        detail: Detail,
        curve_points: usize,
        within: &FieldPath,
    ) -> Self {
        let rates = s.length_rates_m_s.as_deref();
        let sky = s.sky.map(|(az, el)| sky_json(az, el, &s.pose));
        match &s.result {
            Ok(sol) => SampleJson {
                t_s: s.t_s,
                utc: None,
                sky,
                min_frequency_hz: s.min_frequency_hz,
                status: if sol.feasible() {
                    Status::Ok
                } else {
                    Status::Limits
                },
                body: match detail {
                    Detail::Full => {
                        SampleBody::Full(SolutionJson::from_solution(sol, curve_points, rates))
                    }
                    Detail::Compact => SampleBody::Compact(compact(sol, rates)),
                },
            },
            Err(e) => SampleJson {
                t_s: s.t_s,
                utc: None,
                sky,
                min_frequency_hz: None,
                status: Status::of(&s.result),
                body: SampleBody::Failed {
                    pose_requested: finite_pose(&s.pose),
                    error: ApiError::Solver(sample_error(e, within)).body().error,
                },
            },
        }
    }

    /// [`SampleJson::from_sample`], or — when that would carry a non-finite number — a
    /// failed sample with a `not_finite` error naming the field.
    pub fn from_sample_finite(
        s: &Sample,
        detail: Detail,
        curve_points: usize,
        within: &FieldPath,
    ) -> Self {
        let out = Self::from_sample(s, detail, curve_points, within);
        match crate::error::finite(out) {
            Ok(out) => out,
            Err(e) => SampleJson {
                t_s: if s.t_s.is_finite() { s.t_s } else { 0.0 },
                utc: None,
                status: Status::Error,
                sky: None,
                min_frequency_hz: None,
                body: SampleBody::Failed {
                    pose_requested: finite_pose(&s.pose),
                    error: e.body().error,
                },
            },
        }
    }
}

/// A sample's error named as in the request: the solver names a sample's fields within its
/// trajectory (a track's `start_utc`, which the sky refused at this sample's instant), put
/// under `within`; the numbers of the pose the trajectory gave this sample (`pose.…`,
/// `motion.…`: its `pose_requested`, in no request) stay as they are.
fn sample_error(e: &SolverError, within: &FieldPath) -> SolverError {
    match e {
        SolverError::InvalidInput { field, .. }
            if !matches!(field.segments().first(),
                Some(Segment::Key(k)) if k == "pose" || k == "motion") =>
        {
            e.clone().under(within.clone())
        }
        other => other.clone(),
    }
}

fn compact(sol: &Solution, rates: Option<&[f64]>) -> CompactSolutionJson {
    let q = sol.pose.orientation;
    CompactSolutionJson {
        pose: PoseJson {
            position_m: a3(&sol.pose.position_m),
            orientation: Some(OrientationJson {
                quaternion_wxyz: Some([q.w, q.i, q.j, q.k]),
                ..Default::default()
            }),
        },
        motion: MotionJson::from_motion(&sol.motion),
        cables: sol
            .cables
            .iter()
            .map(|c| SampleCableJson {
                cable: c.index + 1,
                unstretched_length_m: c.cable.unstretched_length_m,
                length_rate_m_s: rates.map(|r| r[c.index]),
                horizontal_tension_n: c.cable.horizontal_tension_n,
                vertical_force_body_n: c.cable.vertical_force_body_n,
                vertical_force_anchor_n: c.cable.vertical_force_anchor_n(),
                anchor_azimuth_deg: c.azimuth_deg(),
                tension_max_n: c.cable.tension_max_n(),
            })
            .collect(),
        residual_n: sol.residual_n,
        iterations: sol.iterations,
        feasible: sol.feasible(),
        violations: sol
            .verdicts
            .violations
            .iter()
            .map(ViolationJson::from)
            .collect(),
    }
}

/// Running totals of a trajectory: what `POST /trajectory` reports after its samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TrajectorySummary {
    /// Number of samples.
    pub sample_count: usize,
    /// Samples that could not be solved (`infeasible` or `error`).
    pub failed_samples: usize,
    /// Samples breaking a verdict (tension limits, clearance, stability).
    pub limit_samples: usize,
    /// Per cable, the largest `|dL0/dt|` over the trajectory, m/s.
    pub max_length_rate_m_s: Vec<f64>,
    /// Per cable, the smallest tension along it and the largest (at an end) over the solved
    /// samples, N.
    pub tension_range_n: Vec<[f64; 2]>,
    /// A track: the Earth orientation used at its start, and where it came from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub earth_orientation: Option<EarthOrientationJson>,
    /// Assumed (unpublished) numbers in the system used.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub assumptions: Vec<String>,
}

/// The Earth orientation a track used (at its start; the table's values are interpolated at
/// every sample).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct EarthOrientationJson {
    /// UT1 − UTC, s.
    pub ut1_minus_utc_s: f64,
    /// Polar motion `[x, y]`, arcsec.
    pub polar_motion_arcsec: [f64; 2],
    /// `iers_table`, `request`, `request_and_iers_table` or `zero_outside_iers_table`.
    pub source: String,
    /// The compiled table: its origin and its span.
    pub table: String,
}

impl EarthOrientationJson {
    /// The values `eop` gives at `utc`.
    pub fn at(
        eop: &feedtrack_solver::astro::iers::EopChoice,
        utc: feedtrack_solver::astro::Utc,
    ) -> Self {
        use feedtrack_solver::astro::iers;
        let (e, src) = eop.at(utc);
        let span = iers::table_range_mjd()
            .map(|(a, b)| format!("MJD {a} to {b}"))
            .unwrap_or_default();
        EarthOrientationJson {
            ut1_minus_utc_s: e.ut1_minus_utc_s,
            polar_motion_arcsec: [e.polar_x_arcsec, e.polar_y_arcsec],
            source: src.as_str().into(),
            table: format!("{} ({span})", iers::table_source()),
        }
    }
}

impl TrajectorySummary {
    /// Empty totals for `cables` cables.
    pub fn new(cables: usize, assumptions: Vec<String>) -> Self {
        Self {
            sample_count: 0,
            failed_samples: 0,
            limit_samples: 0,
            max_length_rate_m_s: vec![0.0; cables],
            tension_range_n: vec![[f64::INFINITY, 0.0]; cables],
            earth_orientation: None,
            assumptions,
        }
    }

    /// Counts one sample.
    pub fn add(&mut self, s: &Sample) {
        self.sample_count += 1;
        let Ok(sol) = &s.result else {
            self.failed_samples += 1;
            return;
        };
        if !sol.feasible() {
            self.limit_samples += 1;
        }
        for c in &sol.cables {
            let i = c.index;
            if let Some(r) = s.length_rates_m_s.as_ref().map(|r| r[i]) {
                self.max_length_rate_m_s[i] = self.max_length_rate_m_s[i].max(r.abs());
            }
            let r = &mut self.tension_range_n[i];
            r[0] = r[0].min(c.cable.tension_min_n());
            r[1] = r[1].max(c.cable.tension_max_n());
        }
    }

    /// The totals, with empty tension ranges as `[0, 0]`.
    pub fn finish(mut self) -> Self {
        for r in &mut self.tension_range_n {
            if !r[0].is_finite() {
                *r = [0.0, 0.0];
            }
        }
        self
    }
}

fn finite_pose(p: &feedtrack_solver::Pose) -> Option<PoseJson> {
    crate::error::finite(PoseJson::from_pose(p)).ok()
}
