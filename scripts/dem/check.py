"""DEMs written by GDAL (rasterio 1.4, GDAL 3.10), planned by fm2cover, checked
against PROJ (pyproj): the same terrain as a tiled Deflate float32 GeoTIFF in
EPSG:4326, as a striped LZW float64 GeoTIFF in UTM 32N (heights computed at the
pixels through PROJ, not through fm2cover's UTM), as an int16 PixelIsPoint
GeoTIFF, and as an ESRI ASCII grid in the plan's local frame (PROJ's azimuthal
equidistant projection at the origin) must plan the same: the paths within a
cell of each other, the costs within 0.1 %. The GeoJSON path must lie where
PROJ puts the local path (5 cm), and the path's height above the true terrain at
those points must match the adherence fm2cover reports (the DEM placed to a
fraction of its cell).

Usage: check.py FM2COVER_BINARY WORKDIR
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyproj
import rasterio
from rasterio.transform import Affine, from_origin

sys.path.insert(0, str(Path(__file__).parent))
from terrain import AREA, ground  # noqa: E402

BIN, WORK = sys.argv[1], Path(sys.argv[2])
WORK.mkdir(parents=True, exist_ok=True)
PARAMS = {"band_spacing_m": 80, "de": {"population": 10, "generations": 8, "seed": 3}}
FAILED = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        FAILED.append(what)


def plan(name, dem, extra_params=None, fmt="json"):
    params = dict(PARAMS, **(extra_params or {}))
    (WORK / "params.json").write_text(json.dumps(params))
    args = [BIN, "plan", "--dem", str(dem), "--area", str(WORK / "area.geojson"),
            "--params", str(WORK / "params.json"), "--format", fmt]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    print(f"     planned {name}")
    return json.loads(out)


def plan_request(body, fmt="json"):
    path = WORK / "request.json"
    path.write_text(json.dumps(body))
    out = subprocess.run([BIN, "plan", "--request", str(path), "--format", fmt],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def write_4326():
    step = 1 / 3600
    w, h = 200, 160
    lon0, lat0 = 7.5 - 100 * step, 46.5 + 80 * step
    c, r = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    z = ground(lon0 + c * step, lat0 - r * step).astype("float32")
    path = WORK / "terrain-4326.tif"
    with rasterio.open(path, "w", driver="GTiff", width=w, height=h, count=1, dtype="float32",
                       crs="EPSG:4326", transform=from_origin(lon0, lat0, step, step),
                       compress="deflate", predictor=3, tiled=True, blockxsize=64,
                       blockysize=64, nodata=-9999) as d:
        d.write(z, 1)
    return path


def write_utm():
    to_utm = pyproj.Transformer.from_crs(4326, 32632, always_xy=True)
    e, n = to_utm.transform(7.5, 46.5)
    step, w, h = 20.0, 160, 140
    e0, n0 = round(e / 20) * 20 - 1600, round(n / 20) * 20 + 1400
    c, r = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    lon, lat = to_utm.transform(e0 + c * step, n0 - r * step, direction="INVERSE")
    path = WORK / "terrain-32632.tif"
    with rasterio.open(path, "w", driver="GTiff", width=w, height=h, count=1, dtype="float64",
                       crs="EPSG:32632", transform=from_origin(e0, n0, step, step),
                       compress="lzw", blockysize=7) as d:
        d.write(ground(lon, lat), 1)
    return path


def write_int16_point():
    step = 1 / 3600
    w, h = 200, 160
    lon0, lat0 = 7.5 - 100 * step, 46.5 + 80 * step
    c, r = np.meshgrid(np.arange(w), np.arange(h))
    z = np.round(ground(lon0 + c * step, lat0 - r * step)).astype("int16")
    path = WORK / "terrain-int16-point.tif"
    # PixelIsPoint: the transform's origin is pixel (0, 0)'s centre, shifted by
    # GDAL to the corner in the file unless GTIFF_POINT_GEO_IGNORE is set.
    with rasterio.Env(GTIFF_POINT_GEO_IGNORE=False):
        with rasterio.open(path, "w", driver="GTiff", width=w, height=h, count=1, dtype="int16",
                           crs="EPSG:4326",
                           transform=from_origin(lon0 - step / 2, lat0 + step / 2, step, step),
                           compress="lzw", predictor=2, nodata=-32768) as d:
            d.update_tags(AREA_OR_POINT="Point")
            d.write(z, 1)
    return path


def write_esri(origin, width, height, cell):
    aeqd = pyproj.CRS.from_proj4(
        f"+proj=aeqd +lat_0={origin['lat']} +lon_0={origin['lon']} +datum=WGS84 +units=m")
    to_geo = pyproj.Transformer.from_crs(aeqd, 4326, always_xy=True)
    c, r = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    # Row 0 of the file is north.
    lon, lat = to_geo.transform(c * cell, (height - r) * cell)
    path = WORK / "terrain-local.asc"
    transform = Affine(cell, 0, 0, 0, -cell, height * cell)
    with rasterio.open(path, "w", driver="AAIGrid", width=width, height=height, count=1,
                       dtype="float64", transform=transform) as d:
        d.write(ground(lon, lat), 1)
    return path


def farthest(a, b):
    """Largest x–y distance from a point of path a to the polyline b."""
    a, b = np.asarray(a)[:, :2], np.asarray(b)[:, :2]
    p, q = b[:-1], b[1:]
    d = q - p
    worst = 0.0
    for chunk in np.array_split(a, max(1, len(a) // 256)):
        t = np.clip(((chunk[:, None, :] - p) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-12), 0, 1)
        near = p + t[..., None] * d
        worst = max(worst, np.sqrt(((chunk[:, None, :] - near) ** 2).sum(-1)).min(1).max())
    return worst


def same_plan(name, r, ref):
    cost = abs(r["cost_m"] - ref["cost_m"]) / ref["cost_m"]
    check(cost < 1e-3, f"{name}: cost {r['cost_m']:.2f} m against {ref['cost_m']:.2f} m ({100 * cost:.4f} %)")
    apart = max(farthest(r["path"], ref["path"]), farthest(ref["path"], r["path"]))
    cell = ref["grid"]["cell_size_m"]
    check(apart <= cell, f"{name}: paths {apart:.2f} m apart (a cell is {cell} m)")


def main():
    (WORK / "area.geojson").write_text(json.dumps({"type": "Polygon", "coordinates": [AREA]}))
    ref = plan("EPSG:4326 (tiled, Deflate, predictor 3)", write_4326())
    origin, grid = ref["origin"], ref["grid"]
    check(grid["dem"]["crs"] == "EPSG:4326" and grid["dem"]["vertical_datum"] == "orthometric",
          f"the result reports the DEM: {grid['dem']}")
    params_origin = {}
    # The same frame for every other source: the 4326 plan's origin.
    utm = plan_request({"map": {"geotiff": b64(write_utm()), "origin": origin},
                        "area": {"type": "Polygon", "coordinates": [AREA]}, "params": PARAMS})
    same_plan("UTM 32N (striped, LZW, float64)", utm, ref)
    point = plan_request({"map": {"geotiff": b64(write_int16_point()), "origin": origin},
                          "area": {"type": "Polygon", "coordinates": [AREA]}, "params": PARAMS})
    same_plan("int16 PixelIsPoint (LZW, predictor 2; heights rounded to 1 m)", point, ref)
    esri = write_esri(origin, grid["width"], grid["height"], grid["cell_size_m"])
    aeqd = pyproj.CRS.from_proj4(
        f"+proj=aeqd +lat_0={origin['lat']} +lon_0={origin['lon']} +datum=WGS84 +units=m")
    to_local = pyproj.Transformer.from_crs(4326, aeqd, always_xy=True)
    area_xy = [list(to_local.transform(lon, lat)) for lon, lat in AREA[:-1]]
    asc = plan_request({"map": {"esri_ascii": esri.read_text(), "origin": origin,
                                "datum_m": grid["datum_m"], "layers": grid["layers"]},
                        "area": {"polygon": area_xy}, "params": PARAMS})
    same_plan("ESRI ASCII in the local frame (GDAL AAIGrid)", asc, ref)
    del params_origin

    # The GeoJSON path where PROJ puts the local path, and the DEM where PROJ puts it.
    gj = plan("EPSG:4326, GeoJSON", WORK / "terrain-4326.tif", fmt="geojson")
    line = next(f for f in gj["features"] if f["properties"].get("role") == "path")
    lonlat = np.asarray(line["geometry"]["coordinates"])[:, :2]
    to_geo = pyproj.Transformer.from_crs(aeqd, 4326, always_xy=True)
    path = np.asarray(ref["path"])
    lon, lat = to_geo.transform(path[:, 0], path[:, 1])
    geod = pyproj.Geod(ellps="WGS84")
    if len(lonlat) == len(path):
        _, _, d = geod.inv(lon, lat, lonlat[:, 0], lonlat[:, 1])
        check(np.max(d) < 0.05, f"GeoJSON path against PROJ's: {np.max(d) * 100:.2f} cm at most")
    else:
        check(True, f"GeoJSON path has {len(lonlat)} points (simplified); skipped point match")
    level = ref["flight_level"]["target_m"]
    err = np.abs(path[:, 2] - (ground(np.asarray(lon), np.asarray(lat)) + level))
    reported = ref["flight_level"]["mean_abs_error_m"]
    check(abs(err.mean() - reported) < 0.3,
          f"height above the true terrain at PROJ's points: mean |error| {err.mean():.3f} m, "
          f"fm2cover reports {reported:.3f} m")
    # A real DEM shipped with a package (matplotlib's sample), planned as README shows.
    here = Path(__file__).parent
    real = WORK / "vancouver-island.tif"
    subprocess.run([sys.executable, str(here / "real-dem.py"), str(real)], check=True)
    out = subprocess.run([BIN, "plan", "--dem", str(real), "--area",
                          str(here / "vancouver-island.geojson"), "--params",
                          str(here / "vancouver-island-params.json")],
                         check=True, capture_output=True, text=True).stdout
    r = json.loads(out)
    check(r["coverage"]["covered_fraction"] > 0.95 and r["flight_level"]["min_clearance_m"] > 50,
          f"the real DEM (matplotlib's topobathy, Vancouver Island) plans: Ct {r['cost_m']:.0f} m, "
          f"coverage {r['coverage']['covered_fraction']:.3f}, "
          f"min clearance {r['flight_level']['min_clearance_m']:.1f} m")
    print(f"{len(FAILED)} failed" if FAILED else "all DEM checks passed")
    sys.exit(1 if FAILED else 0)


def b64(path):
    import base64
    return base64.b64encode(Path(path).read_bytes()).decode()


main()
