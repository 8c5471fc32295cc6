//! Persistence: schedules and telemetry in SQLite (rusqlite with its bundled library).
//!
//! One thread owns the connection. Requests queue on a channel; the thread takes every request
//! waiting, runs each in its own savepoint inside one transaction, commits, and only then
//! answers them (group commit): nothing is acknowledged before it is in the database, and under
//! load many measurements share one commit. WAL mode with `synchronous = NORMAL`: a committed
//! transaction survives the process being killed (an operating-system crash may lose the last
//! ones). The schema is versioned by `PRAGMA user_version` and migrated at start.
//!
//! At start, before anything is served:
//!
//! * **one server per data directory.** The lock file `feedtrack.lock` is held (`flock`, through
//!   `File::try_lock`) for the life of the process and names its holder (pid, address); a second
//!   server on the directory refuses to start and says who holds it. The database itself is
//!   opened with `locking_mode = EXCLUSIVE` before its first access, and the lock is taken at
//!   once (`BEGIN EXCLUSIVE`): no other program can write it meanwhile, and SQLite keeps the
//!   WAL index in this process's memory, so there is no `-shm` file to be truncated or made
//!   read-only under us (a `SIGBUS` in a shared mapping).
//! * **`PRAGMA quick_check`.** A damaged file refuses the start with the file's name and how to
//!   move it aside; the server never runs with `/health` ok while every export fails.
//! * **quarantine.** A schedule row that cannot be read (text that is not UTF-8, a plan that
//!   does not parse as a plan, a report that is not JSON) is moved to the table `quarantine`
//!   with its reason and logged; `/health` counts them. The server starts without it.
//!
//! While running: a write that finds the disk full (`SQLITE_FULL`, also the `max_page_count`
//! cap) is [`StoreError::Full`] (507 `storage_full`) and reads go on; the number of stored
//! schedules is capped (`max_schedules`); a telemetry export is read in pages of
//! [`EXPORT_PAGE_ROWS`] rows, one job each, so writes go on between its pages and an export
//! holds only a few pages in memory; at most `max_exports` run at once.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use feedtrack_api::{ApiError, ErrorCode};
use rusqlite::{Connection, OptionalExtension, params};
use serde::Serialize;
use tokio::sync::{OwnedSemaphorePermit, Semaphore, oneshot};

use super::config::Config;
use open::{lock_data_dir, migrate, open_file, quarantine_schedules};

/// Schema migrations, in order: migration `k` takes `user_version` from `k` to `k + 1`.
const MIGRATIONS: &[&str] = &[
    // 1: schedules and telemetry.
    "CREATE TABLE schedules (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        name TEXT NOT NULL,
        created_utc TEXT NOT NULL,
        active INTEGER NOT NULL DEFAULT 0,
        start_utc TEXT NOT NULL,
        end_utc TEXT NOT NULL,
        plan_json TEXT NOT NULL,
        report_json TEXT NOT NULL
    );
    CREATE UNIQUE INDEX schedules_one_active ON schedules(active) WHERE active = 1;
    CREATE TABLE telemetry (
        id INTEGER PRIMARY KEY,
        utc_ms REAL NOT NULL,
        received_ms REAL NOT NULL,
        measurement_json TEXT NOT NULL,
        measured_json TEXT NOT NULL
    );
    CREATE INDEX telemetry_utc ON telemetry(utc_ms);
    CREATE INDEX telemetry_received ON telemetry(received_ms);",
    // 2: rows moved aside because they cannot be read. The row's columns are copied as they
    // were (no declared type: a blob or bad text stays what it was).
    "CREATE TABLE quarantine (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        from_table TEXT NOT NULL,
        row_id INTEGER NOT NULL,
        reason TEXT NOT NULL,
        quarantined_utc TEXT NOT NULL,
        name, created_utc, active, start_utc, end_utc, plan_json, report_json
    );",
    // 3: `Idempotency-Key` of `POST /schedules`: the schedule a key made, kept 24 h (and
    // deleted with its schedule).
    "CREATE TABLE idempotency (
        key TEXT PRIMARY KEY,
        schedule_id INTEGER NOT NULL,
        created_ms REAL NOT NULL
    );
    CREATE INDEX idempotency_created ON idempotency(created_ms);
    CREATE INDEX idempotency_schedule ON idempotency(schedule_id);",
];

