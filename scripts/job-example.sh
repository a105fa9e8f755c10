#!/usr/bin/env bash
# Submit the built-in example as a job, poll it until it finishes, then fetch its
# result as JSON (result.json) and as GeoJSON (result.geojson).
# Usage: scripts/job-example.sh [BASE_URL]   (default http://127.0.0.1:8080)
# FM2COVER_TOKEN, if set, is sent as the bearer token.
set -euo pipefail
base="${1:-http://127.0.0.1:8080}"
auth=()
if [[ -n "${FM2COVER_TOKEN:-}" ]]; then auth=(-H "Authorization: Bearer $FM2COVER_TOKEN"); fi

curl -fsS "${auth[@]}" "$base/v1/examples/paper" -o paper.json
echo "== POST /v1/jobs"
curl -sS "${auth[@]}" -i -X POST "$base/v1/jobs" \
  -H 'Content-Type: application/json' --data-binary @paper.json | tr -d '\r' | tee job.txt
location=$(awk 'tolower($1) == "location:" {print $2}' job.txt)
[[ -n "$location" ]] || { echo "no Location header" >&2; exit 1; }

echo; echo "== GET $location (polling)"
for _ in $(seq 1 600); do
  status=$(curl -fsS "${auth[@]}" "$base$location")
  echo "$status"
  case "$status" in
    *'"status":"succeeded"'*) break ;;
    *'"status":"failed"'* | *'"status":"cancelled"'*) exit 1 ;;
  esac
  sleep 0.1
done

echo; echo "== GET $location/result"
curl -fsS "${auth[@]}" "$base$location/result" -o result.json \
  -w 'HTTP %{http_code}, %{content_type}, %{size_download} bytes -> result.json\n'
echo "== GET $location/result?format=geojson"
curl -fsS "${auth[@]}" "$base$location/result?format=geojson" -o result.geojson \
  -w 'HTTP %{http_code}, %{content_type}, %{size_download} bytes -> result.geojson\n'
head -c 300 result.geojson; echo " …"
