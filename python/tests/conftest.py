"""Shared fixtures: the repository's root, the README's example requests and the
`feedtrack` command line (FEEDTRACK_BIN, else target/debug/feedtrack, built if missing)."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "requests"


def example(name):
    return json.loads((EXAMPLES / name).read_text())


@pytest.fixture(scope="session")
def cli():
    """`cli(args, stdin_obj)` → the command's JSON answer (asserting exit status 0), or
    `cli(args, obj, ok=False)` → (status, stderr JSON)."""
    exe = os.environ.get("FEEDTRACK_BIN") or str(ROOT / "target" / "debug" / "feedtrack")
    if not os.path.exists(exe):
        subprocess.run(
            ["cargo", "build", "--locked", "-p", "feedtrack", "--bin", "feedtrack"],
            cwd=ROOT, check=True,
        )

    def run(args, req, ok=True):
        p = subprocess.run([exe, *args], input=json.dumps(req), capture_output=True, text=True)
        if ok:
            assert p.returncode == 0, p.stderr
            return json.loads(p.stdout)
        return p.returncode, json.loads(p.stderr)

    return run