/// The database's file name in the data directory.
pub const DB_FILE: &str = "feedtrack.sqlite3";
/// The lock file's name in the data directory (holds the pid and address of its server).
pub const LOCK_FILE: &str = "feedtrack.lock";
/// Rows of one export page: one job on the database thread (writes go on between pages).
pub const EXPORT_PAGE_ROWS: usize = 500;
/// Rows one job looks at when a CSV export counts its cables before it starts.
const SCAN_PAGE_ROWS: usize = 5000;
/// How long an `Idempotency-Key` is remembered.
pub const IDEMPOTENCY_KEEP: Duration = Duration::from_secs(24 * 3600);
/// Test hook, not a setting: the database's size cap in pages (`PRAGMA max_page_count`), so a
/// test can fill it without filling a disk. Read only in [`Store::open`].
pub const TEST_MAX_PAGES_ENV: &str = "FEEDTRACK_TEST_MAX_PAGES";

/// Most requests committed together.
const MAX_BATCH: usize = 4096;
/// How often old telemetry (and expired idempotency keys) are deleted.
const RETENTION_EVERY: Duration = Duration::from_secs(60);

/// A stored schedule's row.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleRow {
    /// Id.
    pub id: i64,
    /// Name.
    pub name: String,
    /// When stored.
    pub created_utc: String,
    /// Followed by the live run.
    pub active: bool,
    /// Start of the first item.
    pub start_utc: String,
    /// End of the last item.
    pub end_utc: String,
    /// The `PlanRequest` as JSON.
    pub plan_json: String,
    /// The plan answer as JSON.
    pub report_json: String,
}

/// A schedule to store.
#[derive(Debug, Clone)]
pub struct NewSchedule {
    /// Name (trimmed).
    pub name: String,
    /// When stored.
    pub created_utc: String,
    /// Start of the first item.
    pub start_utc: String,
    /// End of the last item.
    pub end_utc: String,
    /// The `PlanRequest` as JSON.
    pub plan_json: String,
    /// The plan answer as JSON.
    pub report_json: String,
}

/// What [`Store::insert_schedule`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum Inserted {
    /// Stored, with this id.
    New(i64),
    /// Its `Idempotency-Key` already made this schedule from the same request: nothing new.
    Replayed(ScheduleRow),
}

/// An `Idempotency-Key` seen before?
#[derive(Debug, Clone, PartialEq)]
pub enum KeyState {
    /// Not in the last 24 h (or its schedule was deleted since).
    Unused,
    /// It made this schedule from the same request.
    Same(ScheduleRow),
    /// It made schedule `id` from another request.
    Different(i64),
}

/// A stored measurement's row.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryRow {
    /// Its row id (with `utc_ms`, the export's cursor).
    pub id: i64,
    /// Its instant, ms since the Unix epoch.
    pub utc_ms: f64,
    /// The measurement as sent (JSON).
    pub measurement_json: String,
    /// Its solution (JSON).
    pub measured_json: String,
}

/// An export cursor: `(utc_ms, id)` of a measurement; rows are ordered by it.
pub type Cursor = (f64, i64);

/// One page of a telemetry export, fixed before its first byte: the rows with
/// `from_ms ≤ utc < to_ms`, after `after`, up to `end`, and no later arrival than `max_id` (the
/// newest row when it was asked for), so a streamed export holds what one query would have
/// answered at that moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Export {
    from_ms: f64,
    to_ms: f64,
    max_id: i64,
    /// Rows after this cursor.
    pub after: Cursor,
    end: Cursor,
    /// The `after` of the next page (this page's last row) when the range holds more rows
    /// than the limit.
    pub next: Option<Cursor>,
}

