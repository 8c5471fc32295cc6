//! Writing to stdout: every write and the final flush are checked; a failure is a
//! [`WriteError`] (a closed pipe ends the program quietly, anything else is reported).

use std::io::Write;

/// A failed write to stdout.
#[derive(Debug, thiserror::Error)]
#[error("cannot write to stdout: {0}")]
pub struct WriteError(pub std::io::Error);

/// Writes `bytes` to stdout and flushes.
pub fn write(bytes: &[u8]) -> Result<(), WriteError> {
    let mut out = std::io::stdout().lock();
    out.write_all(bytes).map_err(WriteError)?;
    out.flush().map_err(WriteError)
}

/// Writes `text` and a newline.
pub fn line(text: &str) -> Result<(), WriteError> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes()).map_err(WriteError)?;
    out.write_all(b"\n").map_err(WriteError)?;
    out.flush().map_err(WriteError)
}

/// `v` as JSON text (pretty or compact).
pub fn json(v: &impl serde::Serialize, pretty: bool) -> anyhow::Result<String> {
    Ok(if pretty {
        serde_json::to_string_pretty(v)?
    } else {
        serde_json::to_string(v)?
    })
}
