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

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use feedtrack_api::wire::PlanRequest;
use feedtrack_api::{ApiError, ErrorCode};
use rusqlite::types::ValueRef;
use rusqlite::{Connection, OptionalExtension, params};
use serde::Serialize;
use tokio::sync::{OwnedSemaphorePermit, Semaphore, oneshot};

use super::config::Config;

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

fn migrate(conn: &mut Connection) -> Result<(), StoreError> {
    let version: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    let known = MIGRATIONS.len() as i64;
    if version > known {
        return Err(StoreError::Open(format!(
            "the database has schema version {version}; this feedtrack knows up to {known} \
             (a newer feedtrack wrote it)"
        )));
    }
    for (k, sql) in MIGRATIONS.iter().enumerate().skip(version.max(0) as usize) {
        let tx = conn.transaction()?;
        tx.execute_batch(sql)?;
        tx.pragma_update(None, "user_version", k as i64 + 1)?;
        tx.commit()?;
    }
    Ok(())
}

fn now_ms() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

fn now_iso() -> String {
    feedtrack_solver::sky::Utc::from_unix_ms(now_ms()).to_iso()
}

/// Takes the data directory's lock file and writes the holder into it; refused, naming the
/// holder, while another process holds it. (An advisory `flock`: released by the system when
/// the holder exits, however it exits, so a stale file never blocks a start. Assumption: the
/// directory is on a local file system; `flock` over NFS may not exclude.)
fn lock_data_dir(dir: &Path, holder: &str) -> Result<File, StoreError> {
    let path = dir.join(LOCK_FILE);
    let shown = path.display();
    // Not truncated before it is locked: the holder's text must survive a refused start.
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| StoreError::Open(format!("cannot open the lock file {shown}: {e}")))?;
    match f.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut text = String::new();
            let _ = (&mut f).take(4096).read_to_string(&mut text);
            let field = |k: &str| {
                text.lines()
                    .find_map(|l| l.strip_prefix(k))
                    .map(str::trim)
                    .filter(|v| !v.is_empty())
                    .unwrap_or("unknown")
                    .to_string()
            };
            return Err(StoreError::Open(format!(
                "the data directory {} is in use by another feedtrack (pid {}, listening on \
                 {}; lock file {shown}): stop that one, or give this one another --data-dir",
                dir.display(),
                field("pid="),
                field("address="),
            )));
        }
        Err(std::fs::TryLockError::Error(e)) => {
            return Err(StoreError::Open(format!("cannot lock {shown}: {e}")));
        }
    }
    let write = |f: &mut File| -> std::io::Result<()> {
        f.set_len(0)?;
        f.rewind()?;
        write!(f, "pid={}\naddress={holder}\n", std::process::id())?;
        f.sync_all()
    };
    write(&mut f)
        .map_err(|e| StoreError::Open(format!("cannot write the lock file {shown}: {e}")))?;
    Ok(f)
}

/// The error of a damaged database file, with what to do.
fn damaged(path: &Path, detail: &str) -> StoreError {
    let p = path.display();
    StoreError::Open(format!(
        "the database {p} is damaged ({detail}); feedtrack will not serve from it. Move it \
         aside and start again on a new, empty database: stop every feedtrack on this \
         directory, then `mv {p} {p}.damaged` (and, if present, `mv {p}-wal {p}.damaged-wal`); \
         `sqlite3 {p}.damaged .recover` may save its rows"
    ))
}

