//! Encodings of answers that are long: trajectories as JSON, NDJSON or CSV written piece by
//! piece as they are solved ([`TrajectoryEncoder`], the hot path: hand-written rows of numbers
//! and fixed words, nothing that needs quoting), and plans as CSV ([`plan`], with the `csv`
//! crate: names are free text and get RFC 4180 quoting).

pub mod plan;
pub mod telemetry;

use crate::ops::TrajectoryStream;
use crate::wire::{SampleBody, SampleJson, TrajectorySummary};

/// Output formats of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrajectoryFormat {
    /// One JSON document: `{"samples": [...], "sample_count", …}` (the summary after the
    /// samples, so it streams too).
    Json,
    /// One sample per line.
    Ndjson,
    /// One row per sample and cable, after a header row.
    Csv,
}

/// Encodes trajectory samples in one of the [`TrajectoryFormat`]s, piece by piece (so a caller
/// can solve on one thread and encode on another).
#[derive(Debug, Clone)]
pub struct TrajectoryEncoder {
    format: TrajectoryFormat,
    first: bool,
}

impl TrajectoryEncoder {
    /// An encoder; [`TrajectoryEncoder::start`] writes the opening.
    pub fn new(format: TrajectoryFormat) -> Self {
        Self {
            format,
            first: true,
        }
    }

    /// The opening (`{"samples":[` for JSON, the header row for CSV).
    pub fn start(&mut self, buf: &mut Vec<u8>) {
        match self.format {
            TrajectoryFormat::Json => buf.extend_from_slice(b"{\"samples\":["),
            TrajectoryFormat::Csv => {
                buf.extend_from_slice(CSV_HEADER.as_bytes());
                buf.push(b'\n');
            }
            TrajectoryFormat::Ndjson => {}
        }
    }

    /// One sample.
    pub fn sample(&mut self, buf: &mut Vec<u8>, s: &SampleJson) {
        match self.format {
            TrajectoryFormat::Json => {
                if !self.first {
                    buf.push(b',');
                }
                // Serialising our own types into memory cannot fail.
                let _ = serde_json::to_writer(&mut *buf, s);
            }
            TrajectoryFormat::Ndjson => {
                let _ = serde_json::to_writer(&mut *buf, s);
                buf.push(b'\n');
            }
            TrajectoryFormat::Csv => csv_rows(s, buf),
        }
        self.first = false;
    }

    /// The closing: for JSON, the summary's fields after the samples.
    pub fn finish(&mut self, buf: &mut Vec<u8>, summary: &TrajectorySummary) {
        if self.format != TrajectoryFormat::Json {
            return;
        }
        buf.extend_from_slice(b"]");
        if let Ok(serde_json::Value::Object(map)) = serde_json::to_value(summary) {
            for (k, v) in map {
                buf.push(b',');
                let _ = serde_json::to_writer(&mut *buf, &k);
                buf.push(b':');
                let _ = serde_json::to_writer(&mut *buf, &v);
            }
        }
        buf.extend_from_slice(b"}\n");
    }
}

/// Writes a trajectory in `format` to `out` as it is solved, in pieces of about `chunk_bytes`
/// (each handed to `out` whole). Stops early (returning `false`) if `out` returns `false`.
pub fn write_trajectory(
    mut stream: TrajectoryStream,
    format: TrajectoryFormat,
    chunk_bytes: usize,
    out: &mut dyn FnMut(Vec<u8>) -> bool,
) -> bool {
    let mut enc = TrajectoryEncoder::new(format);
    let fresh = || Vec::with_capacity(chunk_bytes.min(1 << 24) + 8192);
    let mut buf = fresh();
    enc.start(&mut buf);
    for s in stream.by_ref() {
        enc.sample(&mut buf, &s);
        if buf.len() >= chunk_bytes && !out(std::mem::replace(&mut buf, fresh())) {
            return false;
        }
    }
    enc.finish(&mut buf, &stream.summary());
    buf.is_empty() || out(buf)
}

/// Header of the CSV form of a trajectory: one row per sample and cable.
pub const CSV_HEADER: &str = "t_s,utc,status,cable,x_m,y_m,z_m,unstretched_length_m,length_rate_m_s,horizontal_tension_n,vertical_force_body_n,vertical_force_anchor_n,anchor_azimuth_deg,tension_max_n";

/// The columns of one cable in a CSV row.
type CableRow = (usize, f64, Option<f64>, f64, f64, f64, f64, f64);

macro_rules! cable_row {
    ($k:expr) => {
        (
            $k.cable,
            $k.unstretched_length_m,
            $k.length_rate_m_s,
            $k.horizontal_tension_n,
            $k.vertical_force_body_n,
            $k.vertical_force_anchor_n,
            $k.anchor_azimuth_deg,
            $k.tension_max_n,
        )
    };
}

/// Appends the CSV rows of one sample; a failed sample gives one row with empty cable fields.
pub fn csv_rows(s: &SampleJson, out: &mut Vec<u8>) {
    use std::io::Write;
    let (pos, cables): ([f64; 3], Vec<CableRow>) = match &s.body {
        SampleBody::Compact(c) => (
            c.pose.position_m,
            c.cables.iter().map(|k| cable_row!(k)).collect(),
        ),
        SampleBody::Full(f) => (
            f.pose.position_m,
            f.cables.iter().map(|k| cable_row!(k)).collect(),
        ),
        SampleBody::Failed { pose_requested, .. } => {
            let p = pose_requested
                .as_ref()
                .map_or([f64::NAN; 3], |p| p.position_m)
                .map(|x| {
                    if x.is_finite() {
                        x.to_string()
                    } else {
                        String::new()
                    }
                });
            let _ = writeln!(
                out,
                "{},{},{},,{},{},{},,,,,,,",
                s.t_s,
                s.utc.as_deref().unwrap_or(""),
                s.status.as_str(),
                p[0],
                p[1],
                p[2]
            );
            return;
        }
    };
    for (n, l, r, h, v, va, az, tm) in cables {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.t_s,
            s.utc.as_deref().unwrap_or(""),
            s.status.as_str(),
            n,
            pos[0],
            pos[1],
            pos[2],
            l,
            r.map(|r| r.to_string()).unwrap_or_default(),
            h,
            v,
            va,
            az,
            tm
        );
    }
}
