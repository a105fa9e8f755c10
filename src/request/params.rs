//! The planner's settings: defaults filled in (see [`limits`](super::limits)) and
//! every value checked, against the map where it must fit it.

use crate::optimize::{DeError, DeSettings, MIN_POPULATION};
use crate::terrain::Map;

use super::limits::{
    default_corridor_radius_m, max_waypoint_tolerance_m, Limits, DEFAULT_ANGLE_RANGE_DEG,
    DEFAULT_BAND_SPACING_M, DEFAULT_FLIGHT_LEVEL_M, DEFAULT_P1, DEFAULT_P2, DEFAULT_W_MAX,
    MAX_EXPONENT, MAX_WAYPOINT_TOLERANCE_CELLS, MAX_W_MAX,
};
use super::wire::{DeSpec, ParamsSpec};
use super::FieldError;

/// Checked planner settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Band spacing D (m).
    pub band_spacing_m: f64,
    /// Flight level L_w (m).
    pub flight_level_m: f64,
    /// Exponent on the flight layer.
    pub p1: f64,
    /// Exponent elsewhere.
    pub p2: f64,
    /// Corridor half width (m).
    pub corridor_radius_m: f64,
    /// Largest speed of W.
    pub w_max: f64,
    /// Range of α (degrees), lo < hi, hi − lo ≤ 360.
    pub angle_range_deg: [f64; 2],
    /// DE settings.
    pub de: DeSettings,
    /// Waypoint simplification tolerance (m).
    pub waypoint_tolerance_m: f64,
    /// Planning cells per DEM cell along each axis (odd; 1 plans on the DEM's grid),
    /// chosen from the band spacing and the corridor by [`refinement`].
    pub refine: usize,
    /// Steepest climb or descent of the path (degrees), when bounded.
    pub max_climb_deg: Option<f64>,
    /// Take-off and landing point in the local frame, when the mission has one.
    pub home: Option<[f64; 2]>,
    /// Height of the transit legs above the ground (m); the flight level by default.
    pub transit_agl_m: f64,
    /// Ground speed (m/s), when given.
    pub speed_mps: Option<f64>,
    /// The survey camera and what it gives, when a camera is given.
    pub survey: Option<super::camera::Survey>,
    /// Most items of a mission file, when bounded.
    pub max_mission_items: Option<usize>,
}

