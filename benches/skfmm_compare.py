#!/usr/bin/env python3
"""Our FMM side by side with scikit-fmm, in one run on the same grids.

1. travel_time: scikit-fmm's order-1 solver against ours (second order, the
   default; first order also timed) on (a) a free 118 x 87 x 40 grid with a point
   source at the centre and (b) the built-in example's FM² speeds over the whole
   paper grid (terrain blocked, Algorithm 1's flight level), source at the goal.
   The same scheme must give the same field: our first-order solver against
   scikit-fmm's order 1, beyond 10 cells from the source, differs by at most
   MAX_REL (free grid) / P99_REL at the 99th percentile (FM² grid, where the two
   treat the cells next to blocked ones differently) and on average by at most
   MEAN_REL. Our default second-order field is compared too and reported (it is
   closer to the Euclidean distance than either first-order one). Both start the
   same way: scikit-fmm from a zero contour that is a sphere of radius R0 about the
   source (phi = |x - s| - R0), offset by R0 / F(source); ours from exact times on
   a ball of 2 cells.
2. distance: scikit-fmm's distance() on the corridor W0 of the example against our
   velocity-map pass (a first-order 2D FMM from every cell outside W0).

Prints medians over REPEATS runs and the ratios, and for the free grid also ROUNDS
interleaved rounds (scikit-fmm, then ours, in each) with the median of the rounds'
ratios: the figure to quote on a shared machine, whose slow spells otherwise fall on
one side. It also gives the ratio of the two sides' fastest rounds, an estimate of
the ratio on a quiet machine. Needs numpy and scikit-fmm (pip).
Run: python3 benches/skfmm_compare.py [REPEATS [ROUNDS]]
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import skfmm

REPEATS = int(sys.argv[1]) if len(sys.argv) > 1 else 7
ROUNDS = int(sys.argv[2]) if len(sys.argv) > 2 else 15
MAX_REL = 0.01
P99_REL = 0.05
MEAN_REL = 0.01
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TARGET = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
BIN = os.path.join(TARGET, "release", "examples", "fmm_grid")


def ours(*args):
    out = subprocess.run([BIN, *map(str, args)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def median_ms(f):
    runs = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        f()
        runs.append((time.perf_counter() - t) * 1e3)
    return statistics.median(runs)


def compare_travel_time(name, meta, d):
    nx, ny, nz = meta["shape"]
    h = meta["h"]
    speed = np.fromfile(os.path.join(d, "speed.bin"), dtype="<f8").reshape(nz, ny, nx)
    t_ours = np.fromfile(os.path.join(d, "times_second.bin"), dtype="<f8").reshape(nz, ny, nx)
    t_first = np.fromfile(os.path.join(d, "times_first.bin"), dtype="<f8").reshape(nz, ny, nx)
    sx, sy, sz = meta["source_m"]
    z, y, x = np.meshgrid((np.arange(nz) + 0.5) * h, (np.arange(ny) + 0.5) * h, (np.arange(nx) + 0.5) * h, indexing="ij")
    dist = np.sqrt((x - sx) ** 2 + (y - sy) ** 2 + (z - sz) ** 2)
    r0 = 1.5 * h
    blocked = speed <= 0
    phi = np.ma.MaskedArray(dist - r0, mask=blocked)
    f = np.where(blocked, 1.0, speed)
    f_source = speed[int(sz // h), int(sy // h), int(sx // h)]
    result = {}

    def run():
        result["t"] = skfmm.travel_time(phi, f, dx=h, order=1)

    sk_ms = median_ms(run)
    t_sk = np.ma.filled(result["t"], np.inf) + r0 / f_source
    both = np.isfinite(t_ours) & np.isfinite(t_sk) & ~blocked & (dist > 10 * h)
    rel = np.abs(t_first[both] - t_sk[both]) / t_sk[both]
    rel2 = np.abs(t_ours[both] - t_sk[both]) / t_sk[both]
    row = {
        "grid": name,
        "cells": int(nx * ny * nz),
        "compared_cells": int(both.sum()),
        "max_rel_diff": float(rel.max()),
        "mean_rel_diff": float(rel.mean()),
        "p99_rel_diff": float(np.percentile(rel, 99)),
        "second_order_max_rel_diff": float(rel2.max()),
        "second_order_mean_rel_diff": float(rel2.mean()),
        "skfmm_order1_ms": round(sk_ms, 2),
        "ours_second_ms": meta["second_ms"],
        "ours_second_fresh_ms": meta["second_fresh_ms"],
        "ours_first_ms": meta["first_ms"],
        "ours_first_fresh_ms": meta["first_fresh_ms"],
        "ratio_skfmm_over_ours": round(sk_ms / meta["second_fresh_ms"], 2),
        "ratio_skfmm_over_ours_first": round(sk_ms / meta["first_fresh_ms"], 2),
    }
    if name == "free":
        row["ours_max_rel_vs_euclid"] = float((np.abs(t_ours[both] - dist[both]) / dist[both]).max())
        row["skfmm_max_rel_vs_euclid"] = float((np.abs(t_sk[both] - dist[both]) / dist[both]).max())
    if name == "free":
        ok = row["max_rel_diff"] <= MAX_REL and row["mean_rel_diff"] <= MEAN_REL
    else:
        ok = row["p99_rel_diff"] <= P99_REL and row["mean_rel_diff"] <= MEAN_REL
    row["agree"] = bool(ok)
    return row, ok


def interleaved(meta, rounds):
    """The free grid timed round by round: scikit-fmm once, then ours (second and first
    order, each a fresh solver in one process kept running) once, so that a slow spell of this shared
    machine weighs on both sides of a round alike. Gives the medians and the median of
    the rounds' ratios."""
    nx, ny, nz = meta["shape"]
    h = meta["h"]
    sx, sy, sz = meta["source_m"]
    z, y, x = np.meshgrid((np.arange(nz) + 0.5) * h, (np.arange(ny) + 0.5) * h, (np.arange(nx) + 0.5) * h, indexing="ij")
    phi = np.sqrt((x - sx) ** 2 + (y - sy) ** 2 + (z - sz) ** 2) - 1.5 * h
    f = np.ones_like(phi)
    sk, second, first = [], [], []
    proc = subprocess.Popen([BIN, "rounds", str(nx), str(ny), str(nz)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def solve(order):
        proc.stdin.write(order + "\n")
        proc.stdin.flush()
        return float(proc.stdout.readline())

    for _ in range(rounds):
        t = time.perf_counter()
        skfmm.travel_time(phi, f, dx=h, order=1)
        sk.append((time.perf_counter() - t) * 1e3)
        second.append(solve("second"))
        first.append(solve("first"))
    proc.stdin.close()
    proc.wait()
    med = statistics.median
    return {
        "grid": "free, interleaved rounds",
        "rounds": rounds,
        "skfmm_order1_ms": round(med(sk), 2),
        "ours_second_ms": round(med(second), 2),
        "ours_first_ms": round(med(first), 2),
        "ratio_second": round(med([a / b for a, b in zip(sk, second)]), 2),
        "ratio_first": round(med([a / b for a, b in zip(sk, first)]), 2),
        "ratio_second_range": [round(min(a / b for a, b in zip(sk, second)), 2), round(max(a / b for a, b in zip(sk, second)), 2)],
        # The fastest round of each side: the least disturbed by other tenants, an
        # estimate of the ratio on a quiet machine (not the figure the target is held to).
        "fastest_ms": {"skfmm_order1": round(min(sk), 2), "ours_second": round(min(second), 2), "ours_first": round(min(first), 2)},
        "ratio_of_fastest": {"second": round(min(sk) / min(second), 2), "first": round(min(sk) / min(first), 2)},
    }


def compare_distance(meta, d):
    nx, ny = meta["shape"]
    h = meta["h"]
    mask = np.fromfile(os.path.join(d, "mask.bin"), dtype=np.uint8).reshape(ny, nx).astype(bool)
    w2 = np.fromfile(os.path.join(d, "w2.bin"), dtype="<f8").reshape(ny, nx)
    phi = np.where(mask, 1.0, -1.0)
    result = {}

    def run():
        result["d"] = skfmm.distance(phi, dx=h, order=1)

    sk_ms = median_ms(run)
    # scikit-fmm measures to the contour half a cell outside W0; ours to the centres of
    # the cells outside. Both normalised to their maximum, as the velocity map is.
    sk = np.where(mask, result["d"] + 0.5 * h, 0.0)
    sk = sk / sk.max()
    diff = np.abs(sk[mask] - w2[mask])
    return {
        "grid": "corridor W0 (2D)",
        "cells": int(nx * ny),
        "skfmm_distance_ms": round(sk_ms, 3),
        "ours_velocity_ms": meta["velocity_ms"],
        "ratio_skfmm_over_ours": round(sk_ms / max(meta["velocity_ms"], 1e-9), 2),
        "max_abs_diff_normalised": float(diff.max()),
        "mean_abs_diff_normalised": float(diff.mean()),
    }


def main():
    subprocess.run(["cargo", "build", "--release", "--quiet", "--example", "fmm_grid"], check=True, cwd=ROOT)
    rows, all_ok = [], True
    with tempfile.TemporaryDirectory() as d:
        meta = ours("free", 118, 87, 40, d, REPEATS)
        row, ok = compare_travel_time("free", meta, d)
        rows.append(row)
        all_ok &= ok
        rows.append(interleaved(meta, ROUNDS))
    with tempfile.TemporaryDirectory() as d:
        meta = ours("fm2", d, REPEATS)
        row, ok = compare_travel_time("fm2 example", meta, d)
        rows.append(row)
        all_ok &= ok
    with tempfile.TemporaryDirectory() as d:
        rows.append(compare_distance(ours("distance", d, REPEATS), d))
    for r in rows:
        print(json.dumps(r))
    print(f"tolerance (first order vs scikit-fmm order 1, beyond 10 cells): free grid max <= {MAX_REL}, "
          f"FM² grid 99th percentile <= {P99_REL}, mean <= {MEAN_REL}")
    if not all_ok:
        print("FAIL: the arrival-time fields disagree beyond the tolerance")
        sys.exit(1)


if __name__ == "__main__":
    main()
