//! `feedtrack catalogue`.

use std::process::ExitCode;

use feedtrack_api::ops;

use super::out;

/// Runs `feedtrack catalogue`.
pub fn run() -> anyhow::Result<ExitCode> {
    for c in ops::catalogue() {
        out::line(&format!(
            "{:<22} ra {:>9.4}°  dec {:>+8.4}°",
            c.name, c.ra_deg, c.dec_deg
        ))?;
    }
    Ok(ExitCode::SUCCESS)
}
