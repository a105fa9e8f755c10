//! A georeferenced DEM resampled into the local metric frame (DESIGN §1.1): the
//! window of pixels a rectangle of the frame needs, and bilinear heights at the
//! planning grid's cell centres, NoData left out of each interpolation and counted.
//!
//! Local metres → lon/lat → the DEM's CRS → pixel is exact (the azimuthal
//! equidistant frame of [`GeoOrigin`], then [`Crs`]) at every eighth cell centre and
//! bilinear between: the chain is smooth, so the interpolation's error is of the
//! order of (8 cells)² / the Earth's radius, under a millimetre for cells of 100 m.
//!
//! [`Crs`]: super::crs::Crs

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::raster::{GeoRaster, Window};
use super::GeoOrigin;

/// A shortfall of coverage below this (m) is rounding.
const SHORT_TOLERANCE_M: f64 = 0.01;

/// Cells between exactly transformed lattice nodes.
const LATTICE: usize = 8;

/// Where a map's ground came from, when it came from a DEM file: reported with the
/// result (`grid.dem`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DemInfo {
    /// `geotiff` or `hgt`.
    pub format: String,
    /// The DEM's horizontal CRS, `EPSG:n`.
    pub crs: String,
    /// The DEM's pixels along x and y.
    pub size: [usize; 2],
    /// Its pixel size on the ground near the area (m, along x and y).
    pub pixel_size_m: [f64; 2],
    /// The pixels read: [first column, first row, columns, rows] (row 0 north).
    pub window: [usize; 4],
    /// The heights' vertical datum as fm2cover takes it: `orthometric` (above the
    /// geoid, i.e. mean sea level, as SRTM and Copernicus give them). Missions'
    /// absolute altitudes are these heights plus the path's height above ground.
    pub vertical_datum: String,
    /// Planning cells whose interpolation left out NoData pixels (weights renormalised
    /// over the others).
    pub nodata_cells_partial: usize,
    /// Planning cells outside the area with no data at all, filled from the nearest
    /// cell with data (along the row, else the column).
    pub nodata_cells_filled: usize,
}

/// A rectangle of the local frame: x in [x0, x1], y in [y0, y1] (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// West edge.
    pub x0: f64,
    /// South edge.
    pub y0: f64,
    /// East edge.
    pub x1: f64,
    /// North edge.
    pub y1: f64,
}

/// By how much (m) the DEM falls short of a rectangle on each side; all 0 when it
/// covers it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shortfall {
    /// West.
    pub west: f64,
    /// East.
    pub east: f64,
    /// South.
    pub south: f64,
    /// North.
    pub north: f64,
}

impl Shortfall {
    /// Whether the DEM covers the rectangle, to a centimetre (a frame placed at the
    /// DEM's own corner meets its edge up to rounding).
    pub fn is_none(&self) -> bool {
        [self.west, self.east, self.south, self.north]
            .iter()
            .all(|v| *v <= SHORT_TOLERANCE_M)
    }
}

impl std::fmt::Display for Shortfall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sides = [
            ("west", self.west),
            ("east", self.east),
            ("south", self.south),
            ("north", self.north),
        ];
        let parts: Vec<String> = sides
            .iter()
            .filter(|(_, v)| *v > SHORT_TOLERANCE_M)
            .map(|(s, v)| format!("{v:.0} m on the {s}"))
            .collect();
        write!(f, "{}", parts.join(", "))
    }
}

/// Bytes a request's DEM file holds as read: its base64 text, and the decoded file
/// (three quarters of it), for the job budget.
pub fn file_bytes(geotiff: Option<&str>, hgt: Option<&str>) -> usize {
    let text = geotiff.map_or(0, str::len) + hgt.map_or(0, str::len);
    text + text / 4 * 3
}

/// Fractional pixel coordinates of a local point.
fn pixel_at(raster: &GeoRaster, origin: &GeoOrigin, x: f64, y: f64) -> [f64; 2] {
    let [lon, lat] = origin.to_lon_lat(x, y);
    let [cx, cy] = raster.crs.from_lon_lat(lon, lat);
    raster.pixel_of(cx, cy)
}

