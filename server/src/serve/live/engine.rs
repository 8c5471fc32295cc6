//! The live engine: one scenario on one clock, solved at [`ENGINE_HZ`], each frame serialised
//! once and published to every client through a `watch` channel.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use axum::extract::ws::Utf8Bytes;
use feedtrack_api::ops::{LiveRun, ScheduleLive, Telemetry, frame_pose};
use feedtrack_api::wire::{
    ClockJson, ControlJson, FrameJson, LiveModeJson, MeasuredJson, PlanRequest, ServerMessage,
    TelemetryRequest, TrajectoryJson,
};
use feedtrack_api::{ApiError, ErrorCode, ErrorDetail};
use feedtrack_solver::Pose;
use feedtrack_solver::live::{LiveClock, wrap};
use feedtrack_solver::sky::Utc;
use tokio::sync::watch;
use tokio_util::sync::CancellationToken;

use crate::serve::metrics::Metrics;
use crate::serve::store::Store;

/// Rate at which the engine computes frames (the most a client may ask for).
pub const ENGINE_HZ: f64 = 60.0;
/// Largest scenario message (it goes to every watcher at each change).
pub const MAX_SCENARIO_BYTES: usize = 96 * 1024;
/// Least frame rate a client may ask for.
pub const MIN_RATE_HZ: f64 = 0.1;

/// A scenario being run.
pub struct ScenarioRun {
    /// Its id (in frames).
    pub id: u64,
    /// Preset name.
    pub preset: String,
    /// `{"type":"scenario",…}`, serialised once.
    pub message: Utf8Bytes,
    trajectory: TrajectoryJson,
    start_s: f64,
    duration_s: f64,
}

impl ScenarioRun {
    fn fold(&self, t: f64) -> f64 {
        wrap(t, self.start_s, self.duration_s)
    }
}

/// A published frame.
pub struct Published {
    /// The scenario it belongs to.
    pub scenario: Arc<ScenarioRun>,
    /// `{"type":"frame",…}`, serialised once for every client.
    pub text: Utf8Bytes,
}

/// The active schedule, as the engine follows it in `now` mode.
pub struct NowRun {
    /// The stored schedule's id.
    pub schedule_id: i64,
    name: String,
    plan: PlanRequest,
    /// Its scenario (the `now` scenario message, with the timeline).
    scenario: Arc<ScenarioRun>,
    /// For the commanded pose at a measurement's instant (not solved).
    commander: ScheduleLive,
}

struct State {
    scenario: Arc<ScenarioRun>,
    clock: LiveClock,
    next_id: u64,
    last_change: Option<Instant>,
    /// The active schedule, if any.
    now: Option<Arc<NowRun>>,
    /// Following it (`now` mode); false: replaying `scenario`.
    follow_now: bool,
}

impl State {
    fn in_now(&self) -> Option<&Arc<NowRun>> {
        self.now.as_ref().filter(|_| self.follow_now)
    }
}

/// The latest measurement.
struct Latest {
    measured: MeasuredJson,
    utc: Utc,
}

/// How long the startup run's choice of source is kept.
const STARTUP_MEMO: Duration = Duration::from_secs(60);

/// Least time between two scenario changes (each one sends the scenario to every watcher).
pub const SCENARIO_EVERY: Duration = Duration::from_millis(500);

/// The live run.
pub struct Engine {
    state: Mutex<State>,
    /// Telemetry's forward problem, warm from the previous measurement.
    telemetry: Mutex<Telemetry>,
    latest: Mutex<Option<Latest>>,
    /// The pose of the latest replay frame (the command a measurement is compared with).
    last_pose: Mutex<Option<Pose>>,
    /// The database (schedules, telemetry).
    pub store: Store,
    frames: watch::Sender<Arc<Published>>,
    /// Metrics of the server.
    pub metrics: Arc<Metrics>,
    token: Option<String>,
    token_required: bool,
    origin: Instant,
    /// The startup run's preset and trajectory, for the `startup` op.
    startup: (String, Option<TrajectoryJson>),
    /// The startup run tracks the catalogue source best placed at the time (chosen again by
    /// the `startup` op); false: the configured trajectory.
    startup_best_source: std::sync::atomic::AtomicBool,
    /// The last choice of the startup run's source, kept a minute (choosing looks at the whole
    /// catalogue's sky: a flood of `startup` ops must not repeat it).
    startup_memo: Mutex<Option<(Instant, Option<TrajectoryJson>)>>,
}

