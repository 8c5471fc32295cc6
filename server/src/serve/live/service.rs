//! The live run as a service for handlers and sockets: changes are rate-limited by the
//! engine's [`Gate`](super::engine::Gate) *before* anything is built, built on the blocking
//! pool, then handed to the [`Engine`] as a command. Activation, deactivation and deletion of
//! schedules go one at a time ([`Live::changes`]), so that the store's active schedule and the
//! followed one never differ.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use feedtrack_api::wire::{ClockJson, PlanRequest, TrajectoryJson};
use feedtrack_api::{ApiError, ErrorDetail};

use super::build::{BuiltSchedule, build_run, build_schedule, validate_run};
use super::engine::{Engine, Ticket};
use crate::serve::pool::Pool;

/// How long the startup run's choice of source is kept.
const STARTUP_MEMO: Duration = Duration::from_secs(60);

/// The startup run: its preset and trajectory, or the catalogue source best placed now.
pub struct Startup {
    /// Preset.
    pub preset: String,
    /// The configured trajectory (`None`: the preset's).
    pub trajectory: Option<TrajectoryJson>,
    /// True: the source best placed at the time is tracked (chosen again by `startup`).
    pub best_source: bool,
    /// The last choice, kept a minute (choosing looks at the whole catalogue's sky).
    memo: Mutex<Option<(Duration, Option<TrajectoryJson>)>>,
}

impl Startup {
    /// The startup run of `preset` along `trajectory`; `best_source`: see the field.
    pub fn new(preset: &str, trajectory: Option<TrajectoryJson>, best_source: bool) -> Self {
        Self {
            preset: preset.to_string(),
            trajectory,
            best_source,
            memo: Mutex::new(None),
        }
    }
}

/// The live run's service.
pub struct Live {
    /// The engine.
    pub engine: Engine,
    pool: Pool,
    /// The live run's preset (that of telemetry and of the schedules it can follow).
    pub preset: String,
    startup: Startup,
    next_id: AtomicU64,
    /// Held while a schedule is activated, deactivated or deleted (store and engine together).
    pub changes: tokio::sync::Mutex<()>,
}

fn internal(e: ApiError) -> ErrorDetail {
    e.body().error
}

impl Live {
    /// The service of `engine` (running scenario `first_id`), building on `pool`.
    pub fn new(engine: Engine, pool: Pool, startup: Startup, first_id: u64) -> Self {
        Self {
            engine,
            pool,
            preset: startup.preset.clone(),
            startup,
            next_id: AtomicU64::new(first_id + 1),
            changes: tokio::sync::Mutex::new(()),
        }
    }

    /// A new scenario id.
    pub fn next_id(&self) -> u64 {
        self.next_id.fetch_add(1, Ordering::Relaxed)
    }

    /// Replays `preset` along `trajectory` from its start (the `scenario` op).
    pub async fn scenario(
        &self,
        preset: String,
        trajectory: Option<TrajectoryJson>,
    ) -> Result<ClockJson, ErrorDetail> {
        validate_run(&preset, trajectory.as_ref())?;
        let ticket = self.engine.gate.begin()?;
        self.build_and_run(ticket, preset, trajectory).await
    }

    async fn build_and_run(
        &self,
        ticket: Ticket,
        preset: String,
        trajectory: Option<TrajectoryJson>,
    ) -> Result<ClockJson, ErrorDetail> {
        let id = self.next_id();
        let permit = self.pool.solve_slot().await.map_err(internal)?;
        let run = self
            .pool
            .blocking("scenario", permit, move |_| {
                build_run(id, &preset, trajectory.as_ref())
            })
            .await
            .map_err(internal)??;
        self.engine.scenario(run, ticket).await
    }

    /// Back to the startup run (the `startup` op): the source best placed now, chosen at most
    /// once a minute.
    pub async fn startup(&self) -> Result<ClockJson, ErrorDetail> {
        let ticket = self.engine.gate.begin()?;
        let s = &self.startup;
        let trajectory = if s.best_source {
            let now = self.engine.clock.mono();
            let kept = s
                .memo
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .as_ref()
                .filter(|(at, _)| now.saturating_sub(*at) < STARTUP_MEMO)
                .map(|(_, t)| t.clone());
            match kept {
                Some(t) => t,
                None => {
                    let (preset, utc) = (s.preset.clone(), self.engine.clock.utc());
                    let permit = self.pool.solve_slot().await.map_err(internal)?;
                    let best = self
                        .pool
                        .blocking("startup", permit, move |_| {
                            feedtrack_api::ops::best_track(&preset, utc, 4.0 * 3600.0, 1.0)
                                .map(|(_, t)| t)
                        })
                        .await
                        .map_err(internal)?;
                    *s.memo.lock().unwrap_or_else(|p| p.into_inner()) = Some((now, best.clone()));
                    best
                }
            }
        } else {
            s.trajectory.clone()
        };
        self.build_and_run(ticket, s.preset.clone(), trajectory)
            .await
    }

    /// Builds stored schedule `id` for following from now on (on the pool).
    pub async fn build_schedule(
        &self,
        id: i64,
        name: String,
        plan: PlanRequest,
    ) -> Result<BuiltSchedule, ApiError> {
        let scenario_id = self.next_id();
        let (preset, now) = (self.preset.clone(), self.engine.clock.utc());
        self.pool
            .solve("schedule", move |_| {
                build_schedule(id, &name, &plan, scenario_id, &preset, now)
            })
            .await
    }
}
