"""MAVSDK's QGroundControl importer reads fm2cover's .plan files.

Plans three missions with the binary as .plan: the README's survey (camera Sony
a6000 16mm, 2 cm GSD, 60 % side, 70 % front overlap, 12 m/s), the same survey flown
from a home ([100, 100], transit 15 m above ground), and examples/paper_home.json
without a camera. Each is imported with MAVSDK's mission_raw plugin
(import_qgroundcontrol_mission, the C++ MAVSDK behind the `mavsdk` 4.x wheel,
which shares nothing with fm2cover), and what MAVSDK read is checked against the
.plan parsed as plain JSON: as many mission items as mission.items; their commands
in order (16 waypoints, 206 with param1 = the trigger distance fm2cover reports
after each band's entry waypoint and 0 after its exit; with a home 22 first and 21
last, at plannedHomePosition); frame, param1..4 as written (null read as NaN); x, y
(int, 1e-7 degrees) and z equal to the .plan's latitude, longitude and altitude to
1e-7 degrees and 1e-3 m. MAVSDK's importer adapts the mission to the vehicle's
autopilot: for PX4 the items are the .plan's; for ArduPilot it puts the planned home
first (item 0, where ArduPilot keeps home), so each file is imported for both, and
the ArduPilot import's item 0 is checked against mission.plannedHomePosition and its
other items against the PX4 import. MissionImportData has no other home field.

mavsdk 4.x is the native binding (libcmavsdk through ctypes, in this process): there
is no mavsdk_server process and no System(mavsdk_server_address=...) any more (that
was the gRPC MAVSDK-Python up to 3.x, now `mavsdk-grpc`); a Mavsdk instance is made
from a Configuration, and a plugin needs a discovered System. So two minimal
vehicles made with pymavlink, system 1 PX4 and system 2 ArduPilot, send HEARTBEATs
to MAVSDK's udpin port on 127.0.0.1 from a thread, for at most VEHICLE_S seconds.
Every wait has a timeout; an alarm ends the whole script at 60 s.

Usage: check_mavsdk.py FM2COVER_BINARY WORKDIR
"""
import asyncio
import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time

from pymavlink import mavutil

from mavsdk import ComponentType, Configuration
from mavsdk.asyncio import Mavsdk
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

BIN, WORK = sys.argv[1], sys.argv[2]
M = mavutil.mavlink
WAYPOINT, TAKEOFF, LAND, TRIG = 16, 22, 21, 206
assert (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND,
        M.MAV_CMD_DO_SET_CAM_TRIGG_DIST) == (WAYPOINT, TAKEOFF, LAND, TRIG)
VEHICLE_S = 40.0


def too_long(*_):
    print("check_mavsdk: over 60 s, giving up", file=sys.stderr, flush=True)
    os._exit(1)


signal.signal(signal.SIGALRM, too_long)
signal.alarm(60)


def run(*args):
    return subprocess.run([BIN, *args], check=True, capture_output=True, text=True,
                          timeout=30).stdout


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_plans():
    """The three .plan files, and fm2cover's JSON result for each (for the trigger
    distance and the band count only)."""
    survey = json.loads(run("example", "paper"))
    p = survey["params"]
    for k in ("band_spacing_m", "flight_level_m"):
        p.pop(k, None)
    p.update({"camera": "Sony a6000 16mm", "gsd_cm": 2.0, "side_overlap": 0.6,
              "front_overlap": 0.7, "speed_mps": 12})
    survey_home = json.loads(json.dumps(survey))
    survey_home["params"].update({"home": [100, 100], "transit_agl_m": 15})
    home = json.load(open("examples/paper_home.json"))
    out = []
    for name, request in (("mavsdk-survey", survey), ("mavsdk-survey-home", survey_home),
                          ("mavsdk-home", home)):
        req, plan = f"{WORK}/{name}.json", f"{WORK}/{name}.plan"
        with open(req, "w") as f:
            json.dump(request, f)
        result = json.loads(run("plan", "--request", req))
        run("plan", "--request", req, "--format", "qgc", "--out", plan)
        out.append((name, plan, "home" in request["params"], result))
    return out


AUTOPILOTS = {1: M.MAV_AUTOPILOT_PX4, 2: M.MAV_AUTOPILOT_ARDUPILOTMEGA}


def vehicles(port, stop):
    """Vehicles that are only a HEARTBEAT, five a second, to MAVSDK's port: one
    autopilot (component 1) per entry of AUTOPILOTS."""
    links = {sysid: mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}",
                                               source_system=sysid, source_component=1)
             for sysid in AUTOPILOTS}
    try:
        end = time.monotonic() + VEHICLE_S
        while not stop.is_set() and time.monotonic() < end:
            for sysid, link in links.items():
                link.mav.heartbeat_send(M.MAV_TYPE_QUADROTOR, AUTOPILOTS[sysid], 0, 0,
                                        M.MAV_STATE_STANDBY)
            stop.wait(0.2)
    finally:
        for link in links.values():
            link.close()


