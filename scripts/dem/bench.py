"""The large-DEM benchmark: a float32 GeoTIFF of 4000 × 4000 1 m pixels in UTM
32N (Deflate, written by GDAL through rasterio; striped as GDAL writes by default,
and tiled 256 × 256), a 2 × 2 km (4 km²) area in its middle, through
POST /v1/plan of a freshly started service whose body limit is raised for it.
Reports the wall time of each request (median of 3, client side: upload, base64
and TIFF decoding, resampling, DE and FM²) and the service's peak RSS (VmHWM).

Usage: bench.py FM2COVER_BINARY WORKDIR
"""
import base64
import json
import os
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pyproj
import rasterio
from rasterio.transform import from_origin

BIN, WORK = sys.argv[1], Path(sys.argv[2])
WORK.mkdir(parents=True, exist_ok=True)
N, STEP = 4000, 1.0
to_utm = pyproj.Transformer.from_crs(4326, 32632, always_xy=True)
E, NN = to_utm.transform(7.5, 46.5)
E0, N0 = round(E) - N / 2, round(NN) + N / 2


def terrain():
    y, x = np.mgrid[0:N, 0:N].astype("float32")
    # Hills and a fine texture, so that Deflate cannot make it trivially small.
    z = 900 + 0.03 * x + 80 * np.sin(x / 300) * np.cos(y / 410)
    z += 0.5 * np.sin(x * 1.7 + y * 0.3) + 0.37 * np.cos(y * 2.3 - x * 0.7)
    return z.astype("float32")


def write(path, **opts):
    if not path.exists():
        with rasterio.open(path, "w", driver="GTiff", width=N, height=N, count=1,
                           dtype="float32", crs="EPSG:32632",
                           transform=from_origin(E0, N0, STEP, STEP), compress="deflate",
                           nodata=-9999, **opts) as d:
            d.write(terrain(), 1)
    return path


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def body(path):
    to_geo = pyproj.Transformer.from_crs(32632, 4326, always_xy=True)
    cx, cy = E0 + N / 2, N0 - N / 2
    ring = [to_geo.transform(cx + dx, cy + dy) for dx, dy in
            [(-1000, -1000), (1000, -1000), (1000, 1000), (-1000, 1000), (-1000, -1000)]]
    return json.dumps({
        "map": {"geotiff": base64.b64encode(path.read_bytes()).decode()},
        "area": {"type": "Polygon", "coordinates": [ring]},
        "params": {"band_spacing_m": 80, "de": {"seed": 1}},
    }).encode()


def run(path):
    port = free_port()
    server = subprocess.Popen([BIN, "serve", "--addr", f"127.0.0.1:{port}",
                               "--body-limit", str(256 << 20)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(100):
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=1)
                break
            except OSError:
                time.sleep(0.1)
        data = body(path)
        times = []
        for _ in range(3):
            req = urllib.request.Request(f"http://127.0.0.1:{port}/v1/plan", data=data,
                                         headers={"Content-Type": "application/json"})
            t = time.perf_counter()
            with urllib.request.urlopen(req, timeout=60) as r:
                result = json.load(r)
            times.append(time.perf_counter() - t)
        status = Path(f"/proc/{server.pid}/status").read_text()
        hwm = int(next(l for l in status.splitlines() if l.startswith("VmHWM")).split()[1])
        return statistics.median(times), hwm / 1024, result, len(data)
    finally:
        server.terminate()
        server.wait()


def main():
    fails = 0
    for name, opts in [("striped", {}), ("tiled 256 × 256", {"tiled": True})]:
        path = write(WORK / f"bench-{name.split()[0]}.tif", **opts)
        t, rss, r, size = run(path)
        ok = t <= 2.0 and rss <= 1024
        fails += not ok
        print(f"{'ok  ' if ok else 'FAIL'} {name}: file {path.stat().st_size / 2**20:.1f} MiB, "
              f"body {size / 2**20:.1f} MiB, POST /v1/plan {t:.2f} s (median of 3), "
              f"peak RSS {rss:.0f} MiB; grid {r['grid']['width']} × {r['grid']['height']} "
              f"× {r['grid']['layers']}, window {r['grid']['dem']['window']}, "
              f"validate {r['timings_ms']['validate']:.0f} ms, total {r['timings_ms']['total']:.0f} ms")
    sys.exit(1 if fails else 0)


main()