/// Why a store operation failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// SQLite said no.
    #[error("database: {0}")]
    Sql(rusqlite::Error),
    /// The disk, or the database's size cap, is full: nothing of the request was stored.
    #[error(
        "the database is full ({0}); nothing was stored. Free space on its disk (or lower \
         telemetry_retention_days); reading still works"
    )]
    Full(String),
    /// The transaction the request shared was not committed.
    #[error("the database did not commit: {0}")]
    Commit(String),
    /// The store's thread has stopped.
    #[error("the database thread has stopped")]
    Gone,
    /// Opening, locking, checking or migrating failed.
    #[error("{0}")]
    Open(String),
    /// `max_schedules` schedules are stored already.
    #[error(
        "the server keeps at most {cap} schedules (max_schedules) and has {cap}: delete one \
         (DELETE /api/v1/schedules/{{id}}) or raise max_schedules"
    )]
    TooManySchedules {
        /// The cap.
        cap: usize,
    },
    /// An `Idempotency-Key` used before with another request.
    #[error(
        "Idempotency-Key {key:?} was used in the last 24 h for another request (it made \
         schedule {id}); send a new key with a new request"
    )]
    KeyReused {
        /// The key.
        key: String,
        /// The schedule it made.
        id: i64,
    },
}

fn is_full(e: &rusqlite::Error) -> bool {
    e.sqlite_error_code() == Some(rusqlite::ErrorCode::DiskFull)
}

impl From<rusqlite::Error> for StoreError {
    fn from(e: rusqlite::Error) -> Self {
        if is_full(&e) {
            StoreError::Full(e.to_string())
        } else {
            StoreError::Sql(e)
        }
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> ApiError {
        match e {
            StoreError::Full(_) | StoreError::TooManySchedules { .. } => {
                ApiError::new(ErrorCode::StorageFull, e.to_string())
            }
            StoreError::KeyReused { .. } => ApiError::Other {
                code: ErrorCode::InvalidRequest,
                message: e.to_string(),
                field: Some("Idempotency-Key".into()),
            },
            other => ApiError::new(ErrorCode::Internal, other.to_string()),
        }
    }
}

/// How a batch's transaction ended for the requests in it that did succeed.
#[derive(Debug, Clone)]
struct Failure {
    full: bool,
    message: String,
}

impl Failure {
    fn of(e: &rusqlite::Error) -> Failure {
        Failure {
            full: is_full(e),
            message: e.to_string(),
        }
    }

    fn error(self) -> StoreError {
        if self.full {
            StoreError::Full(self.message)
        } else {
            StoreError::Commit(self.message)
        }
    }
}

/// Answers the caller once the batch's outcome is known.
type Finish = Box<dyn FnOnce(Result<(), Failure>) + Send>;
/// Runs on the database thread inside the batch's transaction; true when it failed because
/// the database is full.
type Job = Box<dyn FnOnce(&Connection) -> (Finish, bool) + Send>;

/// The store's state as `/health` shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum StoreState {
    /// Writes are committed.
    Ok,
    /// The last write found the disk (or the size cap) full; reads still work.
    Full,
    /// The last commit failed for another reason (see the log).
    Failing,
}

/// `store` in `GET /health`.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct StoreHealth {
    /// Whether writes are committed.
    pub state: StoreState,
    /// The database file (`null`: in memory, nothing is kept).
    pub path: Option<String>,
    /// Rows moved to the table `quarantine` because they could not be read (so far).
    pub quarantined: u64,
    /// Stored schedules.
    pub schedules: u64,
    /// Most stored schedules (`max_schedules`).
    pub max_schedules: usize,
}

#[derive(Default)]
struct Status {
    full: AtomicBool,
    failing: AtomicBool,
    schedules: AtomicU64,
    quarantined: AtomicU64,
}

/// Handle to the database thread (cheap to clone).
#[derive(Clone)]
pub struct Store {
    jobs: mpsc::SyncSender<Job>,
    /// Where the database is (`None`: in memory).
    pub path: Option<PathBuf>,
    status: Arc<Status>,
    exports: Arc<Semaphore>,
    max_exports: usize,
    max_schedules: usize,
}

