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
    /// allowed_hosts, body_limit_bytes, max_connections, max_connections_per_ip,
    /// header_read_timeout_s, idle_timeout_s,
    /// shutdown_deadline_s, max_streams, max_solves, control_messages_per_s, max_samples,
    /// max_kept_samples, max_solve_s, data_dir, telemetry_retention_days, max_schedules,
    /// max_exports, and a [live] table with preset, trajectory, speed, change_every_s
    /// (README: "Security and limits").
    #[arg(long)]
    config: Option<PathBuf>,
}

/// True for the log lines that would carry WebSocket message contents, which are never
/// written whatever `RUST_LOG` says (a control message may hold the token): tungstenite and
/// tokio-tungstenite write every frame and message at `trace` ("received frame …", "Received
/// message …", "Sending frame …"); at `debug` they write handshake steps and Close frames
/// (code and reason) only, so they are capped at `debug`.
pub fn payload_logging(target: &str, level: tracing::Level) -> bool {
    let ws = ["tungstenite", "tokio_tungstenite"].iter().any(|t| {
        target
            .strip_prefix(t)
            .is_some_and(|rest| rest.is_empty() || rest.starts_with("::"))
    });
    ws && level > tracing::Level::DEBUG
}

/// Runs the server until SIGTERM or Ctrl-C.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::{EnvFilter, Layer};
    let env = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    tracing_subscriber::registry()
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
                .with_filter(env)
                .with_filter(tracing_subscriber::filter::filter_fn(|m| {
                    !payload_logging(m.target(), *m.level())
                })),
        )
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
    let r = rt.block_on(serve::run(config));
    // Solves still on the blocking pool were told to stop (their cancellation): the process
    // does not wait for a straggler beyond this.
    rt.shutdown_timeout(std::time::Duration::from_secs(1));
    r.map_err(anyhow::Error::msg)?;
    Ok(ExitCode::SUCCESS)
}
