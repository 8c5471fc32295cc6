//! `feedtrack bench`: solves per second of the benchmark cases on this machine.

use std::process::ExitCode;
use std::time::Instant;

use feedtrack_api::ApiError;

use super::{CliError, out};

/// `feedtrack bench` options.
#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object per case and line (fields: case, solves_per_s, median_ns,
    /// mean_iterations, solves, description).
    #[arg(long)]
    json: bool,
    /// Run only this case.
    #[arg(long, value_enum)]
    case: Option<Case>,
    /// Seconds of timing per case.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
}

/// The bench cases (`feedtrack_solver::fixtures::bench::CASES`).
#[derive(Clone, Copy, clap::ValueEnum)]
enum Case {
    /// One elastic cable from its length, cold.
    Cable,
    /// The paper's 3-cable point mass along its circle, warm.
    #[value(name = "paper-3-cable-inverse")]
    Paper3CableInverse,
    /// fast-like, 6 elastic cables and a rigid body, along a tracking arc, warm.
    FastLikeInverse,
    /// fast-like forward problem, warm.
    FastLikeForward,
    /// fast-like stiffness, mass matrix and modes at a solved pose.
    FastLikeModes,
    /// fast-like 1° × 1° workspace map with verdicts and lowest mode (time per map).
    #[value(name = "fast-like-workspace-1deg")]
    FastLikeWorkspace1deg,
    /// fast-like coupled cabin–cable modes (dynamic stiffness) at a solved pose.
    FastLikeDynamicModes,
}

impl Case {
    fn name(self) -> &'static str {
        match self {
            Case::Cable => "cable",
            Case::Paper3CableInverse => "paper-3-cable-inverse",
            Case::FastLikeInverse => "fast-like-inverse",
            Case::FastLikeForward => "fast-like-forward",
            Case::FastLikeModes => "fast-like-modes",
            Case::FastLikeWorkspace1deg => "fast-like-workspace-1deg",
            Case::FastLikeDynamicModes => "fast-like-dynamic-modes",
        }
    }
}

/// Runs `feedtrack bench`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let origin = Instant::now();
    let mut clock = move || origin.elapsed().as_secs_f64();
    let names: Vec<&str> = match args.case {
        Some(c) => vec![c.name()],
        None => feedtrack_solver::fixtures::bench::CASES
            .iter()
            .map(|c| c.0)
            .collect(),
    };
    if !args.json {
        out::line(&format!(
            "{:<24} {:>14} {:>12} {:>10}  description",
            "case", "solves/s", "median", "iter/solve"
        ))?;
    }
    for name in names {
        let r = feedtrack_solver::fixtures::bench::run_case(name, args.seconds, &mut clock)
            .map_err(|e| CliError::answer(ApiError::Solver(e)))?;
        let text = if args.json {
            serde_json::json!({
                "case": r.case,
                "solves_per_s": r.solves_per_s,
                "median_ns": r.median_ns,
                "mean_iterations": r.mean_iterations,
                "solves": r.solves,
                "description": r.description,
            })
            .to_string()
        } else {
            format!(
                "{:<24} {:>14.0} {:>9.3} µs {:>10.2}  {}",
                r.case,
                r.solves_per_s,
                r.median_ns / 1000.0,
                r.mean_iterations,
                r.description
            )
        };
        out::line(&text)?;
    }
    Ok(ExitCode::SUCCESS)
}
