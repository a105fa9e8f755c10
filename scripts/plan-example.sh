#!/usr/bin/env bash
# Plan the built-in example with one request: fetch the example body, POST it to
# /v1/plan, print the result's headline figures (the whole result goes to plan.json).
# Usage: scripts/plan-example.sh [BASE_URL]   (default http://127.0.0.1:8080)
# FM2COVER_TOKEN, if set, is sent as the bearer token.
set -euo pipefail
base="${1:-http://127.0.0.1:8080}"
auth=()
if [[ -n "${FM2COVER_TOKEN:-}" ]]; then auth=(-H "Authorization: Bearer $FM2COVER_TOKEN"); fi

curl -fsS "${auth[@]}" "$base/v1/examples/paper" -o paper.json
curl -sS "${auth[@]}" -X POST "$base/v1/plan" \
  -H 'Content-Type: application/json' --data-binary @paper.json -o plan.json \
  -w 'HTTP %{http_code} in %{time_total} s\n'
python3 - <<'PY' 2>/dev/null || head -c 400 plan.json
import json
r = json.load(open("plan.json"))
print(json.dumps({k: r[k] for k in ("alpha_deg", "cost_m", "path_length_m", "flight_level", "coverage", "timings_ms")}, indent=1))
PY
