//! What a plan answers: the result bodies and the reports they are made of.

pub(crate) mod schema;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::coverage::Band;
use crate::terrain::{GeoOrigin, Map};

/// A cost with the angle that gave it (one row cell of the paper's Table I).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CostAngle {
    /// Ct(α) in metres.
    pub cost_m: f64,
    /// α in degrees.
    pub alpha_deg: f64,
}

/// DE statistics over every evaluated individual (the paper's Table I).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DeReport {
    /// Objective evaluations (population × generations).
    pub evaluations: usize,
    /// Lowest cost.
    pub best: CostAngle,
    /// Highest cost.
    pub worst: CostAngle,
    /// Median cost (the lower middle individual) and its α.
    pub median: CostAngle,
    /// Mean cost, and the mean α: circular on a full turn, arithmetic on a partial range.
    pub mean: CostAngle,
    /// Individuals per generation.
    pub population: usize,
    /// Generations, the initial one included.
    pub generations: usize,
    /// The seed used.
    pub seed: u64,
}

/// Which stage of the angle search gave the reported α.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum OptimumSource {
    /// DE's best was not beaten by the scan (it was then refined within its basin).
    De,
    /// The deterministic scan found a lower Ct than DE.
    Scan,
}

/// The global optimum of Ct over the angle range, and how it was found: DE (the
/// paper's method, its statistics in `de`), then a deterministic scan of Ct on a
/// uniform grid and on both sides of every angle where Ct breaks (the band count
/// changes, a boundary tip crosses a strip boundary, the bands are parallel to an
/// edge), each promising local minimum refined by golden section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OptimumReport {
    /// The stage whose α is reported.
    pub found_by: OptimumSource,
    /// The reported α (degrees), the same as the result's `alpha_deg`.
    pub alpha_deg: f64,
    /// Ct at α (m), the same as the result's `cost_m`.
    pub cost_m: f64,
    /// How much DE's best cost is above the optimum's, as a fraction of it (0 when
    /// DE found the optimum). With `params.home` both are of the mission estimate
    /// (`mission_estimate_m`), the objective then, as are `de`'s statistics.
    pub de_excess: f64,
    /// Ct evaluations of the scan and the refinements, DE's not included.
    pub evaluations: usize,
    /// Angles where Ct breaks, each sampled on both sides.
    pub breakpoints: usize,
    /// Local minima of the samples refined by golden section.
    pub refined: usize,
    /// The scan's grid step (degrees).
    pub grid_step_deg: f64,
    /// Most Ct evaluations the scan may make, from the polygon's size
    /// (`plan::angle::scan_budget`; 0 in results written before it was reported).
    #[serde(default)]
    pub evaluation_budget: usize,
    /// The budget cut the scan short (breakpoints merged, basins left unrefined):
    /// only then may α miss the optimum by more than 0.01 %. Areas of a few hundred
    /// vertices never reach it.
    #[serde(default)]
    pub cut_short: bool,
}

/// Flight-level adherence of the returned path against the ideal path
/// ground(x, y) + L_w (the paper's Fig. 11), at every path point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FlightLevelReport {
    /// L_w (m).
    pub target_m: f64,
    /// Mean |z − (ground + L_w)| (m).
    pub mean_abs_error_m: f64,
    /// Largest |z − (ground + L_w)| (m).
    pub max_abs_error_m: f64,
    /// Root mean square of z − (ground + L_w) (m).
    pub rms_error_m: f64,
    /// Smallest z − ground (m).
    pub min_clearance_m: f64,
    /// Steepest climb or descent between consecutive path points, in degrees from
    /// the horizontal; at most `params.max_climb_deg` when the request bounds it.
    pub max_climb_deg: f64,
}

/// How well the flight covers the area.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CoverageReport {
    /// The area's size (m²).
    pub area_m2: f64,
    /// Fraction of the area inside the camera footprint (the path's x–y track
    /// buffered by D/2); for a zigzag-only answer, of the zigzag.
    pub covered_fraction: f64,
    /// Zigzag length (bands and arcs) outside the area, for concave areas (m).
    pub zigzag_outside_m: f64,
}

/// Wall-clock milliseconds per stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Timings {
    /// Checking the request and building the map.
    pub validate: f64,
    /// Differential Evolution.
    pub de: f64,
    /// The deterministic angle search after DE (the scan and its refinements).
    #[serde(default)]
    pub optimum: f64,
    /// FM² as a whole (the four steps below).
    pub fm2: f64,
    /// W0 and the 2D velocity map.
    pub velocity: f64,
    /// Algorithm 1's flight-level speeds.
    pub flight_level: f64,
    /// Arrival times from the goal.
    pub arrival: f64,
    /// Gradient descent and terrain following.
    pub descent: f64,
    /// Adherence and coverage.
    pub metrics: f64,
    /// Everything.
    pub total: f64,
}

/// The grid the plan ran on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GridReport {
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Layers.
    pub layers: usize,
    /// Cell edge (m).
    pub cell_size_m: f64,
    /// Bottom of layer 0 (m).
    pub datum_m: f64,
    /// Edge of the cells FM² planned on (m): `cell_size_m`, or a finer grid resampled
    /// bilinearly from the map over the corridor's box when the band spacing and the
    /// corridor need smaller cells (`cell_size_m` over an odd whole number).
    pub planning_cell_size_m: f64,
    /// The DEM file the map was resampled from (`map.geotiff`, `map.hgt`): its CRS,
    /// the pixels read, NoData met, and the heights' vertical datum (orthometric).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dem: Option<crate::terrain::dem::DemInfo>,
}

