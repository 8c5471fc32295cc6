//! Encodings of answers that are long: trajectories as JSON, NDJSON or CSV written piece by
//! piece as they are solved ([`TrajectoryEncoder`], the hot path: hand-written rows of numbers
//! and fixed words, nothing that needs quoting), and plans as CSV ([`plan`], with the `csv`
//! crate: names are free text and get RFC 4180 quoting). Every CSV number is written by [`Num`]:
//! the shortest text that reads back as the same `f64`, with an exponent where that is shorter.

mod number;
pub mod plan;
pub mod simulate;
pub mod telemetry;

pub use number::Num;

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
                        Num(x).to_string()
                    } else {
                        String::new()
                    }
                });
            let _ = writeln!(
                out,
                "{},{},{},,{},{},{},,,,,,,",
                Num(s.t_s),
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
            Num(s.t_s),
            s.utc.as_deref().unwrap_or(""),
            s.status.as_str(),
            n,
            Num(pos[0]),
            Num(pos[1]),
            Num(pos[2]),
            Num(l),
            r.map(|r| Num(r).to_string()).unwrap_or_default(),
            Num(h),
            Num(v),
            Num(va),
            Num(az),
            Num(tm)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{CompactSolutionJson, MotionJson, PoseJson, SampleCableJson, Status};

    fn sample(rate: f64, tension: f64) -> SampleJson {
        SampleJson {
            t_s: 0.1,
            utc: None,
            status: Status::Ok,
            sky: None,
            min_frequency_hz: None,
            body: SampleBody::Compact(CompactSolutionJson {
                pose: PoseJson {
                    position_m: [0.0, -1.25e-20, 327.4655],
                    orientation: None,
                },
                motion: MotionJson::default(),
                cables: vec![SampleCableJson {
                    cable: 1,
                    unstretched_length_m: 320.0,
                    length_rate_m_s: Some(rate),
                    horizontal_tension_n: tension,
                    vertical_force_body_n: 1790.58,
                    vertical_force_anchor_n: 29950.58,
                    anchor_azimuth_deg: 0.001,
                    tension_max_n: 55198.97,
                }],
                residual_n: 0.0,
                iterations: 3,
                feasible: true,
                violations: vec![],
            }),
        }
    }

    #[test]
    fn csv_numbers_take_an_exponent_where_it_is_shorter() {
        let mut out = Vec::new();
        csv_rows(&sample(5.354054758650693e-19, 8e5), &mut out);
        let row = String::from_utf8(out).unwrap();
        assert_eq!(
            row,
            "0.1,,ok,1,0,-1.25e-20,327.4655,320,5.354054758650693e-19,800000,1790.58,29950.58,\
             1e-3,55198.97\n"
        );
    }

    #[test]
    fn csv_numbers_read_back_as_the_json_numbers() {
        let s = sample(-7.033430000000001, 1.2345678901234567e-300);
        let mut out = Vec::new();
        csv_rows(&s, &mut out);
        let row = String::from_utf8(out).unwrap();
        let cells: Vec<&str> = row.trim_end().split(',').collect();
        assert_eq!(cells.len(), CSV_HEADER.split(',').count());
        let SampleBody::Compact(c) = &s.body else {
            unreachable!()
        };
        let k = &c.cables[0];
        let want = [
            (4, c.pose.position_m[0]),
            (5, c.pose.position_m[1]),
            (6, c.pose.position_m[2]),
            (8, k.length_rate_m_s.unwrap_or(f64::NAN)),
            (9, k.horizontal_tension_n),
        ];
        for (i, x) in want {
            assert_eq!(
                cells[i].parse::<f64>().ok().map(f64::to_bits),
                Some(x.to_bits())
            );
        }
        // (plain, it would be 300 zeros long)
        assert!(
            cells[9].len() < 25 && cells[9].ends_with("e-300"),
            "{}",
            cells[9]
        );
    }
}
