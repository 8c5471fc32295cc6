//! `feedtrack plan`.

use std::process::ExitCode;

use feedtrack_api::encode::plan::{plan_csv, plan_ndjson};
use feedtrack_api::wire::PlanRequest;
use feedtrack_api::{ops, parse};

use super::{CliError, Format, InputArgs, out};

/// `feedtrack plan` options.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    io: InputArgs,
}

/// Runs `feedtrack plan`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let text = args.io.read()?;
    let req: PlanRequest = parse(&text).map_err(CliError::answer)?;
    let p = ops::plan(&req).map_err(CliError::answer)?;
    match args.io.format {
        Format::Csv => out::write(plan_csv(&p)?.as_bytes())?,
        Format::Ndjson => out::write(plan_ndjson(&p)?.as_bytes())?,
        Format::Json => out::line(&out::json(&p, false)?)?,
    }
    Ok(ExitCode::SUCCESS)
}