/// What [`Store::open`] needs.
#[derive(Debug, Clone)]
pub struct StoreOptions {
    /// The data directory, or [`IN_MEMORY`].
    pub data_dir: PathBuf,
    /// Telemetry older than this is deleted (every minute).
    pub retention: Duration,
    /// Most stored schedules.
    pub max_schedules: usize,
    /// Exports streamed at once.
    pub max_exports: usize,
    /// Who holds the directory, for the lock file (the server's address).
    pub holder: String,
}

impl StoreOptions {
    /// The options of a server's configuration (its `bind` is the bound address by then).
    pub fn of(config: &Config) -> StoreOptions {
        StoreOptions {
            data_dir: config.data_dir.clone(),
            retention: config.telemetry_retention,
            max_schedules: config.max_schedules,
            max_exports: config.max_exports,
            holder: config.bind.to_string(),
        }
    }
}

/// `data_dir` meaning "keep nothing" (tests only).
pub const IN_MEMORY: &str = ":memory:";

fn now_ms() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

fn now_iso() -> String {
    feedtrack_solver::astro::Utc::from_unix_ms(now_ms()).to_iso()
}

/// Runs `f` in a savepoint of the batch's transaction (undone alone if it fails).
fn in_savepoint<T>(
    c: &Connection,
    f: impl FnOnce(&Connection) -> Result<T, StoreError>,
) -> Result<T, StoreError> {
    c.execute_batch("SAVEPOINT job")?;
    let undo = || {
        // Fails when SQLite has rolled the whole transaction back already (the batch sees it).
        let _ = c.execute_batch("ROLLBACK TO job; RELEASE job");
    };
    match f(c) {
        Ok(v) => match c.execute_batch("RELEASE job") {
            Ok(()) => Ok(v),
            Err(e) => {
                undo();
                Err(e.into())
            }
        },
        Err(e) => {
            undo();
            Err(e)
        }
    }
}

type Reply<T> = oneshot::Receiver<Result<T, StoreError>>;

fn make_job<T: Send + 'static>(
    f: impl FnOnce(&Connection) -> Result<T, StoreError> + Send + 'static,
) -> (Job, Reply<T>) {
    let (tx, rx) = oneshot::channel::<Result<T, StoreError>>();
    let job: Job = Box::new(move |c: &Connection| {
        let result = in_savepoint(c, f);
        let full = matches!(result, Err(StoreError::Full(_)));
        let finish: Finish = Box::new(move |outcome: Result<(), Failure>| {
            let _ = tx.send(match (result, outcome) {
                (Err(e), _) => Err(e),
                (Ok(v), Ok(())) => Ok(v),
                (Ok(_), Err(f)) => Err(f.error()),
            });
        });
        (finish, full)
    });
    (job, rx)
}

