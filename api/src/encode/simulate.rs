//! A simulation's answer written piece by piece as it runs, in one of the
//! [`TrajectoryFormat`]s:
//!
//! * JSON: `{"model", "start", "assumptions", "samples": [...], "summary"}`, and `"error"` after
//!   the summary when the run failed mid-way;
//! * NDJSON: the header (`model`, `start`, `assumptions`) on the first line, one sample per
//!   line, then `{"summary": …}` and, when the run failed, `{"error": …}` (the error body of
//!   every other answer) as the last line;
//! * CSV: one row per sample (`status` `ok`); a run that failed ends with a row whose
//!   `status` is the error's code and whose `message` says why (its other cells empty).
//!
//! A reader can always tell a whole answer from a cut one: the summary (JSON, NDJSON) or the
//! last sample at `duration_s` (CSV) ends a whole answer, an error object (row) one that failed.

use super::{Num, TrajectoryFormat};
use crate::error::{ApiError, ErrorBody};
use crate::ops::{SimNext, SimulationStream};
use crate::wire::simulate::{SimSampleJson, SimulationHeaderJson, SimulationSummaryJson};

/// Encodes a simulation piece by piece.
#[derive(Debug, Clone)]
pub struct SimulationEncoder {
    format: TrajectoryFormat,
    cables: usize,
    first: bool,
}

/// Columns of a simulation's CSV before the cables'.
pub const SIMULATION_CSV_COLUMNS: &str =
    "t_s,status,x_m,y_m,z_m,qw,qx,qy,qz,vx_m_s,vy_m_s,vz_m_s,wx_rad_s,wy_rad_s,wz_rad_s";

/// The CSV header of a simulation of `cables` cables.
pub fn simulation_csv_header(cables: usize) -> String {
    let mut h = String::from(SIMULATION_CSV_COLUMNS);
    for i in 1..=cables {
        h.push_str(&format!(
            ",unstretched_length_{i}_m,tension_body_{i}_n,tension_anchor_{i}_n"
        ));
    }
    h.push_str(",message");
    h
}

/// Writes `value`'s JSON (our own types into memory: cannot fail).
fn json(buf: &mut Vec<u8>, value: &impl serde::Serialize) {
    let _ = serde_json::to_writer(&mut *buf, value);
}

impl SimulationEncoder {
    /// An encoder for a run of `cables` cables.
    pub fn new(format: TrajectoryFormat, cables: usize) -> Self {
        Self {
            format,
            cables,
            first: true,
        }
    }

    /// The opening: the header.
    pub fn start(&mut self, buf: &mut Vec<u8>, header: &SimulationHeaderJson) {
        match self.format {
            TrajectoryFormat::Json => {
                buf.push(b'{');
                if let Ok(serde_json::Value::Object(map)) = serde_json::to_value(header) {
                    for (k, v) in map {
                        json(buf, &k);
                        buf.push(b':');
                        json(buf, &v);
                        buf.push(b',');
                    }
                }
                buf.extend_from_slice(b"\"samples\":[");
            }
            TrajectoryFormat::Ndjson => {
                json(buf, header);
                buf.push(b'\n');
            }
            TrajectoryFormat::Csv => {
                buf.extend_from_slice(simulation_csv_header(self.cables).as_bytes());
                buf.push(b'\n');
            }
        }
    }

    /// One sample.
    pub fn sample(&mut self, buf: &mut Vec<u8>, s: &SimSampleJson) {
        match self.format {
            TrajectoryFormat::Json => {
                if !self.first {
                    buf.push(b',');
                }
                json(buf, s);
            }
            TrajectoryFormat::Ndjson => {
                json(buf, s);
                buf.push(b'\n');
            }
            TrajectoryFormat::Csv => csv_row(s, buf),
        }
        self.first = false;
    }

