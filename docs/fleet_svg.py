"""The README's fleet picture: the area and each vehicle's sorties (legs included)
in its colour, from a fleet plan's result JSON.

    fm2cover plan --request examples/paper_fleet.json | python3 docs/fleet_svg.py > docs/fleet_example.svg
"""
import json
import sys

COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]
r = json.load(sys.stdin)
f = r["fleet"]
xs = [p[0] for p in r["area"]]
ys = [p[1] for p in r["area"]]
for v in f["vehicles"]:
    for s in v["sorties"]:
        for p in s["transit"]["out"] + s["path"] + s["transit"]["back"]:
            xs.append(p[0]); ys.append(p[1])
lo_x, hi_x, lo_y, hi_y = min(xs) - 20, max(xs) + 20, min(ys) - 20, max(ys) + 20
scale = 700.0 / (hi_x - lo_x)
w, h = 700, (hi_y - lo_y) * scale + 40
pt = lambda p: f"{(p[0] - lo_x) * scale:.1f},{(hi_y - p[1]) * scale:.1f}"
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0f}" height="{h:.0f}" viewBox="0 0 {w:.0f} {h:.0f}">',
       '<rect width="100%" height="100%" fill="white"/>',
       f'<polygon points="{" ".join(pt(p) for p in r["area"])}" fill="#eee" stroke="#555" stroke-width="1.5"/>']
legend = []
for i, v in enumerate(f["vehicles"]):
    c = COLOURS[i % len(COLOURS)]
    for j, s in enumerate(v["sorties"]):
        line = s["transit"]["out"] + s["path"] + s["transit"]["back"]
        dash = ' stroke-dasharray="6 3"' if j % 2 else ""
        out.append(f'<polyline points="{" ".join(pt(p) for p in line)}" fill="none" stroke="{c}" stroke-width="1.6" opacity="0.85"{dash}/>')
    legend.append(f"vehicle {i + 1}: bands {v['bands'][0]}–{v['bands'][1]}, {len(v['sorties'])} sorties, {v['mission_m']:.0f} m")
home = f["vehicles"][0]["home"]
out.append(f'<circle cx="{pt(home).split(",")[0]}" cy="{pt(home).split(",")[1]}" r="6" fill="black"/>')
for i, text in enumerate(legend):
    c = COLOURS[i % len(COLOURS)]
    out.append(f'<text x="10" y="{h - 40 + 13 * i + 10:.0f}" font-family="sans-serif" font-size="12" fill="{c}">{text}</text>')
out.append("</svg>")
print("\n".join(out))
