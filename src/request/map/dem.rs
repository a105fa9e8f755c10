//! A map from a DEM file (`geotiff`, or `hgt` with its name or corner): the file read
//! from its base64, the local frame placed (at `origin`, by default the south-west
//! corner of the area's bounding box grown by the margin), the pixels under the area
//! and its margin decoded, and the ground resampled bilinearly at the cell centres.

use std::borrow::Cow;

use base64::engine::general_purpose::{GeneralPurpose, GeneralPurposeConfig};
use base64::engine::DecodePaddingMode;
use base64::Engine;

use crate::terrain::dem::{fill_nodata, resample, window_for, DemInfo, Rect};
use crate::terrain::geotiff::parse_geotiff;
use crate::terrain::hgt::{corner_of_name, parse_hgt};
use crate::terrain::raster::GeoRaster;
use crate::terrain::GeoOrigin;

// Without `params.band_spacing_m` the default cell and margin assume the spacing
// `Params` defaults to.
use super::super::limits::{
    cell_size_ok, height_ok, Limits, CELL_SIZE_RANGE, DEFAULT_BAND_SPACING_M, MAX_HEIGHT_M,
};
use super::super::wire::{AreaSpec, HgtSpec, MapSpec};
use super::super::FieldError;
use super::{Grid, Ground};

/// Planning cells per band spacing by default: the paper's 10 m cells for 80 m bands.
const CELLS_PER_BAND: f64 = 8.0;
/// Layers kept above the highest ground by default: at least this many cells and
/// this many metres, room for a flight level and transit.
const LAYERS_ABOVE_GROUND: u64 = 8;
const HEADROOM_M: f64 = 150.0;
/// The most DEM pixels decoded for one map, as a multiple of the column limit.
const PIXELS_PER_COLUMN: u64 = 4;
/// The largest margin (m).
const MAX_MARGIN_M: f64 = 100_000.0;

/// What the rest of the request says about where the map must lie: the area, and
/// the band spacing for the default cell and margin.
#[derive(Debug, Clone, Copy)]
pub struct AreaHint<'a> {
    /// The request's area, unchecked.
    pub area: &'a AreaSpec,
    /// `params.band_spacing_m`, unchecked.
    pub band_spacing_m: Option<f64>,
}