/// The zigzag and DE part of a plan (the answer of `/v1/zigzag`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ZigzagResult {
    /// The band angle α* (degrees from east towards north).
    pub alpha_deg: f64,
    /// Ct(α*) (m): bands plus arcs.
    pub cost_m: f64,
    /// The flown zigzag: band ends with the arcs sampled, [x, y] in metres.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub zigzag: Vec<[f64; 2]>,
    /// The bands, in flight order.
    #[schema(value_type = Vec<Object>)]
    pub bands: Vec<Band>,
    /// Band spacing D (m).
    pub band_spacing_m: f64,
    /// DE statistics.
    pub de: DeReport,
    /// The global optimum of Ct and the stage that found it.
    pub optimum: OptimumReport,
    /// Coverage of the area by the zigzag's footprint.
    pub coverage: CoverageReport,
    /// The area, in the local frame.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub area: Vec<[f64; 2]>,
    /// The map's georeference, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub origin: Option<GeoOrigin>,
    /// With `params.home`: the order the zigzag is flown in, the shortest mission of
    /// the four (`zigzag`, `bands` and `cost_m` are of that order).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub flight_order: Option<crate::coverage::FlightOrder>,
    /// With `params.home`: Ct plus both transit legs as straight lines in the plane,
    /// what the angle search minimised (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mission_estimate_m: Option<f64>,
    /// Stage timings (ms).
    pub timings_ms: Timings,
}

/// A whole plan (DESIGN §2's result body).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlanResult {
    /// The band angle α* (degrees from east towards north).
    pub alpha_deg: f64,
    /// Ct(α*) (m): bands plus arcs.
    pub cost_m: f64,
    /// The flown zigzag: band ends with the arcs sampled, [x, y] in metres.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub zigzag: Vec<[f64; 2]>,
    /// The bands, in flight order.
    #[schema(value_type = Vec<Object>)]
    pub bands: Vec<Band>,
    /// Band spacing D (m).
    pub band_spacing_m: f64,
    /// The FM² path, [x, y, z] in metres (z in the map's vertical datum).
    #[schema(value_type = Vec<Vec<f64>>)]
    pub path: Vec<[f64; 3]>,
    /// Length of the path in 3D (m).
    pub path_length_m: f64,
    /// DE statistics.
    pub de: DeReport,
    /// The global optimum of Ct and the stage that found it; absent from a replan
    /// that has no plan of its own to report it from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimum: Option<OptimumReport>,
    /// Flight-level adherence.
    pub flight_level: FlightLevelReport,
    /// Coverage of the area by the path's footprint.
    pub coverage: CoverageReport,
    /// The path simplified into the waypoints of the mission files.
    #[schema(value_type = schema::Waypoints)]
    pub waypoints: crate::export::waypoints::Waypoints,
    /// Columns of the corridor W0.
    pub corridor_columns: usize,
    /// Cells FM² solved on: the corridor's box times the layers the path can use.
    pub fm2_cells: usize,
    /// The grid.
    pub grid: GridReport,
    /// The area, in the local frame.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub area: Vec<[f64; 2]>,
    /// The map's georeference, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub origin: Option<GeoOrigin>,
    /// With `params.home`: the transit legs from home to the zigzag and back, in 3D.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transit: Option<super::TransitReport>,
    /// With `params.home`: the whole mission's length, `transit.out_m` +
    /// `path_length_m` + `transit.back_m` (m, 3D).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mission_length_m: Option<f64>,
    /// Stage timings (ms).
    pub timings_ms: Timings,
    /// With a camera: the photos along the path, and the GSD, overlaps and footprint
    /// coverage they achieve.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub survey: Option<super::survey::SurveyReport>,
    /// With a fleet: the vehicles, each with its share of the bands and its sorties;
    /// `path` and `waypoints` then join the vehicles' survey paths in band order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fleet: Option<super::fleet::FleetReport>,
    /// With holes or no-fly zones: what was covered and left out, the cells and the
    /// connections between them, and the check against the zones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exclusions: Option<super::exclusions::ExclusionReport>,
}

impl Timings {
    /// Count the request's check, which took `validate_ms`, in `validate` and `total`.
    pub fn add_validate(&mut self, validate_ms: f64) {
        self.validate = validate_ms;
        self.total += validate_ms;
    }
}

/// The grid's sizes, as reported, with `refine` planning cells per map cell along
/// each axis (`Params::refine`).
pub fn grid_report(map: &Map, refine: usize) -> GridReport {
    GridReport {
        width: map.width(),
        height: map.height(),
        layers: map.layers(),
        cell_size_m: map.cell_size(),
        datum_m: map.datum(),
        planning_cell_size_m: map.cell_size() / refine.max(1) as f64,
        dem: map.dem().cloned(),
    }
}

/// Flight-level adherence of `points` against ground(x, y) + `level`.
pub fn adherence(map: &Map, level: f64, points: &[[f64; 3]]) -> FlightLevelReport {
    let n = points.len().max(1) as f64;
    let (mut sum_abs, mut sum_sq, mut max_abs, mut min_clear) = (0.0, 0.0, 0.0f64, f64::INFINITY);
    for p in points {
        let ground = map.ground(p[0], p[1]);
        let err = p[2] - (ground + level);
        sum_abs += err.abs();
        sum_sq += err * err;
        max_abs = max_abs.max(err.abs());
        min_clear = min_clear.min(p[2] - ground);
    }
    FlightLevelReport {
        target_m: level,
        mean_abs_error_m: sum_abs / n,
        max_abs_error_m: max_abs,
        rms_error_m: (sum_sq / n).sqrt(),
        min_clearance_m: if min_clear.is_finite() {
            min_clear
        } else {
            0.0
        },
        max_climb_deg: crate::fm2::max_climb_deg(points),
    }
}
