//! `feedtrack workspace PRESET`.

use std::process::ExitCode;

use feedtrack_api::ops;

use super::{CliError, out};

/// `feedtrack workspace` options.
#[derive(clap::Args)]
pub struct Args {
    /// Preset name (fast-like).
    preset: String,
    /// Azimuth step, deg (0.5 to 90).
    #[arg(long, default_value_t = 10.0)]
    azimuth_step_deg: f64,
    /// Zenith-angle step, deg (0.5 to 90).
    #[arg(long, default_value_t = 5.0)]
    zenith_step_deg: f64,
}

/// Runs `feedtrack workspace`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let w = ops::workspace(&args.preset, args.azimuth_step_deg, args.zenith_step_deg)
        .map_err(CliError::answer)?;
    out::line(&out::json(&w, true)?)?;
    Ok(ExitCode::SUCCESS)
}
