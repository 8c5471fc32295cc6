//! One cable: the edge cases of physics.md, the analytic Jacobian, and identities.

use feedtrack_solver::SolverError;
use feedtrack_solver::mechanics::cable::{
    CableParams, LowestLocation, VERTICAL_SPAN_M, closure, solve_from_horizontal_tension,
    solve_from_length,
};

fn steel() -> CableParams {
    CableParams::new(88.0, Some(1.8e8)).unwrap()
}

fn assert_finite(s: &feedtrack_solver::CableSolution) {
    for x in [
        s.horizontal_tension_n,
        s.vertical_force_body_n,
        s.vertical_force_anchor_n(),
        s.tension_max_n(),
        s.unstretched_length_m,
        s.lowest_point().rise_m,
        s.lowest_point().span_m,
    ] {
        assert!(x.is_finite(), "{s:?}");
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let cases = [
        (steel(), 2.0e5, 3.0e4, 320.0),
        (steel(), 5.0e4, -2.0e4, 310.0), // lowest point inside the span
        (
            CableParams::inextensible(0.98).unwrap(),
            2900.0,
            370.0,
            290.0,
        ),
        (CableParams::inextensible(50.0).unwrap(), 10.0, -400.0, 12.0), // deep sag, V < 0 < V1
        (
            CableParams::new(3.0, Some(1e6)).unwrap(),
            1e4,
            -1e4 - 1.0,
            2.0,
        ), // V, V1 both < 0
    ];
    for (p, h, v, l) in cases {
        let c = closure(&p, h, v, l);
        let at = |i: usize, e: f64| {
            let mut x = [h, v, l];
            x[i] += e;
            let c = closure(&p, x[0], x[1], x[2]);
            (c.x, c.z)
        };
        for i in 0..3 {
            let e = 1e-6 * [h, v.abs().max(h), l][i];
            let (xp, zp) = at(i, e);
            let (xm, zm) = at(i, -e);
            let fx = (xp - xm) / (2.0 * e);
            let fz = (zp - zm) / (2.0 * e);
            let tol = |a: f64| 1e-6 * a.abs().max(1e-9 * l / h.max(1.0));
            assert!(
                (c.dx[i] - fx).abs() <= tol(fx) + 1e-12,
                "dx[{i}] {} vs {fx} at {h},{v},{l}",
                c.dx[i]
            );
            assert!(
                (c.dz[i] - fz).abs() <= tol(fz) + 1e-12,
                "dz[{i}] {} vs {fz} at {h},{v},{l}",
                c.dz[i]
            );
        }
    }
}

#[test]
fn vertical_cable_branches_agree_at_the_threshold() {
    // Elastic, anchor above: closed form below the threshold, catenary just above it.
    let p = steel();
    let (rise, l0) = (150.0, 149.9);
    let vert = solve_from_length(0.0, rise, &p, l0, None).unwrap();
    assert_eq!(vert.horizontal_tension_n, 0.0);
    // z = L + (V L + w L²/2)/EA = rise
    let ea = 1.8e8;
    let v_expected = (rise - l0) * ea / l0 - 0.5 * 88.0 * l0;
    assert!((vert.vertical_force_body_n - v_expected).abs() < 1e-6 * v_expected);
    let near = solve_from_length(10.0 * VERTICAL_SPAN_M, rise, &p, l0, None).unwrap();
    assert!(near.horizontal_tension_n > 0.0);
    assert!(
        (near.vertical_force_body_n - vert.vertical_force_body_n).abs()
            < 1e-6 * vert.vertical_force_body_n,
        "{near:?} vs {vert:?}"
    );
    assert_eq!(vert.tension_body_n(), vert.vertical_force_body_n);
    assert!((vert.tension_anchor_n() - (v_expected + 88.0 * l0)).abs() < 1e-6 * v_expected);
}

#[test]
fn vertical_inextensible_folded_cable_is_the_catenary_limit() {
    // Longer than the height difference: the cable folds (lowest point below the body).
    let p = CableParams::inextensible(10.0).unwrap();
    let vert = solve_from_length(0.0, 20.0, &p, 30.0, None).unwrap();
    assert!((vert.vertical_force_body_n - 10.0 * (20.0 - 30.0) / 2.0).abs() < 1e-9);
    let near = solve_from_length(1e-6, 20.0, &p, 30.0, None).unwrap();
    assert!((near.vertical_force_body_n - vert.vertical_force_body_n).abs() < 1e-3);
    assert_eq!(vert.lowest_point().location, LowestLocation::Interior);
    // Exactly as long as the height: tension undetermined; shorter: impossible. Both errors.
    assert!(matches!(
        solve_from_length(0.0, 20.0, &p, 20.0, None),
        Err(SolverError::CableGeometry { .. })
    ));
    assert!(matches!(
        solve_from_length(0.0, 20.0, &p, 19.0, None),
        Err(SolverError::CableGeometry { .. })
    ));
}

#[test]
fn long_light_span_does_not_overflow() {
    // x0/a = 1000·w/H would overflow cosh in the paper's form; the arc-length form does not.
    let p = CableParams::inextensible(100.0).unwrap();
    for l0 in [1.5e3, 1e4, 1e5, 1e7] {
        let s = solve_from_length(1000.0, 0.0, &p, l0, None).unwrap();
        assert_finite(&s);
        let (rx, rz) = s.closure_residual_m();
        assert!(
            rx.abs() < 1e-6 * l0 && rz.abs() < 1e-6 * l0,
            "{l0}: {rx} {rz}"
        );
        assert!(s.horizontal_tension_n > 0.0);
        // Symmetric span: half the weight at each end.
        assert!((s.vertical_force_body_n + 0.5 * 100.0 * l0).abs() < 1e-6 * 100.0 * l0);
    }
    // From H: a tension far too small for the span is refused as slack, not inf.
    let e = solve_from_horizontal_tension(1000.0, 0.0, &p, 1e-3).unwrap_err();
    assert!(e.to_string().contains("slack"), "{e}");
    let s = solve_from_horizontal_tension(1000.0, 0.0, &p, 200.0).unwrap();
    assert_finite(&s);
}

#[test]
fn nearly_taut_stiff_cable_converges() {
    // Steel far stiffer than needed, length just under and just over the chord.
    let p = CableParams::new(1.0, Some(1e12)).unwrap();
    let chord = 300.0f64.hypot(100.0);
    for l0 in [
        chord * (1.0 - 1e-6),
        chord * (1.0 - 1e-9),
        chord * (1.0 + 1e-9),
    ] {
        let s = solve_from_length(300.0, 100.0, &p, l0, None).unwrap();
        assert_finite(&s);
        let (rx, rz) = s.closure_residual_m();
        assert!(rx.abs() < 1e-7 && rz.abs() < 1e-7, "{l0}: {rx} {rz} {s:?}");
    }
    // Inextensible and not longer than the chord: a clear error.
    let q = CableParams::inextensible(1.0).unwrap();
    let e = solve_from_length(300.0, 100.0, &q, chord, None).unwrap_err();
    assert!(e.to_string().contains("cannot span"), "{e}");
}

#[test]
fn very_slack_cable_still_closes() {
    // Ten times longer than the chord: deep sag, lowest point far below both ends.
    let p = steel();
    let s = solve_from_length(100.0, 20.0, &p, 1000.0, None).unwrap();
    assert_finite(&s);
    let lp = s.lowest_point();
    assert_eq!(lp.location, LowestLocation::Interior);
    assert!(lp.rise_m < -400.0, "{lp:?}");
}

#[test]
fn anchor_below_attachment_with_sag_between() {
    let p = steel();
    let s = solve_from_length(200.0, -30.0, &p, 260.0, None).unwrap();
    assert!(s.vertical_force_body_n < 0.0);
    let lp = s.lowest_point();
    assert_eq!(lp.location, LowestLocation::Interior);
    assert!(
        lp.rise_m < -30.0 && lp.span_m > 0.0 && lp.span_m < 200.0,
        "{lp:?}"
    );
    // Lowest point: zero slope, so the vertical tension there vanishes: s* = −V/w.
    assert!((lp.arc_length_m + s.vertical_force_body_n / 88.0).abs() < 1e-9);
    // Taut anchor-below cable: lowest at the anchor.
    let t = solve_from_length(200.0, -30.0, &p, 202.3, None).unwrap();
    assert_eq!(t.lowest_point().location, LowestLocation::Anchor);
    // Curve ends at the anchor.
    let curve = s.curve(50);
    let end = curve.last().unwrap();
    assert!((end.0 - 200.0).abs() < 1e-6 && (end.1 + 30.0).abs() < 1e-6);
}

#[test]
fn bad_inputs_are_errors_naming_the_field() {
    let p = steel();
    let cases: Vec<(Result<_, SolverError>, &str)> = vec![
        (solve_from_length(f64::NAN, 1.0, &p, 10.0, None), "span_m"),
        (solve_from_length(-1.0, 1.0, &p, 10.0, None), "span_m"),
        (
            solve_from_length(1.0, f64::INFINITY, &p, 10.0, None),
            "rise_m",
        ),
        (
            solve_from_length(1.0, 1.0, &p, -10.0, None),
            "unstretched_length_m",
        ),
        (
            solve_from_length(1.0, 1.0, &p, 0.0, None),
            "unstretched_length_m",
        ),
        (
            solve_from_horizontal_tension(1.0, 1.0, &p, -5.0),
            "horizontal_tension_n",
        ),
        (
            solve_from_horizontal_tension(1.0, 1.0, &p, f64::NAN),
            "horizontal_tension_n",
        ),
    ];
    for (r, field) in cases {
        match r {
            Err(SolverError::InvalidInput { field: f, .. }) => assert_eq!(f.to_string(), field),
            other => panic!("{field}: {other:?}"),
        }
    }
    for (w, ea, field) in [
        (0.0, None, "weight_n_per_m"),
        (-1.0, None, "weight_n_per_m"),
        (f64::NAN, None, "weight_n_per_m"),
        (1.0, Some(0.0), "ea_n"),
        (1.0, Some(-3.0), "ea_n"),
        (1.0, Some(f64::INFINITY), "ea_n"),
    ] {
        match CableParams::new(w, ea) {
            Err(SolverError::InvalidInput { field: f, .. }) => assert_eq!(f.to_string(), field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn anchor_vertical_force_is_body_force_plus_cable_weight() {
    let p = steel();
    for (x, z, l) in [
        (300.0, 120.0, 330.0),
        (150.0, -40.0, 200.0),
        (10.0, 5.0, 40.0),
    ] {
        let s = solve_from_length(x, z, &p, l, None).unwrap();
        assert!(
            (s.vertical_force_anchor_n() - s.vertical_force_body_n - 88.0 * l).abs()
                < 1e-9 * 88.0 * l
        );
    }
}

#[test]
fn end_swap_symmetry() {
    // The same cable seen from the other end: rise → −rise, V → −(V + w L0), same H.
    let p = steel();
    let a = solve_from_length(280.0, 110.0, &p, 305.0, None).unwrap();
    let b = solve_from_length(280.0, -110.0, &p, 305.0, None).unwrap();
    let scale = a.tension_max_n();
    assert!((a.horizontal_tension_n - b.horizontal_tension_n).abs() < 1e-9 * scale);
    assert!((b.vertical_force_body_n + a.vertical_force_anchor_n()).abs() < 1e-9 * scale);
    assert!((a.tension_max_n() - b.tension_max_n()).abs() < 1e-9 * scale);
}

#[test]
fn elastic_tends_to_inextensible() {
    let inext = CableParams::inextensible(88.0).unwrap();
    let a = solve_from_length(280.0, 110.0, &inext, 305.0, None).unwrap();
    let mut prev = f64::INFINITY;
    for ea in [1e8, 1e10, 1e12, 1e14] {
        let p = CableParams::new(88.0, Some(ea)).unwrap();
        let b = solve_from_length(280.0, 110.0, &p, 305.0, None).unwrap();
        let d = (b.horizontal_tension_n - a.horizontal_tension_n).abs() / a.horizontal_tension_n;
        assert!(d < prev, "not converging: {d} after {prev}");
        prev = d;
    }
    assert!(prev < 1e-7, "{prev}");
}

#[test]
fn from_length_and_from_tension_are_inverse() {
    let p = steel();
    let a = solve_from_length(250.0, 90.0, &p, 280.0, None).unwrap();
    let b = solve_from_horizontal_tension(250.0, 90.0, &p, a.horizontal_tension_n).unwrap();
    assert!((b.unstretched_length_m - 280.0).abs() < 1e-8);
    assert!((b.vertical_force_body_n - a.vertical_force_body_n).abs() < 1e-8 * a.tension_max_n());
}
