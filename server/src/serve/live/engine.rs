//! The live engine: one owner of the live run, on its own thread.
//!
//! The engine thread owns the replay scenario (a [`BuiltRun`]), the followed schedule (a
//! [`BuiltSchedule`]), the looping clock and the latest measurement. Nobody else touches them:
//! handlers and sockets send it typed [`Command`]s over a bounded channel, each carrying what
//! was already *built* on the blocking pool (outside any lock, after its rate limit was
//! checked), so handling a command is a swap. At [`ENGINE_HZ`] it solves one frame (a warm
//! inverse, microseconds), serialises it once, and publishes it with its [`Pose`] through a
//! `watch` channel; what handlers need to know of its state ([`Status`]: the preset, the
//! followed schedule, its commanded poses) is published on a second one. Time comes from an
//! injected [`Clock`]; [`Core`] is the engine without its thread, driven by tests.

use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::extract::ws::Utf8Bytes;
use feedtrack_api::ops::{Commander, LiveRun, LoopClock};
use feedtrack_api::wire::{ClockJson, FrameJson, LiveModeJson, MeasuredJson, ServerMessage};
use feedtrack_api::{ErrorCode, ErrorDetail};
use feedtrack_solver::Pose;
use feedtrack_solver::astro::Utc;
use tokio::sync::{oneshot, watch};
use tokio_util::sync::CancellationToken;

use super::build::{BuiltRun, BuiltSchedule, ScenarioMsg};
use super::clock::Clock;
use crate::serve::metrics::Metrics;

/// Rate at which the engine computes frames (the most a client may ask for).
pub const ENGINE_HZ: f64 = 60.0;
/// Least frame rate a client may ask for.
pub const MIN_RATE_HZ: f64 = 0.1;
/// Default least time between two changes of the live run (each one sends the scenario to
/// every watcher): scenarios, startup, activation, now/replay (`[live] change_every_s`).
pub const CHANGE_EVERY: Duration = Duration::from_millis(500);
/// Commands waiting for the engine at most (a full queue answers `busy`).
pub const COMMAND_QUEUE: usize = 256;

/// A frame as published: its text for every client and the pose it shows.
pub struct Frame {
    /// `{"type":"frame",…}`, serialised once.
    pub text: Utf8Bytes,
    /// The pose it shows (the command a measurement is compared with in a replay).
    pub pose: Pose,
}

/// What clients are sent: the scenario being run and its latest frame (`None`: none yet).
pub struct Published {
    /// The scenario (sent to a client whenever its id changes).
    pub scenario: Arc<ScenarioMsg>,
    /// The latest frame.
    pub frame: Option<Frame>,
}

/// What handlers may know of the engine's state.
#[derive(Clone)]
pub struct Status {
    /// The preset being shown.
    pub preset: String,
    /// The scenario being shown.
    pub scenario_id: u64,
    /// The active schedule (followed unless a viewer asked for a replay).
    pub active: Option<i64>,
    /// The schedule followed now (`now` mode).
    pub following: Option<i64>,
    /// The active schedule's commanded poses.
    pub commander: Option<Arc<Commander>>,
}

/// A change of the live clock (the socket's ops).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClockOp {
    /// Stop the replay clock.
    Pause,
    /// Restart it.
    Resume,
    /// Set its speed factor.
    Speed(f64),
    /// Show this scenario time.
    Seek(f64),
    /// Follow the active schedule at the wall clock.
    Now,
    /// Replay the scenario instead.
    Replay,
    /// Change nothing (the clock's state, e.g. for a `subscribe` ack).
    Query,
}

impl ClockOp {
    /// True for the ops that change the mode (rate-limited like scenario changes).
    pub fn changes_mode(&self) -> bool {
        matches!(self, ClockOp::Now | ClockOp::Replay)
    }
}

type Reply<T> = oneshot::Sender<T>;

/// What the engine is told.
pub enum Command {
    /// Replay this scenario from its start.
    Scenario(Box<BuiltRun>, Reply<ClockJson>),
    /// Follow this schedule (it becomes the active one).
    Activate(Box<BuiltSchedule>, Reply<()>),
    /// Stop following schedule `id` if it is the active one; answers whether it was.
    Deactivate(i64, Reply<bool>),
    /// Change the clock or the mode.
    Clock(ClockOp, Reply<Result<ClockJson, ErrorDetail>>),
    /// Show this measurement (taken at this instant) in the next frames.
    Measured(Box<MeasuredJson>, Utc),
}