fn scenario_run(
    id: u64,
    preset: &str,
    trajectory: Option<&TrajectoryJson>,
) -> Result<ScenarioRun, ApiError> {
    let run = LiveRun::new(id, preset, trajectory)?;
    let json = run.scenario.clone();
    let message = serde_json::to_string(&ServerMessage::Scenario(Box::new(json.clone())))
        .map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))?;
    if message.len() > MAX_SCENARIO_BYTES {
        return Err(ApiError::Other {
            code: ErrorCode::InvalidInput,
            message: format!(
                "the scenario would be a {} kB message to every watcher; at most {} kB (use fewer \
                 samples or waypoints)",
                message.len() / 1024,
                MAX_SCENARIO_BYTES / 1024
            ),
            field: Some("trajectory".into()),
        });
    }
    Ok(ScenarioRun {
        id,
        preset: json.preset,
        message: message.into(),
        trajectory: json.trajectory,
        start_s: run.start_s(),
        duration_s: json.duration_s,
    })
}

/// The refusal of a scenario change less than [`SCENARIO_EVERY`] after the last one.
fn too_soon(st: &State) -> Option<ErrorDetail> {
    st.last_change
        .is_some_and(|l| l.elapsed() < SCENARIO_EVERY)
        .then(|| {
            ErrorDetail::new(
                ErrorCode::RateLimited,
                format!(
                    "the scenario changed less than {} ms ago; try again shortly",
                    SCENARIO_EVERY.as_millis()
                ),
                None,
            )
        })
}