impl Store {
    /// Opens (creating if missing) `data_dir/feedtrack.sqlite3`, or an in-memory database for
    /// [`IN_MEMORY`]: locks the directory, checks the file, migrates it, quarantines what
    /// cannot be read and starts the database thread. Telemetry older than `retention` is
    /// deleted every minute.
    pub fn open(opts: &StoreOptions) -> Result<Store, StoreError> {
        let (mut conn, path, lock) = if opts.data_dir.as_os_str() == IN_MEMORY {
            (Connection::open_in_memory()?, None, None)
        } else {
            std::fs::create_dir_all(&opts.data_dir).map_err(|e| {
                StoreError::Open(format!(
                    "cannot create the data directory {}: {e}",
                    opts.data_dir.display()
                ))
            })?;
            let lock = lock_data_dir(&opts.data_dir, &opts.holder)?;
            let path = opts.data_dir.join(DB_FILE);
            (open_file(&path)?, Some(path), Some(lock))
        };
        let shown = path
            .as_ref()
            .map_or_else(|| IN_MEMORY.to_string(), |p| p.display().to_string());
        let at = |e: StoreError| StoreError::Open(format!("the database {shown}: {e}"));
        migrate(&mut conn).map_err(at)?;
        let moved = quarantine_schedules(&mut conn).map_err(at)?;
        let count = |sql: &str| -> Result<u64, StoreError> {
            Ok(conn.query_row(sql, [], |r| r.get::<_, i64>(0))?.max(0) as u64)
        };
        let status = Arc::new(Status::default());
        status.schedules.store(
            count("SELECT count(*) FROM schedules").map_err(at)?,
            Ordering::Relaxed,
        );
        let quarantined = count("SELECT count(*) FROM quarantine").map_err(at)?;
        status.quarantined.store(quarantined, Ordering::Relaxed);
        if moved > 0 || quarantined > 0 {
            tracing::warn!(
                now = moved,
                total = quarantined,
                "database: rows in quarantine (unreadable; see the table quarantine)"
            );
        }
        // Test hook (see TEST_MAX_PAGES_ENV): only an integer ≥ 1 is applied.
        if let Ok(v) = std::env::var(TEST_MAX_PAGES_ENV) {
            match v.trim().parse::<u32>() {
                Ok(n) if n >= 1 => {
                    let got: i64 = conn
                        .query_row(&format!("PRAGMA max_page_count = {n}"), [], |r| r.get(0))
                        .map_err(|e| at(e.into()))?;
                    tracing::warn!(pages = got, "database: size capped ({TEST_MAX_PAGES_ENV})");
                }
                _ => {
                    tracing::warn!(value = %v, "{TEST_MAX_PAGES_ENV} ignored (not an integer ≥ 1)")
                }
            }
        }
        let (jobs, rx) = mpsc::sync_channel::<Job>(65_536);
        let retention = opts.retention;
        let thread_status = status.clone();
        std::thread::Builder::new()
            .name("feedtrack-store".into())
            .spawn(move || {
                // The directory stays locked as long as its database is open.
                let _lock = lock;
                run(conn, rx, retention, &thread_status)
            })
            .map_err(|e| StoreError::Open(format!("cannot start the database thread: {e}")))?;
        Ok(Store {
            jobs,
            path,
            status,
            exports: Arc::new(Semaphore::new(opts.max_exports)),
            max_exports: opts.max_exports,
            max_schedules: opts.max_schedules,
        })
    }

    /// The store's state for `/health` (never waits for the database).
    pub fn health(&self) -> StoreHealth {
        let state = if self.status.full.load(Ordering::Relaxed) {
            StoreState::Full
        } else if self.status.failing.load(Ordering::Relaxed) {
            StoreState::Failing
        } else {
            StoreState::Ok
        };
        StoreHealth {
            state,
            path: self.path.as_ref().map(|p| p.display().to_string()),
            quarantined: self.status.quarantined.load(Ordering::Relaxed),
            schedules: self.status.schedules.load(Ordering::Relaxed),
            max_schedules: self.max_schedules,
        }
    }

    /// A slot for one telemetry export, if one is free (held until its last page is sent).
    pub fn try_export(&self) -> Option<OwnedSemaphorePermit> {
        self.exports.clone().try_acquire_owned().ok()
    }

    /// Exports streamed at once (`max_exports`).
    pub fn max_exports(&self) -> usize {
        self.max_exports
    }