/// Opens the database file exclusively (see the module's documentation) and checks it.
fn open_file(path: &Path) -> Result<Connection, StoreError> {
    let fail = |what: &str, e: rusqlite::Error| -> StoreError {
        match e.sqlite_error_code() {
            Some(rusqlite::ErrorCode::DatabaseCorrupt | rusqlite::ErrorCode::NotADatabase) => {
                damaged(path, &e.to_string())
            }
            Some(rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked) => {
                StoreError::Open(format!(
                    "the database {} is in use by another program (an sqlite3 shell, a \
                     backup?): {e}; close it and start again",
                    path.display()
                ))
            }
            _ => StoreError::Open(format!(
                "cannot {what} the database {}: {e}",
                path.display()
            )),
        }
    };
    let conn = Connection::open(path).map_err(|e| fail("open", e))?;
    // Before the first access in WAL mode: then SQLite never maps a shared-memory WAL index.
    let mode: String = conn
        .query_row("PRAGMA locking_mode = EXCLUSIVE", [], |r| r.get(0))
        .map_err(|e| fail("set up", e))?;
    let journal: String = conn
        .query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))
        .map_err(|e| fail("set up", e))?;
    if !mode.eq_ignore_ascii_case("exclusive") || !journal.eq_ignore_ascii_case("wal") {
        return Err(StoreError::Open(format!(
            "the database {} is in locking mode {mode:?}, journal mode {journal:?}; feedtrack \
             needs exclusive, wal",
            path.display()
        )));
    }
    conn.pragma_update(None, "synchronous", "NORMAL")
        .map_err(|e| fail("set up", e))?;
    conn.busy_timeout(Duration::from_millis(500))
        .map_err(|e| fail("set up", e))?;
    // Take the lock now (and keep it: exclusive mode never releases it).
    conn.execute_batch("BEGIN EXCLUSIVE; COMMIT;")
        .map_err(|e| fail("lock", e))?;
    let found: Vec<String> = conn
        .prepare("PRAGMA quick_check(5)")
        .and_then(|mut q| q.query_map([], |r| r.get::<_, String>(0))?.collect())
        .map_err(|e| fail("check", e))?;
    if found.len() != 1 || found[0] != "ok" {
        return Err(damaged(path, &format!("quick_check: {}", found.join("; "))));
    }
    Ok(conn)
}

/// A column that must be text.
fn text_of<'a>(v: ValueRef<'a>, column: &str) -> Result<&'a str, String> {
    match v {
        ValueRef::Text(b) => {
            std::str::from_utf8(b).map_err(|e| format!("{column} is not UTF-8 text ({e})"))
        }
        ValueRef::Null => Err(format!("{column} is missing (NULL)")),
        ValueRef::Integer(_) => Err(format!("{column} is an integer, not text")),
        ValueRef::Real(_) => Err(format!("{column} is a number, not text")),
        ValueRef::Blob(_) => Err(format!("{column} is a blob, not text")),
    }
}

/// Why a schedule row cannot be served, if it cannot.
fn unreadable(r: &rusqlite::Row<'_>) -> rusqlite::Result<Option<String>> {
    let mut why = Vec::new();
    for (i, column) in [
        (1, "name"),
        (2, "created_utc"),
        (4, "start_utc"),
        (5, "end_utc"),
    ] {
        if let Err(e) = text_of(r.get_ref(i)?, column) {
            why.push(e);
        }
    }
    if !matches!(r.get_ref(3)?, ValueRef::Integer(_)) {
        why.push("active is not an integer".into());
    }
    match text_of(r.get_ref(6)?, "plan_json") {
        Ok(s) => {
            if let Err(e) = serde_json::from_str::<PlanRequest>(s) {
                why.push(format!("plan_json is not a plan: {e}"));
            }
        }
        Err(e) => why.push(e),
    }
    match text_of(r.get_ref(7)?, "report_json") {
        Ok(s) => {
            if let Err(e) = serde_json::from_str::<serde::de::IgnoredAny>(s) {
                why.push(format!("report_json is not JSON: {e}"));
            }
        }
        Err(e) => why.push(e),
    }
    Ok((!why.is_empty()).then(|| why.join("; ")))
}