/// The pixel window covering `rect` (its boundary sampled every few metres), a
/// pixel of slack on each side for the bilinear stencil, and how far `rect` lies
/// beyond the raster (its extent taken as half a pixel past the edge centres).
pub fn window_for(raster: &GeoRaster, origin: &GeoOrigin, rect: Rect) -> (Window, Shortfall) {
    let n = 64;
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut short = Shortfall::default();
    let [px, py] = raster.pixel_size_m(origin.lat);
    let (w, h) = (raster.width as f64, raster.height as f64);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let xs = rect.x0 + t * (rect.x1 - rect.x0);
        let ys = rect.y0 + t * (rect.y1 - rect.y0);
        for [x, y] in [[xs, rect.y0], [xs, rect.y1], [rect.x0, ys], [rect.x1, ys]] {
            let [c, r] = pixel_at(raster, origin, x, y);
            for (a, v) in [c, r].into_iter().enumerate() {
                lo[a] = lo[a].min(v);
                hi[a] = hi[a].max(v);
            }
            // Columns grow east; rows grow south when dy < 0.
            short.west = short.west.max((-0.5 - c) * px);
            short.east = short.east.max((c - (w - 0.5)) * px);
            let (top, bottom) = ((-0.5 - r) * py, (r - (h - 0.5)) * py);
            if raster.dy < 0.0 {
                short.north = short.north.max(top);
                short.south = short.south.max(bottom);
            } else {
                short.south = short.south.max(top);
                short.north = short.north.max(bottom);
            }
        }
    }
    if !(lo[0] <= hi[0] && lo[1] <= hi[1]) {
        // No boundary point maps to a pixel (coordinates beyond any CRS's range).
        let none = Window {
            c0: 0,
            r0: 0,
            cols: 1,
            rows: 1,
        };
        let all = f64::INFINITY;
        return (
            none,
            Shortfall {
                west: all,
                east: all,
                south: all,
                north: all,
            },
        );
    }
    let clamp = |v: f64, n: usize| v.clamp(0.0, (n - 1) as f64) as usize;
    let (c0, c1) = (
        clamp(lo[0].floor() - 1.0, raster.width),
        clamp(hi[0].ceil() + 1.0, raster.width),
    );
    let (r0, r1) = (
        clamp(lo[1].floor() - 1.0, raster.height),
        clamp(hi[1].ceil() + 1.0, raster.height),
    );
    let window = Window {
        c0,
        r0,
        cols: c1.saturating_sub(c0) + 1,
        rows: r1.saturating_sub(r0) + 1,
    };
    (window, short)
}

/// Heights at the centres of an `nx × ny` grid of `cell` m cells whose south-west
/// corner is the origin: row-major, row 0 south; NaN where no pixel of the stencil
/// has data or the centre lies off the window. Also the count of cells whose
/// stencil left NoData out.
pub fn resample(
    raster: &GeoRaster,
    origin: &GeoOrigin,
    window: Window,
    values: &[f32],
    [nx, ny]: [usize; 2],
    cell: f64,
) -> (Vec<f64>, usize) {
    let (ax, ay) = (nx.div_ceil(LATTICE) + 1, ny.div_ceil(LATTICE) + 1);
    let node = |a: usize, n: usize| (a * LATTICE).min(n - 1);
    let nodes: Vec<[f64; 2]> = (0..ax * ay)
        .into_par_iter()
        .map(|k| {
            let (i, j) = (node(k % ax, nx), node(k / ax, ny));
            let [c, r] = pixel_at(
                raster,
                origin,
                (i as f64 + 0.5) * cell,
                (j as f64 + 0.5) * cell,
            );
            [c - window.c0 as f64, r - window.r0 as f64]
        })
        .collect();
    let mut out = vec![f64::NAN; nx * ny];
    let partial: usize = out
        .par_chunks_mut(nx)
        .enumerate()
        .map(|(j, row)| {
            let (b, tb) = lattice(j, ny);
            let mut partial = 0;
            for (i, z) in row.iter_mut().enumerate() {
                let (a, ta) = lattice(i, nx);
                let at =
                    |da: usize, db: usize| nodes[(b + db).min(ay - 1) * ax + (a + da).min(ax - 1)];
                let (p00, p10, p01, p11) = (at(0, 0), at(1, 0), at(0, 1), at(1, 1));
                let mut p = [0.0; 2];
                for (q, v) in p.iter_mut().enumerate() {
                    *v = (1.0 - tb) * ((1.0 - ta) * p00[q] + ta * p10[q])
                        + tb * ((1.0 - ta) * p01[q] + ta * p11[q]);
                }
                let (value, missing) = bilinear(values, window, p);
                *z = value;
                partial += usize::from(missing && value.is_finite());
            }
            partial
        })
        .sum();
    (out, partial)
}

