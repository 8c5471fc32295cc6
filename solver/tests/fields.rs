//! Field paths: built from segments, put under their caller's, and named by the function that
//! knows where its argument sits.

use feedtrack_solver::astro::Utc;
use feedtrack_solver::astro::iers::EopChoice;
use feedtrack_solver::astro::sky::Source;
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::ops::trajectory::{Trajectory, TrajectoryRun};
use feedtrack_solver::{FieldPath, ForwardSolver, SolverError};

fn field(e: &SolverError) -> String {
    match e {
        SolverError::InvalidInput { field, .. } => field.to_string(),
        other => panic!("not an invalid input: {other:?}"),
    }
}

#[test]
fn a_path_renders_keys_and_indices_and_goes_under_its_parent() {
    let p = FieldPath::new("cables").at(2).key("ea_n");
    assert_eq!(p.to_string(), "cables[2].ea_n");
    assert_eq!(
        p.clone().under("system").to_string(),
        "system.cables[2].ea_n"
    );
    let obs = FieldPath::new("observations").at(1);
    assert_eq!(
        FieldPath::from("start_utc").under(obs).to_string(),
        "observations[1].start_utc"
    );
    assert_eq!(FieldPath::root().to_string(), "");
    assert_eq!(
        FieldPath::root().under("start_utc"),
        FieldPath::new("start_utc")
    );
    let e = SolverError::invalid(p, "must be > 0").under("system");
    assert_eq!(e.to_string(), "system.cables[2].ea_n: must be > 0");
    // An error of no field is unchanged; one of the empty path says only its reason.
    let e = SolverError::Stopped { reason: "x".into() };
    assert_eq!(e.clone().under("system"), e);
    assert_eq!(
        SolverError::invalid(FieldPath::root(), "bad date").to_string(),
        "bad date"
    );
}

#[test]
fn a_system_names_its_cables_and_a_forward_solve_its_lengths() {
    let mut sys = fast_like().system;
    sys.cables[2].params.ea_n = Some(-1.0);
    assert_eq!(field(&sys.validate().unwrap_err()), "cables[2].ea_n");
    let mut fwd = ForwardSolver::new(fast_like().system).unwrap();
    let mut lengths = vec![300.0; 6];
    lengths[3] = f64::NAN;
    let e = fwd.solve(&lengths, None).unwrap_err();
    assert_eq!(field(&e), "unstretched_lengths_m[3]");
    assert!(
        e.to_string()
            .starts_with("unstretched_lengths_m[3]: must be a finite"),
        "{e}"
    );
}

#[test]
fn a_run_names_its_arguments_and_a_tracks_sample_its_start() {
    let pre = fast_like();
    let mut bad = pre.default_trajectory.clone();
    if let Trajectory::FocalArc { step_s, .. } = &mut bad {
        *step_s = 0.0;
    }
    let e = TrajectoryRun::new(pre.system.clone(), bad).err().unwrap();
    assert_eq!(field(&e), "trajectory.step_s");
    // A track past the last date the sky models cover: the sky knows only the instant, the
    // run names the track's start.
    let track = Trajectory::Track {
        reflector: pre.system.reflector.clone().unwrap(),
        site: pre.system.site.clone().unwrap(),
        source: Source {
            ra_deg: 10.0,
            dec_deg: 25.0,
        },
        start: Utc::parse("2099-12-31T23:58:00Z", "start_utc").unwrap(),
        eop: EopChoice::default(),
        duration_s: 240.0,
        step_s: 60.0,
    };
    let run = TrajectoryRun::new(pre.system.clone(), track).unwrap();
    let refused: Vec<_> = run
        .filter_map(|s| match s.result {
            Err(e @ SolverError::InvalidInput { .. }) => Some(e),
            _ => None,
        })
        .collect();
    assert!(!refused.is_empty());
    for e in refused {
        assert_eq!(field(&e), "start_utc", "{e}");
    }
}