    /// Runs `f` in the next transaction; answers after it is committed.
    async fn call<T: Send + 'static>(
        &self,
        f: impl FnOnce(&Connection) -> Result<T, StoreError> + Send + 'static,
    ) -> Result<T, StoreError> {
        let (job, rx) = make_job(f);
        match self.jobs.try_send(job) {
            Ok(()) => {}
            Err(mpsc::TrySendError::Full(job)) => {
                // A full queue waits (on the blocking pool) rather than growing without bound.
                let jobs = self.jobs.clone();
                tokio::task::spawn_blocking(move || jobs.send(job))
                    .await
                    .map_err(|_| StoreError::Gone)?
                    .map_err(|_| StoreError::Gone)?;
            }
            Err(mpsc::TrySendError::Disconnected(_)) => return Err(StoreError::Gone),
        }
        rx.await.map_err(|_| StoreError::Gone)?
    }

    /// [`Store::call`] from a blocking thread (never from an async task).
    fn call_blocking<T: Send + 'static>(
        &self,
        f: impl FnOnce(&Connection) -> Result<T, StoreError> + Send + 'static,
    ) -> Result<T, StoreError> {
        let (job, rx) = make_job(f);
        self.jobs.send(job).map_err(|_| StoreError::Gone)?;
        rx.blocking_recv().map_err(|_| StoreError::Gone)?
    }

    /// Whether `key` made a schedule in the 24 h before `now_ms`, and from this request
    /// (`name` trimmed, `plan_json` as stored).
    pub async fn key_state(
        &self,
        key: String,
        name: String,
        plan_json: String,
        now_ms: f64,
    ) -> Result<KeyState, StoreError> {
        self.call(move |t| key_state(t, &key, &name, &plan_json, now_ms))
            .await
    }

    /// Stores a new schedule (inactive), unless `max_schedules` are stored, or `key` made one
    /// from the same request in the 24 h before `now_ms` (then that one; another request with
    /// the key is [`StoreError::KeyReused`]). Check, insert and key are one transaction.
    pub async fn insert_schedule(
        &self,
        s: NewSchedule,
        key: Option<String>,
        now_ms: f64,
    ) -> Result<Inserted, StoreError> {
        let cap = self.max_schedules;
        let inserted = self
            .call(move |t| {
                if let Some(k) = &key {
                    match key_state(t, k, &s.name, &s.plan_json, now_ms)? {
                        KeyState::Same(row) => return Ok(Inserted::Replayed(row)),
                        KeyState::Different(id) => {
                            return Err(StoreError::KeyReused { key: k.clone(), id });
                        }
                        // (An expired key, or one whose schedule is gone, is used again.)
                        KeyState::Unused => {
                            t.execute("DELETE FROM idempotency WHERE key = ?1", [k])?;
                        }
                    }
                }
                let n: i64 = t.query_row("SELECT count(*) FROM schedules", [], |r| r.get(0))?;
                if n >= 0 && n as usize >= cap {
                    return Err(StoreError::TooManySchedules { cap });
                }
                t.execute(
                    "INSERT INTO schedules (name, created_utc, active, start_utc, end_utc, \
                     plan_json, report_json) VALUES (?1, ?2, 0, ?3, ?4, ?5, ?6)",
                    params![
                        s.name,
                        s.created_utc,
                        s.start_utc,
                        s.end_utc,
                        s.plan_json,
                        s.report_json
                    ],
                )?;
                let id = t.last_insert_rowid();
                if let Some(k) = &key {
                    t.execute(
                        "INSERT INTO idempotency (key, schedule_id, created_ms) VALUES (?1, ?2, ?3)",
                        params![k, id, now_ms],
                    )?;
                }
                Ok(Inserted::New(id))
            })
            .await?;
        if matches!(inserted, Inserted::New(_)) {
            self.status.schedules.fetch_add(1, Ordering::Relaxed);
        }
        Ok(inserted)
    }

    /// Schedules newest first, with an id below `before` (all: `None`), at most `limit`
    /// (without plan and report text); true when more follow.
    pub async fn list_schedules(
        &self,
        before: Option<i64>,
        limit: usize,
    ) -> Result<(Vec<ScheduleRow>, bool), StoreError> {
        let before = before.unwrap_or(i64::MAX);
        self.call(move |t| {
            let mut q = t.prepare_cached(
                "SELECT id, name, created_utc, active, start_utc, end_utc FROM schedules \
                 WHERE id < ?1 ORDER BY id DESC LIMIT ?2",
            )?;
            let rows = q.query_map(params![before, limit as i64 + 1], |r| {
                Ok(ScheduleRow {
                    id: r.get(0)?,
                    name: r.get(1)?,
                    created_utc: r.get(2)?,
                    active: r.get::<_, i64>(3)? != 0,
                    start_utc: r.get(4)?,
                    end_utc: r.get(5)?,
                    plan_json: String::new(),
                    report_json: String::new(),
                })
            })?;
            let mut rows = rows.collect::<rusqlite::Result<Vec<_>>>()?;
            let more = rows.len() > limit;
            rows.truncate(limit);
            Ok((rows, more))
        })
        .await
    }

    /// One schedule, whole.
    pub async fn schedule(&self, id: i64) -> Result<Option<ScheduleRow>, StoreError> {
        self.call(move |t| Ok(get_schedule(t, id)?)).await
    }

    /// The active schedule, if any.
    pub async fn active_schedule(&self) -> Result<Option<ScheduleRow>, StoreError> {
        self.call(|t| {
            let id: Option<i64> = t
                .query_row("SELECT id FROM schedules WHERE active = 1", [], |r| {
                    r.get(0)
                })
                .optional()?;
            match id {
                Some(id) => Ok(get_schedule(t, id)?),
                None => Ok(None),
            }
        })
        .await
    }

    /// Makes `id` the only active schedule; false if there is no such schedule.
    pub async fn activate(&self, id: i64) -> Result<bool, StoreError> {
        self.call(move |t| {
            let exists: Option<i64> = t
                .query_row("SELECT id FROM schedules WHERE id = ?1", [id], |r| r.get(0))
                .optional()?;
            if exists.is_none() {
                return Ok(false);
            }
            t.execute("UPDATE schedules SET active = 0 WHERE active = 1", [])?;
            t.execute("UPDATE schedules SET active = 1 WHERE id = ?1", [id])?;
            Ok(true)
        })
        .await
    }

    /// Makes `id` inactive; its row (as it is now), if it exists.
    pub async fn deactivate(&self, id: i64) -> Result<Option<ScheduleRow>, StoreError> {
        self.call(move |t| {
            t.execute("UPDATE schedules SET active = 0 WHERE id = ?1", [id])?;
            Ok(get_schedule(t, id)?)
        })
        .await
    }

    /// Deletes `id` (deactivated first) and its idempotency key; the row as it was, if it
    /// existed.
    pub async fn delete_schedule(&self, id: i64) -> Result<Option<ScheduleRow>, StoreError> {
        let row = self
            .call(move |t| {
                let row = get_schedule(t, id)?;
                if row.is_some() {
                    t.execute("UPDATE schedules SET active = 0 WHERE id = ?1", [id])?;
                    t.execute("DELETE FROM idempotency WHERE schedule_id = ?1", [id])?;
                    t.execute("DELETE FROM schedules WHERE id = ?1", [id])?;
                }
                Ok(row)
            })
            .await?;
        if row.is_some() {
            self.status.schedules.fetch_sub(1, Ordering::Relaxed);
        }
        Ok(row)
    }

    /// Stores one measurement and its solution.
    pub async fn insert_telemetry(
        &self,
        utc_ms: f64,
        measurement_json: String,
        measured_json: String,
    ) -> Result<(), StoreError> {
        self.call(move |t| {
            let mut q = t.prepare_cached(
                "INSERT INTO telemetry (utc_ms, received_ms, measurement_json, measured_json) \
                 VALUES (?1, ?2, ?3, ?4)",
            )?;
            q.execute(params![utc_ms, now_ms(), measurement_json, measured_json])?;
            Ok(())
        })
        .await
    }
}