/// The lattice cell holding grid index `i` of `n`, and the fraction across it.
fn lattice(i: usize, n: usize) -> (usize, f64) {
    let a = i / LATTICE;
    let (i0, i1) = (a * LATTICE, ((a + 1) * LATTICE).min(n - 1));
    let t = if i1 > i0 {
        (i - i0) as f64 / (i1 - i0) as f64
    } else {
        0.0
    };
    (a, t)
}

/// The bilinear height at fractional window pixel `p`, over the stencil's pixels
/// with data; whether some had none. NaN beyond half a pixel past the window.
fn bilinear(values: &[f32], w: Window, [c, r]: [f64; 2]) -> (f64, bool) {
    let (cols, rows) = (w.cols as f64, w.rows as f64);
    if !(c >= -0.5 && c <= cols - 0.5 && r >= -0.5 && r <= rows - 0.5) {
        return (f64::NAN, false);
    }
    let c = c.clamp(0.0, cols - 1.0);
    let r = r.clamp(0.0, rows - 1.0);
    let (c0, r0) = (
        (c.floor() as usize).min(w.cols.saturating_sub(2)),
        (r.floor() as usize).min(w.rows.saturating_sub(2)),
    );
    let (fc, fr) = (c - c0 as f64, r - r0 as f64);
    let (mut sum, mut weight, mut missing) = (0.0, 0.0, false);
    for (dc, dr, wgt) in [
        (0, 0, (1.0 - fc) * (1.0 - fr)),
        (1, 0, fc * (1.0 - fr)),
        (0, 1, (1.0 - fc) * fr),
        (1, 1, fc * fr),
    ] {
        let (cc, rr) = ((c0 + dc).min(w.cols - 1), (r0 + dr).min(w.rows - 1));
        let v = values[rr * w.cols + cc];
        if v.is_nan() {
            missing |= wgt > 0.0;
        } else if wgt > 0.0 {
            sum += wgt * f64::from(v);
            weight += wgt;
        }
    }
    if weight > 0.0 {
        (sum / weight, missing)
    } else {
        (f64::NAN, missing)
    }
}

/// Fill the NaN cells of an `nx`-wide grid from the nearest cell with data along
/// their row, and the rows without data from the nearest row with data; the count
/// filled. A grid without any data is left as it is.
pub fn fill_nodata(z: &mut [f64], nx: usize) -> usize {
    let before = z.iter().filter(|v| v.is_nan()).count();
    if before == 0 || before == z.len() {
        return 0;
    }
    let mut full_rows = vec![false; z.len() / nx];
    for (j, row) in z.chunks_mut(nx).enumerate() {
        full_rows[j] = fill_line(row);
    }
    let ny = full_rows.len();
    let nearest = |j: usize| {
        (0..ny)
            .filter(|&k| full_rows[k])
            .min_by_key(|&k| k.abs_diff(j))
    };
    for j in 0..ny {
        if !full_rows[j] {
            if let Some(k) = nearest(j) {
                let src: Vec<f64> = z[k * nx..(k + 1) * nx].to_vec();
                z[j * nx..(j + 1) * nx].copy_from_slice(&src);
            }
        }
    }
    before
}

