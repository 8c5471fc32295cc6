//! `feedtrack paper-example`: the paper's Table 1 beside our solution.

use std::process::ExitCode;

use feedtrack_api::ApiError;
use feedtrack_api::wire::SolutionJson;
use feedtrack_solver::fixtures::paper::{self, PaperResiduals};
use serde_json::Value;

use super::{CliError, out};

/// `feedtrack paper-example` options.
#[derive(clap::Args)]
pub struct Args {
    /// Print the rows as JSON instead of Markdown tables.
    #[arg(long)]
    json: bool,
}

fn residuals_json(r: &PaperResiduals) -> Value {
    serde_json::json!({
        "eq14_vertical_n": r.vertical_n,
        "eq14_horizontal_paper_sign_n": r.horizontal_paper_sign_n,
        "eq14_horizontal_centripetal_n": r.horizontal_centripetal_n,
        "eq15_rise_error_m": r.rise_m,
        "eq16_length_error_m": r.length_m,
    })
}

/// Runs `feedtrack paper-example`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let rows = paper::reproduce().map_err(|e| CliError::answer(ApiError::Solver(e)))?;
    if args.json {
        let v: Vec<Value> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "theta_deg": r.theta_deg,
                    "ours": SolutionJson::from_solution(&r.ours, 0, None),
                    "table_residuals": residuals_json(&r.table_residuals),
                    "our_residuals": residuals_json(&r.our_residuals),
                })
            })
            .collect();
        out::line(&out::json(&v, true)?)?;
    } else {
        out::write(paper::report(&rows).as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}
