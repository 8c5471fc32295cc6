//! Every request in `examples/requests/` (the README's examples) is answered the same by the
//! server and the command line, with success.

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::Server;
use serde_json::Value;

fn examples() -> Vec<(String, PathBuf)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/requests");
    let mut files: Vec<(String, PathBuf)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| {
            let stem = p.file_stem().unwrap().to_string_lossy().to_string();
            let kind = stem.split('-').next().unwrap().to_string();
            (kind, p)
        })
        .collect();
    files.sort();
    files
}

fn cli(kind: &str, file: &PathBuf) -> (i32, Value) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_feedtrack"));
    if kind == "plan" {
        cmd.arg("plan");
    } else {
        cmd.args(["solve", kind]);
    }
    let out = cmd.arg("--input").arg(file).output().unwrap();
    let v = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{}: {e}: {}",
            file.display(),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap_or(-1), v)
}

#[tokio::test]
async fn every_example_request_succeeds_alike_on_the_server_and_the_command_line() {
    let s = Server::start(&[], &[]);
    let files = examples();
    let kinds: Vec<&str> = files.iter().map(|(k, _)| k.as_str()).collect();
    for k in [
        "cable",
        "inverse",
        "forward",
        "trajectory",
        "plan",
        "modes",
        "simulate",
    ] {
        assert!(kinds.contains(&k), "no example for {k}");
    }
    for (kind, file) in &files {
        let body = std::fs::read(file).unwrap();
        let r = reqwest::Client::new()
            .post(s.url(&format!("/api/v1/{kind}")))
            .header("content-type", "application/json")
            .body(body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "{}", file.display());
        let served: Value = r.json().await.unwrap();
        let (code, printed) = cli(kind, file);
        assert_eq!(code, 0, "{}", file.display());
        assert_eq!(served, printed, "{}", file.display());
    }
}
