//! The command line: one module per command, each with `run(args) -> anyhow::Result<ExitCode>`.
//! Errors are printed in one place ([`report`]): an API error as its JSON body on stderr (exit
//! 1, or 2 for unreadable input), a closed stdout (`| head`) quietly with exit 0, a failed
//! write to stdout as a `write_failed` error (exit 1).

mod bench;
mod catalogue;
mod openapi;
mod out;
mod paper;
mod plan;
mod presets;
mod serve;
mod simulate;
mod solve;
mod workspace;

use std::io::Read;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use feedtrack_api::{ApiError, ErrorCode};

pub use out::WriteError;

#[derive(Parser)]
#[command(
    name = "feedtrack",
    version,
    about = "Cable lengths, tensions and anchor forces of a cable-suspended feed cabin (FAST-like \
             radio telescope) for any pose and trajectory, and the pose from the cable lengths.",
    long_about = None,
    after_help = "Examples:\n  \
      echo '{\"preset\":\"fast-like\",\"pose\":{\"position_m\":[0,0,-161.67]}}' | feedtrack solve inverse\n  \
      feedtrack solve trajectory --input examples/requests/trajectory-circle.json --format csv\n  \
      feedtrack plan --input examples/requests/plan.json\n  \
      feedtrack presets fast-like\n  \
      feedtrack paper-example\n  \
      feedtrack bench"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Serve the API (/api/v1), the live WebSocket stream (/api/v1/live) and the viewer (/).
    ///
    /// This is also what `feedtrack` with no subcommand does (on 127.0.0.1:8080). Logs go to
    /// stderr (RUST_LOG=warn|info|debug); SIGTERM or Ctrl-C shuts down gracefully: in-flight
    /// requests finish and live sockets get a Close frame.
    Serve(serve::Args),
    /// Solve requests read as JSON (one object, or an array of them) from stdin or --input.
    ///
    /// The request and answer shapes are those of the HTTP API (/api/v1/<kind>); a request names
    /// a "preset" or gives a full "system". Answers go to stdout as JSON; errors go to stderr as
    /// {"error": {"code", "message", "field"}} and the exit status is 1 (2 for unreadable input).
    Solve(solve::Args),
    /// Plan observations: read a plan request (as POST /api/v1/plan) from stdin or --input and
    /// print each observation's track, the slews between them and the feasibility report.
    Plan(plan::Args),
    /// Measure solves per second on this machine (one JSON object per line with --json).
    Bench(bench::Args),
    /// Print the paper's Table 1 beside our solution, with residuals and errata.
    PaperExample(paper::Args),
    /// List the built-in presets, or print one in full (usable as "system" in a request).
    Presets(presets::Args),
    /// Print the workspace map of a preset with a reflector: feasibility and tension margin over
    /// the focal cap (as GET /api/v1/presets/{name}/workspace).
    Workspace(workspace::Args),
    /// List the built-in radio source catalogue (J2000; rounded positions).
    Catalogue,
    /// Send simulated encoder readings to a running server (a demo and test client).
    ///
    /// Follows the server's live stream with a simulated telescope: the cabin on its cables
    /// (`--plant dynamic`, the default, or `quasi-static`), each winch a servo chasing the
    /// frames' commanded lengths, in an optional gusty wind; sends its encoder lengths (and,
    /// with --tensions, its anchor tensions) with noise as telemetry (the `telemetry` op on the
    /// socket) and prints each measured deviation. `--plant none` sends the commanded lengths
    /// with noise and a slow drift instead. The servo and wind numbers are assumptions.
    SimulateTelemetry(simulate::Args),
    /// Print the OpenAPI 3.1 document of the HTTP API (as served at /api/v1/openapi.json).
    Openapi,
}

/// Output formats.
#[derive(Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum Format {
    /// One JSON document.
    #[default]
    Json,
    /// One JSON object per line.
    Ndjson,
    /// Comma-separated values with a header row.
    Csv,
}

/// Where a request comes from and how the answer is written (shared by `solve` and `plan`).
#[derive(clap::Args)]
pub struct InputArgs {
    /// Read the request from this file instead of stdin.
    #[arg(long, short)]
    input: Option<PathBuf>,
    /// Output format: one JSON document, NDJSON (one sample or item per line) or CSV (one row
    /// per sample and cable, or per plan item and cable).
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
}

impl InputArgs {
    /// The request's bytes (a missing file is `not_found`, an unreadable one `bad_body`).
    fn read(&self) -> Result<Vec<u8>, CliError> {
        let mut text = Vec::new();
        let (what, r) = match &self.input {
            Some(p) => (p.display().to_string(), std::fs::read(p).map(|t| text = t)),
            None => (
                "stdin".to_string(),
                std::io::stdin().read_to_end(&mut text).map(|_| ()),
            ),
        };
        r.map_err(|e| {
            let code = if e.kind() == std::io::ErrorKind::NotFound {
                ErrorCode::NotFound
            } else {
                ErrorCode::BadBody
            };
            CliError::input(ApiError::new(code, format!("cannot read {what}: {e}")))
        })?;
        Ok(text)
    }
}

/// An error the command line reports as its JSON body, with an exit status.
#[derive(Debug, thiserror::Error)]
#[error("{error}")]
pub struct CliError {
    /// The error.
    pub error: ApiError,
    /// Exit status.
    pub exit: u8,
}

impl CliError {
    /// An error in the answer (exit 1).
    pub fn answer(error: ApiError) -> Self {
        let exit = if error.code() == ErrorCode::MalformedJson {
            2
        } else {
            1
        };
        CliError { error, exit }
    }
    /// Unreadable input (exit 2).
    pub fn input(error: ApiError) -> Self {
        CliError { error, exit: 2 }
    }
}

impl From<ApiError> for CliError {
    fn from(e: ApiError) -> Self {
        CliError::answer(e)
    }
}

/// Runs the command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        None => serve::run(serve::Args::default()),
        Some(Command::Serve(a)) => serve::run(a),
        Some(Command::Solve(a)) => solve::run(a),
        Some(Command::Plan(a)) => plan::run(a),
        Some(Command::Bench(a)) => bench::run(a),
        Some(Command::PaperExample(a)) => paper::run(a),
        Some(Command::Presets(a)) => presets::run(a),
        Some(Command::Workspace(a)) => workspace::run(a),
        Some(Command::Catalogue) => catalogue::run(),
        Some(Command::SimulateTelemetry(a)) => simulate::run(a),
        Some(Command::Openapi) => openapi::run(),
    }
}

/// The one place where errors are printed.
pub fn report(e: anyhow::Error) -> ExitCode {
    let print = |err: &ApiError| {
        let body = serde_json::to_string(&err.body()).unwrap_or_else(|_| err.to_string());
        eprintln!("{body}");
    };
    if let Some(c) = e.downcast_ref::<CliError>() {
        print(&c.error);
        return ExitCode::from(c.exit);
    }
    if let Some(w) = e.downcast_ref::<WriteError>() {
        if w.0.kind() == std::io::ErrorKind::BrokenPipe {
            return ExitCode::SUCCESS;
        }
        print(&ApiError::new(
            ErrorCode::WriteFailed,
            format!("cannot write the answer to stdout: {}", w.0),
        ));
        return ExitCode::from(1);
    }
    print(&ApiError::new(ErrorCode::Internal, format!("{e:#}")));
    ExitCode::from(1)
}
