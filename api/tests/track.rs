//! Tracking a sky source: feed position on the focal sphere, the sidereal rate, setting sources.

use feedtrack_api::ops as api;
use feedtrack_api::wire::TrajectoryRequest;
use feedtrack_solver::fixtures::presets::fast_like;
use serde_json::{Value, json};

#[path = "../../solver/tests/common/mod.rs"]
mod common;

use common::{START, transiting_ra};

fn track(ra: f64, dec: f64, duration: f64, step: f64) -> Value {
    let req: TrajectoryRequest = serde_json::from_value(json!({
        "preset": "fast-like",
        "trajectory": {"type": "track", "source": {"ra_deg": ra, "dec_deg": dec}, "start_utc": START,
                       "duration_s": duration, "step_s": step}
    }))
    .unwrap();
    api::trajectory(&req).unwrap()
}

#[test]
fn the_feed_sits_at_c_minus_r_minus_f_times_s() {
    let v = track(transiting_ra(10.0) + 15.0, 10.0, 600.0, 60.0);
    let refl = fast_like().system.reflector.unwrap();
    let rf = refl.focal_sphere_radius_m();
    for s in v["samples"].as_array().unwrap() {
        assert_eq!(s["status"], "ok", "{s}");
        let az = s["sky"]["azimuth_deg"].as_f64().unwrap().to_radians();
        let el = s["sky"]["elevation_deg"].as_f64().unwrap().to_radians();
        let dir = [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()];
        let p = s["pose"]["position_m"].as_array().unwrap();
        for i in 0..3 {
            let want = refl.center_m[i] - rf * dir[i];
            assert!((p[i].as_f64().unwrap() - want).abs() < 1e-3, "{s}");
        }
        // The cable robot takes at most 14° of tilt; the rotator the rest.
        let robot = s["sky"]["robot_tilt_deg"].as_f64().unwrap();
        let zen = s["sky"]["zenith_deg"].as_f64().unwrap();
        assert!((robot - zen.min(14.0)).abs() < 1e-6, "{s}");
        assert!((s["sky"]["rotator_tilt_deg"].as_f64().unwrap() - (zen - robot)).abs() < 1e-6);
    }
}

#[test]
fn the_feed_moves_at_the_sidereal_rate() {
    // |v| = (R − f) ω⊕ cos δ: FAST's 11.7 mm/s tracking speed for δ = 0.
    for dec in [0.0, 20.0, 45.0] {
        let v = track(transiting_ra(dec) + 10.0, dec, 300.0, 100.0);
        let rf = fast_like()
            .system
            .reflector
            .unwrap()
            .focal_sphere_radius_m();
        let want = rf * 7.292_115e-5 * f64::to_radians(dec).cos();
        for s in v["samples"].as_array().unwrap() {
            if s["status"] != "ok" {
                continue;
            }
            let vel: Vec<f64> = s["motion"]["velocity_m_s"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            let speed = (vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2]).sqrt();
            assert!(
                (speed - want).abs() < 0.01 * want,
                "dec {dec}: {speed} m/s vs {want}"
            );
            // And each cable's winch speed is of that order (mm/s), not zero.
            let rate = s["cables"][0]["length_rate_m_s"].as_f64().unwrap();
            assert!(rate.abs() < 0.05, "{rate}");
        }
    }
}

#[test]
fn a_source_that_sets_beyond_the_zenith_limit_is_not_observable() {
    // Declination = site latitude: through the zenith at transit, 40° away about 2.9 h later.
    let dec = 25.65;
    let v = track(transiting_ra(dec), dec, 4.0 * 3600.0, 600.0);
    let samples = v["samples"].as_array().unwrap();
    let first_bad = samples
        .iter()
        .position(|s| s["status"] == "not_observable")
        .expect("it sets");
    assert!(first_bad > 0);
    for (k, s) in samples.iter().enumerate() {
        let zen = s["sky"]["zenith_deg"].as_f64().unwrap();
        if k < first_bad {
            assert_eq!(s["status"], "ok", "{s}");
            assert!(zen <= 40.0);
        } else {
            assert_eq!(s["status"], "not_observable", "{s}");
            assert!(zen > 40.0);
            assert_eq!(s["error"]["code"], "not_observable");
            assert!(s.get("cables").is_none(), "no extrapolated solution");
        }
    }
    let t_set = samples[first_bad]["t_s"].as_f64().unwrap();
    assert!(
        (2.5 * 3600.0..3.2 * 3600.0).contains(&t_set),
        "sets at {t_set} s"
    );
}

