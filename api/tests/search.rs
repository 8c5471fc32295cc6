//! `POST /inverse` with `solutions: "all"` and `POST /forward` with `equilibria: "all"` over
//! the wire types: every equilibrium the search finds, taut (or stable) first, and how it was
//! searched. References: the independent held-out set (`tools/heldout_equilibria.py`).

use feedtrack_api::ops;
use feedtrack_api::wire::{ForwardRequest, InverseRequest, SolveAnswer};
use serde_json::{Value, json};

fn total(s: &Value) -> f64 {
    s["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["unstretched_length_m"].as_f64().unwrap())
        .sum()
}

fn inverse(v: Value) -> Value {
    let req: InverseRequest = serde_json::from_value(v).unwrap();
    serde_json::to_value(ops::inverse(&req).unwrap()).unwrap()
}

#[test]
fn every_inverse_branch_is_listed_taut_first_with_its_search() {
    let doc: Value =
        serde_json::from_str(include_str!("../../solver/tests/data/heldout_inverse.json")).unwrap();
    let mut multi = 0;
    for c in doc["cases"].as_array().unwrap() {
        if c["group"] != "heavy-rigid-branches" {
            continue;
        }
        let system = &doc["systems"][c["system"].as_str().unwrap()];
        let a = inverse(json!({"system": system, "pose": c["pose"], "solutions": "all"}));
        let list = a["solutions"].as_array().unwrap();
        let refs = c["solutions"].as_array().unwrap();
        let taut = refs.iter().find(|r| r["taut"] == true).unwrap();
        // The top level is the taut one, which is the reference's least total length.
        assert_eq!(a["cables"], list[0]["cables"]);
        let t = taut["total_length_m"].as_f64().unwrap();
        assert!(
            (total(&list[0]) - t).abs() < 1e-6 * t,
            "{} vs {t}",
            total(&list[0])
        );
        // Sorted by total length; each with its verdicts.
        for w in list.windows(2) {
            assert!(total(&w[0]) <= total(&w[1]) + 1e-9);
        }
        assert!(
            list.iter()
                .all(|s| s.get("feasible").is_some() && s.get("stability").is_some())
        );
        // Every branch the independent search found is listed.
        for r in refs {
            let want = r["total_length_m"].as_f64().unwrap();
            assert!(
                list.iter().any(|s| (total(s) - want).abs() < 1e-6 * want),
                "the branch of total {want} m is not listed: {:?}",
                list.iter().map(total).collect::<Vec<_>>()
            );
        }
        if refs.len() > 1 {
            multi += 1;
        }
        let s = &a["search"];
        assert!(s["method"].as_str().unwrap().contains("cold search"), "{s}");
        assert!(s["equilibria_found"].as_u64().unwrap() as usize >= list.len().min(2));
        assert!(s["iterations"].as_u64().unwrap() <= s["iteration_budget"].as_u64().unwrap());
        // Without `solutions`, the same taut answer and its search.
        let one = inverse(json!({"system": system, "pose": c["pose"]}));
        assert_eq!(one["cables"], list[0]["cables"]);
        assert!(one.get("solutions").is_none());
        assert!(one["search"]["method"].is_string());
    }
    assert!(multi >= 10, "only {multi} multi-branch cases");
}

#[test]
fn forward_all_says_how_it_searched() {
    let req: ForwardRequest = serde_json::from_value(json!({
        "preset": "fast-like",
        "unstretched_lengths_m": [327.4655, 327.4655, 327.4655, 327.4655, 327.4655, 327.4655],
        "equilibria": "all"}))
    .unwrap();
    let a: SolveAnswer = ops::forward(&req).unwrap();
    let list = a.equilibria.unwrap();
    // The stable home first, then the saddles the old 24-start search missed.
    assert!(list.len() >= 9, "{} equilibria", list.len());
    assert!(list[0].stability.stable && !list[1].stability.stable);
    let s = a.search.unwrap();
    assert!(s.starts > 24 && s.equilibria_found >= list.len(), "{s:?}");
    assert!(s.method.contains("deflated Newton"), "{}", s.method);
    assert!(!s.budget_exhausted);
}
