//! The one home of the numbers a request is checked against: the deployment's
//! [`Limits`] with their defaults, the ranges of map values, and the planner's
//! defaults (the paper's, §V).
//!
//! Differential Evolution keeps its defaults and ranges with the optimiser
//! ([`DeSettings::default`], [`DeSettings::problems`]): a request's `params.de` is
//! checked by them.
//!
//! [`DeSettings::default`]: crate::optimize::DeSettings
//! [`DeSettings::problems`]: crate::optimize::DeSettings::problems

use std::ops::RangeInclusive;

/// Default limit on grid cells (width × height × layers).
pub const DEFAULT_MAX_CELLS: u64 = 1 << 28;
/// Default most columns (width × height) of a map.
pub const DEFAULT_MAX_COLUMNS: u64 = 1 << 22;
/// Default most cells FM² may solve on (the corridor's box × usable layers).
pub const DEFAULT_MAX_FM2_CELLS: u64 = 16_000_000;
/// Default most vertices in the area polygon and in each obstacle.
pub const DEFAULT_MAX_VERTICES: usize = 10_000;
/// Default most obstacles of one request.
pub const DEFAULT_MAX_OBSTACLES: usize = 1_000;
/// Most holes of the area, and most no-fly zones, of one request: a thousand tiny
/// holes plan; each ring also counts against the vertex limit.
pub const MAX_RINGS: usize = 2_000;
/// Default most DE evaluations (population × generations) of one request.
pub const DEFAULT_MAX_DE_EVALUATIONS: u64 = 1_000_000;

/// Limits a deployment puts on requests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest grid, in cells (width × height × layers). The map itself costs memory
    /// per column; FM² costs it per cell of the corridor's window (`max_fm2_cells`).
    pub max_cells: u64,
    /// Most columns (width × height): the terrain arrays hold ~24 bytes a column.
    pub max_columns: u64,
    /// Most cells FM² may solve on (the corridor's box times the usable layers),
    /// ~40 bytes a cell.
    pub max_fm2_cells: u64,
    /// Most vertices in the area polygon and in each obstacle.
    pub max_vertices: usize,
    /// Most obstacles.
    pub max_obstacles: usize,
    /// Most DE evaluations (population × generations).
    pub max_evaluations: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_cells: DEFAULT_MAX_CELLS,
            max_columns: DEFAULT_MAX_COLUMNS,
            max_fm2_cells: DEFAULT_MAX_FM2_CELLS,
            max_vertices: DEFAULT_MAX_VERTICES,
            max_obstacles: DEFAULT_MAX_OBSTACLES,
            max_evaluations: DEFAULT_MAX_DE_EVALUATIONS,
        }
    }
}

/// Heights (ground, datum) beyond ±100 km are no terrain, and would overflow the
/// layer arithmetic of the map (a layer index is `height / cell` as an integer).
pub const MAX_HEIGHT_M: f64 = 100_000.0;

/// Cell sizes (m): from a centimetre to 10 km.
pub const CELL_SIZE_M: RangeInclusive<f64> = 0.01..=10_000.0;

/// What a cell size outside [`CELL_SIZE_M`] is told.
pub(super) const CELL_SIZE_RANGE: &str = "must be a number of metres from 0.01 to 10000";

/// A grid needs at least this many cells along each axis.
pub const MIN_CELLS_PER_AXIS: u64 = 2;

/// Whether `c` is a usable cell size (m).
pub(super) fn cell_size_ok(c: f64) -> bool {
    c.is_finite() && CELL_SIZE_M.contains(&c)
}

/// Whether `z` is a usable height (m).
pub(super) fn height_ok(z: f64) -> bool {
    z.is_finite() && z.abs() <= MAX_HEIGHT_M
}

/// Area coordinates (m, in the local frame) lie within ±this: beyond the widest map
/// the default limits allow (half of [`DEFAULT_MAX_COLUMNS`] cells of 10 km along
/// one axis, 2.1 × 10¹⁰ m), so a vertex out of it lies off every map. It is refused
/// before any geometry is done on it (products of such coordinates overflow the
/// area and intersection tests).
pub const MAX_COORDINATE_M: f64 = 1e11;

/// Largest exponent p1 or p2 of the velocity map: each lies in (0, 10]. The paper
/// uses 0.5 and 1.3; beyond 10 the speeds w^p underflow towards the speed floor
/// everywhere but at the corridor's centre, and the map says nothing more.
pub const MAX_EXPONENT: f64 = 10.0;

