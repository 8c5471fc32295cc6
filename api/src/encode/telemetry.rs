//! Stored telemetry as NDJSON (one `{"measurement", "measured"}` record a line) or CSV (one row
//! per measurement, a column per cable).

use super::Num;
use crate::error::{ApiError, ErrorCode};
use crate::wire::{MeasuredJson, TelemetryRequest};

fn internal(e: impl std::fmt::Display) -> ApiError {
    ApiError::new(ErrorCode::Internal, format!("stored telemetry: {e}"))
}

/// NDJSON of stored `(measurement, measured)` JSON texts.
pub fn telemetry_ndjson(rows: &[(&str, &str)]) -> Result<Vec<u8>, ApiError> {
    let mut out = Vec::with_capacity(rows.iter().map(|r| r.0.len() + r.1.len() + 32).sum());
    for (m, d) in rows {
        out.extend_from_slice(b"{\"measurement\":");
        out.extend_from_slice(m.as_bytes());
        out.extend_from_slice(b",\"measured\":");
        out.extend_from_slice(d.as_bytes());
        out.extend_from_slice(b"}\n");
    }
    Ok(out)
}

/// CSV of stored measurements: `utc`, the measured pose, its deviations, then per cable `k`
/// `unstretched_length_k_m`, `tension_k_n` and `tension_residual_k_n` (empty without load
/// cells).
pub fn telemetry_csv(rows: &[(&str, &str)]) -> Result<Vec<u8>, ApiError> {
    let mut cables = 0usize;
    for (m, _) in rows {
        let m: TelemetryRequest = serde_json::from_str(m).map_err(internal)?;
        cables = cables.max(m.unstretched_lengths_m.len());
    }
    let mut out = telemetry_csv_header(cables)?;
    out.extend(telemetry_csv_rows(rows, cables)?);
    Ok(out)
}

/// The header line of [`telemetry_csv`] for `cables` cables (a streamed export writes it
/// first, then [`telemetry_csv_rows`] page by page).
pub fn telemetry_csv_header(cables: usize) -> Result<Vec<u8>, ApiError> {
    let mut header: Vec<String> = [
        "utc",
        "position_x_m",
        "position_y_m",
        "position_z_m",
        "quaternion_w",
        "quaternion_x",
        "quaternion_y",
        "quaternion_z",
        "deviation_mm",
        "tilt_deviation_deg",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for k in 1..=cables {
        header.push(format!("unstretched_length_{k}_m"));
        header.push(format!("tension_{k}_n"));
        header.push(format!("tension_residual_{k}_n"));
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header).map_err(internal)?;
    w.into_inner().map_err(internal)
}

/// Rows of [`telemetry_csv`] (no header), each with the columns of `cables` cables.
pub fn telemetry_csv_rows(rows: &[(&str, &str)], cables: usize) -> Result<Vec<u8>, ApiError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let opt = |v: Option<&f64>| v.map(|x| Num(*x).to_string()).unwrap_or_default();
    for (m, d) in rows {
        let m: TelemetryRequest = serde_json::from_str(m).map_err(internal)?;
        let d: MeasuredJson = serde_json::from_str(d).map_err(internal)?;
        let mut row = vec![m.utc.clone()];
        row.extend(d.position_m.iter().map(|x| Num(*x).to_string()));
        row.extend(d.quaternion_wxyz.iter().map(|x| Num(*x).to_string()));
        row.push(Num(d.deviation_mm).to_string());
        row.push(Num(d.tilt_deviation_deg).to_string());
        for k in 0..cables {
            row.push(opt(m.unstretched_lengths_m.get(k)));
            row.push(opt(m.tensions_n.as_ref().and_then(|t| t.get(k))));
            row.push(opt(d.tension_residual_n.as_ref().and_then(|t| t.get(k))));
        }
        w.write_record(&row).map_err(internal)?;
    }
    w.into_inner().map_err(internal)
}
