//! `feedtrack solve cable|inverse|forward|trajectory|modes|simulate`.

use std::process::ExitCode;

use feedtrack_api::encode::simulate::write_simulation;
use feedtrack_api::encode::{TrajectoryFormat, write_trajectory};
use feedtrack_api::wire::{SimulateRequest, TrajectoryRequest};
use feedtrack_api::{ApiError, ErrorCode, from_value, ops};
use serde_json::Value;

use super::{CliError, Format, InputArgs, WriteError, out};

/// `feedtrack solve` options.
#[derive(clap::Args)]
pub struct Args {
    /// What to solve.
    kind: Kind,
    #[command(flatten)]
    io: InputArgs,
    /// Pretty-print JSON.
    #[arg(long)]
    pretty: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Kind {
    /// One cable from its length or its horizontal tension.
    Cable,
    /// Cable lengths and forces for a pose.
    Inverse,
    /// Pose and forces for given cable lengths.
    Forward,
    /// Cable lengths, forces and winch speeds along a trajectory.
    Trajectory,
    /// Stiffness, natural modes (of the coupled cabin–cable system by default) and deflection
    /// of the body at a pose.
    Modes,
    /// The cabin on its cables in motion: winches, loads, the lumped-mass dynamic model.
    Simulate,
}

/// Solves one request value; returns the answer as JSON.
fn solve_one(kind: Kind, value: Value, prefix: &str) -> Result<Value, ApiError> {
    fn enc<T: serde::Serialize>(v: T) -> Result<Value, ApiError> {
        serde_json::to_value(v).map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))
    }
    match kind {
        Kind::Cable => enc(ops::cable(&from_value(value, prefix)?)?),
        Kind::Inverse => enc(ops::inverse(&from_value(value, prefix)?)?),
        Kind::Forward => enc(ops::forward(&from_value(value, prefix)?)?),
        Kind::Trajectory => enc(ops::trajectory(&from_value(value, prefix)?)?),
        Kind::Modes => enc(ops::modes(&from_value(value, prefix)?)?),
        Kind::Simulate => enc(ops::simulate(&from_value(value, prefix)?)?),
    }
}

/// Runs `feedtrack solve`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let text = args.io.read()?;
    let is_array = text
        .iter()
        .find(|b| !b.is_ascii_whitespace())
        .is_some_and(|b| *b == b'[');
    if is_array {
        if args.io.format != Format::Json {
            return Err(format_error().into());
        }
        return solve_array(args.kind, &text, args.pretty);
    }
    let value: Value = serde_json::from_slice(&text)
        .map_err(|e| CliError::input(ApiError::MalformedJson(e.to_string())))?;
    if matches!(args.kind, Kind::Trajectory) && !args.pretty {
        return stream_trajectory(value, args.io.format);
    }
    if matches!(args.kind, Kind::Simulate) && !args.pretty {
        return stream_simulation(value, args.io.format);
    }
    if args.io.format != Format::Json {
        return Err(format_error().into());
    }
    let a = solve_one(args.kind, value, "").map_err(CliError::answer)?;
    out::line(&out::json(&a, args.pretty)?)?;
    Ok(ExitCode::SUCCESS)
}

fn format_error() -> CliError {
    CliError::input(ApiError::Shape {
        field: None,
        message: "--format ndjson|csv is for one trajectory or simulate request (not an array, \
                  not --pretty)"
            .into(),
    })
}

/// An array of requests, solved and written one element at a time: memory holds one request
/// and one answer, whatever the array's length.
fn solve_array(kind: Kind, text: &[u8], pretty: bool) -> anyhow::Result<ExitCode> {
    use serde::de::{Deserializer as _, SeqAccess, Visitor};

    struct Each<'a> {
        kind: Kind,
        pretty: bool,
        failed: &'a mut usize,
        written: &'a mut usize,
        write_error: &'a mut Option<WriteError>,
    }
    impl<'de> Visitor<'de> for Each<'_> {
        type Value = ();
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an array of requests")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
            let mut i = 0;
            while let Some(v) = seq.next_element::<Value>()? {
                let answer = match solve_one(self.kind, v, &format!("[{i}].")) {
                    Ok(a) => a,
                    Err(e) => {
                        *self.failed += 1;
                        serde_json::to_value(e.body()).unwrap_or(Value::Null)
                    }
                };
                let sep = if i == 0 { "[" } else { "," };
                let body = out::json(&answer, self.pretty).unwrap_or_default();
                if let Err(e) = out::write(format!("{sep}{body}").as_bytes()) {
                    *self.write_error = Some(e);
                    return Ok(());
                }
                *self.written += 1;
                i += 1;
            }
            Ok(())
        }
    }

    let (mut failed, mut written, mut write_error) = (0, 0, None);
    let mut de = serde_json::Deserializer::from_slice(text);
    let parsed = de
        .deserialize_seq(Each {
            kind,
            pretty,
            failed: &mut failed,
            written: &mut written,
            write_error: &mut write_error,
        })
        .and_then(|()| de.end());
    if let Some(e) = write_error {
        return Err(e.into());
    }
    out::line(if written == 0 { "[]" } else { "]" })?;
    if let Err(e) = parsed {
        return Err(CliError::input(ApiError::MalformedJson(format!(
            "after {written} requests: {e}"
        )))
        .into());
    }
    if failed > 0 {
        return Err(CliError::answer(ApiError::new(
            ErrorCode::InvalidRequest,
            format!("{failed} of {written} requests failed; their errors are in the answer array"),
        ))
        .into());
    }
    Ok(ExitCode::SUCCESS)
}

fn stream_trajectory(value: Value, format: Format) -> anyhow::Result<ExitCode> {
    let req: TrajectoryRequest = from_value(value, "").map_err(CliError::answer)?;
    let stream = ops::trajectory_stream(&req).map_err(CliError::answer)?;
    let format = format_of(format);
    // Written as solved, in 64 KiB pieces; stops at the first failed write.
    let mut failure: Option<WriteError> = None;
    write_trajectory(
        stream,
        format,
        64 * 1024,
        &mut |chunk| match out::write(&chunk) {
            Ok(()) => true,
            Err(e) => {
                failure = Some(e);
                false
            }
        },
    );
    match failure {
        Some(e) => Err(e.into()),
        None => Ok(ExitCode::SUCCESS),
    }
}

fn format_of(format: Format) -> TrajectoryFormat {
    match format {
        Format::Json => TrajectoryFormat::Json,
        Format::Ndjson => TrajectoryFormat::Ndjson,
        Format::Csv => TrajectoryFormat::Csv,
    }
}

/// A simulation written as it runs (64 KiB pieces, stopping at the first failed write). A run
/// that fails mid-way ends its answer with the error, and the error goes to stderr too (exit 1).
fn stream_simulation(value: Value, format: Format) -> anyhow::Result<ExitCode> {
    let req: SimulateRequest = from_value(value, "").map_err(CliError::answer)?;
    let stream = ops::simulation_stream(&req).map_err(CliError::answer)?;
    let mut failure: Option<WriteError> = None;
    let outcome =
        write_simulation(
            stream,
            format_of(format),
            64 * 1024,
            &mut |chunk| match out::write(&chunk) {
                Ok(()) => true,
                Err(e) => {
                    failure = Some(e);
                    false
                }
            },
        );
    if let Some(e) = failure {
        return Err(e.into());
    }
    match outcome.error {
        Some(e) => Err(CliError::answer(e).into()),
        None => Ok(ExitCode::SUCCESS),
    }
}
