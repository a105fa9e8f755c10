"""A real DEM that ships with a package: matplotlib's sample `topobathy.npz`
(a 2′ × 1.3′ grid, 120 × 91, of the coast and mountains around Vancouver Island,
48–50° N, 126–122° W, heights and depths in metres), written as a GeoTIFF in
EPSG:4326 by GDAL (rasterio), for `fm2cover plan --dem`.

Usage: real-dem.py OUT.tif
"""
import sys

import numpy as np
import rasterio
from matplotlib import cbook
from rasterio.transform import from_origin

d = cbook.get_sample_data("topobathy.npz")
topo, lon, lat = d["topo"], d["longitude"] - 360.0, d["latitude"]
dx = (lon[-1] - lon[0]) / (len(lon) - 1)
dy = (lat[-1] - lat[0]) / (len(lat) - 1)
# Row 0 of the sample is south; a GeoTIFF's is north.
with rasterio.open(sys.argv[1], "w", driver="GTiff", width=len(lon), height=len(lat), count=1,
                   dtype="float32", crs="EPSG:4326",
                   transform=from_origin(lon[0] - dx / 2, lat[-1] + dy / 2, dx, dy),
                   compress="deflate") as out:
    out.write(np.flipud(topo).astype("float32"), 1)