    /// The closing: the summary, and the error of a run that failed.
    pub fn finish(
        &mut self,
        buf: &mut Vec<u8>,
        summary: &SimulationSummaryJson,
        error: Option<&ApiError>,
    ) {
        let body = error.map(ApiError::body);
        match self.format {
            TrajectoryFormat::Json => {
                buf.extend_from_slice(b"],\"summary\":");
                json(buf, summary);
                if let Some(ErrorBody { error }) = &body {
                    buf.extend_from_slice(b",\"error\":");
                    json(buf, error);
                }
                buf.extend_from_slice(b"}\n");
            }
            TrajectoryFormat::Ndjson => {
                buf.extend_from_slice(b"{\"summary\":");
                json(buf, summary);
                buf.extend_from_slice(b"}\n");
                if let Some(b) = &body {
                    json(buf, b);
                    buf.push(b'\n');
                }
            }
            TrajectoryFormat::Csv => {
                if let Some(ErrorBody { error }) = &body {
                    // No time (the message says where the run stopped), the code, empty
                    // numbers, the message quoted (RFC 4180).
                    buf.push(b',');
                    buf.extend_from_slice(error.code.as_str().as_bytes());
                    let empty = SIMULATION_CSV_COLUMNS.split(',').count() - 2 + 3 * self.cables;
                    buf.extend(std::iter::repeat_n(b',', empty));
                    buf.extend_from_slice(b",\"");
                    buf.extend_from_slice(error.message.replace('"', "\"\"").as_bytes());
                    buf.extend_from_slice(b"\"\n");
                }
            }
        }
    }
}

/// Appends the CSV row of one sample.
fn csv_row(s: &SimSampleJson, out: &mut Vec<u8>) {
    use std::io::Write;
    let p = s.pose.position_m;
    let q = s
        .pose
        .orientation
        .as_ref()
        .and_then(|o| o.quaternion_wxyz)
        .unwrap_or([1.0, 0.0, 0.0, 0.0]);
    let (v, w) = (s.velocity_m_s, s.angular_velocity_rad_s);
    let _ = write!(out, "{},ok", Num(s.t_s));
    for x in p.iter().chain(&q).chain(&v).chain(&w) {
        let _ = write!(out, ",{}", Num(*x));
    }
    for c in &s.cables {
        let _ = write!(
            out,
            ",{},{},{}",
            Num(c.unstretched_length_m),
            Num(c.tension_body_n),
            Num(c.tension_anchor_n)
        );
    }
    out.extend_from_slice(b",\n");
}

/// How a written simulation ended.
#[derive(Debug)]
pub struct SimulationOutcome {
    /// False when `out` refused a piece (nothing more was written).
    pub written: bool,
    /// The run's failure, written at the end of the answer.
    pub error: Option<ApiError>,
}

/// Writes a simulation in `format` to `out` as it runs, in pieces of about `chunk_bytes`
/// (each handed to `out` whole); stops early if `out` returns `false`.
pub fn write_simulation(
    mut stream: SimulationStream,
    format: TrajectoryFormat,
    chunk_bytes: usize,
    out: &mut dyn FnMut(Vec<u8>) -> bool,
) -> SimulationOutcome {
    let mut enc = SimulationEncoder::new(format, stream.cables());
    let fresh = || Vec::with_capacity(chunk_bytes.min(1 << 24) + 8192);
    let mut buf = fresh();
    enc.start(&mut buf, stream.header());
    let mut error = None;
    loop {
        match stream.next_sample(&mut || true) {
            SimNext::Sample(s) => {
                enc.sample(&mut buf, &s);
                if buf.len() >= chunk_bytes && !out(std::mem::replace(&mut buf, fresh())) {
                    return SimulationOutcome {
                        written: false,
                        error: None,
                    };
                }
            }
            SimNext::Failed(e) => {
                error = Some(e);
                break;
            }
            SimNext::Done | SimNext::Stopped => break,
        }
    }
    enc.finish(&mut buf, &stream.summary(), error.as_ref());
    SimulationOutcome {
        written: buf.is_empty() || out(buf),
        error,
    }
}
