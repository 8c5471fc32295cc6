//! `feedtrack presets [NAME]`.

use std::process::ExitCode;

use feedtrack_api::ops;

use super::{CliError, out};

/// `feedtrack presets` options.
#[derive(clap::Args)]
pub struct Args {
    /// Preset name (paper-3-cable, fast-like); without it, the list.
    name: Option<String>,
}

/// Runs `feedtrack presets`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    match args.name {
        None => {
            for p in ops::presets() {
                out::line(&format!("{:<16} {}", p.name, p.description))?;
            }
        }
        Some(n) => {
            let p = ops::preset(&n).map_err(CliError::answer)?;
            out::line(&out::json(&p, true)?)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
