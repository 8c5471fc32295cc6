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
