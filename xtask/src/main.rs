//! `cargo xtask` — the project's build helper (the cargo-xtask convention).
//!
//! * `cargo xtask dist` builds `web/` for `wasm32-unknown-unknown` in release, binds it with
//!   `wasm-bindgen-cli-support` (the same version as the `wasm-bindgen` crate, so the two always
//!   agree) and writes `static/pkg/`, completing the static site in `static/`. It adds the wasm32
//!   target with rustup when it is missing. Nothing is downloaded but crates.
//! * `cargo xtask run [ARGS]` runs `dist`, then `feedtrack serve [ARGS]` (release).
//! * `cargo xtask test [ARGS]` runs `dist`, then `cargo test --workspace [ARGS]` (the browser
//!   tests need the built site), then `tools/openapi_check.sh` (openapi-spec-validator and
//!   Schemathesis against the built server), then the Python package's tests ([`python_tests`]).

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn run(cmd: &mut Command) -> Result<(), String> {
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{cmd:?} failed ({status})"))
    }
}

fn ensure_wasm_target() -> Result<(), String> {
    let out = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output();
    match out {
        Ok(o) if String::from_utf8_lossy(&o.stdout).contains("wasm32-unknown-unknown") => Ok(()),
        Ok(_) => {
            eprintln!("xtask: adding the wasm32-unknown-unknown target");
            run(Command::new("rustup").args(["target", "add", "wasm32-unknown-unknown"]))
        }
        // No rustup: hope the target is there (the build will say if not).
        Err(_) => Ok(()),
    }
}

fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"))
}

fn dist() -> Result<(), String> {
    let root = root();
    ensure_wasm_target()?;
    eprintln!("xtask: building the viewer (wasm32, release)");
    run(cargo().current_dir(&root).args([
        "build",
        "--release",
        "--package",
        "feedtrack-web",
        "--target",
        "wasm32-unknown-unknown",
    ]))?;
    let wasm = target_dir(&root).join("wasm32-unknown-unknown/release/feedtrack_web.wasm");
    let out = root.join("static/pkg");
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    eprintln!("xtask: wasm-bindgen → {}", out.display());
    let mut b = wasm_bindgen_cli_support::Bindgen::new();
    b.input_path(&wasm)
        .web(true)
        .map_err(|e| format!("bindgen: {e}"))?
        // The library's default is `true`, the CLI's `false`: without this the generated
        // `init()` has no default URL for the .wasm.
        .omit_default_module_path(false)
        .typescript(false)
        .generate(&out)
        .map_err(|e| format!("bindgen: {e}"))?;
    let wasm_out = out.join("feedtrack_web_bg.wasm");
    let bytes =
        std::fs::read(&wasm_out).map_err(|e| format!("cannot read {}: {e}", wasm_out.display()))?;
    let stripped = strip_names(&bytes)?;
    std::fs::write(&wasm_out, &stripped)
        .map_err(|e| format!("cannot write {}: {e}", wasm_out.display()))?;
    let size = stripped.len();
    eprintln!(
        "xtask: static site ready in {} (wasm {:.2} MB)",
        root.join("static").display(),
        size as f64 / 1e6
    );
    Ok(())
}

/// Drops the `name` custom section (debug names: about 15 % of the module, unused by the page).
fn strip_names(wasm: &[u8]) -> Result<Vec<u8>, String> {
    fn leb(data: &[u8], mut i: usize) -> Option<(usize, usize)> {
        let (mut v, mut shift) = (0usize, 0);
        loop {
            let b = *data.get(i)?;
            i += 1;
            v |= ((b & 0x7f) as usize) << shift;
            shift += 7;
            if b < 0x80 {
                return Some((v, i));
            }
        }
    }
    if wasm.len() < 8 || &wasm[..4] != b"\0asm" {
        return Err("not a wasm module".into());
    }
    let mut out = wasm[..8].to_vec();
    let mut i = 8;
    while i < wasm.len() {
        let start = i;
        let id = wasm[i];
        let (size, body) = leb(wasm, i + 1).ok_or("truncated wasm section")?;
        let end = body + size;
        if end > wasm.len() {
            return Err("truncated wasm section".into());
        }
        let is_name = id == 0
            && leb(wasm, body).is_some_and(|(n, j)| wasm.get(j..j + n) == Some(b"name".as_slice()));
        if !is_name {
            out.extend_from_slice(&wasm[start..end]);
        }
        i = end;
    }
    Ok(out)
}