/// Fill a line's NaNs from its nearest finite value; whether it had one.
fn fill_line(line: &mut [f64]) -> bool {
    let known: Vec<usize> = (0..line.len()).filter(|&i| !line[i].is_nan()).collect();
    if known.is_empty() {
        return false;
    }
    let mut k = 0;
    for i in 0..line.len() {
        while k + 1 < known.len() && known[k + 1].abs_diff(i) <= known[k].abs_diff(i) {
            k += 1;
        }
        if line[i].is_nan() {
            line[i] = line[known[k]];
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::crs::Crs;
    use crate::terrain::raster::Pixels;

    /// A 4326 raster of `w × h` pixels of `step` degrees from (lon0, lat0) at the
    /// centre of its north-west pixel, heights from `f(lon, lat)`, as an .hgt-like
    /// in-memory tile.
    fn raster(w: usize, h: usize, lon0: f64, lat0: f64, step: f64) -> GeoRaster {
        GeoRaster {
            width: w,
            height: h,
            crs: Crs::from_epsg(4326).unwrap(),
            x0: lon0,
            y0: lat0,
            dx: step,
            dy: -step,
            pixels: Pixels::Hgt(Vec::new()),
            format: "hgt",
        }
    }

    /// A plane in lon/lat is bilinear-exact: the resampled heights equal the plane
    /// at each cell centre's lon/lat, computed independently through the geodesic.
    #[test]
    fn a_plane_resamples_exactly_at_every_cell_centre() {
        let step = 1.0 / 1200.0;
        let r = raster(400, 400, 7.0, 46.5, step);
        let f = |lon: f64, lat: f64| 1000.0 + 3000.0 * (lon - 7.0) - 2000.0 * (lat - 46.4);
        let origin = GeoOrigin {
            lat: 46.42,
            lon: 7.03,
        };
        let (nx, ny, cell) = (57, 43, 37.0);
        let rect = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: nx as f64 * cell,
            y1: ny as f64 * cell,
        };
        let (w, short) = window_for(&r, &origin, rect);
        assert!(short.is_none(), "{short}");
        let values: Vec<f32> = (0..w.cols * w.rows)
            .map(|k| {
                let [lon, lat] = r.crs_of((w.c0 + k % w.cols) as f64, (w.r0 + k / w.cols) as f64);
                f(lon, lat) as f32
            })
            .collect();
        let (z, partial) = resample(&r, &origin, w, &values, [nx, ny], cell);
        assert_eq!(partial, 0);
        for j in 0..ny {
            for i in 0..nx {
                let [lon, lat] =
                    origin.to_lon_lat((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                let want = f(lon, lat);
                let got = z[j * nx + i];
                // f32 storage of ~1000 m values: 1e-4 m; the lattice: far less.
                assert!(
                    (got - want).abs() < 2e-3,
                    "({i}, {j}): {got} against {want}"
                );
            }
        }
    }

    #[test]
    fn a_rectangle_past_the_raster_is_short_by_the_right_amount() {
        let step = 1.0 / 1200.0;
        let r = raster(120, 120, 7.0, 46.5, step);
        // The raster's west edge is half a pixel west of 7°; start 1 km further west.
        let [x_edge, _] = GeoOrigin {
            lat: 46.45,
            lon: 7.0,
        }
        .to_local(7.0 - step / 2.0, 46.45);
        let origin = GeoOrigin {
            lat: 46.45,
            lon: 7.0,
        }
        .to_lon_lat(x_edge - 1000.0, 0.0);
        let origin = GeoOrigin {
            lon: origin[0],
            lat: origin[1],
        };
        let (_, short) = window_for(
            &r,
            &origin,
            Rect {
                x0: 0.0,
                y0: 0.0,
                x1: 1500.0,
                y1: 500.0,
            },
        );
        assert!((short.west - 1000.0).abs() < 5.0, "{short:?}");
        assert!(short.east <= 0.0 && short.north <= 0.0 && short.south <= 0.0);
        assert_eq!(short.to_string(), "1000 m on the west");
    }

    #[test]
    fn nodata_is_left_out_of_the_stencil_and_counted() {
        let w = Window {
            c0: 0,
            r0: 0,
            cols: 2,
            rows: 2,
        };
        let v = [10.0, f32::NAN, 30.0, 40.0];
        let (z, missing) = bilinear(&v, w, [0.5, 0.5]);
        assert!(missing && (z - 80.0 / 3.0).abs() < 1e-9, "{z}");
        let (z, missing) = bilinear(&v, w, [0.0, 0.0]);
        assert!(!missing && z == 10.0);
        let (z, _) = bilinear(&[f32::NAN; 4], w, [0.5, 0.5]);
        assert!(z.is_nan());
    }

    #[test]
    fn empty_cells_take_the_nearest_value_of_their_row_or_column() {
        let n = f64::NAN;
        let mut z = vec![n, 1.0, n, n, 4.0, n, n, n, n, n, n, n];
        assert_eq!(fill_nodata(&mut z, 4), 10);
        assert_eq!(
            z,
            [1.0, 1.0, 1.0, 1.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0]
        );
        let mut none = vec![n; 4];
        assert_eq!(fill_nodata(&mut none, 2), 0);
    }
}
