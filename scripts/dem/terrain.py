"""The test terrain of scripts/dem/check.py, written by GDAL (through rasterio)
as GeoTIFFs in EPSG:4326 and in UTM 32N and as an ESRI ASCII grid in the
request's local frame: the same function of lon/lat as tests/it/dem.rs."""
import numpy as np


def ground(lon, lat):
    x, y = (lon - 7.5) * 76_600.0, (lat - 46.5) * 111_200.0

    def hill(cx, cy, r, h):
        return h * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (r * r))

    return 800.0 + 0.02 * x + hill(300.0, 200.0, 350.0, 90.0) + hill(-400.0, -300.0, 500.0, 60.0)


AREA = [[7.4925, 46.4960], [7.5075, 46.4965], [7.5060, 46.5040], [7.4935, 46.5035], [7.4925, 46.4960]]
