//! `feedtrack serve` (also `feedtrack` with no subcommand).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use feedtrack::serve;

/// `feedtrack serve` options.
#[derive(clap::Args, Default)]
pub struct Args {
    /// Address to listen on [default: 127.0.0.1:8080]. Beyond loopback, changing the live run
    /// needs the token (FEEDTRACK_TOKEN or `token` in the config file).
    #[arg(long)]
    bind: Option<std::net::SocketAddr>,
    /// Directory of the viewer's static files [default: static].
    #[arg(long)]
    static_dir: Option<PathBuf>,
    /// Directory of the database of schedules and telemetry (SQLite, created if missing)
    /// [default: ./feedtrack-data]. `:memory:` keeps nothing (tests only).
    #[arg(long)]
    data_dir: Option<PathBuf>,
    /// TOML config file; flags override it. Keys: bind, static_dir, token, cors_origins,
    /// body_limit_bytes, max_connections, header_read_timeout_s, idle_timeout_s,
    /// shutdown_deadline_s, max_streams, max_solves, control_messages_per_s, max_samples,
    /// max_kept_samples, max_solve_s, data_dir, telemetry_retention_days, max_schedules,
    /// max_exports, and a [live] table with preset, trajectory, speed (README: "Security and
    /// limits").
    #[arg(long)]
    config: Option<PathBuf>,
}

/// Runs the server until SIGTERM or Ctrl-C.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let config = match serve::config::load(
        args.config.as_deref(),
        args.bind,
        args.static_dir,
        args.data_dir,
    ) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("feedtrack: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the runtime")?;
    rt.block_on(serve::run(config))
        .map_err(anyhow::Error::msg)?;
    Ok(ExitCode::SUCCESS)
}