/// The OpenAPI document validated and the running server checked against it by Schemathesis
/// (`tools/openapi_check.sh`); skipped with a note when the Python tools are missing, except
/// in CI (`CI=true`), where that is an error.
fn contract_check(root: &Path) -> Result<(), String> {
    let have = Command::new("st")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        let msg = "the contract check needs `pip install openapi-spec-validator schemathesis`";
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            return Err(msg.into());
        }
        eprintln!("xtask: skipped: {msg}");
        return Ok(());
    }
    let bin = target_dir(root).join("debug/feedtrack");
    eprintln!(
        "xtask: OpenAPI validation and Schemathesis against {}",
        bin.display()
    );
    run(Command::new("bash")
        .current_dir(root)
        .arg("tools/openapi_check.sh")
        .arg(&bin)
        .args(["50", "1"]))
}

/// The Python package (`python/`): built by maturin and installed into a virtual environment
/// under the target directory (`python-venv`, with the system's site packages: numpy, pytest,
/// matplotlib, moorpy and maturin as `.ci/run` installs them; no build isolation, so nothing
/// is downloaded), then its pytest suite against the command line built by `cargo test`, and
/// the example script headless. Skipped with a note when Python or maturin is missing, except
/// in CI (`CI=true`), where that is an error.
fn python_tests(root: &Path) -> Result<(), String> {
    let have = |module: &str| {
        Command::new("python3")
            .args(["-c", &format!("import {module}")])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let missing: Vec<&str> = ["maturin", "numpy", "pytest", "matplotlib"]
        .into_iter()
        .filter(|m| !have(m))
        .collect();
    if !missing.is_empty() {
        let msg = format!(
            "the Python package's tests need `pip install {}` (see .ci/run for the versions)",
            missing.join(" ")
        );
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            return Err(msg);
        }
        eprintln!("xtask: skipped: {msg}");
        return Ok(());
    }
    let target = target_dir(root);
    let venv = target.join("python-venv");
    let python = venv.join("bin/python");
    if !python.exists() {
        run(Command::new("python3")
            .args(["-m", "venv", "--system-site-packages"])
            .arg(&venv))?;
    }
    eprintln!(
        "xtask: pip install ./python (maturin, release) into {}",
        venv.display()
    );
    run(Command::new(&python)
        .current_dir(root)
        // The lock file holds, as for every other build of the workspace.
        .env("MATURIN_PEP517_ARGS", "--locked")
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-build-isolation",
            "--force-reinstall",
            "--no-deps",
            "./python",
        ]))?;
    eprintln!("xtask: pytest python/tests");
    run(Command::new(&python)
        .current_dir(root)
        .env("FEEDTRACK_BIN", target.join("debug/feedtrack"))
        .args(["-m", "pytest", "-q", "python/tests"]))?;
    eprintln!("xtask: the example script, headless");
    run(Command::new(&python)
        .current_dir(root)
        .env("MPLBACKEND", "Agg")
        .arg("python/examples/workspace_map.py")
        .arg(target.join("workspace_map.png")))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = root();
    let result = match args.first().map(String::as_str) {
        Some("dist") => dist(),
        Some("run") => dist().and_then(|_| {
            run(cargo()
                .current_dir(&root)
                .args(["run", "--release", "--bin", "feedtrack", "--", "serve"])
                .args(&args[1..]))
        }),
        Some("test") => dist()
            .and_then(|_| {
                run(cargo()
                    .current_dir(&root)
                    .args(["test", "--workspace"])
                    .args(&args[1..]))
            })
            .and_then(|_| contract_check(&root))
            .and_then(|_| python_tests(&root)),
        _ => {
            eprintln!(
                "usage: cargo xtask <command>\n\n  dist   build the viewer into static/ (wasm + bindgen)\n  run    dist, then `feedtrack serve` (release) with the remaining arguments\n  test   dist, then `cargo test --workspace` with the remaining arguments, then the\n         OpenAPI/Schemathesis contract check (tools/openapi_check.sh), then the Python\n         package's pytest suite (python/tests)"
            );
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
