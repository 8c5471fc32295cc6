//! A plan as CSV (one row per item and cable, RFC 4180 quoting by the `csv` crate) and as
//! NDJSON (one item per line). With the request's `simulate`, each observation's rows also
//! carry its predicted feed error and verdict (empty where there is none: a slew, a plan
//! without `simulate`, an observation whose loop could not start).

use super::Num;
use crate::wire::PlanAnswer;
use crate::wire::simulate::BudgetVerdict;

/// Columns of the plan CSV.
pub const PLAN_CSV_HEADER: [&str; 14] = [
    "kind",
    "index",
    "name",
    "start_utc",
    "duration_s",
    "cable",
    "tension_min_n",
    "tension_max_n",
    "max_length_rate_m_s",
    "time_above_zenith_limit_s",
    "warnings",
    "feed_error_rms_mm",
    "feed_error_max_mm",
    "tracking_verdict",
];

/// CSV of a plan: one row per item and cable.
pub fn plan_csv(p: &PlanAnswer) -> Result<String, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(PLAN_CSV_HEADER)?;
    for it in &p.items {
        let warnings: Vec<String> = it
            .warnings
            .iter()
            .map(|w| format!("{}@{:.0}s", w.kind.as_str(), w.t_s))
            .collect();
        let kind = match it.kind {
            crate::wire::ItemKindJson::Observation => "observation",
            crate::wire::ItemKindJson::Slew => "slew",
        };
        let summary = it.tracking.as_ref().and_then(|t| t.summary.as_ref());
        let (rms, max, verdict) = summary
            .map(|s| {
                (
                    Num(s.feed_error_mm.rms).to_string(),
                    Num(s.feed_error_mm.max).to_string(),
                    match s.verdict {
                        BudgetVerdict::WithinBudget => "within_budget",
                        BudgetVerdict::OverBudget => "over_budget",
                    }
                    .to_string(),
                )
            })
            .unwrap_or_default();
        for c in &it.cables {
            w.write_record([
                kind.to_string(),
                it.index.to_string(),
                it.name.clone(),
                it.start_utc.clone(),
                Num(it.duration_s).to_string(),
                c.cable.to_string(),
                // Empty where nothing was solved (JSON's null).
                c.tension_min_n
                    .map(|x| Num(x).to_string())
                    .unwrap_or_default(),
                c.tension_max_n
                    .map(|x| Num(x).to_string())
                    .unwrap_or_default(),
                c.max_length_rate_m_s
                    .map(|x| Num(x).to_string())
                    .unwrap_or_default(),
                Num(it.time_above_zenith_limit_s).to_string(),
                warnings.join(" "),
                rms.clone(),
                max.clone(),
                verdict.clone(),
            ])?;
        }
    }
    let bytes = w
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// NDJSON of a plan: one item per line.
pub fn plan_ndjson(p: &PlanAnswer) -> Result<String, serde_json::Error> {
    let mut out = String::new();
    for it in &p.items {
        out.push_str(&serde_json::to_string(it)?);
        out.push('\n');
    }
    Ok(out)
}
