"""pymavlink reads a mission flown from a home (issue 15, item 3).

Plans examples/paper_home.json, with and without the README's survey camera, as
WPL and as .plan, and checks with pymavlink and plain JSON, sharing nothing with
fm2cover: item 0 is home on the ground at params.home; the first item is a
take-off (22) over home at the transit height; the last a landing (21) at home;
with the camera, every DO_SET_CAM_TRIGG_DIST (206) lies between them and after the
leg out's waypoints; the .plan holds the same commands as the WPL.

Usage: check_home.py FM2COVER_BINARY WORKDIR
"""
import json
import math
import subprocess
import sys

from pymavlink import mavutil, mavwp

BIN, WORK = sys.argv[1], sys.argv[2]
M = mavutil.mavlink
assert (M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST) == (22, 21, 206)


def run(*args):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True).stdout


def lat_lon(origin, x, y):
    """The local (x east, y north) metres as latitude, longitude with the WGS84
    ellipsoid's radii of curvature at the origin: within millimetres a few hundred
    metres from it."""
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = math.radians(origin["lat"])
    w = 1 - e2 * math.sin(phi) ** 2
    meridian, normal = a * (1 - e2) / w ** 1.5, a / math.sqrt(w)
    lat = origin["lat"] + math.degrees(y / meridian)
    lon = origin["lon"] + math.degrees(x / (normal * math.cos(phi)))
    return lat, lon


base = json.load(open("examples/paper_home.json"))
survey = json.loads(json.dumps(base))
p = survey["params"]
for k in ("band_spacing_m", "flight_level_m"):
    p.pop(k, None)
p.update({"camera": "Sony a6000 16mm", "gsd_cm": 2.0, "side_overlap": 0.6, "front_overlap": 0.7})
for name, request in (("home", base), ("home-survey", survey)):
    path = f"{WORK}/{name}.json"
    json.dump(request, open(path, "w"))
    result = json.loads(run("plan", "--request", path))
    run("plan", "--request", path, "--format", "wpl", "--out", f"{WORK}/{name}.waypoints")
    run("plan", "--request", path, "--format", "qgc", "--out", f"{WORK}/{name}.plan")
    home = result["transit"]["home"]
    lat, lon = lat_lon(request["map"]["origin"], home[0], home[1])
    loader = mavwp.MAVWPLoader()
    count = loader.load(f"{WORK}/{name}.waypoints")
    items = [loader.wp(k) for k in range(count)]
    near = lambda w: abs(w.x - lat) < 1e-7 and abs(w.y - lon) < 1e-7
    assert near(items[0]) and abs(items[0].z - home[2]) < 1e-3, ("home", items[0])
    first, last = items[1], items[-1]
    assert first.command == M.MAV_CMD_NAV_TAKEOFF and near(first), first
    assert last.command == M.MAV_CMD_NAV_LAND and near(last), last
    cmds = [w.command for w in items[1:]]
    triggers = [k for k, c in enumerate(cmds) if c == M.MAV_CMD_DO_SET_CAM_TRIGG_DIST]
    out_wps = len(result["transit"]["out_waypoints"]) - 2
    if "survey" in result:
        assert len(triggers) == 2 * len(result["survey"]["bands"]), triggers
        assert min(triggers) > 1 + out_wps and max(triggers) < len(cmds) - 1, triggers
    else:
        assert not triggers
    plan = json.load(open(f"{WORK}/{name}.plan"))
    assert [i["command"] for i in plan["mission"]["items"]] == cmds, f"{name}: .plan and WPL"
    print(f"ok: {name}: {count - 1} items through pymavlink, take-off and landing at home, "
          f"{len(triggers)} camera commands between")