fn key_state(
    t: &Connection,
    key: &str,
    name: &str,
    plan_json: &str,
    now_ms: f64,
) -> Result<KeyState, StoreError> {
    let id: Option<i64> = t
        .query_row(
            "SELECT schedule_id FROM idempotency WHERE key = ?1 AND created_ms > ?2",
            params![key, now_ms - IDEMPOTENCY_KEEP.as_secs_f64() * 1e3],
            |r| r.get(0),
        )
        .optional()?;
    let Some(id) = id else {
        return Ok(KeyState::Unused);
    };
    Ok(match get_schedule(t, id)? {
        None => KeyState::Unused,
        Some(row) if row.name == name && row.plan_json == plan_json => KeyState::Same(row),
        Some(row) => KeyState::Different(row.id),
    })
}

fn get_schedule(t: &Connection, id: i64) -> rusqlite::Result<Option<ScheduleRow>> {
    t.query_row(
        "SELECT id, name, created_utc, active, start_utc, end_utc, plan_json, report_json \
         FROM schedules WHERE id = ?1",
        [id],
        |r| {
            Ok(ScheduleRow {
                id: r.get(0)?,
                name: r.get(1)?,
                created_utc: r.get(2)?,
                active: r.get::<_, i64>(3)? != 0,
                start_utc: r.get(4)?,
                end_utc: r.get(5)?,
                plan_json: r.get(6)?,
                report_json: r.get(7)?,
            })
        },
    )
    .optional()
}

