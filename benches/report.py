#!/usr/bin/env python3
"""Medians of the last `cargo bench --bench planner` run and the ratios the issues ask
for, read from criterion's estimates under target/criterion.

Run: cargo bench --bench planner && python3 benches/report.py
"""
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CRIT = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "criterion")
PAPER_TOTAL_MS = 4150.0  # the paper: DE 3.79 s + FM² 0.36 s


def median_ms(*parts):
    # A benchmark named "a/b" outside a group is stored as "a_b".
    path = os.path.join(CRIT, *parts, "new", "estimates.json")
    if not os.path.exists(path):
        path = os.path.join(CRIT, "_".join(parts), "new", "estimates.json")
    with open(path) as f:
        return json.load(f)["median"]["point_estimate"] / 1e6


def fmt(ms):
    return f"{ms * 1000:.2f} µs" if ms < 1 else f"{ms:.2f} ms"


rows = [
    ("Ct(α), 6-vertex polygon", ("ct", "6_vertices")),
    ("Ct(α), 200-vertex polygon", ("ct", "200_vertices")),
    ("DE, paper settings (600 evaluations)", ("de", "paper")),
    ("3D FMM, 118 × 87 × 40 free grid", ("fmm3d", "paper_grid")),
    ("3D FMM, 4× cells", ("fmm3d", "4x")),
    ("3D FMM, 16× cells", ("fmm3d", "16x")),
    ("FM² alone, built-in example", ("fm2", "paper")),
    ("whole plan, built-in example", ("plan", "paper")),
    ("GeoJSON of a result", ("geojson", "paper")),
    ("full FM² (replan group)", ("replan", "full_fm2")),
    ("held plan, built when a job ends", ("replan", "held_plan_build")),
    ("replan mid-mission, held job (plan_id)", ("replan", "mid_mission_held_job")),
    ("replan mid-mission, result only (--plan)", ("replan", "mid_mission_held_plan")),
]
values = {}
print("| benchmark | median |")
print("|---|---|")
for name, parts in rows:
    try:
        values[parts] = median_ms(*parts)
        print(f"| {name} | {fmt(values[parts])} |")
    except FileNotFoundError:
        print(f"| {name} | (not run) |")
if ("plan", "paper") in values:
    print(f"\nwhole plan vs the paper's 4.15 s: {PAPER_TOTAL_MS / values[('plan', 'paper')]:.0f}× faster")
for name, what in [("mid_mission_held_job", "held job"), ("mid_mission_held_plan", "result only")]:
    if ("replan", "full_fm2") in values and ("replan", name) in values:
        r = values[("replan", name)] / values[("replan", "full_fm2")]
        print(f"replan ({what}) / full FM²: {r:.3f} (target ≤ 0.25)")
if ("fmm3d", "4x") in values:
    base = values[("fmm3d", "paper_grid")]
    print(f"FMM scaling: 4× cells → {values[('fmm3d', '4x')] / base:.1f}×, 16× cells → "
          f"{values.get(('fmm3d', '16x'), float('nan')) / base:.1f}×")
sys.exit(0)
