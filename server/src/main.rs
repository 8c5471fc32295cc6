//! `feedtrack` — cable lengths, tensions and anchor forces for a cable-suspended feed cabin.
//!
//! `feedtrack serve` (also with no subcommand) runs the HTTP API, the live stream and the viewer;
//! `solve`, `bench`, `paper-example`, `presets` and `openapi` are the command-line front. Every
//! answer comes from `feedtrack_solver::api`, the same code for both.

use feedtrack::serve;

use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use feedtrack_solver::api::{self, ApiError};
use serde_json::Value;

#[derive(Parser)]
#[command(
    name = "feedtrack",
    version,
    about = "Cable lengths, tensions and anchor forces of a cable-suspended feed cabin (FAST-like \
             radio telescope) for any pose and trajectory, and the pose from the cable lengths.",
    long_about = None,
    after_help = "Examples:\n  \
      echo '{\"preset\":\"fast-like\",\"pose\":{\"position_m\":[0,0,-161.67]}}' | feedtrack solve inverse\n  \
      echo '{\"span_m\":300,\"rise_m\":100,\"weight_n_per_m\":88,\"ea_n\":1.8e8,\"unstretched_length_m\":320}' | feedtrack solve cable\n  \
      feedtrack presets fast-like\n  \
      feedtrack paper-example\n  \
      feedtrack bench"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Serve the API (/api/v1), the live WebSocket stream (/api/v1/live) and the viewer (/).
    ///
    /// This is also what `feedtrack` with no subcommand does (on 127.0.0.1:8080). Logs go to
    /// stderr (RUST_LOG=warn|info|debug); SIGTERM or Ctrl-C shuts down gracefully: in-flight
    /// requests finish and live sockets get a Close frame.
    Serve(ServeArgs),
    /// Solve requests read as JSON (one object, or an array of them) from stdin or --input.
    ///
    /// The request and answer shapes are those of the HTTP API (/api/v1/<kind>); a request names
    /// a "preset" or gives a full "system". Answers go to stdout as JSON; errors go to stderr as
    /// {"error": {"code", "message", "field"}} and the exit status is 1 (2 for unreadable input).
    Solve {
        /// What to solve.
        kind: Kind,
        /// Read the request from this file instead of stdin.
        #[arg(long, short)]
        input: Option<PathBuf>,
        /// Output format for trajectories: one JSON document, NDJSON (one sample per line) or CSV
        /// (one row per sample and cable); all are written as the samples are solved.
        #[arg(long, value_enum, default_value_t = Format::Json)]
        format: Format,
        /// Pretty-print JSON.
        #[arg(long)]
        pretty: bool,
    },
    /// Measure solves per second on this machine (one JSON object per line with --json).
    Bench {
        /// Print one JSON object per case and line (fields: case, solves_per_s, median_ns,
        /// mean_iterations, solves, description).
        #[arg(long)]
        json: bool,
        /// Run only this case (cable, paper-3-cable-inverse, fast-like-inverse, fast-like-forward).
        #[arg(long)]
        case: Option<String>,
        /// Seconds of timing per case.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
    /// Print the paper's Table 1 beside our solution, with residuals and errata.
    PaperExample {
        /// Print the rows as JSON instead of Markdown tables.
        #[arg(long)]
        json: bool,
    },
    /// List the built-in presets, or print one in full (usable as "system" in a request).
    Presets {
        /// Preset name (paper-3-cable, fast-like).
        name: Option<String>,
    },
    /// Print the OpenAPI 3.1 document of the HTTP API (as served at /api/v1/openapi.json).
    Openapi,
    /// Print the workspace map of a preset with a reflector: feasibility and tension margin over
    /// the focal cap (as GET /api/v1/presets/{name}/workspace).
    Workspace {
        /// Preset name (fast-like).
        preset: String,
        /// Azimuth step, deg.
        #[arg(long, default_value_t = 10.0)]
        azimuth_step_deg: f64,
        /// Zenith-angle step, deg.
        #[arg(long, default_value_t = 5.0)]
        zenith_step_deg: f64,
    },
    /// List the built-in radio source catalogue (J2000; rounded positions).
    Catalogue,
    /// Plan observations: read a plan request (as POST /api/v1/plan) from stdin or --input and
    /// print each observation's track, the slews between them and the feasibility report.
    Plan {
        /// Read the request from this file instead of stdin.
        #[arg(long, short)]
        input: Option<PathBuf>,
        /// Output as JSON (default), NDJSON (one item per line) or CSV (one row per item and cable).
        #[arg(long, value_enum, default_value_t = Format::Json)]
        format: Format,
    },
}

