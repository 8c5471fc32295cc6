#!/usr/bin/env bash
# The HTTP contract checked from outside with the ecosystem's own tools:
#   1. openapi-spec-validator on the served document (and the committed copy),
#   2. Schemathesis against a running server, every check, with a fixed seed and a bounded
#      number of examples per operation (hooks: tools/schemathesis_hooks.py explains the one
#      check that is replaced, and why).
#
# usage: tools/openapi_check.sh [path/to/feedtrack] [examples per operation] [seed]
# needs: pip install openapi-spec-validator schemathesis
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/debug/feedtrack}
examples=${2:-50}
seed=${3:-1}
port=$((20000 + RANDOM % 20000))
log=$(mktemp)
RUST_LOG=warn "$bin" serve --bind "127.0.0.1:$port" --static-dir "$(mktemp -d)" --data-dir "$(mktemp -d)" >"$log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true; rm -f "$log"' EXIT
python3 - "$port" <<'PY'
import sys, time, urllib.request
for _ in range(100):
    try:
        urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/api/v1/health", timeout=1)
        break
    except Exception:
        time.sleep(0.2)
else:
    sys.exit("the server did not start")
PY
url="http://127.0.0.1:$port/api/v1/openapi.json"
python3 - "$url" <<'PY'
import json, sys, urllib.request
from openapi_spec_validator import validate
served = json.load(urllib.request.urlopen(sys.argv[1]))
validate(served)
validate(json.load(open("docs/openapi.json")))
print("openapi-spec-validator: the served document and docs/openapi.json are valid")
PY
cd tools
SCHEMATHESIS_HOOKS=schemathesis_hooks PYTHONPATH=. st run "$url" \
  --checks all --exclude-checks positive_data_acceptance \
  --max-examples "$examples" --seed "$seed" --generation-database none --no-color
