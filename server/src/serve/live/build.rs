//! What the engine is handed: a scenario run or a schedule, *built* (validated, its sky looked
//! at, its run made, its scene computed — the planned path, the tension range, the cap's map —
//! and its scenario message serialised) on the blocking pool before the engine sees it, so the
//! engine's loop only swaps it in and no viewer solves for its drawing.

use std::sync::Arc;

use axum::extract::ws::Utf8Bytes;
use feedtrack_api::ops::{
    Commander, LiveRun, MAX_SCENE_BYTES, ScheduleLive, attach_scene, check_scenario,
};
use feedtrack_api::wire::{PlanRequest, ServerMessage, TrajectoryJson};
use feedtrack_api::{ApiError, ErrorCode, ErrorDetail};
use feedtrack_solver::astro::Utc;

/// Largest scenario message besides its scene (it goes to every watcher at each change); the
/// scene adds at most [`MAX_SCENE_BYTES`].
pub const MAX_SCENARIO_BYTES: usize = 96 * 1024;

/// A scenario's `{"type":"scenario",…}` message, serialised once for every client.
pub struct ScenarioMsg {
    /// Its id (as in frames).
    pub id: u64,
    /// Preset name.
    pub preset: String,
    /// The message text.
    pub text: Utf8Bytes,
}

/// A replay scenario, ready to run.
pub struct BuiltRun {
    /// The run (the solver's state, warm from one frame to the next).
    pub run: LiveRun,
    /// Its scenario message.
    pub scenario: Arc<ScenarioMsg>,
    /// What it was built from (to rebuild it after a panic in a frame).
    pub trajectory: TrajectoryJson,
}

/// A stored schedule, ready to follow at the wall clock.
pub struct BuiltSchedule {
    /// The stored schedule's id.
    pub id: i64,
    /// Its name.
    pub name: String,
    /// Its plan (to rebuild the run after a panic in a frame).
    pub plan: PlanRequest,
    /// The run.
    pub live: ScheduleLive,
    /// Its `now` scenario message (with the timeline).
    pub scenario: Arc<ScenarioMsg>,
    /// The commanded pose at any instant (for telemetry).
    pub commander: Arc<Commander>,
    /// Seconds until its first item starts, if it starts later.
    pub starts_in_s: Option<f64>,
}

fn message(
    json: &feedtrack_api::wire::ScenarioJson,
    what: &str,
    field: &str,
) -> Result<Utf8Bytes, ApiError> {
    let internal = |e: serde_json::Error| ApiError::new(ErrorCode::Internal, e.to_string());
    let text = serde_json::to_string(&ServerMessage::Scenario(Box::new(json.clone())))
        .map_err(internal)?;
    // The scene is bounded by its own construction; the limit is on what the request chose.
    let scene = match &json.scene {
        Some(s) => serde_json::to_string(s).map_err(internal)?.len(),
        None => 0,
    };
    if scene > MAX_SCENE_BYTES {
        return Err(ApiError::new(
            ErrorCode::Internal,
            format!("the scene is {scene} bytes, over its bound of {MAX_SCENE_BYTES}"),
        ));
    }
    if text.len() - scene > MAX_SCENARIO_BYTES {
        return Err(ApiError::Other {
            code: ErrorCode::InvalidInput,
            message: format!(
                "{what} would be a {} kB message to every watcher; at most {} kB",
                (text.len() - scene) / 1024,
                MAX_SCENARIO_BYTES / 1024
            ),
            field: Some(field.into()),
        });
    }
    Ok(text.into())
}

/// A refusal of a scenario: the api names its field as in the socket's `scenario` op
/// (`trajectory.…`), so it is passed on as it is.
fn scenario_refusal(e: ApiError) -> ErrorDetail {
    e.body().error
}

/// Checks a scenario's fields without looking at the sky or solving (microseconds): a bad
/// field is named even while changes are rate-limited.
pub fn validate_run(preset: &str, trajectory: Option<&TrajectoryJson>) -> Result<(), ErrorDetail> {
    check_scenario(preset, trajectory).map_err(scenario_refusal)
}

/// Builds scenario `id`: `preset` along `trajectory` (default: the preset's own), with its
/// scene (`LiveRun::with_scene`: up to 200 solves along the trajectory, the preset's cap map
/// made once per process).
pub fn build_run(
    id: u64,
    preset: &str,
    trajectory: Option<&TrajectoryJson>,
) -> Result<BuiltRun, ErrorDetail> {
    let built = (|| {
        let run = LiveRun::with_scene(id, preset, trajectory)?;
        let text = message(
            &run.scenario,
            "the scenario (use fewer samples or waypoints)",
            "trajectory",
        )?;
        let scenario = Arc::new(ScenarioMsg {
            id,
            preset: run.scenario.preset.clone(),
            text,
        });
        let trajectory = run.scenario.trajectory.clone();
        Ok::<_, ApiError>(BuiltRun {
            run,
            scenario,
            trajectory,
        })
    })();
    built.map_err(scenario_refusal)
}

/// Builds stored schedule `id` as scenario `scenario_id`, to be followed from `now` on: it
/// must be of the live run's `preset` and must not have ended.
pub fn build_schedule(
    id: i64,
    name: &str,
    plan: &PlanRequest,
    scenario_id: u64,
    preset: &str,
    now: Utc,
) -> Result<BuiltSchedule, ApiError> {
    let mut live = ScheduleLive::new(id, name, plan, scenario_id)?;
    if live.scenario.preset != preset {
        return Err(ApiError::Other {
            code: ErrorCode::InvalidInput,
            message: format!(
                "the live run (and its telemetry) is of preset {preset}; this schedule is for {}",
                live.scenario.preset
            ),
            field: Some("plan.preset".into()),
        });
    }
    let end = live.end();
    let past = now.seconds_since(&end);
    if past >= 0.0 {
        return Err(ApiError::Other {
            code: ErrorCode::InvalidInput,
            message: format!(
                "schedule {id} ended at {} ({:.0} s ago): there is nothing left to follow; store \
                 a schedule for the hours ahead",
                end.to_iso(),
                past
            ),
            field: Some("end_utc".into()),
        });
    }
    attach_scene(&mut live.scenario)?;
    let text = message(
        &live.scenario,
        "the schedule's timeline (fewer observations, shorter names)",
        "plan.observations",
    )?;
    let scenario = Arc::new(ScenarioMsg {
        id: scenario_id,
        preset: live.scenario.preset.clone(),
        text,
    });
    let ahead = live.start().seconds_since(&now);
    Ok(BuiltSchedule {
        id,
        name: name.to_string(),
        plan: plan.clone(),
        commander: Arc::new(live.commander()),
        live,
        scenario,
        starts_in_s: (ahead > 0.0).then_some(ahead),
    })
}