async def systems(mavsdk, timeout_s):
    """MAVSDK's System for each of AUTOPILOTS, once it has seen them all."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        found = {}
        for system in await mavsdk.get_systems():
            if await system.has_autopilot():
                found[await system.get_system_id()] = system
        if set(found) >= set(AUTOPILOTS):
            return found
        await asyncio.sleep(0.1)
    raise AssertionError(f"MAVSDK did not see vehicles {sorted(AUTOPILOTS)} within {timeout_s} s")


def check(name, path, with_home, result, data, ardupilot):
    plan = json.load(open(path))
    items = plan["mission"]["items"]
    assert all(i["type"] == "SimpleItem" for i in items), f"{name}: not all SimpleItem"
    got = data.mission_items
    assert len(got) == len(items), (name, len(got), len(items))
    assert not data.geofence_items and not data.rally_items, name
    cmds = [g.command for g in got]
    assert cmds == [i["command"] for i in items], f"{name}: commands differ"
    assert set(cmds) <= {WAYPOINT, TAKEOFF, LAND, TRIG}, (name, set(cmds))
    for k, (g, i) in enumerate(zip(got, items)):
        assert g.seq == k and g.frame == i["frame"], (name, k, g.seq, g.frame, i["frame"])
        assert g.autocontinue == int(i["autoContinue"]), (name, k)
        # param1..4 as written (null is NaN, QGroundControl's "unset"), then the
        # position: x, y in 1e-7 degrees, z in metres.
        for n, want in enumerate(i["params"][:4]):
            have = getattr(g, f"param{n + 1}")
            if want is None:
                assert math.isnan(have), (name, k, n, have)
            else:
                assert abs(have - want) <= 1e-5 * max(1.0, abs(want)), (name, k, n, have, want)
        lat, lon, alt = i["params"][4:7]
        assert abs(g.x * 1e-7 - lat) <= 1e-7 and abs(g.y * 1e-7 - lon) <= 1e-7, (name, k, g.x, g.y, lat, lon)
        assert abs(g.z - alt) <= 1e-3, (name, k, g.z, alt)
    # Camera commands: after each band's entry waypoint the trigger distance, after
    # its exit waypoint 0, alternating; each right after a waypoint.
    trig = [k for k, c in enumerate(cmds) if c == TRIG]
    if "survey" in result:
        dist = result["survey"]["settings"]["trigger_distance_m"]
        assert len(trig) == 2 * len(result["survey"]["bands"]), (name, len(trig))
        for n, k in enumerate(trig):
            assert k > 0 and cmds[k - 1] == WAYPOINT, (name, k)
            want = dist if n % 2 == 0 else 0.0
            assert abs(got[k].param1 - want) < 1e-3, (name, k, got[k].param1, want)
    else:
        assert not trig, name
    if with_home:
        home = plan["mission"]["plannedHomePosition"]
        first, last = got[0], got[-1]
        assert first.command == TAKEOFF and last.command == LAND, (name, cmds[0], cmds[-1])
        for g in (first, last):
            assert abs(g.x * 1e-7 - home[0]) <= 1e-7 and abs(g.y * 1e-7 - home[1]) <= 1e-7, (name, g.x, g.y, home)
        assert abs(last.z - home[2]) <= 1e-3, (name, last.z, home)
        assert TAKEOFF not in cmds[1:] and LAND not in cmds[:-1], name
    else:
        assert TAKEOFF not in cmds and LAND not in cmds, name
    # ArduPilot: the planned home first, then the same items.
    home = plan["mission"]["plannedHomePosition"]
    ap = ardupilot.mission_items
    assert len(ap) == len(got) + 1, (name, len(ap), len(got))
    h = ap[0]
    assert h.command == WAYPOINT and abs(h.x * 1e-7 - home[0]) <= 1e-7 \
        and abs(h.y * 1e-7 - home[1]) <= 1e-7 and abs(h.z - home[2]) <= 1e-3, (name, vars(h), home)
    fields = ("command", "frame", "param1", "x", "y", "z")
    for k, (a, g) in enumerate(zip(ap[1:], got)):
        assert a.seq == k + 1 and all(getattr(a, f) == getattr(g, f) for f in fields), (name, k, vars(a), vars(g))
    print(f"ok: {name}.plan: MAVSDK imported {len(got)} mission items = mission.items "
          f"({cmds.count(WAYPOINT)} waypoints, {len(trig)} camera commands"
          + (", take-off and landing at plannedHomePosition" if with_home else "")
          + f"), positions to 1e-7 deg and 1 mm; for ArduPilot {len(ap)}, "
          "item 0 the plannedHomePosition")


async def main():
    plans = write_plans()
    port = free_udp_port()
    stop = threading.Event()
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    mavsdk = Mavsdk(config)
    thread = None
    plugins = []
    try:
        await asyncio.wait_for(mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}"), 10)
        thread = threading.Thread(target=vehicles, args=(port, stop), daemon=True)
        thread.start()
        found = await asyncio.wait_for(systems(mavsdk, 10.0), 15)
        for sysid, autopilot in (1, "px4"), (2, "ardupilot"):
            got = await found[sysid].autopilot_type()
            assert got.name.lower() == autopilot, (sysid, got)
        px4, ardupilot = MissionRawAsync(found[1]), MissionRawAsync(found[2])
        plugins = [px4, ardupilot]
        for name, path, with_home, result in plans:
            data = await asyncio.wait_for(px4.import_qgroundcontrol_mission(path), 10)
            data_ap = await asyncio.wait_for(ardupilot.import_qgroundcontrol_mission(path), 10)
            check(name, path, with_home, result, data, data_ap)
    finally:
        for plugin in plugins:
            plugin.destroy()
        stop.set()
        if thread is not None:
            thread.join(5)
        mavsdk.destroy()


asyncio.run(main())