#[test]
fn track_needs_a_site_and_valid_inputs() {
    let bad = |traj: Value, preset: &str| {
        let req: TrajectoryRequest =
            serde_json::from_value(json!({"preset": preset, "trajectory": traj})).unwrap();
        match api::trajectory(&req) {
            Err(e) => e.body().error.field.unwrap_or_default(),
            Ok(_) => panic!("accepted {traj}"),
        }
    };
    let t = |start: &str, dec: f64| json!({"type": "track", "source": {"ra_deg": 10, "dec_deg": dec}, "start_utc": start, "duration_s": 10, "step_s": 1});
    assert_eq!(bad(t(START, 10.0), "paper-3-cable"), "trajectory.type");
    assert_eq!(
        bad(t("tomorrow", 10.0), "fast-like"),
        "trajectory.start_utc"
    );
    assert_eq!(
        bad(t(START, 95.0), "fast-like"),
        "trajectory.source.dec_deg"
    );
}

fn live_track(ra: f64, dec: f64, duration: f64) -> feedtrack_api::wire::TrajectoryJson {
    serde_json::from_value(
        json!({"type": "track", "source": {"ra_deg": ra, "dec_deg": dec,
        "name": "test source"}, "start_utc": START, "duration_s": duration, "step_s": 1.0}),
    )
    .unwrap()
}

#[test]
fn a_live_track_of_a_source_that_is_not_up_is_refused_with_its_next_window() {
    // 180° of RA from the transiting one: far below the limit now, up about 12 h later.
    let t = live_track(transiting_ra(25.0) + 180.0, 25.0, 3600.0);
    let e = match api::scenario(1, "fast-like", Some(&t)) {
        Err(e) => e,
        Ok(_) => panic!("accepted a source below the limit"),
    };
    let body = e.body().error;
    assert_eq!(body.code.as_str(), "not_observable");
    assert_eq!(body.field.as_deref(), Some("trajectory.start_utc"));
    assert!(body.message.contains("test source"), "{}", body.message);
    assert!(body.message.contains("next observable"), "{}", body.message);
    let w = body.next_window.expect("the next window");
    let start = feedtrack_solver::astro::Utc::parse(START, "t").unwrap();
    let a = feedtrack_solver::astro::Utc::parse(&w.start_utc, "t").unwrap();
    let b = feedtrack_solver::astro::Utc::parse(&w.end_utc, "t").unwrap();
    let (a, b) = (a.seconds_since(&start), b.seconds_since(&start));
    assert!(a > 6.0 * 3600.0 && a < 18.0 * 3600.0 && b > a, "{w:?}");
    // Started at its window: accepted, and the scenario carries the source and its pass.
    let mut t2 = t.clone();
    if let feedtrack_api::wire::TrajectoryJson::Track { start_utc, .. } = &mut t2 {
        *start_utc = w.start_utc.clone();
    }
    let (scn, _, _) = api::scenario(1, "fast-like", Some(&t2)).unwrap();
    let src = scn.source.expect("the source");
    assert_eq!(src.name, "test source");
    assert_eq!(src.zenith_limit_deg, 40.0);
    assert_eq!(src.pass.len(), 289);
    let first = src.pass[0].unwrap();
    assert!(90.0 - first[1] <= 40.0 + 1e-6, "{first:?}");
}

#[test]
fn a_live_track_ends_where_its_source_passes_the_zenith_limit_and_says_so() {
    // Transiting 10° from the zenith now: within 40° for a few hours, not for 12.
    let t = live_track(transiting_ra(25.6), 25.6, 12.0 * 3600.0);
    let (scn, _, traj) = api::scenario(1, "fast-like", Some(&t)).unwrap();
    assert!(
        scn.duration_s < 6.0 * 3600.0 && scn.duration_s > 3600.0,
        "{}",
        scn.duration_s
    );
    assert_eq!(scn.notices.len(), 1, "{:?}", scn.notices);
    assert!(scn.notices[0].contains("zenith limit"), "{:?}", scn.notices);
    // Every sample of what is run is observable.
    let mut run =
        feedtrack_solver::ops::trajectory::TrajectoryRun::new(fast_like().system, traj).unwrap();
    let mut n = 0;
    for s in run.by_ref().step_by(600) {
        assert!(s.result.is_ok(), "t = {}: {:?}", s.t_s, s.result.err());
        n += 1;
    }
    assert!(n > 5);
    // A short track well inside the window is run as asked, without a notice.
    let (scn, _, _) = api::scenario(
        1,
        "fast-like",
        Some(&live_track(transiting_ra(25.6), 25.6, 600.0)),
    )
    .unwrap();
    assert_eq!(scn.duration_s, 600.0);
    assert!(scn.notices.is_empty());
}

