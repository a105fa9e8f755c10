//! The pipeline: a checked request in, a plan out (DESIGN §1), with progress and
//! cancellation through [`Control`].

use std::time::Instant;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::control::{Cancelled, Control, Stage};
use crate::coverage::{self, Band, Zigzag};
use crate::fm2::{self, Fm2Error, Fm2Settings, Fm2Timings};
use crate::optimize::{self, Boundary, Bounds, DeError, Evaluation};
use crate::request::{FieldError, InvalidRequest, Limits, Mission, PlanRequest};
use crate::terrain::GeoOrigin;

/// Arcs are drawn with points at most this many metres apart (and the corridor is
/// rasterised from them): a fraction of the smallest sensible cell.
const ARC_STEP_M: f64 = 2.0;

/// Why a plan failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Values in the request are unusable (each with its JSON pointer).
    #[error(transparent)]
    Invalid(#[from] InvalidRequest),
    /// The request is valid but no path exists (start in rock, corridor cut off, …).
    #[error("{message}")]
    Infeasible {
        /// The field to change, as a JSON pointer.
        pointer: String,
        /// What is wrong.
        message: String,
    },
    /// Cancelled at a checkpoint.
    #[error("cancelled")]
    Cancelled,
}

impl From<Cancelled> for PlanError {
    fn from(_: Cancelled) -> Self {
        Self::Cancelled
    }
}

impl PlanError {
    /// The field errors, for a problem document.
    pub fn field_errors(&self) -> Vec<FieldError> {
        match self {
            Self::Invalid(InvalidRequest(errors)) => errors.clone(),
            Self::Infeasible { pointer, message } => {
                vec![FieldError::new(pointer.clone(), message.clone())]
            }
            Self::Cancelled => Vec::new(),
        }
    }
}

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
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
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
    /// Coverage of the area by the zigzag's footprint.
    pub coverage: CoverageReport,
    /// The area, in the local frame.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub area: Vec<[f64; 2]>,
    /// The map's georeference, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub origin: Option<GeoOrigin>,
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
    /// Flight-level adherence.
    pub flight_level: FlightLevelReport,
    /// Coverage of the area by the path's footprint.
    pub coverage: CoverageReport,
    /// The path simplified into the waypoints of the mission files.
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
    /// Stage timings (ms).
    pub timings_ms: Timings,
}

