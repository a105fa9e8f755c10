#!/usr/bin/env bash
# The planner benches of two commits, side by side: each commit's bench binary is
# built in a worktree (one shared target dir, so dependencies build once), then the
# two run in interleaved rounds (A B, B A, A B, ...) so that the machine's drift
# hits both alike. Prints each bench's medians per round and the ratios B/A of the
# median and of the fastest round.
#
#   benches/ab_planner.sh OLD_COMMIT NEW_COMMIT [ROUNDS] [FILTER]
#
# FILTER is criterion's regex (default: every bench but fmm3d/16x, which takes
# minutes a round). On a shared machine, pause other builds meanwhile.
set -euo pipefail
old=$1 new=$2 rounds=${3:-3}
filter=${4:-'^(ct|de|fm2|plan|geojson|replan|fmm3d/paper_grid|fmm3d/4x)'}
repo=$(git rev-parse --show-toplevel)
work=$(mktemp -d "${TMPDIR:-/tmp}/ab_planner.XXXXXX")
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}"
for side in A B; do
  commit=$old; [ $side = B ] && commit=$new
  git -C "$repo" worktree add -f --detach "$work/$side" "$commit" >/dev/null
  exe=$(cd "$work/$side" && cargo bench --bench planner --no-run --message-format=json 2>/dev/null \
    | python3 -c 'import sys,json
for l in sys.stdin:
    m=json.loads(l)
    if m.get("executable") and m["target"]["name"]=="planner": print(m["executable"])' | tail -1)
  cp "$exe" "$work/planner-$side"
done
for r in $(seq 1 "$rounds"); do
  order="A B"; [ $((r % 2)) = 0 ] && order="B A"
  for side in $order; do
    (cd "$work/$side" && CRITERION_HOME="$work/crit-$side-$r" "$work/planner-$side" --bench \
      --warm-up-time 1 --measurement-time 3 --noplot "$filter" >"$work/run-$side-$r.log" 2>&1)
  done
done
python3 - "$work" "$old" "$new" <<'PY'
import glob, json, os, statistics, sys
work, old, new = sys.argv[1:]
med = {}
for d in glob.glob(f"{work}/crit-*"):
    side = os.path.basename(d).split("-")[1]
    for f in glob.glob(f"{d}/**/new/estimates.json", recursive=True):
        name = os.path.relpath(os.path.dirname(os.path.dirname(f)), d)
        med.setdefault(name, {}).setdefault(side, []).append(json.load(open(f))["median"]["point_estimate"])
fmt = lambda ns: f"{ns / 1e6:.3f} ms" if ns >= 1e5 else f"{ns / 1e3:.2f} µs"
print(f"| bench | A = {old[:7]} | B = {new[:7]} | B/A medians | B/A fastest |")
print("|---|---|---|---|---|")
for n in sorted(med):
    a, b = med[n].get("A", []), med[n].get("B", [])
    if a and b:
        print(f"| {n} | {', '.join(map(fmt, a))} | {', '.join(map(fmt, b))} "
              f"| {statistics.median(b) / statistics.median(a):.3f} | {min(b) / min(a):.3f} |")
PY
for side in A B; do git -C "$repo" worktree remove --force "$work/$side"; done