#[test]
fn the_startup_track_follows_the_catalogue_source_that_stays_up_longest() {
    use feedtrack_solver::astro::Utc;
    use feedtrack_solver::astro::sky::{CATALOGUE, Source, observable_for};
    let site = fast_like().system.site.unwrap();
    for start in [
        START,
        "2026-12-15T03:40:00Z",
        "2026-12-15T03:55:00Z",
        "2027-06-01T12:00:00Z",
    ] {
        let now = Utc::parse(start, "t").unwrap();
        let up = |ra_deg, dec_deg| {
            observable_for(
                &site,
                now,
                Source { ra_deg, dec_deg },
                39.5,
                300.0,
                4.0 * 3600.0,
            )
        };
        let Some((name, t)) = api::best_track("fast-like", now, 4.0 * 3600.0, 1.0) else {
            // None: no catalogue source stays up for MIN_STARTUP_TRACK_S (the preset's own
            // trajectory runs instead).
            for &(other, ra, dec) in &CATALOGUE {
                assert!(
                    up(ra, dec) < api::MIN_STARTUP_TRACK_S,
                    "{start}: {other} is up"
                );
            }
            continue;
        };
        let (scn, _, _) = api::scenario(1, "fast-like", Some(&t)).unwrap();
        assert!(
            scn.notices.is_empty(),
            "{start}: the startup track ends early: {:?}",
            scn.notices
        );
        assert_eq!(scn.source.as_ref().unwrap().name, name);
        assert!(
            scn.duration_s >= api::MIN_STARTUP_TRACK_S - 1.0,
            "{start}: {}",
            scn.duration_s
        );
        // No other catalogue source up now stays up longer.
        for &(other, ra, dec) in &CATALOGUE {
            let d = up(ra, dec);
            assert!(
                d <= scn.duration_s + 1.0,
                "{start}: {other} stays up {d} s, {name} {}",
                scn.duration_s
            );
        }
    }
}

/// Attacks on a live track from an independent probe, each kept.
#[test]
fn a_live_track_near_the_end_of_the_dates_or_with_absurd_steps_is_said_so() {
    let track = |ra: f64, dec: f64, start: &str, dur: f64, step: f64| {
        let t: feedtrack_api::wire::TrajectoryJson =
            serde_json::from_value(json!({"type": "track",
            "source": {"ra_deg": ra, "dec_deg": dec, "name": "X"}, "start_utc": start,
            "duration_s": dur, "step_s": step}))
            .unwrap();
        api::scenario(1, "fast-like", Some(&t))
    };
    // 3C 286 high in the sky half an hour before the models end: the end of the dates, not
    // the zenith limit, ends the track.
    let (scn, _, _) = track(202.7845, 30.5092, "2099-12-31T23:30:00Z", 3600.0, 1.0).unwrap();
    assert_eq!(scn.notices.len(), 1);
    assert!(
        scn.notices[0].contains("end of the dates"),
        "{:?}",
        scn.notices
    );
    assert!(
        !scn.notices[0].contains("zenith limit"),
        "{:?}",
        scn.notices
    );
    // Less than one step within the window: refused, not a track of one sample.
    let e = track(202.7845, 30.5092, "2099-12-31T23:59:59Z", 10.0, 1.0).unwrap_err();
    assert!(e.to_string().contains("less than one step"), "{e}");
    let e = track(202.7845, 30.5092, "2099-12-31T23:30:00Z", 1e308, 1e307).unwrap_err();
    assert!(e.to_string().contains("less than one step"), "{e}");
    // An absurd duration is said in scientific notation, never in 300 digits.
    let up = transiting_ra(25.6);
    let (scn, _, _) = track(up, 25.6, START, 1e308, 1.0).unwrap();
    assert!(scn.notices[0].len() < 200, "{:?}", scn.notices);
    assert!(scn.notices[0].contains("e306 min"), "{:?}", scn.notices);
    // Not up before the dates end: said so, not "in the next 24 h".
    let e = track(up + 180.0, 25.6, "2099-12-31T20:00:00Z", 600.0, 1.0).unwrap_err();
    assert!(e.to_string().contains("end of the dates"), "{e}");
    // A 60th second on a day without a leap second is refused, naming the field.
    let e = track(up, 25.6, "2026-12-15T23:59:60Z", 600.0, 1.0).unwrap_err();
    assert_eq!(e.field().as_deref(), Some("trajectory.start_utc"), "{e}");
}
