//! `feedtrack solve cable|inverse|forward|trajectory`.

use std::process::ExitCode;

use feedtrack_api::encode::{TrajectoryFormat, write_trajectory};
use feedtrack_api::wire::TrajectoryRequest;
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
    }
}

/// Runs `feedtrack solve`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let text = args.io.read()?;
    let value: Value = serde_json::from_slice(&text)
        .map_err(|e| CliError::input(ApiError::MalformedJson(e.to_string())))?;
    if matches!(args.kind, Kind::Trajectory) && !value.is_array() && !args.pretty {
        return stream_trajectory(value, args.io.format);
    }
    if args.io.format != Format::Json {
        return Err(CliError::input(ApiError::Shape {
            field: None,
            message:
                "--format ndjson|csv is for one trajectory request (not an array, not --pretty)"
                    .into(),
        })
        .into());
    }
    match value {
        Value::Array(items) => {
            let n = items.len();
            let mut failed = 0;
            let answers: Vec<Value> = items
                .into_iter()
                .enumerate()
                .map(|(i, v)| match solve_one(args.kind, v, &format!("[{i}].")) {
                    Ok(a) => a,
                    Err(e) => {
                        failed += 1;
                        serde_json::to_value(e.body()).unwrap_or(Value::Null)
                    }
                })
                .collect();
            out::line(&out::json(&answers, args.pretty)?)?;
            if failed > 0 {
                return Err(CliError::answer(ApiError::new(
                    ErrorCode::InvalidRequest,
                    format!(
                        "{failed} of {n} requests failed; their errors are in the answer array"
                    ),
                ))
                .into());
            }
            Ok(ExitCode::SUCCESS)
        }
        v => {
            let a = solve_one(args.kind, v, "").map_err(CliError::answer)?;
            out::line(&out::json(&a, args.pretty)?)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn stream_trajectory(value: Value, format: Format) -> anyhow::Result<ExitCode> {
    let req: TrajectoryRequest = from_value(value, "").map_err(CliError::answer)?;
    let stream = ops::trajectory_stream(&req).map_err(CliError::answer)?;
    let format = match format {
        Format::Json => TrajectoryFormat::Json,
        Format::Ndjson => TrajectoryFormat::Ndjson,
        Format::Csv => TrajectoryFormat::Csv,
    };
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
