//! The batch's verdicts (`verdict::judge_kinds`: a certified lower bound on each cable's gap,
//! the exact search only where the bound cannot clear the cable) against the exact judge
//! (`verdict::judge`, what `POST /inverse` answers): the same kinds broken at every pose, on
//! the fast-like preset over and beyond its focal cap, tilted and lowered toward the
//! reflector, with its ground plane raised above the rim, a smaller aperture, no ground, and
//! heavy sagging cables; and at margins set to each cable's exact gap plus or minus a little
//! (every pose then near its limit). Wherever the bound clears a cable, the exact gap is at
//! least the margin.

mod common;
use common::heavy;

use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::mechanics::verdict::{cable_clear, judge, judge_kinds};
use feedtrack_solver::{InverseSolver, Motion, Pose, Solution, System, Verdicts, ViolationKind};
use nalgebra::UnitQuaternion;

fn kinds(v: &Verdicts) -> [bool; 4] {
    let mut k = [false; 4];
    for x in &v.violations {
        k[x.kind as usize] = true;
    }
    k
}

/// Poses over the focal sphere to `max_zenith_deg` (the preset's tilt), and the same
/// directions pulled down toward the reflector (`scale` × the focal radius) and tilted further.
fn poses(sys: &System, max_zenith_deg: f64, scales: &[f64]) -> Vec<Pose> {
    let r = sys.reflector.as_ref().unwrap();
    let mut out = vec![];
    for &scale in scales {
        for zi in 0..=12 {
            let zen = (max_zenith_deg * zi as f64 / 12.0).max(0.5).to_radians();
            for ai in 0..24 {
                let az = (15.0 * ai as f64 + 7.0 * zi as f64).to_radians();
                let mut p = r.focal_pose(az, zen);
                p.position_m = r.center_m + (p.position_m - r.center_m) * scale;
                if scale > 1.0 {
                    p.orientation =
                        UnitQuaternion::from_euler_angles(0.05, -0.04, 0.3) * p.orientation;
                }
                out.push(p);
            }
        }
    }
    out
}

/// Every pose solved warm in order (a refused one skipped and the solver reset).
fn solved(sys: &System, poses: &[Pose]) -> Vec<Solution> {
    let mut solver = InverseSolver::new(sys.clone()).unwrap();
    let mut out = vec![];
    for p in poses {
        match solver.solve(p, &Motion::default()) {
            Ok(s) => out.push(s),
            Err(_) => solver.reset(),
        }
    }
    out
}

#[derive(Default, Debug)]
struct Tally {
    poses: usize,
    clearance: usize,
    other: usize,
    certified: usize,
    not_certified: usize,
}

/// `judge_kinds` equals the exact judge's kinds, and a cleared cable's exact gap is at least
/// the margin.
fn check(sys: &System, sols: &[Solution], tally: &mut Tally, what: &str) {
    let r = sys.reflector.as_ref().unwrap();
    for s in sols {
        let exact = judge(sys, s);
        assert_eq!(
            judge_kinds(sys, s),
            kinds(&exact),
            "{what}: pose {:?}: {:?}",
            s.pose.position_m,
            exact.violations
        );
        tally.poses += 1;
        let k = kinds(&exact);
        tally.clearance += usize::from(k[ViolationKind::Clearance as usize]);
        tally.other += usize::from(k[0] || k[1] || k[3]);
        for (c, gap) in s.cables.iter().zip(&exact.clearances) {
            if cable_clear(r, c, r.clearance_m) {
                tally.certified += 1;
                assert!(
                    gap.gap_m >= r.clearance_m,
                    "{what}: cable {} cleared by the bound, exact gap {} < {}",
                    c.index,
                    gap.gap_m,
                    r.clearance_m
                );
            } else {
                tally.not_certified += 1;
            }
        }
    }
}

/// The same solutions with the margin at each cable's exact gap ± `deltas`: the verdicts
/// agree there too.
fn check_near_limits(sys: &System, sols: &[Solution], tally: &mut Tally, what: &str) {
    for s in sols.iter().step_by(3) {
        let exact = judge(sys, s);
        for gap in exact.clearances.iter().filter(|g| g.cable.is_some()) {
            for delta in [-1e-2, -1e-7, 0.0, 1e-7, 1e-4, 1e-2, 0.5] {
                let mut near = sys.clone();
                near.reflector.as_mut().unwrap().clearance_m = gap.gap_m + delta;
                check(&near, std::slice::from_ref(s), tally, what);
            }
        }
    }
}

fn with_ground(ground_z_m: Option<f64>, aperture_m: f64) -> System {
    let mut sys = fast_like().system;
    let r = sys.reflector.as_mut().unwrap();
    r.ground_z_m = ground_z_m;
    r.aperture_m = aperture_m;
    sys
}

#[test]
fn fast_like_over_and_beyond_the_cap() {
    let sys = fast_like().system;
    let sols = solved(&sys, &poses(&sys, 55.0, &[1.0, 1.4, 1.7]));
    let mut t = Tally::default();
    check(&sys, &sols, &mut t, "fast-like");
    assert!(t.poses > 500, "{t:?}");
    // Far off axis and low, the margin is broken; on the cap the bound clears most cables.
    assert!(t.clearance > 10 && t.clearance < t.poses, "{t:?}");
    assert!(t.certified > 5 * t.not_certified, "{t:?}");
    let mut near = Tally::default();
    check_near_limits(&sys, &sols, &mut near, "fast-like near its limits");
    assert!(
        near.clearance > 100 && near.clearance < near.poses,
        "{near:?}"
    );
}

#[test]
fn ground_planes_apertures_and_heavy_cables() {
    let mut heavy_sys = heavy();
    heavy_sys.reflector = fast_like().system.reflector;
    let systems = [
        ("ground at -120", with_ground(Some(-120.0), 500.0)),
        ("ground at -50", with_ground(Some(-50.0), 500.0)),
        (
            "aperture 440, ground at -80",
            with_ground(Some(-80.0), 440.0),
        ),
        ("no ground", with_ground(None, 500.0)),
        ("heavy cables", heavy_sys),
    ];
    for (what, sys) in &systems {
        let sols = solved(sys, &poses(sys, 45.0, &[1.0, 1.5]));
        let mut t = Tally::default();
        check(sys, &sols, &mut t, what);
        assert!(t.poses > 300, "{what}: {t:?}");
        check_near_limits(sys, &sols, &mut t, what);
        assert!(t.clearance > 0 && t.certified > 0, "{what}: {t:?}");
        eprintln!("{what}: {t:?}");
    }
}