/// Which DEM file the map gives.
pub(super) enum DemFile<'a> {
    /// `geotiff`: base64.
    GeoTiff(&'a str),
    /// `hgt`.
    Hgt(&'a HgtSpec),
}

/// The grid of a DEM file resampled into the local frame.
pub(super) fn grid(
    spec: &MapSpec,
    file: DemFile<'_>,
    hint: Option<AreaHint<'_>>,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> Option<Grid<'static>> {
    let at = match file {
        DemFile::GeoTiff(_) => "/map/geotiff",
        DemFile::Hgt(_) => "/map/hgt",
    };
    for (name, given) in [("width", spec.width), ("height", spec.height)] {
        if given.is_some() {
            errors.push(FieldError::new(
                format!("/map/{name}"),
                format!(
                    "with {}, the sizes come from the area and the cell size",
                    &at[5..]
                ),
            ));
        }
    }
    let before = errors.len();
    let raster = read_raster(file, errors)?;
    if spec.origin.is_some_and(|o| !o.is_valid()) {
        // Said at /map/origin by the map's placement check.
        return None;
    }
    let d = hint
        .and_then(|h| h.band_spacing_m)
        .filter(|d| d.is_finite() && *d > 0.0)
        .unwrap_or(DEFAULT_BAND_SPACING_M);
    let given_cell = match spec.cell_size_m {
        Some(c) if cell_size_ok(c) => Some(c),
        Some(_) => {
            errors.push(FieldError::new("/map/cell_size_m", CELL_SIZE_RANGE));
            None
        }
        None => None,
    };
    let mut cell = given_cell.unwrap_or_else(|| (d / CELLS_PER_BAND).clamp(0.01, 10_000.0));
    let margin = match spec.margin_m {
        Some(m) if m.is_finite() && (0.0..=MAX_MARGIN_M).contains(&m) => m,
        Some(_) => {
            errors.push(FieldError::new(
                "/map/margin_m",
                format!("must be a number of metres from 0 to {MAX_MARGIN_M}"),
            ));
            0.0
        }
        None => 2.0 * d + 2.0 * cell,
    };
    if errors.len() > before {
        return None;
    }
    let (origin, ring) = frame(spec, hint.map(|h| h.area), &raster, margin);
    let rect = needed(&raster, &origin, ring.as_deref(), margin);
    let size = |c: f64| [(rect.x1 / c).ceil().max(2.0), (rect.y1 / c).ceil().max(2.0)];
    let [mut nx, mut ny] = size(cell);
    let most = limits.max_columns as f64;
    if given_cell.is_none() && nx * ny > most {
        // Coarser cells until the columns fit the limit.
        cell *= (nx * ny / most).sqrt() * 1.001;
        [nx, ny] = size(cell);
    }
    if !super::check_sizes(nx as u64, ny as u64, 2, at, limits, errors) {
        return None;
    }
    let (nx, ny) = (nx as usize, ny as usize);
    let (window, short) = window_for(&raster, &origin, rect);
    // Without an area the map is the bounding box of the whole DEM in the frame: its
    // corners overhang the DEM's curved edges by a few metres, and are filled.
    if !short.is_none() && ring.is_some() {
        errors.push(FieldError::new(
            at,
            format!(
                "the DEM does not cover the area plus its {margin:.0} m margin: it falls short by {short}"
            ),
        ));
        return None;
    }
    let values = raster
        .read(window, PIXELS_PER_COLUMN.saturating_mul(limits.max_columns))
        .map_err(|e| errors.push(FieldError::new(at, e.to_string())))
        .ok()?;
    let (mut z, partial) = resample(&raster, &origin, window, &values, [nx, ny], cell);
    drop(values);
    if let Some(message) = nodata_under(&z, nx, cell, ring.as_deref(), &origin) {
        errors.push(FieldError::new(at, message));
        return None;
    }
    // Cells outside the needed rectangle (between an origin given far off and the
    // area) are filled too, but they are no NoData of the DEM: not counted.
    let in_rect = |n: usize| {
        let (x, y) = (
            ((n % nx) as f64 + 0.5) * cell,
            ((n / nx) as f64 + 0.5) * cell,
        );
        x >= rect.x0 && x <= rect.x1 && y >= rect.y0 && y <= rect.y1
    };
    let filled = (0..z.len())
        .filter(|&n| z[n].is_nan() && in_rect(n))
        .count();
    fill_nodata(&mut z, nx);
    if let Some(n) = z.iter().position(|v| !height_ok(*v)) {
        errors.push(FieldError::new(
            at,
            format!(
                "the ground at cell ({}, {}) is {}: heights must be within ±{MAX_HEIGHT_M} m",
                n % nx,
                n / nx,
                z[n]
            ),
        ));
        return None;
    }
    let lo = z.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let datum = spec.datum_m.unwrap_or((lo / cell).floor() * cell);
    let above = LAYERS_ABOVE_GROUND.max((HEADROOM_M / cell).ceil() as u64);
    let fitted = (((hi - datum) / cell).ceil().max(0.0) as u64).saturating_add(above);
    let info = DemInfo {
        format: raster.format.to_string(),
        crs: format!("EPSG:{}", raster.crs.epsg()),
        size: [raster.width, raster.height],
        pixel_size_m: raster.pixel_size_m(origin.lat),
        window: [window.c0, window.r0, window.cols, window.rows],
        vertical_datum: "orthometric".into(),
        nodata_cells_partial: partial,
        nodata_cells_filled: filled,
    };
    Some(Grid {
        at,
        width: nx as u64,
        height: ny as u64,
        layers: spec.layers.unwrap_or(fitted),
        cell_size_m: cell,
        datum_m: datum,
        ground: Ground::Heights(Cow::Owned(z)),
        origin: Some(origin),
        dem: Some(info),
    })
}

/// The raster of the file, from its base64; why not pushed to `errors`.
fn read_raster(file: DemFile<'_>, errors: &mut Vec<FieldError>) -> Option<GeoRaster> {
    match file {
        DemFile::GeoTiff(text) => {
            let bytes = decode_base64(text, "/map/geotiff", errors)?;
            parse_geotiff(bytes)
                .map_err(|e| errors.push(FieldError::new("/map/geotiff", e.to_string())))
                .ok()
        }
        DemFile::Hgt(hgt) => {
            let corner = match (&hgt.name, hgt.corner) {
                (_, Some(c)) => {
                    let whole =
                        |v: f64, lo: f64, hi: f64| v.fract() == 0.0 && (lo..=hi).contains(&v);
                    if whole(c.lat, -90.0, 89.0) && whole(c.lon, -180.0, 179.0) {
                        Some((c.lat, c.lon))
                    } else {
                        errors.push(FieldError::new(
                            "/map/hgt/corner",
                            "lat and lon must be whole degrees, lat −90 … 89 and lon −180 … 179",
                        ));
                        None
                    }
                }
                (Some(name), None) => corner_of_name(name)
                    .map(|(lat, lon)| (f64::from(lat), f64::from(lon)))
                    .map_err(|e| errors.push(FieldError::new("/map/hgt/name", e.to_string())))
                    .ok(),
                (None, None) => {
                    errors.push(FieldError::new(
                        "/map/hgt",
                        "give the tile's name (N46E007.hgt) or its corner {lat, lon}",
                    ));
                    None
                }
            };
            let bytes = decode_base64(&hgt.data, "/map/hgt/data", errors)?;
            let (lat, lon) = corner?;
            parse_hgt(bytes, lat, lon)
                .map_err(|e| errors.push(FieldError::new("/map/hgt/data", e.to_string())))
                .ok()
        }
    }
}

/// The bytes of base64 text (standard alphabet, padding optional, line breaks allowed).
fn decode_base64(text: &str, at: &str, errors: &mut Vec<FieldError>) -> Option<Vec<u8>> {
    let engine = GeneralPurpose::new(
        &base64::alphabet::STANDARD,
        GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent),
    );
    let decoded = if text.bytes().any(|b| b.is_ascii_whitespace()) {
        let packed: Vec<u8> = text.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
        engine.decode(packed)
    } else {
        engine.decode(text)
    };
    decoded
        .map_err(|e| {
            errors.push(FieldError::new(
                at,
                format!("not base64 (RFC 4648, standard alphabet): {e}"),
            ))
        })
        .ok()
}

/// The local frame's origin and the area's ring in it (when the area gives one).
/// A GeoJSON area without `map.origin` sets the origin `margin` south-west of its
/// bounding box's corner; an area in metres is in the frame of `map.origin`, by
/// default the DEM's south-west corner.
fn frame(
    spec: &MapSpec,
    area: Option<&AreaSpec>,
    raster: &GeoRaster,
    margin: f64,
) -> (GeoOrigin, Option<Vec<[f64; 2]>>) {
    let lon_lat: Option<Vec<[f64; 2]>> = area
        .filter(|a| a.polygon.is_none())
        .and_then(|a| a.coordinates.as_ref())
        .and_then(|rings| rings.first())
        .map(|ring| {
            ring.iter()
                .filter(|p| p.len() >= 2 && p[0].is_finite() && p[1].is_finite())
                .map(|p| [p[0], p[1]])
                .collect()
        })
        .filter(|r: &Vec<[f64; 2]>| {
            r.len() >= 3 && r.iter().all(|p| p[0].abs() <= 180.0 && p[1].abs() < 89.9)
        });
    if let Some(ring) = lon_lat {
        let origin = spec.origin.unwrap_or_else(|| {
            let sw = GeoOrigin {
                lon: ring.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min),
                lat: ring.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min),
            };
            let [lon, lat] = sw.to_lon_lat(-margin, -margin);
            GeoOrigin { lat, lon }
        });
        let local = ring.iter().map(|p| origin.to_local(p[0], p[1])).collect();
        return (origin, Some(local));
    }
    let origin = spec.origin.unwrap_or_else(|| south_west(raster));
    let local = area
        .and_then(|a| a.polygon.clone())
        .filter(|r| r.len() >= 3 && r.iter().all(|p| p[0].is_finite() && p[1].is_finite()));
    (origin, local)
}

