#!/usr/bin/env python3
"""Two or more builds of examples/fmm_grid timed side by side, round by round.

Each round runs every binary once (`fmm_grid time ORDER NX NY NZ REPEATS`, which
prints the fastest of REPEATS solves with a reused solver), in the order given, so
that a slow spell of this shared VM falls on all of them alike. Prints each
binary's median and fastest round, and for every binary after the first the median
of the per-round ratios first / it (above 1: faster than the first).

This is how solver variants were compared (docs/DECISIONS.md, "FMM speed"): build
each variant into its own target dir, copy its binary out, and run e.g.

    python3 benches/ab_fmm.py 21 second /tmp/fmm_grid_main /tmp/fmm_grid_variant

Options: ROUNDS ORDER BIN [BIN ...]; the grid is the free 118 x 87 x 40 one of
benches/skfmm_compare.py unless FMM_GRID="NX NY NZ" is set.
"""
import json
import os
import statistics
import subprocess
import sys


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    rounds, order, bins = int(sys.argv[1]), sys.argv[2], sys.argv[3:]
    grid = os.environ.get("FMM_GRID", "118 87 40").split()
    times = {b: [] for b in bins}
    for _ in range(rounds):
        for b in bins:
            out = subprocess.run([b, "time", order, *grid, "3"], check=True, capture_output=True, text=True)
            times[b].append(json.loads(out.stdout)["min_ms"])
    first = times[bins[0]]
    for b in bins:
        row = {
            "binary": b,
            "median_ms": round(statistics.median(times[b]), 2),
            "fastest_ms": round(min(times[b]), 2),
        }
        if b != bins[0]:
            row["speedup_vs_first"] = round(statistics.median([a / x for a, x in zip(first, times[b])]), 3)
        print(json.dumps(row))


if __name__ == "__main__":
    main()