/// Runs `preset` along `trajectory` from now on (the `scenario` and `startup` ops).
fn change_scenario(
    st: &mut State,
    preset: &str,
    trajectory: Option<&TrajectoryJson>,
    wall: f64,
) -> Result<(), ErrorDetail> {
    let id = st.next_id;
    let new = scenario_run(id, preset, trajectory).map_err(|e| {
        let mut d = e.body().error;
        if let Some(f) = d.field.take() {
            d.field = Some(if f.starts_with("trajectory") || f == "preset" {
                f
            } else {
                format!("trajectory.{f}")
            });
        }
        d
    })?;
    if let Some(e) = too_soon(st) {
        return Err(e);
    }
    st.next_id += 1;
    st.last_change = Some(Instant::now());
    st.clock.seek(new.start_s, wall);
    st.scenario = Arc::new(new);
    st.follow_now = false;
    Ok(())
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A panic while holding this lock cannot leave the state inconsistent (plain fields).
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn wall_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

fn refuse(field: &str, message: String) -> ErrorDetail {
    ErrorDetail::new(ErrorCode::InvalidInput, message, Some(field))
}

impl Engine {
    /// An engine running `preset` (and `trajectory`, default the preset's) at `speed`.
    pub fn new(
        preset: &str,
        trajectory: Option<&TrajectoryJson>,
        speed: f64,
        metrics: Arc<Metrics>,
        token: Option<String>,
        token_required: bool,
        store: Store,
    ) -> Result<Arc<Self>, ApiError> {
        let run = Arc::new(scenario_run(1, preset, trajectory)?);
        let clock = LiveClock::new(run.start_s, 0.0, speed);
        let first = Arc::new(Published {
            scenario: run.clone(),
            text: Utf8Bytes::from_static("{}"),
        });
        let (frames, _) = watch::channel(first);
        Ok(Arc::new(Self {
            telemetry: Mutex::new(Telemetry::new(&run.preset)?),
            latest: Mutex::new(None),
            last_pose: Mutex::new(None),
            store,
            state: Mutex::new(State {
                scenario: run,
                clock,
                next_id: 2,
                last_change: None,
                now: None,
                follow_now: false,
            }),
            frames,
            metrics,
            token,
            token_required,
            origin: Instant::now(),
            startup: (preset.to_string(), trajectory.cloned()),
            startup_best_source: false.into(),
            startup_memo: Mutex::new(None),
        }))
    }

    /// Says that the startup run tracks the catalogue source best placed at the time: the
    /// `startup` op chooses it again.
    pub fn startup_tracks_best_source(&self) {
        self.startup_best_source.store(true, Ordering::Relaxed);
    }

    /// The startup run's preset and trajectory as of now.
    fn startup_scenario(&self) -> (String, Option<TrajectoryJson>) {
        let (preset, trajectory) = &self.startup;
        if self.startup_best_source.load(Ordering::Relaxed) {
            // The source best placed now, or (none up long enough) the preset's own
            // trajectory: never the startup's track replayed after its source has set.
            let mut memo = lock(&self.startup_memo);
            if let Some((at, t)) = memo.as_ref()
                && at.elapsed() < STARTUP_MEMO
            {
                return (preset.clone(), t.clone());
            }
            let now = feedtrack_solver::sky::Utc::from_unix_ms(wall_ms());
            let best =
                feedtrack_api::ops::best_track(preset, now, 4.0 * 3600.0, 1.0).map(|(_, t)| t);
            *memo = Some((Instant::now(), best.clone()));
            return (preset.clone(), best);
        }
        (preset.clone(), trajectory.clone())
    }

    /// Seconds on the engine's monotonic clock.
    fn wall_s(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }

    /// Computes frames at [`ENGINE_HZ`] until `shutdown`.
    pub async fn run(self: Arc<Self>, shutdown: CancellationToken) {
        let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / ENGINE_HZ));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut run: Option<LiveRun> = None;
        let mut now_live: Option<ScheduleLive> = None;
        loop {
            tokio::select! {
                _ = shutdown.cancelled() => return,
                _ = tick.tick() => {}
            }
            let (scenario, t, speed, paused, now) = {
                let st = lock(&self.state);
                match st.in_now() {
                    Some(n) => (n.scenario.clone(), 0.0, 1.0, false, Some(n.clone())),
                    None => {
                        let t = st.scenario.fold(st.clock.now(self.wall_s()));
                        (
                            st.scenario.clone(),
                            t,
                            st.clock.speed,
                            st.clock.paused,
                            None,
                        )
                    }
                }
            };
            let started = Instant::now();
            let wall = wall_ms();
            let utc = Utc::from_unix_ms(wall);
            let frame = match now {
                Some(n) => self.now_frame(&n, &mut now_live, utc, wall),
                None => {
                    now_live = None;
                    self.replay_frame(&scenario, &mut run, t, wall, speed, paused)
                }
            };
            let Some(mut frame) = frame else {
                continue;
            };
            if let Some(l) = lock(&self.latest).as_ref() {
                let mut m = l.measured.clone();
                m.age_s = utc.seconds_since(&l.utc);
                frame.measured = Some(Box::new(m));
            }
            self.metrics
                .observe_solve("live", started.elapsed().as_secs_f64());
            let Ok(text) = serde_json::to_string(&ServerMessage::Frame(frame)) else {
                continue;
            };
            self.frames.send_replace(Arc::new(Published {
                scenario,
                text: text.into(),
            }));
        }
    }

    /// A `now` frame of the active schedule at `utc` (the run rebuilt when the schedule changes).
    fn now_frame(
        &self,
        n: &NowRun,
        live: &mut Option<ScheduleLive>,
        utc: Utc,
        wall: f64,
    ) -> Option<FrameJson> {
        if live.as_ref().map(|l| l.scenario.scenario_id) != Some(n.scenario.id) {
            *live = ScheduleLive::new(n.schedule_id, &n.name, &n.plan, n.scenario.id).ok();
        }
        let l = live.as_mut()?;
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| l.frame(utc, wall))) {
            Ok(f) if feedtrack_api::finite::first_non_finite(&f).is_none() => {
                if f.error.is_some() {
                    self.metrics.live_frame_errors.inc();
                }
                Some(f)
            }
            _ => {
                self.metrics.live_frame_errors.inc();
                tracing::warn!("live (now) frame failed; the run is rebuilt");
                *live = None;
                None
            }
        }
    }

    /// A replay frame of `scenario` at scenario time `t`.
    fn replay_frame(
        &self,
        scenario: &ScenarioRun,
        run: &mut Option<LiveRun>,
        t: f64,
        wall: f64,
        speed: f64,
        paused: bool,
    ) -> Option<FrameJson> {
        if run.as_ref().map(|r| r.scenario.scenario_id) != Some(scenario.id) {
            *run = LiveRun::new(scenario.id, &scenario.preset, Some(&scenario.trajectory)).ok();
        }
        let r = run.as_mut()?;
        // Nothing a client sent may stop the engine: a panic in a dependency becomes an
        // error frame, the run is rebuilt, and the next frame is solved anyway.
        let frame = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            r.frame(t, wall, speed, paused)
        }));
        let frame = match frame {
            Ok(f) if feedtrack_api::finite::first_non_finite(&f).is_some() => {
                self.metrics.live_frame_errors.inc();
                r.error_frame(
                    t,
                    wall,
                    speed,
                    paused,
                    "this instant's pose or forces are not finite numbers".into(),
                )
            }
            Ok(f) => {
                if f.error.is_some() {
                    self.metrics.live_frame_errors.inc();
                }
                f
            }
            Err(_) => {
                self.metrics.live_frame_errors.inc();
                tracing::warn!(t_s = t, "live frame panicked; the run is rebuilt");
                let f = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    r.error_frame(
                        t,
                        wall,
                        speed,
                        paused,
                        "the solve failed at this instant".into(),
                    )
                }));
                *run = None;
                f.ok()?
            }
        };
        *lock(&self.last_pose) = Some(frame_pose(&frame));
        Some(frame)
    }

    fn clock_json(&self, st: &State, rate_hz: f64) -> ClockJson {
        match st.in_now() {
            Some(n) => ClockJson {
                t_s: 0.0,
                speed: 1.0,
                paused: false,
                scenario_id: n.scenario.id,
                rate_hz,
                mode: LiveModeJson::Now,
            },
            None => ClockJson {
                t_s: st.scenario.fold(st.clock.now(self.wall_s())),
                speed: st.clock.speed,
                paused: st.clock.paused,
                scenario_id: st.scenario.id,
                rate_hz,
                mode: LiveModeJson::Replay,
            },
        }
    }

    /// True when `token` allows changes (compared in constant time).
    pub fn token_ok(&self, token: Option<&str>) -> bool {
        use subtle::ConstantTimeEq;
        if !self.token_required {
            return true;
        }
        match (&self.token, token) {
            (Some(a), Some(b)) => bool::from(a.as_bytes().ct_eq(b.as_bytes())),
            _ => false,
        }
    }

    /// Applies a control message (the connection's own authorisation in `authorized`).
    pub fn apply(
        &self,
        msg: &ControlJson,
        authorized: bool,
        rate_hz: &AtomicU64,
    ) -> Result<ClockJson, ErrorDetail> {
        if !matches!(msg, ControlJson::Subscribe { .. })
            && !authorized
            && !self.token_ok(msg.token())
        {
            return Err(ErrorDetail::new(
                ErrorCode::Unauthorized,
                if self.token.is_some() {
                    "changing the live run needs the server's token (Authorization: Bearer …, \
                     ?token=… on the socket URL, or \"token\" in the message)"
                } else {
                    "changing the live run is disabled on this server: it listens beyond \
                     loopback and no FEEDTRACK_TOKEN is configured"
                },
                Some("token"),
            ));
        }
        let wall = self.wall_s();
        // The startup run's source is chosen before the lock (it looks at the sky), and only
        // when the change would be allowed: a flood of `startup` ops costs nothing.
        let startup = if matches!(msg, ControlJson::Startup { .. }) {
            if let Some(e) = too_soon(&lock(&self.state)) {
                return Err(e);
            }
            Some(self.startup_scenario())
        } else {
            None
        };
        let mut st = lock(&self.state);
        let run = st.scenario.clone();
        if st.in_now().is_some()
            && matches!(
                msg,
                ControlJson::Pause { .. }
                    | ControlJson::Resume { .. }
                    | ControlJson::Speed { .. }
                    | ControlJson::Seek { .. }
            )
        {
            return Err(ErrorDetail::new(
                ErrorCode::InvalidInput,
                format!(
                    "the live run follows the active schedule at the wall clock (now mode): {} \
                     does not apply; send {{\"op\":\"replay\"}} to replay a scenario instead",
                    msg.op()
                ),
                Some("op"),
            ));
        }
        if matches!(msg, ControlJson::Now { .. } | ControlJson::Replay { .. })
            && st.last_change.is_some_and(|l| l.elapsed() < SCENARIO_EVERY)
        {
            return Err(ErrorDetail::new(
                ErrorCode::RateLimited,
                format!(
                    "the live run changed less than {} ms ago; try again shortly",
                    SCENARIO_EVERY.as_millis()
                ),
                None,
            ));
        }
        match msg {
            ControlJson::Now { .. } => {
                if st.now.is_none() {
                    return Err(ErrorDetail::new(
                        ErrorCode::InvalidInput,
                        "no schedule is active: activate one (POST /api/v1/schedules/{id}/activate)",
                        Some("op"),
                    ));
                }
                if !st.follow_now {
                    st.follow_now = true;
                    st.last_change = Some(Instant::now());
                }
            }
            ControlJson::Replay { .. } => {
                if st.follow_now {
                    st.follow_now = false;
                    st.last_change = Some(Instant::now());
                    let start = run.start_s;
                    st.clock.seek(start, wall);
                }
            }
            ControlJson::Telemetry { .. } => {
                return Err(ErrorDetail::new(
                    ErrorCode::Internal,
                    "telemetry is taken by the socket's reader",
                    Some("op"),
                ));
            }
            ControlJson::Pause { .. } => st.clock.set_paused(true, wall, |t| run.fold(t)),
            ControlJson::Resume { .. } => st.clock.set_paused(false, wall, |t| run.fold(t)),
            ControlJson::Speed { factor, .. } => {
                if !(factor.is_finite() && *factor >= 1e-3 && *factor <= 1e5) {
                    return Err(refuse(
                        "factor",
                        format!("factor must be in [0.001, 100000], got {factor}"),
                    ));
                }
                st.clock.set_speed(*factor, wall, |t| run.fold(t));
            }
            ControlJson::Seek { t_s, .. } => {
                let (a, b) = (run.start_s, run.start_s + run.duration_s);
                if !(t_s.is_finite() && *t_s >= a && *t_s <= b) {
                    return Err(refuse(
                        "t_s",
                        format!("t_s must be within the trajectory, [{a}, {b}] s; got {t_s}"),
                    ));
                }
                st.clock.seek(*t_s, wall);
            }
            ControlJson::Subscribe { rate_hz: r } => {
                if !(r.is_finite() && *r >= MIN_RATE_HZ && *r <= ENGINE_HZ) {
                    return Err(refuse(
                        "rate_hz",
                        format!("rate_hz must be in [{MIN_RATE_HZ}, {ENGINE_HZ}], got {r}"),
                    ));
                }
                rate_hz.store(r.to_bits(), Ordering::Relaxed);
            }
            ControlJson::Scenario {
                preset, trajectory, ..
            } => change_scenario(&mut st, preset, trajectory.as_ref(), wall)?,
            ControlJson::Startup { .. } => {
                let (preset, trajectory) = startup.unwrap_or_else(|| self.startup_scenario());
                change_scenario(&mut st, &preset, trajectory.as_ref(), wall)?
            }
        }
        Ok(self.clock_json(&st, f64::from_bits(rate_hz.load(Ordering::Relaxed))))
    }

    /// The latest frame's channel.
    pub fn subscribe(&self) -> watch::Receiver<Arc<Published>> {
        self.frames.subscribe()
    }

    /// The current scenario's preset and id.
    pub fn scenario_info(&self) -> (String, u64) {
        let st = lock(&self.state);
        match st.in_now() {
            Some(n) => (n.scenario.preset.clone(), n.scenario.id),
            None => (st.scenario.preset.clone(), st.scenario.id),
        }
    }

    /// Follows stored schedule `id` (its `plan`) at the wall clock from now on (`now` mode).
    pub fn activate(&self, id: i64, name: &str, plan: &PlanRequest) -> Result<(), ApiError> {
        // The schedule is built outside the state lock: frames go on meanwhile.
        let (scenario_id, preset) = {
            let mut st = lock(&self.state);
            st.next_id += 1;
            (st.next_id - 1, st.scenario.preset.clone())
        };
        let commander = ScheduleLive::new(id, name, plan, scenario_id)?;
        if commander.scenario.preset != preset {
            return Err(ApiError::Other {
                code: ErrorCode::InvalidInput,
                message: format!(
                    "the live run (and its telemetry) is of preset {preset}; this schedule is for {}",
                    commander.scenario.preset
                ),
                field: Some("plan.preset".into()),
            });
        }
        let message = serde_json::to_string(&ServerMessage::Scenario(Box::new(
            commander.scenario.clone(),
        )))
        .map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))?;
        if message.len() > MAX_SCENARIO_BYTES {
            return Err(ApiError::Other {
                code: ErrorCode::InvalidInput,
                message: format!(
                    "the schedule's timeline would be a {} kB message to every watcher; at most \
                     {} kB (fewer observations, shorter names)",
                    message.len() / 1024,
                    MAX_SCENARIO_BYTES / 1024
                ),
                field: Some("plan.observations".into()),
            });
        }
        let scenario = Arc::new(ScenarioRun {
            id: scenario_id,
            preset: commander.scenario.preset.clone(),
            message: message.into(),
            trajectory: commander.scenario.trajectory.clone(),
            start_s: 0.0,
            duration_s: commander.scenario.duration_s,
        });
        let mut st = lock(&self.state);
        st.now = Some(Arc::new(NowRun {
            schedule_id: id,
            name: name.to_string(),
            plan: plan.clone(),
            scenario,
            commander,
        }));
        st.follow_now = true;
        st.last_change = Some(Instant::now());
        Ok(())
    }

    /// Whether the live run follows the active schedule now (`now` mode).
    pub fn following(&self) -> Option<i64> {
        lock(&self.state).in_now().map(|n| n.schedule_id)
    }

    /// Stops following schedule `id` if it is the active one (the replay resumes).
    pub fn deactivate(&self, id: i64) {
        let mut st = lock(&self.state);
        if st.now.as_ref().is_some_and(|n| n.schedule_id == id) {
            st.now = None;
            if st.follow_now {
                st.follow_now = false;
                let (start, wall) = (st.scenario.start_s, self.wall_s());
                st.clock.seek(start, wall);
            }
        }
    }

    /// The pose commanded at `utc`: the active schedule's in `now` mode, else the latest
    /// replay frame's.
    pub fn commanded(&self, utc: &Utc) -> Option<Pose> {
        let now = lock(&self.state).in_now().cloned();
        match now {
            Some(n) => n.commander.commanded(utc),
            None => lock(&self.last_pose).clone(),
        }
    }

    /// Takes a measurement: checks it, solves its pose (warm), compares it with the command at
    /// its instant, stores it (answering only once it is committed) and shows it in the next
    /// frames.
    pub async fn ingest(&self, req: &TelemetryRequest) -> Result<MeasuredJson, ApiError> {
        let now = Utc::from_unix_ms(wall_ms());
        let m = lock(&self.telemetry).check(req, now)?;
        let commanded = self.commanded(&m.utc);
        let measured = lock(&self.telemetry).measure(&m, commanded.as_ref(), now)?;
        let (a, b) = (
            serde_json::to_string(req)
                .map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))?,
            serde_json::to_string(&measured)
                .map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))?,
        );
        // (A full database is 507 storage_full, not 500: the store's own mapping.)
        self.store
            .insert_telemetry(m.utc.unix_ms(), a, b)
            .await
            .map_err(ApiError::from)?;
        let mut latest = lock(&self.latest);
        if latest
            .as_ref()
            .is_none_or(|l| m.utc.seconds_since(&l.utc) >= 0.0)
        {
            *latest = Some(Latest {
                measured: measured.clone(),
                utc: m.utc,
            });
        }
        Ok(measured)
    }
}
