//! Telemetry exports: a page fixed before the first byte, then read in pieces of
//! [`EXPORT_PAGE_ROWS`] rows.

use super::*;

/// The condition of an export page on `(utc_ms, id)`: parameters ?1 from, ?2 to, ?3 max id,
/// ?4 ?5 after, ?6 ?7 end; ?1 is already the greater of `from` and the cursor's instant.
pub(super) const EXPORT_WHERE: &str = "utc_ms >= ?1 AND utc_ms < ?2 AND utc_ms <= ?6 AND id <= ?3 \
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

pub(super) fn export_page(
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
