#!/usr/bin/env bash
# Fire N requests, C at a time, with curl against a running fm2cover on this machine,
# and print throughput, p50/p95/p99 latency and the count of non-2xx answers.
# One curl process runs every request (--parallel, up to C connections kept open),
# so the load generator takes little of the CPU it shares with the service.
#
# Usage: scripts/load.sh [-n N] [-c C] [-u BASE_URL] [-p PATH] [-t SECONDS]
#   -n  requests (default 200, at most 10000)
#   -c  requests in parallel (default 4, at most 64)
#   -u  the service (default http://127.0.0.1:8080; loopback addresses only)
#   -p  POST target (default /v1/plan; /v1/zigzag and /v1/jobs work too)
#   -t  stop after this many seconds in all (default 300); each request gets at most 60 s
# The body is the built-in example, fetched from /v1/examples/paper.
# FM2COVER_TOKEN, if set, is sent as the bearer token.
set -euo pipefail
n=200 c=4 base=http://127.0.0.1:8080 path=/v1/plan budget=300
while getopts "n:c:u:p:t:h" opt; do
  case "$opt" in
    n) n=$OPTARG ;; c) c=$OPTARG ;; u) base=$OPTARG ;; p) path=$OPTARG ;; t) budget=$OPTARG ;;
    *) sed -n '2,12p' "$0"; exit 2 ;;
  esac
done
[[ "$n" =~ ^[0-9]+$ && "$n" -ge 1 && "$n" -le 10000 ]] || { echo "-n must be 1..10000" >&2; exit 2; }
[[ "$c" =~ ^[0-9]+$ && "$c" -ge 1 && "$c" -le 64 ]] || { echo "-c must be 1..64" >&2; exit 2; }
[[ "$budget" =~ ^[0-9]+$ && "$budget" -ge 1 ]] || { echo "-t must be a whole number of seconds" >&2; exit 2; }
case "$base" in
  http://127.0.0.1:* | http://127.0.0.1 | http://localhost:* | http://localhost | "http://[::1]:"*) ;;
  *) echo "refusing $base: this load script only targets a server on this machine" >&2; exit 2 ;;
esac

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
auth=()
if [[ -n "${FM2COVER_TOKEN:-}" ]]; then auth=(-H "Authorization: Bearer $FM2COVER_TOKEN"); fi
curl -fsS "${auth[@]}" "$base/v1/examples/paper" -o "$work/body.json"

# One transfer per request in a curl config file; curl runs C of them at a time.
{
  for ((k = 1; k <= n; k++)); do
    ((k > 1)) && echo next
    printf 'url = "%s"\nrequest = "POST"\nheader = "Content-Type: application/json"\n' "$base$path"
    if [[ -n "${FM2COVER_TOKEN:-}" ]]; then
      printf 'header = "Authorization: Bearer %s"\n' "$FM2COVER_TOKEN"
    fi
    printf 'data-binary = "@%s"\noutput = "/dev/null"\nmax-time = 60\n' "$work/body.json"
    printf 'write-out = "%%{http_code} %%{time_total}\\n"\n'
  done
} >"$work/requests.cfg"

start=$(date +%s.%N)
# One line per request: status and total time in seconds.
timeout "$budget" curl -s --no-progress-meter --parallel --parallel-max "$c" --parallel-immediate \
  -K "$work/requests.cfg" >"$work/out.txt" || true
end=$(date +%s.%N)

done_n=$(wc -l <"$work/out.txt")
sort -k2,2g "$work/out.txt" | awk -v n="$n" -v done_n="$done_n" -v c="$c" \
  -v start="$start" -v end="$end" -v target="$base$path" '
  { t[NR] = $2; if ($1 !~ /^2/) bad++ }
  function pct(p,   k) { k = int(p * NR + 0.999999); if (k < 1) k = 1; if (k > NR) k = NR; return t[k] * 1000 }
  END {
    wall = end - start
    if (NR == 0) { print "no answers"; exit 1 }
    printf "%s: %d of %d requests, concurrency %d, in %.2f s\n", target, done_n, n, c, wall
    printf "throughput %.1f req/s\n", NR / wall
    printf "latency ms: p50 %.1f  p95 %.1f  p99 %.1f  (max %.1f)\n", pct(0.50), pct(0.95), pct(0.99), t[NR] * 1000
    printf "non-2xx: %d\n", bad + 0
  }'
