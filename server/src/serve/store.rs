//! Persistence: schedules and telemetry in SQLite (rusqlite with its bundled library).
//!
//! One thread owns the connection. Requests queue on a channel; the thread takes every request
//! waiting, runs each in its own savepoint inside one transaction, commits, and only then
//! answers them (group commit): nothing is acknowledged before it is in the database, and under
//! load many measurements share one commit. WAL mode with `synchronous = NORMAL`: a committed
//! transaction survives the process being killed (an operating-system crash may lose the last
//! ones). The schema is versioned by `PRAGMA user_version` and migrated at start.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use rusqlite::{Connection, OptionalExtension, Transaction, params};
use tokio::sync::oneshot;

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
];

/// Most requests committed together.
const MAX_BATCH: usize = 4096;
/// How often old telemetry is deleted.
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

/// Why a store operation failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// SQLite said no.
    #[error("database: {0}")]
    Sql(#[from] rusqlite::Error),
    /// The store's thread has stopped.
    #[error("the database thread has stopped")]
    Gone,
    /// Opening or migrating failed.
    #[error("{0}")]
    Open(String),
}

type Finish = Box<dyn FnOnce(bool) + Send>;
type Job = Box<dyn FnOnce(&mut Transaction<'_>) -> Finish + Send>;

/// Handle to the database thread (cheap to clone).
#[derive(Clone)]
pub struct Store {
    jobs: mpsc::SyncSender<Job>,
    /// Where the database is (`None`: in memory).
    pub path: Option<PathBuf>,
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
    for (k, sql) in MIGRATIONS.iter().enumerate().skip(version as usize) {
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

impl Store {
    /// Opens (creating if missing) `data_dir/feedtrack.sqlite3`, or an in-memory database for
    /// [`IN_MEMORY`], migrates it and starts its thread. Telemetry older than `retention` is
    /// deleted every minute.
    pub fn open(data_dir: &Path, retention: Duration) -> Result<Store, StoreError> {
        let (mut conn, path) = if data_dir.as_os_str() == IN_MEMORY {
            (Connection::open_in_memory()?, None)
        } else {
            std::fs::create_dir_all(data_dir).map_err(|e| {
                StoreError::Open(format!(
                    "cannot create the data directory {}: {e}",
                    data_dir.display()
                ))
            })?;
            let path = data_dir.join("feedtrack.sqlite3");
            let conn = Connection::open(&path)
                .map_err(|e| StoreError::Open(format!("cannot open {}: {e}", path.display())))?;
            (conn, Some(path))
        };
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.busy_timeout(Duration::from_secs(5))?;
        migrate(&mut conn)?;
        let (jobs, rx) = mpsc::sync_channel::<Job>(65_536);
        std::thread::Builder::new()
            .name("feedtrack-store".into())
            .spawn(move || run(conn, rx, retention))
            .map_err(|e| StoreError::Open(format!("cannot start the database thread: {e}")))?;
        Ok(Store { jobs, path })
    }

    /// Runs `f` in the next transaction; answers after it is committed.
    async fn call<T: Send + 'static>(
        &self,
        f: impl FnOnce(&Connection) -> rusqlite::Result<T> + Send + 'static,
    ) -> Result<T, StoreError> {
        let (tx, rx) = oneshot::channel::<Result<T, StoreError>>();
        let job: Job = Box::new(move |t: &mut Transaction<'_>| {
            let result = match t.savepoint() {
                Ok(mut sp) => match f(&sp) {
                    Ok(v) => sp.commit().map(|_| v),
                    Err(e) => {
                        let _ = sp.rollback();
                        Err(e)
                    }
                },
                Err(e) => Err(e),
            };
            Box::new(move |committed: bool| {
                let _ = tx.send(match (result, committed) {
                    (Ok(v), true) => Ok(v),
                    (Ok(_), false) => Err(StoreError::Open("the commit failed".into())),
                    (Err(e), _) => Err(e.into()),
                });
            })
        });
        // A full queue waits (on the blocking pool) rather than growing without bound.
        let jobs = self.jobs.clone();
        tokio::task::spawn_blocking(move || jobs.send(job))
            .await
            .map_err(|_| StoreError::Gone)?
            .map_err(|_| StoreError::Gone)?;
        rx.await.map_err(|_| StoreError::Gone)?
    }

    /// Stores a new schedule (inactive); its id.
    pub async fn insert_schedule(
        &self,
        name: String,
        created_utc: String,
        start_utc: String,
        end_utc: String,
        plan_json: String,
        report_json: String,
    ) -> Result<i64, StoreError> {
        self.call(move |t| {
            t.execute(
                "INSERT INTO schedules (name, created_utc, active, start_utc, end_utc, plan_json, \
                 report_json) VALUES (?1, ?2, 0, ?3, ?4, ?5, ?6)",
                params![
                    name,
                    created_utc,
                    start_utc,
                    end_utc,
                    plan_json,
                    report_json
                ],
            )?;
            Ok(t.last_insert_rowid())
        })
        .await
    }

    /// Every schedule, newest first (without plan and report text).
    pub async fn list_schedules(&self) -> Result<Vec<ScheduleRow>, StoreError> {
        self.call(|t| {
            let mut q = t.prepare(
                "SELECT id, name, created_utc, active, start_utc, end_utc FROM schedules \
                 ORDER BY id DESC",
            )?;
            let rows = q.query_map([], |r| {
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
            rows.collect()
        })
        .await
    }

    /// One schedule, whole.
    pub async fn schedule(&self, id: i64) -> Result<Option<ScheduleRow>, StoreError> {
        self.call(move |t| get_schedule(t, id)).await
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
                Some(id) => get_schedule(t, id),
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
            get_schedule(t, id)
        })
        .await
    }

    /// Deletes `id` (deactivated first); the row as it was, if it existed.
    pub async fn delete_schedule(&self, id: i64) -> Result<Option<ScheduleRow>, StoreError> {
        self.call(move |t| {
            let row = get_schedule(t, id)?;
            if row.is_some() {
                t.execute("UPDATE schedules SET active = 0 WHERE id = ?1", [id])?;
                t.execute("DELETE FROM schedules WHERE id = ?1", [id])?;
            }
            Ok(row)
        })
        .await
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
    /// cursor `after` (`(utc_ms, id)` of the last one already read), at most `limit`.
    pub async fn telemetry(
        &self,
        from_ms: f64,
        to_ms: f64,
        after: Option<(f64, i64)>,
        limit: usize,
    ) -> Result<Vec<TelemetryRow>, StoreError> {
        let (a_ms, a_id) = after.unwrap_or((f64::NEG_INFINITY, i64::MIN));
        self.call(move |t| {
            let mut q = t.prepare_cached(
                "SELECT id, utc_ms, measurement_json, measured_json FROM telemetry \
                 WHERE utc_ms >= ?1 AND utc_ms < ?2 AND (utc_ms > ?3 OR (utc_ms = ?3 AND id > ?4)) \
                 ORDER BY utc_ms, id LIMIT ?5",
            )?;
            let rows = q.query_map(params![from_ms, to_ms, a_ms, a_id, limit as i64], |r| {
                Ok(TelemetryRow {
                    id: r.get(0)?,
                    utc_ms: r.get(1)?,
                    measurement_json: r.get(2)?,
                    measured_json: r.get(3)?,
                })
            })?;
            rows.collect()
        })
        .await
    }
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
fn run(mut conn: Connection, rx: mpsc::Receiver<Job>, retention: Duration) {
    let mut last_cleanup = Instant::now();
    while let Ok(first) = rx.recv() {
        let mut batch = vec![first];
        while batch.len() < MAX_BATCH {
            match rx.try_recv() {
                Ok(j) => batch.push(j),
                Err(_) => break,
            }
        }
        let tx = match conn.transaction() {
            Ok(tx) => tx,
            Err(e) => {
                tracing::error!(error = %e, "database: cannot begin a transaction");
                continue;
            }
        };
        let mut tx = tx;
        let finishes: Vec<Finish> = batch.into_iter().map(|job| job(&mut tx)).collect();
        let committed = match tx.commit() {
            Ok(()) => true,
            Err(e) => {
                tracing::error!(error = %e, "database: commit failed");
                false
            }
        };
        for f in finishes {
            f(committed);
        }
        if last_cleanup.elapsed() >= RETENTION_EVERY {
            last_cleanup = Instant::now();
            let cutoff = now_ms() - retention.as_secs_f64() * 1e3;
            if let Err(e) = conn.execute("DELETE FROM telemetry WHERE received_ms < ?1", [cutoff]) {
                tracing::warn!(error = %e, "database: retention cleanup failed");
            }
        }
    }
}
