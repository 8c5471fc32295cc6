//! `feedtrack openapi`.

use std::process::ExitCode;

use feedtrack::serve::openapi;

use super::out;

/// Runs `feedtrack openapi`.
pub fn run() -> anyhow::Result<ExitCode> {
    out::line(&openapi::document())?;
    Ok(ExitCode::SUCCESS)
}
