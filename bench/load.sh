#!/usr/bin/env bash
# Load figures of `feedtrack serve` on this machine (README "Speed and load"):
#   1. POST /api/v1/inverse (fast-like) with wrk,
#   2. a 100 000-sample fast-like trajectory streamed as NDJSON with curl,
#   3. 500 live subscribers at 30 Hz (+ one that never reads) with the fanout example.
# Needs wrk (apt-get install -y wrk) and curl. Usage: bench/load.sh [port]
set -euo pipefail
cd "$(dirname "$0")/.."
port=${1:-8090}
cargo build --release -q -p feedtrack --bin feedtrack --example fanout
# Every client here comes from 127.0.0.1: the per-address connection cap (256) is raised.
cfg=$(mktemp); printf 'max_connections_per_ip = 1024\n' > "$cfg"
RUST_LOG=warn ./target/release/feedtrack serve --bind "127.0.0.1:$port" --data-dir :memory: --config "$cfg" > /dev/null 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true; rm -f "$cfg"' EXIT
sleep 1
ulimit -n 8192 || true

echo "== POST /api/v1/inverse, fast-like (wrk, 2 threads)"
for c in 16 32 64; do
  printf 'connections %-3s ' "$c"
  wrk -t2 -c"$c" -d10s -s bench/inverse.lua "http://127.0.0.1:$port/api/v1/inverse" | tail -1
done

echo "== 100 000-sample trajectory as NDJSON (fast-like, focal arc)"
req='{"preset":"fast-like","trajectory":{"type":"focal_arc","azimuth_deg":150,"zenith_start_deg":5,"zenith_end_deg":35,"duration_s":99999,"step_s":1}}'
for i in 1 2 3; do
  curl -s -o /dev/null -w '%{time_total} s, %{size_download} bytes\n' -X POST \
    -H 'Accept: application/x-ndjson' --data "$req" "http://127.0.0.1:$port/api/v1/trajectory"
done

echo "== live stream: 500 subscribers at 30 Hz for 20 s, plus one client that never reads"
./target/release/examples/fanout "ws://127.0.0.1:$port/api/v1/live" 500 20 "$pid" --silent