/// The latest measurement.
struct Latest {
    measured: MeasuredJson,
    utc: Utc,
}

/// The engine's state and its frame, without the thread (tests drive it directly).
pub struct Core {
    clock: Arc<dyn Clock>,
    replay: BuiltRun,
    loop_clock: LoopClock,
    now: Option<BuiltSchedule>,
    follow_now: bool,
    latest: Option<Latest>,
    frames: watch::Sender<Arc<Published>>,
    status: watch::Sender<Status>,
    metrics: Arc<Metrics>,
}

fn refuse(field: &str, message: String) -> ErrorDetail {
    ErrorDetail::new(ErrorCode::InvalidInput, message, Some(field))
}

impl Core {
    /// An engine replaying `first` at `speed` from now on.
    pub fn new(first: BuiltRun, speed: f64, clock: Arc<dyn Clock>, metrics: Arc<Metrics>) -> Self {
        let loop_clock = LoopClock::new(
            first.run.start_s(),
            first.run.duration_s(),
            speed,
            clock.mono(),
        );
        let (frames, _) = watch::channel(Arc::new(Published {
            scenario: first.scenario.clone(),
            frame: None,
        }));
        let (status, _) = watch::channel(Status {
            preset: first.scenario.preset.clone(),
            scenario_id: first.scenario.id,
            active: None,
            following: None,
            commander: None,
        });
        Self {
            clock,
            replay: first,
            loop_clock,
            now: None,
            follow_now: false,
            latest: None,
            frames,
            status,
            metrics,
        }
    }

    /// The frames' channel.
    pub fn frames(&self) -> watch::Receiver<Arc<Published>> {
        self.frames.subscribe()
    }

    /// The status channel.
    pub fn status(&self) -> watch::Receiver<Status> {
        self.status.subscribe()
    }

    fn following(&self) -> Option<&BuiltSchedule> {
        self.now.as_ref().filter(|_| self.follow_now)
    }

    fn scenario(&self) -> &Arc<ScenarioMsg> {
        match self.following() {
            Some(n) => &n.scenario,
            None => &self.replay.scenario,
        }
    }

    fn publish_status(&self) {
        let s = self.scenario();
        self.status.send_replace(Status {
            preset: s.preset.clone(),
            scenario_id: s.id,
            active: self.now.as_ref().map(|n| n.id),
            following: self.following().map(|n| n.id),
            commander: self.now.as_ref().map(|n| n.commander.clone()),
        });
    }

    /// The clock as the socket's acks show it (`rate_hz` is the client's own: 0 here).
    pub fn clock_json(&self) -> ClockJson {
        match self.following() {
            Some(n) => ClockJson {
                t_s: self.clock.utc().seconds_since(&n.live.start()),
                speed: 1.0,
                paused: false,
                scenario_id: n.scenario.id,
                rate_hz: 0.0,
                mode: LiveModeJson::Now,
            },
            None => ClockJson {
                t_s: self.loop_clock.t_s(self.clock.mono()),
                speed: self.loop_clock.speed(),
                paused: self.loop_clock.paused(),
                scenario_id: self.replay.scenario.id,
                rate_hz: 0.0,
                mode: LiveModeJson::Replay,
            },
        }
    }

    /// Applies a command (a swap: everything was built before). A change of what is shown is
    /// published at once with its first frame: nobody sees the old run's frame after the ack.
    pub fn handle(&mut self, cmd: Command) {
        let shown = self.scenario().id;
        self.apply(cmd);
        if self.scenario().id != shown {
            self.tick();
        }
    }

    fn apply(&mut self, cmd: Command) {
        match cmd {
            Command::Scenario(run, reply) => {
                let run = *run;
                self.loop_clock
                    .restart(run.run.start_s(), run.run.duration_s(), self.clock.mono());
                self.replay = run;
                self.follow_now = false;
                self.publish_status();
                let _ = reply.send(self.clock_json());
            }
            Command::Activate(s, reply) => {
                self.now = Some(*s);
                self.follow_now = true;
                self.publish_status();
                let _ = reply.send(());
            }
            Command::Deactivate(id, reply) => {
                let was = self.now.as_ref().is_some_and(|n| n.id == id);
                if was {
                    self.now = None;
                    if self.follow_now {
                        self.follow_now = false;
                        self.loop_clock.rewind(self.clock.mono());
                    }
                    // Telemetry no longer applies to what is shown.
                    self.latest = None;
                    self.publish_status();
                }
                let _ = reply.send(was);
            }
            Command::Clock(op, reply) => {
                let r = self.clock_op(op);
                if r.is_ok() {
                    self.publish_status();
                }
                let _ = reply.send(r.map(|()| self.clock_json()));
            }
            Command::Measured(m, utc) => {
                if self
                    .latest
                    .as_ref()
                    .is_none_or(|l| utc.seconds_since(&l.utc) >= 0.0)
                {
                    self.latest = Some(Latest { measured: *m, utc });
                }
            }
        }
    }

