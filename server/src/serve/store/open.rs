//! Opening the database: the data directory's lock, the file's checks, migrations and the
//! quarantine of unreadable rows.

use std::fs::OpenOptions;
use std::io::{Read, Seek};

use feedtrack_api::wire::PlanRequest;
use rusqlite::types::ValueRef;

use super::*;

pub(super) fn migrate(conn: &mut Connection) -> Result<(), StoreError> {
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

/// Takes the data directory's lock file and writes the holder into it; refused, naming the
/// holder, while another process holds it. (An advisory `flock`: released by the system when
/// the holder exits, however it exits, so a stale file never blocks a start. Assumption: the
/// directory is on a local file system; `flock` over NFS may not exclude.)
pub(super) fn lock_data_dir(dir: &Path, holder: &str) -> Result<File, StoreError> {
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
pub(super) fn damaged(path: &Path, detail: &str) -> StoreError {
    let p = path.display();
    StoreError::Open(format!(
        "the database {p} is damaged ({detail}); feedtrack will not serve from it. Move it \
         aside and start again on a new, empty database: stop every feedtrack on this \
         directory, then `mv {p} {p}.damaged` (and, if present, `mv {p}-wal {p}.damaged-wal`); \
         `sqlite3 {p}.damaged .recover` may save its rows"
    ))
}

/// Opens the database file exclusively (see the module's documentation) and checks it.
pub(super) fn open_file(path: &Path) -> Result<Connection, StoreError> {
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
pub(super) fn text_of<'a>(v: ValueRef<'a>, column: &str) -> Result<&'a str, String> {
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
pub(super) fn unreadable(r: &rusqlite::Row<'_>) -> rusqlite::Result<Option<String>> {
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
pub(super) fn quarantine_schedules(conn: &mut Connection) -> Result<usize, StoreError> {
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
