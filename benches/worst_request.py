#!/usr/bin/env python3
"""The heaviest request found that the default limits accept (issue 14): a star of
10,000 vertices (--max-vertices) on a synthetic 2048 x 2048 x 3 map (2^22 columns,
--max-columns), 41 m bands, the paper's DE. Writes it to the path given.

    python3 benches/worst_request.py star.json
    /usr/bin/time -v target/debug/fm2cover plan --request star.json > /dev/null
"""
import json
import math
import sys

n, cx, cy, outer, inner = 10_000, 10_240.0, 10_240.0, 9_800.0, 4_000.0
ring = []
for i in range(n):
    t = 2 * math.pi * i / n
    r = outer if i % 2 == 0 else inner
    ring.append([round(cx + r * math.cos(t), 3), round(cy + r * math.sin(t), 3)])
request = {
    "map": {"synthetic": {"seed": 7, "width": 2048, "height": 2048, "layers": 3, "cell_size_m": 10.0}},
    "area": {"polygon": ring},
    "params": {"band_spacing_m": 41, "flight_level_m": 5, "de": {"population": 20, "generations": 30}},
}
with open(sys.argv[1], "w") as f:
    json.dump(request, f)