    fn clock_op(&mut self, op: ClockOp) -> Result<(), ErrorDetail> {
        let at = self.clock.mono();
        if self.following().is_some()
            && matches!(
                op,
                ClockOp::Pause | ClockOp::Resume | ClockOp::Speed(_) | ClockOp::Seek(_)
            )
        {
            return Err(refuse(
                "op",
                "the live run follows the active schedule at the wall clock (now mode): the \
                 replay clock does not apply; send {\"op\":\"replay\"} to replay a scenario \
                 instead"
                    .into(),
            ));
        }
        match op {
            ClockOp::Query => {}
            ClockOp::Pause => self.loop_clock.set_paused(true, at),
            ClockOp::Resume => self.loop_clock.set_paused(false, at),
            ClockOp::Speed(f) => {
                if !(f.is_finite() && (1e-3..=1e5).contains(&f)) {
                    return Err(refuse(
                        "factor",
                        format!("factor must be in [0.001, 100000], got {f}"),
                    ));
                }
                self.loop_clock.set_speed(f, at);
            }
            ClockOp::Seek(t) => {
                if !self.loop_clock.contains(t) {
                    let (a, b) = self.loop_clock.span();
                    return Err(refuse(
                        "t_s",
                        format!("t_s must be within the trajectory, [{a}, {b}] s; got {t}"),
                    ));
                }
                self.loop_clock.seek(t, at);
            }
            ClockOp::Now => {
                if self.now.is_none() {
                    return Err(refuse(
                        "op",
                        "no schedule is active: activate one (POST /api/v1/schedules/{id}/activate)"
                            .into(),
                    ));
                }
                self.follow_now = true;
            }
            ClockOp::Replay => {
                if self.follow_now {
                    self.follow_now = false;
                    self.loop_clock.rewind(at);
                }
            }
        }
        Ok(())
    }

    /// Solves and publishes the frame of this instant.
    pub fn tick(&mut self) {
        let started = std::time::Instant::now();
        let utc = self.clock.utc();
        let wall_ms = utc.unix_ms();
        let frame = if self.follow_now && self.now.is_some() {
            self.now_frame(utc, wall_ms)
        } else {
            self.replay_frame(wall_ms)
        };
        let Some((mut json, pose)) = frame else {
            return;
        };
        if let Some(l) = &self.latest {
            let mut m = l.measured.clone();
            m.age_s = utc.seconds_since(&l.utc);
            json.measured = Some(Box::new(m));
        }
        self.metrics
            .observe_solve("live", started.elapsed().as_secs_f64());
        let Ok(text) = serde_json::to_string(&ServerMessage::Frame(json)) else {
            return;
        };
        self.frames.send_replace(Arc::new(Published {
            scenario: self.scenario().clone(),
            frame: Some(Frame {
                text: text.into(),
                pose,
            }),
        }));
    }

    fn now_frame(&mut self, utc: Utc, wall_ms: f64) -> Option<(FrameJson, Pose)> {
        let n = self.now.as_mut()?;
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            n.live.frame_posed(utc, wall_ms)
        }));
        match r {
            Ok((f, pose)) if feedtrack_api::finite::first_non_finite(&f).is_none() => {
                if f.error.is_some() {
                    self.metrics.live_frame_errors.inc();
                }
                Some((f, pose))
            }
            _ => {
                self.metrics.live_frame_errors.inc();
                tracing::warn!(
                    schedule = n.id,
                    "live (now) frame failed; its run is rebuilt"
                );
                // Rare (a bug): the run's solver state is rebuilt here, from the stored plan.
                if let Ok(live) =
                    feedtrack_api::ops::ScheduleLive::new(n.id, &n.name, &n.plan, n.scenario.id)
                {
                    n.live = live;
                }
                None
            }
        }
    }

    fn replay_frame(&mut self, wall_ms: f64) -> Option<(FrameJson, Pose)> {
        let t = self.loop_clock.t_s(self.clock.mono());
        let (speed, paused) = (self.loop_clock.speed(), self.loop_clock.paused());
        let run = &mut self.replay.run;
        // Nothing a client sent may stop the engine: a panic in a dependency becomes an
        // error frame, the run is rebuilt, and the next frame is solved anyway.
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run.frame_posed(t, wall_ms, speed, paused)
        }));
        match r {
            Ok((f, pose)) if feedtrack_api::finite::first_non_finite(&f).is_some() => {
                self.metrics.live_frame_errors.inc();
                let f = run.error_frame(
                    t,
                    wall_ms,
                    speed,
                    paused,
                    "this instant's pose or forces are not finite numbers".into(),
                );
                Some((f, pose))
            }
            Ok((f, pose)) => {
                if f.error.is_some() {
                    self.metrics.live_frame_errors.inc();
                }
                Some((f, pose))
            }
            Err(_) => {
                self.metrics.live_frame_errors.inc();
                tracing::warn!(t_s = t, "live frame panicked; the run is rebuilt");
                // Only the run: its scenario message (and scene) are unchanged, and nothing
                // else is solved on this thread.
                let id = self.replay.scenario.id;
                let preset = self.replay.scenario.preset.clone();
                if let Ok(run) = LiveRun::new(id, &preset, Some(&self.replay.trajectory)) {
                    self.replay.run = run;
                }
                None
            }
        }
    }
}