/// Moves every schedule row that cannot be served to `quarantine` (one transaction); how many.
fn quarantine_schedules(conn: &mut Connection) -> Result<usize, StoreError> {
    let tx = conn.transaction()?;
    let bad: Vec<(i64, String)> = {
        let mut q = tx.prepare(
            "SELECT id, name, created_utc, active, start_utc, end_utc, plan_json, report_json \
             FROM schedules",
        )?;
        let mut rows = q.query([])?;
        let mut bad = Vec::new();
        while let Some(r) = rows.next()? {
            if let Some(why) = unreadable(r)? {
                bad.push((r.get(0)?, why));
            }
        }
        bad
    };
    let when = now_iso();
    for (id, why) in &bad {
        tx.execute(
            "INSERT INTO quarantine (from_table, row_id, reason, quarantined_utc, name, \
             created_utc, active, start_utc, end_utc, plan_json, report_json) \
             SELECT 'schedules', id, ?2, ?3, name, created_utc, active, start_utc, end_utc, \
             plan_json, report_json FROM schedules WHERE id = ?1",
            params![id, why, when],
        )?;
        tx.execute("DELETE FROM idempotency WHERE schedule_id = ?1", [id])?;
        tx.execute("DELETE FROM schedules WHERE id = ?1", [id])?;
        tracing::warn!(
            id,
            reason = %why,
            "database: schedule row cannot be read; moved to the table quarantine"
        );
    }
    tx.commit()?;
    Ok(bad.len())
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

/// The condition of an export page on `(utc_ms, id)`: parameters ?1 from, ?2 to, ?3 max id,
/// ?4 ?5 after, ?6 ?7 end; ?1 is already the greater of `from` and the cursor's instant.
const EXPORT_WHERE: &str = "utc_ms >= ?1 AND utc_ms < ?2 AND utc_ms <= ?6 AND id <= ?3 \
     AND (utc_ms > ?4 OR (utc_ms = ?4 AND id > ?5)) \
     AND (utc_ms < ?6 OR (utc_ms = ?6 AND id <= ?7))";

impl Export {
    fn bind(&self, after: Cursor) -> (f64, f64, i64, f64, i64, f64, i64) {
        (
            self.from_ms.max(after.0),
            self.to_ms,
            self.max_id,
            after.0,
            after.1,
            self.end.0,
            self.end.1,
        )
    }
}

fn export_page(
    c: &Connection,
    e: &Export,
    after: Cursor,
    n: usize,
) -> rusqlite::Result<Vec<TelemetryRow>> {
    let mut q = c.prepare_cached(&format!(
        "SELECT id, utc_ms, measurement_json, measured_json FROM telemetry WHERE {EXPORT_WHERE} \
         ORDER BY utc_ms, id LIMIT ?8"
    ))?;
    let b = e.bind(after);
    let rows = q.query_map(params![b.0, b.1, b.2, b.3, b.4, b.5, b.6, n as i64], |r| {
        Ok(TelemetryRow {
            id: r.get(0)?,
            utc_ms: r.get(1)?,
            measurement_json: r.get(2)?,
            measured_json: r.get(3)?,
        })
    })?;
    rows.collect()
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

    /// Measurements with `from_ms ≤ utc < to_ms`, ordered by instant then arrival, after the
    /// cursor `after` (`(utc_ms, id)` of the last one already read), at most `limit`, in one
    /// query (the reference a streamed [`Export`] is tested against).
    pub async fn telemetry(
        &self,
        from_ms: f64,
        to_ms: f64,
        after: Option<Cursor>,
        limit: usize,
    ) -> Result<Vec<TelemetryRow>, StoreError> {
        let e = Export {
            from_ms,
            to_ms,
            max_id: i64::MAX,
            after: after.unwrap_or((f64::NEG_INFINITY, i64::MIN)),
            end: (f64::INFINITY, i64::MAX),
            next: None,
        };
        self.call(move |t| Ok(export_page(t, &e, e.after, limit)?))
            .await
    }

    /// Fixes one export page (see [`Export`]): at most `limit` rows, and where the next page
    /// starts when more follow. Cheap: it walks the instant's index, not the rows.
    pub async fn export(
        &self,
        from_ms: f64,
        to_ms: f64,
        after: Option<Cursor>,
        limit: usize,
    ) -> Result<Export, StoreError> {
        let limit = limit.max(1);
        self.call(move |t| {
            let max_id: i64 =
                t.query_row("SELECT coalesce(max(id), 0) FROM telemetry", [], |r| {
                    r.get(0)
                })?;
            let mut e = Export {
                from_ms,
                to_ms,
                max_id,
                after: after.unwrap_or((f64::NEG_INFINITY, i64::MIN)),
                end: (f64::INFINITY, i64::MAX),
                next: None,
            };
            let b = e.bind(e.after);
            let mut q = t.prepare_cached(&format!(
                "SELECT utc_ms, id FROM telemetry WHERE {EXPORT_WHERE} \
                 ORDER BY utc_ms, id LIMIT 2 OFFSET ?8"
            ))?;
            let ends = q
                .query_map(
                    params![b.0, b.1, b.2, b.3, b.4, b.5, b.6, limit as i64 - 1],
                    |r| Ok((r.get::<_, f64>(0)?, r.get::<_, i64>(1)?)),
                )?
                .collect::<rusqlite::Result<Vec<Cursor>>>()?;
            if let Some(last) = ends.first() {
                e.end = *last;
                e.next = (ends.len() == 2).then_some(*last);
            }
            Ok(e)
        })
        .await
    }

    /// The most cables of any measurement of the export (its CSV columns), read in jobs of a
    /// few thousand rows (writes go on between them).
    pub async fn export_cables(&self, e: &Export) -> Result<usize, StoreError> {
        let (mut cables, mut after) = (0usize, e.after);
        let e = *e;
        loop {
            let (most, last, n) = self
                .call(move |t| {
                    let b = e.bind(after);
                    let mut q = t.prepare_cached(&format!(
                        "SELECT utc_ms, id, CASE WHEN json_valid(measurement_json) THEN \
                         json_array_length(measurement_json, '$.unstretched_lengths_m') END \
                         FROM telemetry WHERE {EXPORT_WHERE} ORDER BY utc_ms, id LIMIT ?8"
                    ))?;
                    let mut rows = q.query(params![
                        b.0,
                        b.1,
                        b.2,
                        b.3,
                        b.4,
                        b.5,
                        b.6,
                        SCAN_PAGE_ROWS as i64
                    ])?;
                    let (mut most, mut last, mut n) = (0usize, after, 0usize);
                    while let Some(r) = rows.next()? {
                        last = (r.get(0)?, r.get(1)?);
                        most = most.max(r.get::<_, Option<i64>>(2)?.unwrap_or(0).max(0) as usize);
                        n += 1;
                    }
                    Ok((most, last, n))
                })
                .await?;
            cables = cables.max(most);
            after = last;
            if n < SCAN_PAGE_ROWS {
                return Ok(cables);
            }
        }
    }

    /// The next at most `n` rows of export `e` after `after`, from a blocking thread.
    pub fn export_page_blocking(
        &self,
        e: &Export,
        after: Cursor,
        n: usize,
    ) -> Result<Vec<TelemetryRow>, StoreError> {
        let e = *e;
        self.call_blocking(move |t| Ok(export_page(t, &e, after, n)?))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn memory(max_schedules: usize) -> Store {
        Store::open(&StoreOptions {
            data_dir: IN_MEMORY.into(),
            retention: Duration::from_secs(3650 * 86_400),
            max_schedules,
            max_exports: 2,
            holder: "test".into(),
        })
        .unwrap()
    }

    fn schedule(name: &str) -> NewSchedule {
        NewSchedule {
            name: name.into(),
            created_utc: "2026-12-16T00:00:00Z".into(),
            start_utc: "2026-12-16T00:00:00Z".into(),
            end_utc: "2026-12-16T01:00:00Z".into(),
            plan_json: "{}".into(),
            report_json: "{}".into(),
        }
    }

    #[tokio::test]
    async fn idempotency_keys_are_kept_24_h() {
        let st = memory(10);
        let (t0, day) = (1.0e12, IDEMPOTENCY_KEEP.as_secs_f64() * 1e3);
        let k = || Some("key".to_string());
        let Inserted::New(id) = st.insert_schedule(schedule("a"), k(), t0).await.unwrap() else {
            panic!("a new schedule")
        };
        let almost = t0 + day - 1.0;
        match st
            .insert_schedule(schedule("a"), k(), almost)
            .await
            .unwrap()
        {
            Inserted::Replayed(row) => assert_eq!(row.id, id),
            other => panic!("{other:?}"),
        }
        match st.insert_schedule(schedule("b"), k(), almost).await {
            Err(StoreError::KeyReused { id: i, .. }) => assert_eq!(i, id),
            other => panic!("{other:?}"),
        }
        // 24 h later the key is free: another request with it is a new schedule.
        let later = t0 + day;
        assert_eq!(
            st.key_state("key".into(), "b".into(), "{}".into(), later)
                .await
                .unwrap(),
            KeyState::Unused
        );
        match st.insert_schedule(schedule("b"), k(), later).await.unwrap() {
            Inserted::New(n) => assert_ne!(n, id),
            other => panic!("{other:?}"),
        }
        assert_eq!(st.health().schedules, 2);
    }

    #[test]
    fn the_cleanup_deletes_keys_older_than_24_h() {
        let mut c = Connection::open_in_memory().unwrap();
        migrate(&mut c).unwrap();
        let (t0, day) = (1.0e12, IDEMPOTENCY_KEEP.as_secs_f64() * 1e3);
        c.execute(
            "INSERT INTO idempotency (key, schedule_id, created_ms) VALUES ('k', 1, ?1)",
            [t0],
        )
        .unwrap();
        let keys = |c: &Connection| -> i64 {
            c.query_row("SELECT count(*) FROM idempotency", [], |r| r.get(0))
                .unwrap()
        };
        cleanup(&c, Duration::from_secs(86_400), t0 + day - 1.0);
        assert_eq!(keys(&c), 1);
        cleanup(&c, Duration::from_secs(86_400), t0 + day);
        assert_eq!(keys(&c), 0);
    }

    #[tokio::test]
    async fn the_schedule_cap_is_checked_in_the_insert() {
        let st = memory(2);
        for name in ["a", "b"] {
            st.insert_schedule(schedule(name), None, 0.0).await.unwrap();
        }
        match st.insert_schedule(schedule("c"), None, 0.0).await {
            Err(e @ StoreError::TooManySchedules { cap: 2 }) => {
                assert_eq!(ApiError::from(e).code(), ErrorCode::StorageFull)
            }
            other => panic!("{other:?}"),
        }
        let (rows, more) = st.list_schedules(None, 10).await.unwrap();
        assert_eq!((rows.len(), more), (2, false));
    }

    /// Every page of the export, read as the handler reads it.
    async fn pages(st: &Store, e: Export) -> Vec<TelemetryRow> {
        let st = st.clone();
        tokio::task::spawn_blocking(move || {
            let (mut all, mut after) = (Vec::new(), e.after);
            loop {
                let rows = st
                    .export_page_blocking(&e, after, EXPORT_PAGE_ROWS)
                    .unwrap();
                let n = rows.len();
                if let Some(l) = rows.last() {
                    after = (l.utc_ms, l.id);
                }
                all.extend(rows);
                if n < EXPORT_PAGE_ROWS {
                    return all;
                }
            }
        })
        .await
        .unwrap()
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn a_paged_export_holds_the_rows_of_one_query() {
        let st = memory(10);
        // Out of order, instants shared by three or four rows.
        for k in 0..2300u64 {
            let ms = 1000.0 * ((k * 7919) % 700) as f64;
            st.insert_telemetry(
                ms,
                format!(
                    "{{\"unstretched_lengths_m\":[{}]}}",
                    "1,".repeat((k % 5) as usize) + "1"
                ),
                "{}".into(),
            )
            .await
            .unwrap();
        }
        for (from, to, limit) in [
            (0.0, 1e9, 100_000),
            (0.0, 1e9, 2300),
            (0.0, 1e9, 2299),
            (0.0, 1e9, 1000),
            (50_000.0, 400_000.0, 333),
            (0.0, 1e9, 1),
            (1e9, 2e9, 10),
        ] {
            let (mut after, mut total, mut rounds) = (None, 0, 0);
            loop {
                let want = st.telemetry(from, to, after, limit).await.unwrap();
                let e = st.export(from, to, after, limit).await.unwrap();
                assert_eq!(pages(&st, e).await, want, "{from} {to} {limit} {after:?}");
                let last = want.last().map(|r| (r.utc_ms, r.id));
                let more = match last {
                    Some(c) => !st.telemetry(from, to, Some(c), 1).await.unwrap().is_empty(),
                    None => false,
                };
                assert_eq!(e.next, last.filter(|_| more), "{from} {to} {limit}");
                let cables = want
                    .iter()
                    .map(|r| r.measurement_json.matches('1').count())
                    .max()
                    .unwrap_or(0);
                assert_eq!(st.export_cables(&e).await.unwrap(), cables);
                total += want.len();
                rounds += 1;
                match e.next {
                    Some(n) if rounds < 3000 => after = Some(n),
                    _ => break,
                }
            }
            let all = st.telemetry(from, to, None, 100_000).await.unwrap();
            assert_eq!(total, all.len(), "{from} {to} {limit}");
        }
        // Rows that arrive after the export was fixed are not in it.
        let e = st.export(0.0, 1e9, None, 100_000).await.unwrap();
        st.insert_telemetry(5.0, "{}".into(), "{}".into())
            .await
            .unwrap();
        assert_eq!(pages(&st, e).await.len(), 2300);
    }
}
