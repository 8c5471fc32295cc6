//! The paper's example: lengths and angles against Table 1, forces against the independent
//! reference solution (`tests/data/paper_example.json`, scipy fsolve of the correct equations).

use feedtrack_solver::fixtures::paper::{TABLE1, angle_diff_deg, reproduce};
use serde_json::Value;

#[test]
fn lengths_and_angles_match_table1() {
    let rows = reproduce().unwrap();
    for (k, row) in rows.iter().enumerate() {
        for i in 0..3 {
            let c = &row.ours.cables[i];
            let dl = c.cable.unstretched_length_m - TABLE1.l_m[k][i];
            let da = angle_diff_deg(c.azimuth_deg(), TABLE1.alpha_deg[k][i]);
            assert!(
                dl.abs() <= 0.15,
                "θ={} cable {}: ΔL = {dl}",
                row.theta_deg,
                i + 1
            );
            assert!(
                da.abs() <= 0.01,
                "θ={} cable {}: Δα = {da}",
                row.theta_deg,
                i + 1
            );
        }
    }
}

#[test]
fn forces_match_reference_centripetal_within_1e_6() {
    let v: Value = serde_json::from_str(include_str!("data/paper_example.json")).unwrap();
    let rows_ref = v["reference_centripetal"]["rows"].as_array().unwrap();
    let rows = reproduce().unwrap();
    assert_eq!(rows.len(), rows_ref.len());
    for (row, r) in rows.iter().zip(rows_ref) {
        assert_eq!(row.theta_deg, r["theta_deg"].as_f64().unwrap());
        for i in 0..3 {
            let c = &row.ours.cables[i].cable;
            let pairs = [
                (c.horizontal_tension_n, "horizontal_tension_n"),
                (c.vertical_force_body_n, "vertical_force_body_n"),
                (c.vertical_force_anchor_n(), "vertical_force_anchor_n"),
                (c.unstretched_length_m, "unstretched_length_m"),
            ];
            for (ours, key) in pairs {
                let want = r[key][i].as_f64().unwrap();
                let tol = 1e-6 * want.abs();
                assert!(
                    (ours - want).abs() <= tol,
                    "θ={} cable {} {key}: {ours} vs {want}",
                    row.theta_deg,
                    i + 1
                );
            }
            let az = r["azimuth_deg"][i].as_f64().unwrap();
            assert!(angle_diff_deg(row.ours.cables[i].azimuth_deg(), az).abs() < 1e-4);
        }
        // Balance of our own solution, and of the table in the paper's equations, for the record.
        assert!(row.our_residuals.vertical_n.abs() < 1e-9);
        assert!(row.our_residuals.horizontal_centripetal_n < 1e-9);
        assert!(row.our_residuals.rise_m.iter().all(|e| e.abs() < 1e-8));
    }
}

#[test]
fn table1_forces_violate_the_papers_own_eq15() {
    // Erratum 6: at θ = 0°, cable 1 (H = 2431.9 N, W = 239.2 N, 330 m span) rises 54.6 m, not 50.
    let rows = reproduce().unwrap();
    let e = rows[0].table_residuals.rise_m[0];
    assert!((e - 4.6).abs() < 0.1, "rise error {e}");
    // and Table 1's vertical forces at θ = 30° sum to about 791 N instead of 980 N.
    assert!((rows[1].table_residuals.vertical_n + 188.6).abs() < 1.0);
}