#[derive(clap::Args, Default)]
struct ServeArgs {
    /// Address to listen on [default: 127.0.0.1:8080]. Beyond loopback, changing the live run
    /// needs the token (FEEDTRACK_TOKEN or `token` in the config file).
    #[arg(long)]
    bind: Option<std::net::SocketAddr>,
    /// Directory of the viewer's static files [default: static].
    #[arg(long)]
    static_dir: Option<PathBuf>,
    /// TOML config file (bind, static_dir, token, cors_origins, body_limit_bytes, and a [live]
    /// table with preset, trajectory, speed); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum Kind {
    /// One cable from its length or its horizontal tension.
    Cable,
    /// Cable lengths and forces for a pose.
    Inverse,
    /// Pose and forces for given cable lengths.
    Forward,
    /// Cable lengths, forces and winch speeds along a trajectory.
    Trajectory,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum Format {
    Json,
    Ndjson,
    Csv,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        None => run_server(ServeArgs::default()),
        Some(Command::Serve(args)) => run_server(args),
        Some(Command::Openapi) => {
            println!("{}", serve::openapi::document());
            ExitCode::SUCCESS
        }
        Some(Command::Workspace {
            preset,
            azimuth_step_deg,
            zenith_step_deg,
        }) => match api::workspace(&preset, azimuth_step_deg, zenith_step_deg) {
            Ok(w) => {
                println!("{}", to_json(&w, true));
                ExitCode::SUCCESS
            }
            Err(e) => {
                print_error(&e);
                ExitCode::from(1)
            }
        },
        Some(Command::Plan { input, format }) => plan(input, format),
        Some(Command::Catalogue) => {
            for c in api::catalogue() {
                println!(
                    "{:<22} ra {:>9.4}°  dec {:>+8.4}°",
                    c.name, c.ra_deg, c.dec_deg
                );
            }
            ExitCode::SUCCESS
        }
        Some(Command::Solve {
            kind,
            input,
            format,
            pretty,
        }) => solve(kind, input, format, pretty),
        Some(Command::Bench {
            json,
            case,
            seconds,
        }) => bench(json, case, seconds),
        Some(Command::PaperExample { json }) => paper_example(json),
        Some(Command::Presets { name }) => presets(name),
    }
}

fn run_server(args: ServeArgs) -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let config = match serve::config::load(args.config.as_deref(), args.bind, args.static_dir) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("feedtrack: {e}");
            return ExitCode::from(2);
        }
    };
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("feedtrack: cannot start the runtime: {e}");
            return ExitCode::from(1);
        }
    };
    match rt.block_on(serve::run(config)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("feedtrack: {e}");
            ExitCode::from(1)
        }
    }
}

fn print_error(e: &ApiError) {
    let body = serde_json::to_string(&e.body()).unwrap_or_default();
    eprintln!("{body}");
}

fn to_json(v: &impl serde::Serialize, pretty: bool) -> String {
    let r = if pretty {
        serde_json::to_string_pretty(v)
    } else {
        serde_json::to_string(v)
    };
    r.unwrap_or_else(|e| format!("{{\"error\":{{\"code\":\"internal\",\"message\":\"{e}\"}}}}"))
}