/// The request's settings, checked: every error pushed to `errors`. Without a
/// `map` (it was invalid) the checks against it are skipped and no settings come
/// back.
pub(super) fn parse_params(
    spec: &ParamsSpec,
    map: Option<&Map>,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> Option<Params> {
    let before = errors.len();
    let survey = super::survey::parse_survey(spec, map, errors);
    let speed_mps = super::survey::speed(spec.speed_mps, errors);
    let max_mission_items = super::survey::max_items(spec.max_mission_items, errors);
    let mut positive = |v: Option<f64>, default: f64, name: &str| -> f64 {
        let v = v.unwrap_or(default);
        if !(v.is_finite() && v > 0.0) {
            errors.push(FieldError::new(
                format!("/params/{name}"),
                format!("must be a positive finite number, got {v}"),
            ));
        }
        v
    };
    let d = positive(
        spec.band_spacing_m.or(survey.band_spacing_m),
        DEFAULT_BAND_SPACING_M,
        "band_spacing_m",
    );
    let level = positive(
        spec.flight_level_m.or(survey.flight_level_m),
        DEFAULT_FLIGHT_LEVEL_M,
        "flight_level_m",
    );
    let p1 = positive(spec.p1, DEFAULT_P1, "p1");
    let p2 = positive(spec.p2, DEFAULT_P2, "p2");
    let w_max = positive(spec.w_max, DEFAULT_W_MAX, "w_max");
    let radius = positive(
        spec.corridor_radius_m,
        default_corridor_radius_m(d),
        "corridor_radius_m",
    );
    for (v, name) in [(p1, "p1"), (p2, "p2")] {
        if v.is_finite() && v > MAX_EXPONENT {
            errors.push(FieldError::new(
                format!("/params/{name}"),
                format!("must be in (0, {MAX_EXPONENT}], got {v}"),
            ));
        }
    }
    // The checks between values mean something only once each value does.
    let mut refine = 1;
    if errors.len() == before {
        refine = check_fm2_values(d, level, radius, w_max, map, limits, errors);
    }
    let max_climb_deg = spec.max_climb_deg;
    if let Some(v) = max_climb_deg.filter(|v| !(v.is_finite() && *v > 0.0 && *v < 90.0)) {
        errors.push(FieldError::new(
            "/params/max_climb_deg",
            format!("must be in (0, 90) degrees from the horizontal, got {v}"),
        ));
    }
    let home = super::home::parse_home(spec.home.as_ref(), map, errors);
    let transit_agl_m = super::home::parse_transit_agl(spec.transit_agl_m, level, map, errors);
    let angle_range_deg = angle_range(spec.angle_range_deg, errors);
    let waypoint_tolerance_m = waypoint_tolerance(spec.waypoint_tolerance_m, map, level, errors);
    let de = de_settings(spec.de.as_ref(), limits, errors);
    if errors.len() > before {
        return None;
    }
    Some(Params {
        band_spacing_m: d,
        flight_level_m: level,
        p1,
        p2,
        corridor_radius_m: radius,
        w_max,
        angle_range_deg,
        de,
        waypoint_tolerance_m: waypoint_tolerance_m?,
        refine,
        max_climb_deg,
        home,
        transit_agl_m,
        speed_mps,
        survey: survey.survey,
        max_mission_items,
    })
}

/// W's largest speed, and the band spacing, corridor and flight level against the
/// map's cells and height; the planning grid's refinement (1 without a map).
fn check_fm2_values(
    d: f64,
    level: f64,
    radius: f64,
    w_max: f64,
    map: Option<&Map>,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> usize {
    if w_max > MAX_W_MAX {
        errors.push(FieldError::new(
            "/params/w_max",
            format!("must be in (0, {MAX_W_MAX}], got {w_max}"),
        ));
    }
    let Some(map) = map else { return 1 };
    let c = map.cell_size();
    let top = map.max_elevation() + level;
    if top >= map.ceiling() {
        errors.push(FieldError::new(
            "/params/flight_level_m",
            format!(
                "the highest ground ({:.1} m) plus the flight level ({level} m) reaches the top of the grid ({:.1} m): add layers or lower the flight level",
                map.max_elevation(),
                map.ceiling()
            ),
        ));
    }
    if radius >= d / 2.0 {
        errors.push(FieldError::new(
            "/params/corridor_radius_m",
            format!(
                "{radius} m must be below D/2 ({} m), or neighbouring bands' corridors touch",
                d / 2.0
            ),
        ));
        return 1;
    }
    let m = refinement(d, radius, c);
    let most = (limits.max_fm2_cells as f64).sqrt();
    if m as f64 > most {
        errors.push(FieldError::new(
            "/params/band_spacing_m",
            format!(
                "{d} m with a corridor radius of {radius} m needs planning cells of {:.4} m, {m} per {c} m DEM cell along each axis: a single DEM cell would hold more than the FM² cell limit of {} (--max-fm2-cells)",
                c / m as f64,
                limits.max_fm2_cells
            ),
        ));
        return 1;
    }
    m
}

/// Planning cells per DEM cell of edge `c` for band spacing `d` and corridor radius
/// `radius` (< d/2). The DEM's own cells (1) when the corridor fits them as it must
/// (DESIGN §1.4: a radius of at least a cell and below D/2 minus a cell, so D over
/// 4 cells), so a request that planned before plans the same. Otherwise the smallest
/// odd m whose cells c/m are at most D/8, half the radius and half of D/2 − radius:
/// the paper's proportions (D = 80 m, radius 20 m on 10 m cells) kept for the
/// default radius D/4. Odd, so the DEM's cell centres are planning cell centres (see
/// [`PlanningGrid`](crate::fm2::PlanningGrid)).
pub fn refinement(d: f64, radius: f64, c: f64) -> usize {
    if d > 4.0 * c && radius >= c && radius < d / 2.0 - c {
        return 1;
    }
    let cell = (d / 8.0).min(radius / 2.0).min((d / 2.0 - radius) / 2.0);
    let m = (c / cell).ceil().clamp(1.0, usize::MAX as f64 / 4.0) as usize;
    if m % 2 == 0 {
        m + 1
    } else {
        m
    }
}

/// The range of α: lo < hi and at most a full turn.
fn angle_range(given: Option<[f64; 2]>, errors: &mut Vec<FieldError>) -> [f64; 2] {
    let range = given.unwrap_or(DEFAULT_ANGLE_RANGE_DEG);
    if !(range[0].is_finite() && range[1].is_finite())
        || range[0] >= range[1]
        || range[1] - range[0] > 360.0
    {
        errors.push(FieldError::new(
            "/params/angle_range_deg",
            format!(
                "must be [lo, hi] with lo < hi and hi − lo ≤ 360, got [{}, {}]",
                range[0], range[1]
            ),
        ));
    }
    range
}

/// The waypoint tolerance; its default and its bound depend on the map's cells, so
/// without a map only a given one is checked, for its sign (and `None` comes back).
fn waypoint_tolerance(
    given: Option<f64>,
    map: Option<&Map>,
    level: f64,
    errors: &mut Vec<FieldError>,
) -> Option<f64> {
    let tolerance = given
        .or_else(|| map.map(|m| crate::export::waypoints::default_tolerance(m.cell_size())))?;
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        errors.push(FieldError::new(
            "/params/waypoint_tolerance_m",
            format!("must be a non-negative number of metres, got {tolerance}"),
        ));
        return Some(tolerance);
    }
    let Some(map) = map else {
        return Some(tolerance);
    };
    let most = max_waypoint_tolerance_m(level, map.cell_size());
    if level.is_finite() && tolerance > most {
        errors.push(FieldError::new(
            "/params/waypoint_tolerance_m",
            format!(
                "{tolerance} m is more than the larger of the flight level and {MAX_WAYPOINT_TOLERANCE_CELLS} cells ({most} m)"
            ),
        ));
    }
    Some(tolerance)
}

/// DE's settings: the optimiser's defaults for what is not given, its own ranges,
/// and the deployment's limit on evaluations.
fn de_settings(spec: Option<&DeSpec>, limits: &Limits, errors: &mut Vec<FieldError>) -> DeSettings {
    let paper = DeSettings::default();
    let spec = spec.cloned().unwrap_or_default();
    let population = spec.population.unwrap_or(paper.population as u64);
    let generations = spec.generations.unwrap_or(paper.generations as u64);
    let de = DeSettings {
        population: usize::try_from(population).unwrap_or(usize::MAX),
        generations: usize::try_from(generations).unwrap_or(usize::MAX),
        f: spec.f.unwrap_or(paper.f),
        cr: spec.cr.unwrap_or(paper.cr),
        seed: spec.seed.unwrap_or(paper.seed),
    };
    errors.extend(de.problems().into_iter().map(de_field_error));
    if (population as u128) * (generations as u128) > limits.max_evaluations as u128 {
        errors.push(FieldError::new(
            "/params/de",
            format!(
                "population × generations exceeds the limit of {} evaluations",
                limits.max_evaluations
            ),
        ));
    }
    de
}

/// A DE setting out of range, at its field under `/params/de`.
fn de_field_error(e: DeError) -> FieldError {
    match e {
        DeError::PopulationTooSmall { population } => FieldError::new(
            "/params/de/population",
            format!("must be at least {MIN_POPULATION}, got {population}"),
        ),
        DeError::NoGenerations => FieldError::new("/params/de/generations", "must be at least 1"),
        DeError::MutationFactor { f } => {
            FieldError::new("/params/de/f", format!("must be in (0, 2], got {f}"))
        }
        DeError::CrossoverRate { cr } => {
            FieldError::new("/params/de/cr", format!("must be in [0, 1], got {cr}"))
        }
        other => FieldError::new("/params/de", other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::refinement;

    #[test]
    fn the_planning_cell_is_the_dems_while_the_corridor_fits_it_and_finer_otherwise() {
        // The paper's proportions and anything the DEM's cells held before: 1.
        assert_eq!(refinement(80.0, 20.0, 10.0), 1);
        assert_eq!(refinement(45.0, 11.25, 10.0), 1);
        // D = 40 m on 10 m cells: D/8 = 5 m → 10/3 m cells (3 is odd).
        assert_eq!(refinement(40.0, 10.0, 10.0), 3);
        // D = 30 m on a 30 m DEM: 3.75 m → 8, made odd: 9, cells of 3.33 m.
        assert_eq!(refinement(30.0, 7.5, 30.0), 9);
        // A radius close to D/2 leaves a thin gap between corridors: the cell fits
        // half of it, (25 − 20) / 2 = 2.5 m → 4, odd: 5.
        assert_eq!(refinement(50.0, 20.0, 10.0), 5);
        // A radius under a DEM cell: half of it.
        assert_eq!(refinement(80.0, 4.0, 10.0), 5);
        for (d, r, c) in [(40.0, 10.0, 10.0), (30.0, 7.5, 30.0), (50.0, 20.0, 10.0)] {
            let m = refinement(d, r, c);
            let cell = c / m as f64;
            assert!(m % 2 == 1 && cell <= d / 8.0 && r >= cell && r < d / 2.0 - cell);
        }
    }
}