/// FM²'s settings from a request's checked parameters and the deployment's limits.
pub fn fm2_settings(p: &crate::request::Params, limits: &Limits) -> Fm2Settings {
    Fm2Settings {
        flight_level_m: p.flight_level_m,
        p1: p.p1,
        p2: p.p2,
        corridor_radius_m: p.corridor_radius_m,
        w_max: p.w_max,
        speed_floor: 1e-3,
        max_cells: limits.max_fm2_cells,
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Parse and plan: the whole pipeline of DESIGN §1.
pub fn plan(
    request: &PlanRequest,
    limits: &Limits,
    control: &Control,
) -> Result<PlanResult, PlanError> {
    plan_and_keep(request, limits, control).map(|(result, _)| result)
}

/// [`plan`], also giving back the parsed request (a held job keeps it for replans).
pub fn plan_and_keep(
    request: &PlanRequest,
    limits: &Limits,
    control: &Control,
) -> Result<(PlanResult, Mission), PlanError> {
    let t0 = Instant::now();
    control.report(Stage::Validate, 0.0);
    let problem = request.parse(limits)?;
    let validate = ms(t0);
    control.report(Stage::Validate, 1.0);
    let zz = best_zigzag(&problem, control)?;
    let p = &problem.params;
    let settings = fm2_settings(p, limits);
    let t = Instant::now();
    let path = fm2::plan_path(&problem.map, &zz.zigzag, &settings, control).map_err(fm2_error)?;
    let fm2_ms = ms(t);

    let t = Instant::now();
    let flight_level = adherence(&problem.map, p.flight_level_m, &path.points);
    let waypoints = crate::export::waypoints::simplify_path(
        &problem.map,
        &path.points,
        p.flight_level_m,
        p.waypoint_tolerance_m,
    );
    let xy: Vec<[f64; 2]> = path.points.iter().map(|p| [p[0], p[1]]).collect();
    let (area_m2, covered_fraction) =
        coverage::footprint_coverage(problem.area.vertices(), &xy, p.band_spacing_m / 2.0);
    let path_length_m = path
        .points
        .windows(2)
        .map(|w| {
            ((w[1][0] - w[0][0]).powi(2)
                + (w[1][1] - w[0][1]).powi(2)
                + (w[1][2] - w[0][2]).powi(2))
            .sqrt()
        })
        .sum();
    let metrics = ms(t);
    control.report(Stage::Done, 1.0);
    let Fm2Timings {
        velocity,
        flight_level: flight_level_ms,
        arrival,
        descent,
    } = path.timings;
    let map = &problem.map;
    let result = PlanResult {
        alpha_deg: zz.alpha_deg,
        cost_m: zz.cost_m,
        zigzag: zz.zigzag,
        bands: zz.bands,
        band_spacing_m: p.band_spacing_m,
        path: path.points,
        path_length_m,
        de: zz.de,
        flight_level,
        coverage: CoverageReport {
            area_m2,
            covered_fraction,
            zigzag_outside_m: zz.coverage.zigzag_outside_m,
        },
        waypoints,
        corridor_columns: path.corridor_columns,
        fm2_cells: path.window_cells,
        grid: grid_report(map),
        area: zz.area,
        origin: zz.origin,
        timings_ms: Timings {
            validate,
            de: zz.timings_ms.de,
            fm2: fm2_ms,
            velocity,
            flight_level: flight_level_ms,
            arrival,
            descent,
            metrics: metrics + zz.timings_ms.metrics,
            total: ms(t0),
        },
    };
    Ok((result, problem))
}

/// Parse, then DE and the zigzag only (no FM²).
pub fn plan_zigzag(
    request: &PlanRequest,
    limits: &Limits,
    control: &Control,
) -> Result<ZigzagResult, PlanError> {
    let t0 = Instant::now();
    let problem = request.parse(limits)?;
    let validate = ms(t0);
    let mut zz = best_zigzag(&problem, control)?;
    let t = Instant::now();
    // The footprint of the flown zigzag; arcs at 8 segments each keep the band ends
    // exact and the buffer cheap.
    let coarse = coverage::zigzag(problem.area.vertices(), zz.alpha_deg, zz.band_spacing_m)
        .polyline(f64::INFINITY);
    let (area_m2, covered_fraction) =
        coverage::footprint_coverage(problem.area.vertices(), &coarse, zz.band_spacing_m / 2.0);
    zz.coverage.area_m2 = area_m2;
    zz.coverage.covered_fraction = covered_fraction;
    zz.timings_ms.metrics += ms(t);
    zz.timings_ms.validate = validate;
    zz.timings_ms.total = ms(t0);
    control.report(Stage::Done, 1.0);
    Ok(zz)
}

/// DE over α on a checked problem, then the zigzag at α* and how much of it lies
/// outside the area (its footprint coverage is left at 0: a plan measures the
/// path's, [`plan_zigzag`] the zigzag's).
pub fn best_zigzag(problem: &Mission, control: &Control) -> Result<ZigzagResult, PlanError> {
    let p = &problem.params;
    let polygon = problem.area.vertices();
    let d = p.band_spacing_m;
    let [lo, hi] = p.angle_range_deg;
    let bounds = Bounds {
        lo: vec![lo],
        hi: vec![hi],
        // A full turn is periodic; a partial range (the paper's [1°, 89°]) has walls.
        boundary: if hi - lo >= 360.0 {
            Boundary::Wrap
        } else {
            Boundary::Midpoint
        },
    };
    let t = Instant::now();
    let outcome = optimize::minimize(
        |x: &[f64]| coverage::cost(polygon, x[0], d),
        &bounds,
        &p.de,
        control,
    )
    .map_err(|e| match e {
        DeError::Cancelled => PlanError::Cancelled,
        other => PlanError::Infeasible {
            pointer: "/params/de".into(),
            message: other.to_string(),
        },
    })?;
    let de_ms = ms(t);
    let stats = outcome.statistics();
    let row = |e: &Evaluation| CostAngle {
        cost_m: e.cost,
        alpha_deg: e.x[0],
    };
    let mut mean = row(&stats.mean);
    if bounds.boundary == Boundary::Wrap {
        mean.alpha_deg = circular_mean_deg(outcome.evaluations.iter().map(|e| e.x[0]), lo);
    }
    let de = DeReport {
        evaluations: outcome.evaluations.len(),
        best: row(&stats.best),
        worst: row(&stats.worst),
        median: row(&stats.median),
        mean,
        population: p.de.population,
        generations: p.de.generations,
        seed: p.de.seed,
    };
    let t = Instant::now();
    let alpha = outcome.best.x[0];
    let zz: Zigzag = coverage::zigzag(polygon, alpha, d);
    let line = zz.polyline(ARC_STEP_M);
    let (outside, _) = coverage::outside_length(polygon, &line);
    Ok(ZigzagResult {
        alpha_deg: alpha,
        cost_m: zz.cost_m,
        zigzag: line,
        bands: zz.bands,
        band_spacing_m: d,
        de,
        coverage: CoverageReport {
            area_m2: problem.area.area(),
            covered_fraction: 0.0,
            zigzag_outside_m: outside,
        },
        area: polygon.to_vec(),
        origin: problem.map.origin().copied(),
        timings_ms: Timings {
            de: de_ms,
            metrics: ms(t),
            ..Timings::default()
        },
    })
}

/// The circular mean of angles (degrees), placed in [lo, lo + 360). On a full turn
/// the arithmetic mean is meaningless: 350° and 10° would average to 180°.
fn circular_mean_deg(angles: impl Iterator<Item = f64>, lo: f64) -> f64 {
    let (s, c) = angles.fold((0.0, 0.0), |(s, c), a| {
        let r = a.to_radians();
        (s + r.sin(), c + r.cos())
    });
    let mean = s.atan2(c).to_degrees();
    lo + (mean - lo).rem_euclid(360.0)
}

fn fm2_error(e: Fm2Error) -> PlanError {
    let pointer = match &e {
        Fm2Error::Cancelled => return PlanError::Cancelled,
        Fm2Error::LeavesMap { .. } | Fm2Error::TooLarge { .. } => "/area/polygon",
        Fm2Error::Blocked { .. } => "/params/flight_level_m",
        Fm2Error::CorridorCut { .. } => "/params/corridor_radius_m",
        Fm2Error::Descent(_) => "",
    };
    PlanError::Infeasible {
        pointer: pointer.into(),
        message: e.to_string(),
    }
}

/// The grid's sizes, as reported.
pub fn grid_report(map: &crate::terrain::Map) -> GridReport {
    GridReport {
        width: map.width(),
        height: map.height(),
        layers: map.layers(),
        cell_size_m: map.cell_size(),
        datum_m: map.datum(),
    }
}

/// Flight-level adherence of `points` against ground(x, y) + `level`.
pub fn adherence(map: &crate::terrain::Map, level: f64, points: &[[f64; 3]]) -> FlightLevelReport {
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
    }
}

#[cfg(test)]
mod tests {
    use super::circular_mean_deg;

    #[test]
    fn circular_mean_wraps_around_north() {
        let m = circular_mean_deg([350.0, 10.0, 0.0].into_iter(), 0.0);
        assert!(m.abs() < 1e-9 || (m - 360.0).abs() < 1e-9, "{m}");
        let m = circular_mean_deg([80.0, 100.0].into_iter(), 0.0);
        assert!((m - 90.0).abs() < 1e-9);
        let m = circular_mean_deg([350.0, 340.0].into_iter(), 0.0);
        assert!((m - 345.0).abs() < 1e-9);
    }
}