/// Largest speed of the velocity map: `w_max` lies in (0, 1] (W is a normalised
/// speed).
pub const MAX_W_MAX: f64 = 1.0;

/// The waypoint tolerance lies in [0, max(flight level, this many cells)]: a
/// simplified mission may stray from the path by no more than it flies above the
/// ground, or than a few cells of the grid the path was planned on.
pub const MAX_WAYPOINT_TOLERANCE_CELLS: f64 = 4.0;

/// The largest waypoint tolerance (m) for `flight_level_m` over cells of `cell_m`.
pub fn max_waypoint_tolerance_m(flight_level_m: f64, cell_m: f64) -> f64 {
    flight_level_m.max(MAX_WAYPOINT_TOLERANCE_CELLS * cell_m)
}

/// Band spacing D, the camera's footprint width (m).
pub const DEFAULT_BAND_SPACING_M: f64 = 80.0;
/// Flight level L_w above the ground (m).
pub const DEFAULT_FLIGHT_LEVEL_M: f64 = 10.0;
/// Exponent p1 of the velocity map on the flight layer.
pub const DEFAULT_P1: f64 = 0.5;
/// Exponent p2 of the velocity map elsewhere.
pub const DEFAULT_P2: f64 = 1.3;
/// Largest speed of the velocity map W.
pub const DEFAULT_W_MAX: f64 = 0.5;
/// Range of the band angle α (degrees): a full turn.
pub const DEFAULT_ANGLE_RANGE_DEG: [f64; 2] = [0.0, 360.0];

/// The corridor's half width for band spacing `d`: a quarter of it, halfway between
/// the zigzag and the corridor's limit of D/2.
pub fn default_corridor_radius_m(band_spacing_m: f64) -> f64 {
    band_spacing_m / 4.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::{DeSettings, MIN_POPULATION};
    use crate::request::{DeSpec, ParamsSpec};
    use utoipa::PartialSchema;

    /// Asserts that the documentation of `field` in `schema` contains `text`.
    fn says(schema: &utoipa::openapi::RefOr<utoipa::openapi::Schema>, field: &str, text: String) {
        let schema = serde_json::to_value(schema).unwrap();
        let doc = schema["properties"][field]["description"]
            .as_str()
            .unwrap_or_default();
        assert!(doc.contains(&text), "{field}: {doc:?} should say {text:?}");
    }

    #[test]
    fn every_map_the_default_limits_allow_lies_within_the_coordinate_range() {
        let widest = (DEFAULT_MAX_COLUMNS / MIN_CELLS_PER_AXIS) as f64 * CELL_SIZE_M.end();
        assert!(widest < MAX_COORDINATE_M, "{widest}");
    }

    /// The wire types' documentation (and so the OpenAPI document) states the
    /// defaults in words: it must say what the constants are.
    #[test]
    fn the_documented_defaults_are_the_constants() {
        let params = ParamsSpec::schema();
        says(
            &params,
            "band_spacing_m",
            format!("default {DEFAULT_BAND_SPACING_M} m"),
        );
        says(
            &params,
            "flight_level_m",
            format!("default {DEFAULT_FLIGHT_LEVEL_M} m"),
        );
        says(&params, "p1", format!("default {DEFAULT_P1}"));
        says(&params, "p2", format!("default {DEFAULT_P2}"));
        says(&params, "w_max", format!("default {DEFAULT_W_MAX}"));
        says(&params, "p1", format!("in (0, {MAX_EXPONENT}]"));
        says(&params, "p2", format!("in (0, {MAX_EXPONENT}]"));
        says(&params, "w_max", format!("in (0, {MAX_W_MAX}]"));
        says(
            &params,
            "waypoint_tolerance_m",
            format!("the larger of the flight level and {MAX_WAYPOINT_TOLERANCE_CELLS} cells"),
        );
        let [lo, hi] = DEFAULT_ANGLE_RANGE_DEG;
        says(&params, "angle_range_deg", format!("default [{lo}, {hi}]"));
        says(&params, "corridor_radius_m", "default D/4".into());
        assert_eq!(default_corridor_radius_m(80.0), 20.0);

        let de = DeSpec::schema();
        let paper = DeSettings::default();
        says(&de, "population", format!("default {}", paper.population));
        says(&de, "population", format!("at least {MIN_POPULATION}"));
        says(&de, "generations", format!("default {}", paper.generations));
        says(&de, "f", format!("default {}", paper.f));
        says(&de, "cr", format!("default {}", paper.cr));
        says(&de, "seed", format!("default {}", paper.seed));
    }
}