/// The raster's south-west corner (the edge of its corner pixel).
fn south_west(raster: &GeoRaster) -> GeoOrigin {
    let r = if raster.dy < 0.0 {
        raster.height as f64 - 0.5
    } else {
        -0.5
    };
    let [x, y] = raster.crs_of(-0.5, r);
    let [lon, lat] = raster.crs.to_lon_lat(x, y);
    GeoOrigin { lat, lon }
}

/// The rectangle of the frame the ground is needed over: the area's bounding box
/// grown by `margin`, or without an area the raster's extent; cut at x, y ≥ 0.
fn needed(raster: &GeoRaster, origin: &GeoOrigin, ring: Option<&[[f64; 2]]>, margin: f64) -> Rect {
    let corners;
    let (points, grow) = match ring {
        Some(r) => (r, margin),
        None => {
            let (w, h) = (raster.width as f64 - 0.5, raster.height as f64 - 0.5);
            corners = [[-0.5, -0.5], [w, -0.5], [-0.5, h], [w, h]].map(|[c, r]| {
                let [x, y] = raster.crs_of(c, r);
                let [lon, lat] = raster.crs.to_lon_lat(x, y);
                origin.to_local(lon, lat)
            });
            (&corners[..], 0.0)
        }
    };
    let (lo, hi) = crate::terrain::map::bbox(points);
    Rect {
        x0: (lo[0] - grow).max(0.0),
        y0: (lo[1] - grow).max(0.0),
        x1: (hi[0] + grow).max(0.0),
        y1: (hi[1] + grow).max(0.0),
    }
}

/// Why the resampled ground cannot be used: no data at all, or cells inside the
/// area without data; `None` when it can.
fn nodata_under(
    z: &[f64],
    nx: usize,
    cell: f64,
    ring: Option<&[[f64; 2]]>,
    origin: &GeoOrigin,
) -> Option<String> {
    if z.iter().all(|v| v.is_nan()) {
        return Some("the DEM holds only NoData where the map lies".into());
    }
    let ring = ring?;
    let centre = |n: usize| {
        [
            ((n % nx) as f64 + 0.5) * cell,
            ((n / nx) as f64 + 0.5) * cell,
        ]
    };
    let under: Vec<usize> = (0..z.len())
        .filter(|&n| z[n].is_nan() && crate::geometry::inside_ring(ring, centre(n)))
        .collect();
    let first = *under.first()?;
    let [x, y] = centre(first);
    let [lon, lat] = origin.to_lon_lat(x, y);
    Some(format!(
        "{} cells of {cell} m inside the area lie over the DEM's NoData (the first at x = {x:.0} m, y = {y:.0} m; lon {lon:.6}, lat {lat:.6}): fill the voids (e.g. gdal_fillnodata) or move the area",
        under.len()
    ))
}
