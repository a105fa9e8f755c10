"""Independent readers of fm2cover's survey missions (issue 16).

Plans the README's survey with the binary, then reads what it wrote with code that
shares nothing with fm2cover:
- pymavlink's MAVWPLoader loads the WPL, and its items are checked: home first, a
  DO_SET_CAM_TRIGG_DIST (206) with the trigger distance right after the waypoint
  entering each band and a 206 with 0 right after the waypoint leaving it;
- the .plan is parsed as plain JSON: the same commands in the same order, and the
  photo count against the bands' length over the trigger distance, the lengths
  measured here from the waypoints' latitudes and longitudes (haversine);
- the .plan with QGroundControl's Survey item: the keys QGroundControl's loaders
  require (SurveyComplexItem v5, TransectStyleComplexItem v2, CameraCalc v2 with the
  terrain keys that DistanceMode 3 needs), and Items equal to the plain plan's.

Usage: check_missions.py FM2COVER_BINARY WORKDIR
"""
import json
import math
import subprocess
import sys

from pymavlink import mavutil, mavwp

BIN, WORK = sys.argv[1], sys.argv[2]
TRIG = mavutil.mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST
WAYPOINT = mavutil.mavlink.MAV_CMD_NAV_WAYPOINT
assert TRIG == 206 and WAYPOINT == 16


def run(*args):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True).stdout


def metres(a, b):
    """Haversine distance between (lat, lon) pairs on the WGS84 mean sphere."""
    r = 6371008.8
    p1, p2 = math.radians(a[0]), math.radians(b[0])
    dp, dl = p2 - p1, math.radians(b[1] - a[1])
    h = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * r * math.asin(math.sqrt(h))


request = json.loads(run("example", "paper"))
params = request["params"]
params.pop("band_spacing_m", None)
params.pop("flight_level_m", None)
params.update({"camera": "Sony a6000 16mm", "gsd_cm": 2.0, "side_overlap": 0.6,
               "front_overlap": 0.7, "speed_mps": 12})
with open(f"{WORK}/survey.json", "w") as f:
    json.dump(request, f)
req = f"{WORK}/survey.json"
result = json.loads(run("plan", "--request", req))
survey = result["survey"]
trigger = survey["settings"]["trigger_distance_m"]
bands = len(survey["bands"])
run("plan", "--request", req, "--format", "wpl", "--out", f"{WORK}/survey.waypoints")
run("plan", "--request", req, "--format", "qgc", "--out", f"{WORK}/survey.plan")
run("plan", "--request", req, "--format", "qgc", "--survey", "--out", f"{WORK}/survey-item.plan")

# WPL through pymavlink.
loader = mavwp.MAVWPLoader()
count = loader.load(f"{WORK}/survey.waypoints")
items = [loader.wp(k) for k in range(count)]
assert items[0].seq == 0 and items[0].command == WAYPOINT, "home first"
wpl = [(w.command, w.param1, w.x, w.y) for w in items[1:]]


def check_triggers(cmds, what):
    """206 (T) after the entry waypoint, 206 (0) after the exit one, band by band;
    the bands' lengths between them; returns the photo estimate."""
    starts = [k for k, c in enumerate(cmds) if c[0] == TRIG and c[1] > 0]
    stops = [k for k, c in enumerate(cmds) if c[0] == TRIG and c[1] == 0]
    assert len(starts) == bands and len(stops) == bands, (what, len(starts), len(stops))
    estimate = 0.0
    for a, b in zip(starts, stops):
        assert a < b, (what, a, b)
        assert abs(cmds[a][1] - trigger) < 1e-5, (what, cmds[a][1], trigger)
        assert cmds[a - 1][0] == WAYPOINT and cmds[b - 1][0] == WAYPOINT, what
        legs = [c for c in cmds[a - 1:b] if c[0] == WAYPOINT]
        length = sum(metres(p[2:], q[2:]) for p, q in zip(legs, legs[1:]))
        estimate += length / trigger + 1
    for s, e in zip(stops, starts[1:]):
        assert s < e, (what, "a band starts before the last stopped")
    return estimate


estimate = check_triggers(wpl, "WPL")
shots = survey["photo_count"]
assert abs(shots - estimate) <= bands + 0.02 * shots, (shots, estimate)

# The .plan as JSON.
with open(f"{WORK}/survey.plan") as f:
    plan = json.load(f)
plan_items = plan["mission"]["items"]
cmds = [(i["command"], i["params"][0], i["params"][4] or 0, i["params"][5] or 0) for i in plan_items]
assert len(cmds) == len(wpl), (len(cmds), len(wpl))
assert all(a[0] == b[0] and abs(a[1] - b[1]) < 1e-5 for a, b in zip(cmds, wpl)), ".plan and WPL agree"
check_triggers(cmds, ".plan")
for i in plan_items:
    if i["command"] == TRIG:
        assert i["frame"] == 2 and "Altitude" not in i, i

# QGroundControl's Survey item.
with open(f"{WORK}/survey-item.plan") as f:
    item_plan = json.load(f)
(item,) = item_plan["mission"]["items"]
assert item["type"] == "ComplexItem" and item["complexItemType"] == "survey" and item["version"] == 5
for key in ["angle", "entryLocation", "flyAlternateTransects", "polygon", "TransectStyleComplexItem"]:
    assert key in item, key
t = item["TransectStyleComplexItem"]
for key in ["version", "TurnAroundDistance", "CameraTriggerInTurnAround", "HoverAndCapture",
            "Refly90Degrees", "CameraShots", "CameraCalc", "VisualTransectPoints", "Items"]:
    assert key in t, key
c = t["CameraCalc"]
assert c["version"] == 2 and c["DistanceMode"] == 3
for key in ["TerrainAdjustTolerance", "TerrainAdjustMaxClimbRate", "TerrainAdjustMaxDescentRate"]:
    assert key in t, key
# The camera's own figures give back the spacing and trigger distance (QGC CameraCalc).
gsd = c["DistanceToSurface"] * c["SensorWidth"] * 100 / (c["ImageWidth"] * c["FocalLength"])
assert abs(gsd - c["ImageDensity"]) < 1e-9
assert abs(c["ImageWidth"] * gsd / 100 * (1 - c["SideOverlap"] / 100) - c["AdjustedFootprintSide"]) < 1e-6
assert abs(c["ImageHeight"] * gsd / 100 * (1 - c["FrontalOverlap"] / 100) - c["AdjustedFootprintFrontal"]) < 1e-6
assert t["CameraShots"] == shots
assert t["Items"] == plan_items, "the Survey flies fm2cover's own items"
assert len(t["VisualTransectPoints"]) == 2 * bands

print(f"ok: {count - 1} WPL items through pymavlink, {bands} bands triggered in order, "
      f"{shots} photos against {estimate:.1f} from the waypoints' length, Survey item complete")