/// The database thread: group commits until every handle is dropped.
fn run(conn: Connection, rx: mpsc::Receiver<Job>, retention: Duration, status: &Status) {
    let mut last_cleanup = Instant::now();
    while let Ok(first) = rx.recv() {
        let mut batch = vec![first];
        while batch.len() < MAX_BATCH {
            match rx.try_recv() {
                Ok(j) => batch.push(j),
                Err(_) => break,
            }
        }
        run_batch(&conn, batch, status);
        if last_cleanup.elapsed() >= RETENTION_EVERY {
            last_cleanup = Instant::now();
            cleanup(&conn, retention, now_ms());
        }
    }
}

/// Deletes telemetry older than `retention` and idempotency keys older than 24 h.
fn cleanup(conn: &Connection, retention: Duration, now_ms: f64) {
    let cutoff = now_ms - retention.as_secs_f64() * 1e3;
    if let Err(e) = conn.execute("DELETE FROM telemetry WHERE received_ms < ?1", [cutoff]) {
        tracing::warn!(error = %e, "database: retention cleanup failed");
    }
    let keys = now_ms - IDEMPOTENCY_KEEP.as_secs_f64() * 1e3;
    if let Err(e) = conn.execute("DELETE FROM idempotency WHERE created_ms <= ?1", [keys]) {
        tracing::warn!(error = %e, "database: idempotency key cleanup failed");
    }
}

/// One group commit: every job in a savepoint of one transaction, then the commit, then the
/// answers. When SQLite rolls the whole transaction back itself (it may, after `SQLITE_FULL`
/// or an I/O error), the jobs before are answered with that failure and the rest go on in a
/// new transaction.
fn run_batch(conn: &Connection, batch: Vec<Job>, status: &Status) {
    let before = conn.total_changes();
    let mut pending: Vec<Finish> = Vec::with_capacity(batch.len());
    let (mut open, mut saw_full) = (false, false);
    for job in batch {
        if !open {
            match conn.execute_batch("BEGIN") {
                Ok(()) => open = true,
                Err(e) => tracing::error!(error = %e, "database: cannot begin a transaction"),
            }
        }
        let (finish, full) = job(conn);
        saw_full |= full;
        if full {
            status.full.store(true, Ordering::Relaxed);
        }
        if !open {
            // It ran on its own: its savepoint was its transaction, and its result says all.
            finish(Ok(()));
            continue;
        }
        pending.push(finish);
        if conn.is_autocommit() {
            let failure = Failure {
                full,
                message: "rolled back by SQLite with the transaction it shared".into(),
            };
            for f in pending.drain(..) {
                f(Err(failure.clone()));
            }
            open = false;
        }
    }
    if !open {
        return;
    }
    match conn.execute_batch("COMMIT") {
        Ok(()) => {
            if !saw_full && conn.total_changes() > before {
                status.full.store(false, Ordering::Relaxed);
            }
            status.failing.store(false, Ordering::Relaxed);
            for f in pending {
                f(Ok(()));
            }
        }
        Err(e) => {
            let failure = Failure::of(&e);
            if failure.full {
                status.full.store(true, Ordering::Relaxed);
            } else {
                status.failing.store(true, Ordering::Relaxed);
            }
            tracing::error!(error = %e, "database: commit failed");
            if !conn.is_autocommit() {
                let _ = conn.execute_batch("ROLLBACK");
            }
            for f in pending {
                f(Err(failure.clone()));
            }
        }
    }
}

mod export;
mod open;
#[cfg(test)]
mod tests;
