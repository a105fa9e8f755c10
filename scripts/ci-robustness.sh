#!/usr/bin/env bash
# Robustness in CI: start the real binary on a free loopback port with modest limits,
# run schemathesis against the committed openapi/openapi.json with every check and
# every phase (the stateful one follows the document's links from POST /v1/jobs to
# the job's GET, result and DELETE), a short soak, then SIGTERM it and require
# exit 0. Stops the service on any exit.
#
# Usage: scripts/ci-robustness.sh [BINARY]
#   BINARY          default: built with `cargo build --profile test --bin fm2cover`
#   ST_EXAMPLES     schemathesis examples per operation (default 200)
#   SOAK_CONCURRENCY operations in parallel (default 8)
#   SOAK_REQUESTS   most soak operations (default 30000; README gives the long run)
#   SOAK_SECONDS    start no soak operation after this (default 60)
set -euo pipefail
cd "$(dirname "$0")/.."
target=${CARGO_TARGET_DIR:-target}
bin=${1:-}
if [[ -z "$bin" ]]; then
  cargo build --profile test --bin fm2cover
  bin="$target/debug/fm2cover"
fi
examples=${ST_EXAMPLES:-200}
soak_concurrency=${SOAK_CONCURRENCY:-8}
soak_requests=${SOAK_REQUESTS:-30000}
soak_seconds=${SOAK_SECONDS:-60}

venv=${FM2COVER_CI_VENV:-${TMPDIR:-/tmp}/fm2cover-ci-venv}
if ! "$venv/bin/st" --version 2>/dev/null | grep -q "$(sed -n 's/^schemathesis==//p' scripts/schemathesis/requirements.txt)"; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check -r scripts/schemathesis/requirements.txt
fi
"$venv/bin/st" --version

port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
base="http://127.0.0.1:$port"
work=$(mktemp -d)
"$bin" serve --addr "127.0.0.1:$port" --workers 2 --queue-size 32 \
  --body-limit 1048576 --max-cells 2000000 --max-columns 100000 --max-fm2-cells 1000000 \
  --max-de-evaluations 20000 --job-time-limit 10s --max-finished-jobs 512 \
  --shutdown-grace 10s >"$work/service.log" 2>&1 &
pid=$!
cleanup() {
  if kill -0 "$pid" 2>/dev/null; then kill -KILL "$pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
for _ in $(seq 100); do
  curl -fsS "$base/healthz" >/dev/null 2>&1 && break
  sleep 0.1
done
curl -fsS "$base/healthz" >/dev/null

echo "== schemathesis: all checks, all phases, $examples examples per operation against $base"
spec="$PWD/openapi/openapi.json"
config="$PWD/scripts/schemathesis/schemathesis.toml"
if ! (cd "$work" && timeout 600 "$venv/bin/st" --config-file "$config" run "$spec" --url "$base" \
  --max-examples "$examples" --seed 6 --workers 2 \
  --checks all --phases examples,coverage,fuzzing,stateful \
  --request-timeout 30 --generation-database none --no-color --warnings off) >"$work/st.txt" 2>&1; then
  cat "$work/st.txt"
  echo "schemathesis failed" >&2
  exit 1
fi
grep -E "Scenarios:|API Links:" "$work/st.txt"
sed -n '/^API Operations:/,$p' "$work/st.txt"

echo "== soak: at most $soak_requests operations and $soak_seconds s, $soak_concurrency at a time"
timeout $((soak_seconds + 180)) python3 scripts/soak.py --url "$base" --pid "$pid" \
  --requests "$soak_requests" --concurrency "$soak_concurrency" --max-seconds "$soak_seconds"

echo "== SIGTERM: the service drains and exits 0"
kill -TERM "$pid"
status=0
timeout 30 tail --pid="$pid" -f /dev/null || status=$?
wait "$pid" || status=$?
if [[ $status -ne 0 ]]; then
  echo "the service exited $status" >&2
  tail -20 "$work/service.log" >&2
  exit 1
fi
if grep -Eq "panicked|ERROR" "$work/service.log"; then
  echo "the service logged errors:" >&2
  grep -E "panicked|ERROR" "$work/service.log" | head -20 >&2
  exit 1
fi
echo "robustness: schemathesis, soak and shutdown passed"
