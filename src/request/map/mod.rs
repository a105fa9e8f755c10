//! The map: one function per source of terrain (an elevation array, the synthetic
//! generator, an ESRI ASCII grid, a GeoTIFF or SRTM tile), each giving the [`Grid`] it describes, and one
//! shared tail that checks the grid's sizes, builds the [`Map`] and blocks the
//! obstacles.

mod dem;
mod elevation;
mod esri;
mod synthetic;

use std::borrow::Cow;

use crate::terrain::dem::DemInfo;
use crate::terrain::{synthetic_elevation, GeoOrigin, Map, MapError, SyntheticTerrain};

pub use dem::AreaHint;

use super::limits::{Limits, MAX_HEIGHT_M, MIN_CELLS_PER_AXIS};
use super::obstacles::check_obstacles;
use super::wire::MapSpec;
use super::{FieldError, InvalidRequest};

/// Where the terrain comes from: exactly one source per map.
enum Source<'a> {
    /// `elevation_m` with its sizes.
    Elevation(&'a [f64]),
    /// `synthetic`.
    Synthetic(&'a SyntheticTerrain),
    /// `esri_ascii`.
    EsriAscii(&'a str),
    /// `geotiff` or `hgt`.
    Dem(dem::DemFile<'a>),
}

impl<'a> Source<'a> {
    /// The map's one source; `None` when it gives none or several.
    fn of(spec: &'a MapSpec) -> Option<Self> {
        let dem = match (&spec.geotiff, &spec.hgt) {
            (None, None) => None,
            (Some(text), None) => Some(dem::DemFile::GeoTiff(text)),
            (None, Some(hgt)) => Some(dem::DemFile::Hgt(hgt)),
            _ => return None,
        };
        match (&spec.elevation_m, &spec.synthetic, &spec.esri_ascii, dem) {
            (Some(heights), None, None, None) => Some(Self::Elevation(heights)),
            (None, Some(terrain), None, None) => Some(Self::Synthetic(terrain)),
            (None, None, Some(text), None) => Some(Self::EsriAscii(text)),
            (None, None, None, Some(file)) => Some(Self::Dem(file)),
            _ => None,
        }
    }
}

/// The grid a source describes, before its sizes are checked against the limits.
struct Grid<'a> {
    /// Where errors in its sizes are reported (`/map`, `/map/synthetic`).
    at: &'static str,
    width: u64,
    height: u64,
    layers: u64,
    cell_size_m: f64,
    datum_m: f64,
    ground: Ground<'a>,
    /// The georeference the source sets (a DEM's frame); `None`: the request's.
    origin: Option<GeoOrigin>,
    /// Where a DEM file's ground came from.
    dem: Option<DemInfo>,
}

/// The ground heights of a grid: given, or generated once the sizes are known to fit.
enum Ground<'a> {
    /// Row-major heights at cell centres, row 0 southmost.
    Heights(Cow<'a, [f64]>),
    /// The synthetic terrain generator's.
    Synthetic(&'a SyntheticTerrain),
}

impl MapSpec {
    /// Check the map alone and build it, as [`PlanRequest::parse`] does (errors point
    /// under `/map`): for showing a request's terrain before its area and settings
    /// are complete.
    ///
    /// [`PlanRequest::parse`]: super::PlanRequest::parse
    pub fn parse(&self, limits: &Limits) -> Result<Map, InvalidRequest> {
        let mut errors = Vec::new();
        match parse_map(self, None, limits, &mut errors) {
            Some(map) if errors.is_empty() => Ok(map),
            _ if errors.is_empty() => Err(InvalidRequest(vec![FieldError::new(
                "/map",
                "the map cannot be built",
            )])),
            _ => Err(InvalidRequest(errors)),
        }
    }
}

/// The request's map with its obstacles blocked; every error is pushed to `errors`.
/// A DEM file is placed and cropped by `hint` (the request's area), or read whole.
pub(super) fn parse_map(
    spec: &MapSpec,
    hint: Option<AreaHint<'_>>,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> Option<Map> {
    let before = errors.len();
    let source = Source::of(spec);
    if source.is_none() {
        errors.push(FieldError::new(
            "/map",
            "give exactly one of elevation_m (with width, height, layers, cell_size_m), synthetic, esri_ascii, geotiff or hgt",
        ));
    }
    check_placement(spec, errors);
    let grid = source.and_then(|source| match source {
        Source::Elevation(heights) => elevation::grid(spec, heights, errors),
        Source::Synthetic(terrain) => synthetic::grid(spec, terrain, errors),
        Source::EsriAscii(text) => esri::grid(spec, text, limits, errors),
        Source::Dem(file) => dem::grid(spec, file, hint, limits, errors),
    });
    let fits = grid
        .as_ref()
        .is_some_and(|g| check_sizes(g.width, g.height, g.layers, g.at, limits, errors));
    let map = grid
        .filter(|_| fits && errors.len() == before)
        .and_then(|g| build(g, spec.origin, errors));
    let obstacles = check_obstacles(&spec.obstacles, "/map/obstacles", limits, errors);
    let mut map = map.filter(|_| errors.len() == before)?;
    for (_, obstacle) in obstacles {
        map.add_obstacle(obstacle);
    }
    Some(map)
}

/// The georeference and the vertical datum, whichever the source.
fn check_placement(spec: &MapSpec, errors: &mut Vec<FieldError>) {
    if spec.origin.is_some_and(|o| !o.is_valid()) {
        errors.push(FieldError::new(
            "/map/origin",
            "lat must be within ±89.9° and lon within ±180°",
        ));
    }
    if let Some(d) = spec.datum_m {
        if !(d.is_finite() && d.abs() <= MAX_HEIGHT_M) {
            errors.push(FieldError::new(
                "/map/datum_m",
                format!("must be a finite height within ±{MAX_HEIGHT_M} m"),
            ));
        }
    }
}

/// The map of a grid whose sizes fit: its ground generated if need be.
fn build(grid: Grid<'_>, origin: Option<GeoOrigin>, errors: &mut Vec<FieldError>) -> Option<Map> {
    let elevation = match grid.ground {
        Ground::Heights(heights) => heights.into_owned(),
        Ground::Synthetic(terrain) => synthetic_elevation(terrain),
    };
    let built = Map::new(
        grid.width as usize,
        grid.height as usize,
        grid.layers as usize,
        grid.cell_size_m,
        grid.datum_m,
        elevation,
    );
    match built {
        Ok(map) => Some(map.with_origin(grid.origin.or(origin)).with_dem(grid.dem)),
        Err(e) => {
            let pointer = match &e {
                MapError::ElevationCount { .. } => "/map/elevation_m".to_string(),
                MapError::NonFinite { index } => format!("/map/elevation_m/{index}"),
                MapError::BadSize { .. } => "/map".to_string(),
            };
            errors.push(FieldError::new(pointer, e.to_string()));
            None
        }
    }
}

/// Whether a grid of `w × h × l` cells fits `limits`; if not, why is pushed to
/// `errors` at `at` (`{at}/width` … for an axis under two cells).
pub(super) fn check_sizes(
    w: u64,
    h: u64,
    l: u64,
    at: &str,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> bool {
    let mut ok = true;
    for (name, v) in [("width", w), ("height", h), ("layers", l)] {
        if v < MIN_CELLS_PER_AXIS {
            errors.push(FieldError::new(
                format!("{at}/{name}"),
                format!("{name} must be at least {MIN_CELLS_PER_AXIS}, got {v}"),
            ));
            ok = false;
        }
    }
    // u64 × u64 fits u128; a third factor may not, and past the limit the exact
    // count does not matter.
    let columns = (w as u128) * (h as u128);
    let cells = columns.saturating_mul(l as u128);
    if ok && columns > limits.max_columns as u128 {
        errors.push(FieldError::new(
            at,
            format!(
                "{w} × {h} = {columns} columns, more than the limit of {}",
                limits.max_columns
            ),
        ));
        ok = false;
    }
    if ok && cells > limits.max_cells as u128 {
        errors.push(FieldError::new(
            at,
            format!(
                "{w} × {h} × {l} = {cells} cells, more than the limit of {}",
                limits.max_cells
            ),
        ));
        ok = false;
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three axes near u64::MAX overflow even u128: the count saturates and the grid
    /// is refused as over the limit, never a panic.
    #[test]
    fn sizes_beyond_any_integer_are_refused_as_over_the_limit() {
        let mut errors = Vec::new();
        let big = 1u64 << 63;
        assert!(!check_sizes(
            2,
            2,
            big,
            "/map",
            &Limits::default(),
            &mut errors
        ));
        assert!(!check_sizes(
            big,
            big,
            big,
            "/map",
            &Limits::default(),
            &mut errors
        ));
        assert_eq!(errors.len(), 2, "{errors:?}");
        assert!(errors.iter().all(|e| e.pointer == "/map"), "{errors:?}");
        assert!(errors
            .iter()
            .all(|e| e.message.contains("more than the limit")));
    }
}