/// The rate limit of changes to the live run ([`CHANGE_EVERY`]), checked *before* anything is
/// built, with at most one change being built at a time.
pub struct Gate {
    clock: Arc<dyn Clock>,
    every: Duration,
    state: Mutex<GateState>,
}

struct GateState {
    last: Option<Duration>,
    building: bool,
}

/// A change allowed by the [`Gate`]: [`Ticket::commit`] when it took effect; dropped
/// uncommitted (refused, failed) it leaves the limit as it was.
pub struct Ticket {
    gate: Arc<Gate>,
    committed: bool,
}

impl Gate {
    /// A gate on `clock` letting a change through at most every `every`.
    pub fn new(clock: Arc<dyn Clock>, every: Duration) -> Arc<Self> {
        Arc::new(Self {
            clock,
            every,
            state: Mutex::new(GateState {
                last: None,
                building: false,
            }),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, GateState> {
        // Plain fields: a panic while holding the lock cannot leave them inconsistent.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A ticket for one change, or `rate_limited`.
    pub fn begin(self: &Arc<Self>) -> Result<Ticket, ErrorDetail> {
        let mut s = self.lock();
        let now = self.clock.mono();
        if s.building {
            return Err(ErrorDetail::new(
                ErrorCode::RateLimited,
                "another change of the live run is being prepared; try again shortly",
                None,
            ));
        }
        if s.last.is_some_and(|l| now.saturating_sub(l) < self.every) {
            return Err(ErrorDetail::new(
                ErrorCode::RateLimited,
                format!(
                    "the live run changed less than {} ms ago; try again shortly",
                    self.every.as_millis()
                ),
                None,
            ));
        }
        s.building = true;
        Ok(Ticket {
            gate: self.clone(),
            committed: false,
        })
    }
}

impl Ticket {
    /// The change took effect: the next one waits [`CHANGE_EVERY`].
    pub fn commit(mut self) {
        self.committed = true;
    }
}

impl Drop for Ticket {
    fn drop(&mut self) {
        let mut s = self.gate.lock();
        s.building = false;
        if self.committed {
            s.last = Some(self.gate.clock.mono());
        }
    }
}

/// The handle everybody else holds: commands in, frames and status out.
#[derive(Clone)]
pub struct Engine {
    commands: SyncSender<Command>,
    frames: watch::Receiver<Arc<Published>>,
    status: watch::Receiver<Status>,
    /// The rate limit of changes.
    pub gate: Arc<Gate>,
    /// Where time comes from.
    pub clock: Arc<dyn Clock>,
}

/// The engine's thread is gone (the server is stopping).
fn gone() -> ErrorDetail {
    ErrorDetail::new(
        ErrorCode::Busy,
        "the live engine is not running (the server is stopping)",
        None,
    )
}

impl Engine {
    /// Starts the engine thread on `core`, letting changes through at most every
    /// `change_every`; it stops at `shutdown`.
    pub fn start(
        core: Core,
        change_every: Duration,
        shutdown: CancellationToken,
    ) -> Result<Self, String> {
        let (tx, rx) = sync_channel(COMMAND_QUEUE);
        let handle = Engine {
            commands: tx,
            frames: core.frames(),
            status: core.status(),
            gate: Gate::new(core.clock.clone(), change_every),
            clock: core.clock.clone(),
        };
        std::thread::Builder::new()
            .name("feedtrack-live".into())
            .spawn(move || run(core, rx, shutdown))
            .map_err(|e| format!("cannot start the live engine's thread: {e}"))?;
        Ok(handle)
    }

    /// A handle on `core` without a thread: commands wait until the test calls
    /// [`Core::handle`] with what [`Engine::take`] gives.
    pub fn detached(core: &Core) -> (Self, Receiver<Command>) {
        let (tx, rx) = sync_channel(COMMAND_QUEUE);
        (
            Engine {
                commands: tx,
                frames: core.frames(),
                status: core.status(),
                gate: Gate::new(core.clock.clone(), CHANGE_EVERY),
                clock: core.clock.clone(),
            },
            rx,
        )
    }

    /// Sends a command and waits for its answer (never blocks the caller's thread: a full
    /// queue is `busy`).
    async fn call<T>(&self, make: impl FnOnce(Reply<T>) -> Command) -> Result<T, ErrorDetail> {
        let (tx, rx) = oneshot::channel();
        match self.commands.try_send(make(tx)) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                return Err(ErrorDetail::new(
                    ErrorCode::Busy,
                    "the live engine has too many changes waiting; try again shortly",
                    None,
                ));
            }
            Err(TrySendError::Disconnected(_)) => return Err(gone()),
        }
        rx.await.map_err(|_| gone())
    }

    /// Replays `run` from its start (its ticket is committed once the engine runs it).
    pub async fn scenario(&self, run: BuiltRun, ticket: Ticket) -> Result<ClockJson, ErrorDetail> {
        let r = self
            .call(|reply| Command::Scenario(Box::new(run), reply))
            .await?;
        ticket.commit();
        Ok(r)
    }

    /// Follows `schedule` from now on.
    pub async fn activate(&self, schedule: BuiltSchedule) -> Result<(), ErrorDetail> {
        self.call(|reply| Command::Activate(Box::new(schedule), reply))
            .await
    }

    /// Stops following schedule `id`; whether it was the active one.
    pub async fn deactivate(&self, id: i64) -> Result<bool, ErrorDetail> {
        self.call(|reply| Command::Deactivate(id, reply)).await
    }

    /// A clock or mode change (mode changes are rate-limited by the [`Gate`]).
    pub async fn clock_op(&self, op: ClockOp) -> Result<ClockJson, ErrorDetail> {
        let ticket = if op.changes_mode() {
            Some(self.gate.begin()?)
        } else {
            None
        };
        let r = self.call(|reply| Command::Clock(op, reply)).await??;
        if let Some(t) = ticket {
            t.commit();
        }
        Ok(r)
    }

    /// Shows a measurement in the next frames (dropped when the queue is full: the next one
    /// will do).
    pub fn measured(&self, m: MeasuredJson, utc: Utc) {
        let _ = self.commands.try_send(Command::Measured(Box::new(m), utc));
    }

    /// The latest frame's channel.
    pub fn subscribe(&self) -> watch::Receiver<Arc<Published>> {
        self.frames.clone()
    }

    /// The engine's state as last published.
    pub fn status(&self) -> Status {
        self.status.borrow().clone()
    }

    /// The schedule followed now, if any.
    pub fn following(&self) -> Option<i64> {
        self.status.borrow().following
    }

    /// The pose commanded at `utc`: the active schedule's when it is followed, else the
    /// latest replay frame's.
    pub fn commanded(&self, utc: &Utc) -> Option<Pose> {
        let s = self.status.borrow().clone();
        match (s.following, s.commander) {
            (Some(_), Some(c)) => c.commanded(utc),
            _ => self.frames.borrow().frame.as_ref().map(|f| f.pose.clone()),
        }
    }
}

/// The engine thread: a frame every `1/ENGINE_HZ` (by the machine's clock: pacing only, the
/// frames' times come from the injected one), commands in between, until `shutdown` or until
/// every handle is dropped.
fn run(mut core: Core, rx: Receiver<Command>, shutdown: CancellationToken) {
    let period = Duration::from_secs_f64(1.0 / ENGINE_HZ);
    let mut next = std::time::Instant::now();
    while !shutdown.is_cancelled() {
        let now = std::time::Instant::now();
        if now >= next {
            core.tick();
            next += period;
            if next <= now {
                // Late (the machine was busy): skip the missed ticks, never burst.
                next = now + period;
            }
            continue;
        }
        match rx.recv_timeout(next - now) {
            Ok(cmd) => core.handle(cmd),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
}
