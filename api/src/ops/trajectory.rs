//! `POST /trajectory`: a trajectory solved sample by sample, as a stream.

use feedtrack_solver::FieldPath;
use feedtrack_solver::ops::trajectory::TrajectoryRun;

use super::{check_curve_points, resolve};
use crate::encode::{TrajectoryFormat, write_trajectory};
use crate::error::ApiError;
use crate::wire::{Detail, SampleJson, TrajectoryRequest, TrajectorySummary};

/// A trajectory being solved, sample by sample (for streaming).
pub struct TrajectoryStream {
    run: TrajectoryRun,
    detail: Detail,
    curve_points: usize,
    summary: TrajectorySummary,
    /// A track's start: each sample then carries its UTC.
    start: Option<feedtrack_solver::astro::Utc>,
}

impl TrajectoryStream {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.run.len()
    }
    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.run.is_empty()
    }
    /// The totals over the samples read so far.
    pub fn summary(&self) -> TrajectorySummary {
        self.summary.clone().finish()
    }
}

impl Iterator for TrajectoryStream {
    type Item = SampleJson;
    fn next(&mut self) -> Option<SampleJson> {
        let s = self.run.next()?;
        self.summary.add(&s);
        let within = FieldPath::new("trajectory");
        let mut json = SampleJson::from_sample_finite(&s, self.detail, self.curve_points, &within);
        json.utc = self.start.map(|u| u.plus_seconds(s.t_s).to_iso());
        Some(json)
    }
}

/// Starts `POST /trajectory`: validates everything and checks the sample limit, then solves as
/// the stream is read.
pub fn trajectory_stream(req: &TrajectoryRequest) -> Result<TrajectoryStream, ApiError> {
    trajectory_stream_within(req, &super::Budget::default())
}

/// [`trajectory_stream`] within `budget`.
pub fn trajectory_stream_within(
    req: &TrajectoryRequest,
    budget: &super::Budget,
) -> Result<TrajectoryStream, ApiError> {
    let sys = resolve(&req.preset, &req.system)?;
    check_curve_points(req.curve_points, sys.cables.len())?;
    let traj = req.trajectory.to_trajectory(&sys)?;
    let n = traj.len();
    if n > budget.max_samples {
        return Err(ApiError::TooManySamples {
            requested: n,
            limit: budget.max_samples,
            field: "trajectory.step_s".into(),
        });
    }
    let mut summary = TrajectorySummary::new(sys.cables.len(), sys.assumptions.clone());
    let mut track_start = None;
    if let feedtrack_solver::ops::trajectory::Trajectory::Track { eop, start, .. } = &traj {
        track_start = Some(*start);
        summary.earth_orientation =
            Some(crate::wire::sample::EarthOrientationJson::at(eop, *start));
    }
    // Its errors name its arguments, `system.…` and `trajectory.…`, as the request does.
    let run = TrajectoryRun::new(sys, traj)?.with_modes(req.modes);
    Ok(TrajectoryStream {
        run,
        detail: req.detail,
        curve_points: req.curve_points,
        summary,
        start: track_start,
    })
}

/// `POST /trajectory`, the whole JSON answer at once (as a JSON value).
pub fn trajectory(req: &TrajectoryRequest) -> Result<serde_json::Value, ApiError> {
    let stream = trajectory_stream(req)?;
    let mut bytes = Vec::new();
    write_trajectory(stream, TrajectoryFormat::Json, usize::MAX, &mut |b| {
        bytes.extend_from_slice(&b);
        true
    });
    serde_json::from_slice(&bytes)
        .map_err(|e| ApiError::new(crate::ErrorCode::Internal, e.to_string()))
}