/// Solves one request value; returns the answer as JSON.
fn solve_one(kind: Kind, value: Value, prefix: &str) -> Result<Value, ApiError> {
    let to_value = |v: Result<Value, serde_json::Error>| {
        v.map_err(|e| ApiError::MalformedJson(format!("cannot encode the answer: {e}")))
    };
    match kind {
        Kind::Cable => to_value(serde_json::to_value(api::cable(&api::from_value(
            value, prefix,
        )?)?)),
        Kind::Inverse => to_value(serde_json::to_value(api::inverse(&api::from_value(
            value, prefix,
        )?)?)),
        Kind::Forward => to_value(serde_json::to_value(api::forward(&api::from_value(
            value, prefix,
        )?)?)),
        Kind::Trajectory => to_value(serde_json::to_value(api::trajectory(&api::from_value(
            value, prefix,
        )?)?)),
    }
}

fn solve(kind: Kind, input: Option<PathBuf>, format: Format, pretty: bool) -> ExitCode {
    let mut text = Vec::new();
    let read = match &input {
        Some(p) => std::fs::read(p).map(|t| text = t),
        None => std::io::stdin().read_to_end(&mut text).map(|_| ()),
    };
    if let Err(e) = read {
        let what = input.map_or("stdin".to_string(), |p| p.display().to_string());
        print_error(&ApiError::MalformedJson(format!("cannot read {what}: {e}")));
        return ExitCode::from(2);
    }
    let value: Value = match serde_json::from_slice(&text) {
        Ok(v) => v,
        Err(e) => {
            print_error(&ApiError::MalformedJson(e.to_string()));
            return ExitCode::from(2);
        }
    };
    if matches!(kind, Kind::Trajectory) && !value.is_array() && !pretty {
        return stream_trajectory(value, format);
    }
    if format != Format::Json {
        print_error(&ApiError::Shape {
            field: None,
            message:
                "--format ndjson|csv is for one trajectory request (not an array, not --pretty)"
                    .into(),
        });
        return ExitCode::from(2);
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match value {
        Value::Array(items) => {
            let mut failed = false;
            let answers: Vec<Value> = items
                .into_iter()
                .enumerate()
                .map(|(i, v)| match solve_one(kind, v, &format!("[{i}].")) {
                    Ok(a) => a,
                    Err(e) => {
                        failed = true;
                        print_error(&e);
                        serde_json::to_value(e.body()).unwrap_or(Value::Null)
                    }
                })
                .collect();
            let _ = writeln!(out, "{}", to_json(&answers, pretty));
            if failed {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
        v => match solve_one(kind, v, "") {
            Ok(a) => {
                let _ = writeln!(out, "{}", to_json(&a, pretty));
                ExitCode::SUCCESS
            }
            Err(e) => {
                print_error(&e);
                ExitCode::from(1)
            }
        },
    }
}

fn stream_trajectory(value: Value, format: Format) -> ExitCode {
    let req: api::TrajectoryRequest = match api::from_value(value, "") {
        Ok(r) => r,
        Err(e) => {
            print_error(&e);
            return ExitCode::from(1);
        }
    };
    let stream = match api::trajectory_stream(&req) {
        Ok(s) => s,
        Err(e) => {
            print_error(&e);
            return ExitCode::from(1);
        }
    };
    let format = match format {
        Format::Json => api::TrajectoryFormat::Json,
        Format::Ndjson => api::TrajectoryFormat::Ndjson,
        Format::Csv => api::TrajectoryFormat::Csv,
    };
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    // Written as solved, in 64 KiB pieces; stops quietly if the reader goes away (`| head`).
    api::write_trajectory(stream, format, 64 * 1024, &mut |chunk| {
        out.write_all(&chunk).is_ok()
    });
    let _ = out.flush();
    ExitCode::SUCCESS
}

fn bench(json: bool, case: Option<String>, seconds: f64) -> ExitCode {
    let origin = Instant::now();
    let mut clock = move || origin.elapsed().as_secs_f64();
    let names: Vec<String> = match case {
        Some(c) => vec![c],
        None => feedtrack_solver::bench::CASES
            .iter()
            .map(|c| c.0.to_string())
            .collect(),
    };
    if !json {
        println!(
            "{:<24} {:>14} {:>12} {:>10}  description",
            "case", "solves/s", "median", "iter/solve"
        );
    }
    for name in names {
        match feedtrack_solver::bench::run_case(&name, seconds, &mut clock) {
            Ok(r) => {
                if json {
                    println!(
                        "{}",
                        serde_json::json!({
                            "case": r.case,
                            "solves_per_s": r.solves_per_s,
                            "median_ns": r.median_ns,
                            "mean_iterations": r.mean_iterations,
                            "solves": r.solves,
                            "description": r.description,
                        })
                    );
                } else {
                    println!(
                        "{:<24} {:>14.0} {:>9.3} µs {:>10.2}  {}",
                        r.case,
                        r.solves_per_s,
                        r.median_ns / 1000.0,
                        r.mean_iterations,
                        r.description
                    );
                }
            }
            Err(e) => {
                print_error(&ApiError::Solver(e));
                return ExitCode::from(1);
            }
        }
    }
    ExitCode::SUCCESS
}

fn paper_example(json: bool) -> ExitCode {
    match feedtrack_solver::paper::reproduce() {
        Ok(rows) => {
            if json {
                let v: Vec<Value> = rows
                    .iter()
                    .map(|r| {
                        serde_json::json!({
                            "theta_deg": r.theta_deg,
                            "ours": api::SolutionJson::from_solution(&r.ours, 0, None),
                            "table_residuals": residuals_json(&r.table_residuals),
                            "our_residuals": residuals_json(&r.our_residuals),
                        })
                    })
                    .collect();
                println!("{}", to_json(&v, true));
            } else {
                print!("{}", feedtrack_solver::paper::report(&rows));
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            print_error(&ApiError::Solver(e));
            ExitCode::from(1)
        }
    }
}

fn residuals_json(r: &feedtrack_solver::paper::PaperResiduals) -> Value {
    serde_json::json!({
        "eq14_vertical_n": r.vertical_n,
        "eq14_horizontal_paper_sign_n": r.horizontal_paper_sign_n,
        "eq14_horizontal_centripetal_n": r.horizontal_centripetal_n,
        "eq15_rise_error_m": r.rise_m,
        "eq16_length_error_m": r.length_m,
    })
}

fn plan(input: Option<PathBuf>, format: Format) -> ExitCode {
    let text = match &input {
        Some(p) => std::fs::read(p),
        None => {
            let mut t = Vec::new();
            std::io::stdin().read_to_end(&mut t).map(|_| t)
        }
    };
    let text = match text {
        Ok(t) => t,
        Err(e) => {
            print_error(&ApiError::MalformedJson(format!(
                "cannot read the request: {e}"
            )));
            return ExitCode::from(2);
        }
    };
    let answer = api::parse::<api::PlanRequest>(&text).and_then(|r| api::plan(&r));
    match answer {
        Ok(p) => {
            match format {
                Format::Csv => print!("{}", api::plan_csv(&p)),
                Format::Ndjson => {
                    for it in &p.items {
                        println!("{}", to_json(it, false));
                    }
                }
                Format::Json => println!("{}", to_json(&p, false)),
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            print_error(&e);
            ExitCode::from(if matches!(e, ApiError::MalformedJson(_)) {
                2
            } else {
                1
            })
        }
    }
}

fn presets(name: Option<String>) -> ExitCode {
    match name {
        None => {
            for p in api::presets() {
                println!("{:<16} {}", p.name, p.description);
            }
            ExitCode::SUCCESS
        }
        Some(n) => match api::preset(&n) {
            Ok(p) => {
                println!("{}", to_json(&p, true));
                ExitCode::SUCCESS
            }
            Err(e) => {
                print_error(&e);
                ExitCode::from(1)
            }
        },
    }
}
