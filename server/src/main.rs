//! `feedtrack` — cable lengths, tensions and anchor forces for a cable-suspended feed cabin.
//!
//! `feedtrack serve` (also with no subcommand) runs the HTTP API, the live stream and the viewer;
//! `solve`, `plan`, `bench`, `paper-example`, `presets`, `workspace`, `catalogue` and `openapi`
//! are the command-line front ([`cli`], one module per command). Every answer comes from
//! `feedtrack_api::ops`, the same code for both.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    match cli::run(cli::Cli::parse()) {
        Ok(code) => code,
        Err(e) => cli::report(e),
    }
}
