//! The pipeline: a checked [`Mission`] in, a plan out (DESIGN §1), with progress and
//! cancellation through [`Control`].

pub mod angle;
mod error;
pub mod exclusions;
pub mod fleet;
pub mod mission_fit;
pub mod photos;
mod result;
pub mod survey;
pub mod transit;

use std::time::Instant;

use crate::control::{elapsed_ms, Control, Stage};
use crate::coverage::{self, Zigzag};
use crate::fm2::{self, Fm2Settings, Fm2Timings};
use crate::request::{InvalidRequest, Limits, Mission, Params, PlanRequest};

pub use error::{Infeasible, PlanError};
/// The schema mirrors of the result's export types.
pub(crate) use result::schema as result_schema;
pub use result::{
    adherence, grid_report, CostAngle, CoverageReport, DeReport, FlightLevelReport, GridReport,
    OptimumReport, OptimumSource, PlanResult, Timings, ZigzagResult,
};
pub use transit::TransitReport;

/// Arcs are drawn with points at most this many metres apart (and the corridor is
/// rasterised from them): a fraction of the smallest sensible cell.
const ARC_STEP_M: f64 = 2.0;

/// FM²'s settings from a request's checked parameters and the deployment's limits.
pub fn fm2_settings(p: &Params, limits: &Limits) -> Fm2Settings {
    Fm2Settings {
        flight_level_m: p.flight_level_m,
        p1: p.p1,
        p2: p.p2,
        corridor_radius_m: p.corridor_radius_m,
        w_max: p.w_max,
        speed_floor: 1e-3,
        max_cells: limits.max_fm2_cells,
        refine: p.refine,
        max_climb_deg: p.max_climb_deg,
    }
}

/// The path's waypoints, simplified on the grid FM² planned on: its free space is
/// the one the path keeps to (a finer grid's free cells lie partly in the map's
/// blocked ones), and its ground is the map's.
fn simplify_on_planning_grid(
    path: &fm2::Fm2Path,
    map: &crate::terrain::Map,
    p: &Params,
    control: &Control,
) -> Result<crate::export::waypoints::Waypoints, crate::control::Cancelled> {
    use crate::export::waypoints::simplify_path_in;
    let (level, tolerance) = (p.flight_level_m, p.waypoint_tolerance_m);
    let Some(grid) = &path.planning else {
        return simplify_path_in(map, &path.points, level, tolerance, control);
    };
    let local: Vec<[f64; 3]> = path.points.iter().map(|q| grid.to_local(*q)).collect();
    let mut w = simplify_path_in(&grid.map, &local, level, tolerance, control)?;
    for q in &mut w.points {
        *q = grid.to_map(*q);
    }
    Ok(w)
}

/// Check `request` into its mission, reported as [`Stage::Validate`]; with the time
/// it took (ms), for the result's `timings_ms.validate`.
pub fn validate(
    request: &PlanRequest,
    limits: &Limits,
    control: &Control,
) -> Result<(Mission, f64), InvalidRequest> {
    let t = Instant::now();
    control.report(Stage::Validate, 0.0);
    let mission = request.parse(limits)?;
    control.report(Stage::Validate, 1.0);
    Ok((mission, elapsed_ms(t)))
}

/// The whole pipeline of DESIGN §1 on a request as it arrives: [`validate`], then
/// [`plan`].
pub fn plan_request(
    request: &PlanRequest,
    limits: &Limits,
    control: &Control,
) -> Result<PlanResult, PlanError> {
    let (mission, validate_ms) = validate(request, limits, control)?;
    let mut result = plan(&mission, limits, control)?;
    result.timings_ms.add_validate(validate_ms);
    Ok(result)
}

/// Plan a checked mission: DE over α, FM² along the best zigzag, and the metrics.
/// `timings_ms.validate` is left at 0 (see [`Timings::add_validate`]).
pub fn plan(
    mission: &Mission,
    limits: &Limits,
    control: &Control,
) -> Result<PlanResult, PlanError> {
    if let Some(fleet) = &mission.fleet {
        return fleet::plan_fleet(mission, fleet, limits, control);
    }
    let t0 = Instant::now();
    let ex = exclusions::prepare(mission);
    let (zz, excluded) = match &ex {
        Some(ex) => {
            let (zz, cells) = exclusions::best_zigzag(mission, ex, control)?;
            (zz, Some((mission, ex, cells)))
        }
        None => (best_zigzag(mission, control)?, None),
    };
    let map = ex.as_ref().map_or(&mission.map, |e| &e.blocked);
    let along = (map, &mission.area, &mission.params);
    plan_along(along, zz, excluded, limits, control, t0)
}

/// Holes and no-fly zones as [`plan`] met them: the mission, its exclusions and the
/// cells chosen with the zigzag.
pub(crate) type Excluded<'a> = (
    &'a Mission,
    &'a exclusions::Exclusions,
    exclusions::CellPlan,
);

/// The plan of a mission along a zigzag chosen already (`zz`: its polyline, bands,
/// flight order and estimate): FM², the legs with `params.home`, the waypoints and
/// the metrics. With `excluded`, the cells are flown and the path checked against
/// the zones. `t0` is when the plan began, for `timings_ms.total`.
pub(crate) fn plan_along(
    scene: (&crate::terrain::Map, &crate::request::AreaPolygon, &Params),
    zz: ZigzagResult,
    excluded: Option<Excluded<'_>>,
    limits: &Limits,
    control: &Control,
    t0: Instant,
) -> Result<PlanResult, PlanError> {
    plan_along_with(scene, zz, excluded, limits, None, control, t0)
}

/// [`plan_along`] with the legs by descent on `field` when given (one arrival field
/// from home for all of a fleet vehicle's legs, [`transit::HomeField`]).
pub(crate) fn plan_along_with(
    (map, area, p): (&crate::terrain::Map, &crate::request::AreaPolygon, &Params),
    zz: ZigzagResult,
    excluded: Option<Excluded<'_>>,
    limits: &Limits,
    field: Option<&transit::HomeField>,
    control: &Control,
    t0: Instant,
) -> Result<PlanResult, PlanError> {
    let settings = fm2_settings(p, limits);
    let t = Instant::now();
    let path = match &excluded {
        Some((_, _, cells)) => exclusions::plan_path(map, cells, &settings, control)?,
        None => fm2::plan_path(map, &zz.zigzag, &settings, control)?,
    };
    let fm2_ms = elapsed_ms(t);

    // The legs first: their items count against `params.max_mission_items`.
    let transit = match (p.home, zz.flight_order, zz.mission_estimate_m) {
        (Some(home), Some(order), Some(estimate)) => Some(transit::plan_transit(
            map,
            p,
            limits,
            home,
            (order, estimate),
            (&path, field),
            control,
        )?),
        _ => None,
    };
    let t = Instant::now();
    let flight_level = adherence(map, p.flight_level_m, &path.points);
    let survey = match &p.survey {
        Some(s) => Some(survey::survey_report(
            map,
            area.vertices(),
            &path.points,
            &zz.bands,
            s,
            p.speed_mps,
            control,
        )?),
        None => None,
    };
    let waypoints = if survey.is_none() && p.max_mission_items.is_none() {
        simplify_on_planning_grid(&path, map, p, control)?
    } else {
        let legs = transit.as_ref().map_or(0, TransitReport::mission_items);
        let count = |w: &crate::export::waypoints::Waypoints| {
            crate::export::triggers::item_count(w, survey.as_ref()) + legs
        };
        mission_fit::fit(&path, map, p, survey.as_ref(), count, control)?.map_err(|e| {
            InvalidRequest(vec![crate::request::FieldError::new(
                "/params/max_mission_items",
                e.to_string(),
            )])
        })?
    };
    let xy: Vec<[f64; 2]> = path.points.iter().map(|p| [p[0], p[1]]).collect();
    let exclusions = match excluded {
        Some((mission, ex, cells)) => {
            let flat = |l: &[[f64; 3]]| l.iter().map(|p| [p[0], p[1]]).collect::<Vec<_>>();
            let mut lines = vec![xy.clone(), flat(&waypoints.points)];
            if let Some(t) = &transit {
                lines.extend(
                    [&t.out, &t.back, &t.out_waypoints, &t.back_waypoints].map(|l| flat(l)),
                );
            }
            Some(exclusions::report(mission, ex, cells, &lines)?)
        }
        None => None,
    };
    let (area_m2, covered_fraction) = match &exclusions {
        Some(e) if e.area_to_cover_m2 > 0.0 => {
            (e.area_to_cover_m2, e.covered_m2 / e.area_to_cover_m2)
        }
        _ => coverage::footprint_coverage(area.vertices(), &xy, p.band_spacing_m / 2.0, control)?,
    };
    let path_length_m = crate::geometry::length3(&path.points);
    let metrics = elapsed_ms(t);
    let mission_length_m = transit.as_ref().map(|t| t.out_m + path_length_m + t.back_m);
    control.report(Stage::Done, 1.0);
    let Fm2Timings {
        velocity,
        flight_level: flight_level_ms,
        arrival,
        descent,
    } = path.timings;
    Ok(PlanResult {
        alpha_deg: zz.alpha_deg,
        cost_m: zz.cost_m,
        zigzag: zz.zigzag,
        bands: zz.bands,
        band_spacing_m: p.band_spacing_m,
        path: path.points,
        path_length_m,
        de: zz.de,
        optimum: Some(zz.optimum),
        flight_level,
        coverage: CoverageReport {
            area_m2,
            covered_fraction,
            zigzag_outside_m: zz.coverage.zigzag_outside_m,
        },
        waypoints,
        corridor_columns: path.corridor_columns,
        fm2_cells: path.window_cells,
        grid: grid_report(map, p.refine),
        area: zz.area,
        origin: zz.origin,
        transit,
        mission_length_m,
        timings_ms: Timings {
            validate: 0.0,
            de: zz.timings_ms.de,
            optimum: zz.timings_ms.optimum,
            fm2: fm2_ms,
            velocity,
            flight_level: flight_level_ms,
            arrival,
            descent,
            metrics: metrics + zz.timings_ms.metrics,
            total: elapsed_ms(t0),
        },
        survey,
        fleet: None,
        exclusions,
    })
}

/// DE and the zigzag only (no FM²) on a request as it arrives: checked (timed, not
/// reported as a stage), then [`plan_zigzag`].
pub fn zigzag_request(
    request: &PlanRequest,
    limits: &Limits,
    control: &Control,
) -> Result<ZigzagResult, PlanError> {
    let t = Instant::now();
    let mission = request.parse(limits)?;
    let validate_ms = elapsed_ms(t);
    let mut result = plan_zigzag(&mission, control)?;
    result.timings_ms.add_validate(validate_ms);
    Ok(result)
}

/// DE and the zigzag of a checked mission, with the zigzag's footprint coverage.
pub fn plan_zigzag(mission: &Mission, control: &Control) -> Result<ZigzagResult, PlanError> {
    let t0 = Instant::now();
    let mut zz = best_zigzag(mission, control)?;
    let t = Instant::now();
    // The footprint of the flown zigzag; arcs at 8 segments each keep the band ends
    // exact and the buffer cheap.
    let (flown, _) = transit::flown_zigzag(
        mission.area.vertices(),
        zz.alpha_deg,
        zz.band_spacing_m,
        mission.params.home,
    );
    let coarse = flown.polyline(f64::INFINITY);
    let (area_m2, covered_fraction) = coverage::footprint_coverage(
        mission.area.vertices(),
        &coarse,
        zz.band_spacing_m / 2.0,
        control,
    )?;
    zz.coverage.area_m2 = area_m2;
    zz.coverage.covered_fraction = covered_fraction;
    zz.timings_ms.metrics += elapsed_ms(t);
    zz.timings_ms.total = elapsed_ms(t0);
    control.report(Stage::Done, 1.0);
    Ok(zz)
}

/// The band angle on a checked mission ([`angle::search`]: DE, then the global
/// optimum), then the zigzag at α* and how much of it lies outside the area (its
/// footprint coverage is left at 0: a plan measures the path's, [`plan_zigzag`] the
/// zigzag's).
pub fn best_zigzag(mission: &Mission, control: &Control) -> Result<ZigzagResult, PlanError> {
    let polygon = mission.area.vertices();
    let d = mission.params.band_spacing_m;
    let found = angle::search(polygon, &mission.params, control)?;
    let t = Instant::now();
    let alpha = found.alpha_deg;
    let (zz, order): (Zigzag, _) = transit::flown_zigzag(polygon, alpha, d, mission.params.home);
    let line = zz.polyline(ARC_STEP_M);
    control.checkpoint()?;
    let (outside, _) = coverage::outside_length(polygon, &line, control)?;
    let mut optimum = found.optimum;
    if order.is_some() {
        // The search minimised the mission; the report keeps Ct of the flown zigzag.
        optimum.cost_m = zz.cost_m;
    }
    Ok(ZigzagResult {
        alpha_deg: alpha,
        cost_m: zz.cost_m,
        zigzag: line,
        bands: zz.bands,
        band_spacing_m: d,
        de: found.de,
        optimum,
        coverage: CoverageReport {
            area_m2: mission.area.area(),
            covered_fraction: 0.0,
            zigzag_outside_m: outside,
        },
        area: polygon.to_vec(),
        origin: mission.map.origin().copied(),
        flight_order: order.map(|o| o.0),
        mission_estimate_m: order.map(|o| o.1),
        timings_ms: Timings {
            de: found.de_ms,
            optimum: found.optimum_ms,
            metrics: elapsed_ms(t),
            ..Timings::default()
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fm2::Fm2Error;
    use crate::optimize::DeSettings;
    use crate::request::AreaPolygon;
    use crate::terrain::Map;
    use std::time::Duration;

    /// A corridor over the FM² cell limit is refused from the zigzag's box right
    /// after DE ([`fm2::check_window_size`], FM²'s first step once the start and goal
    /// are known free), without rasterising the corridor: diagonal bands on a large grid
    /// would otherwise cost a scan of most of the map per band first.
    #[test]
    fn a_corridor_too_large_for_fm2_is_refused_right_after_de() {
        let n = 1500;
        let map = Map::new(n, n, 20, 1.0, 0.0, vec![0.0; n * n]).unwrap();
        let area = AreaPolygon::parse(
            &[
                [50.0, 50.0],
                [1450.0, 50.0],
                [1450.0, 1450.0],
                [50.0, 1450.0],
            ],
            "/area/polygon",
            100,
        )
        .unwrap();
        let params = Params {
            band_spacing_m: 10.0,
            flight_level_m: 5.0,
            p1: 0.5,
            p2: 1.3,
            corridor_radius_m: 2.5,
            w_max: 0.5,
            angle_range_deg: [44.0, 46.0],
            de: DeSettings {
                population: 8,
                generations: 2,
                ..DeSettings::default()
            },
            waypoint_tolerance_m: 0.25,
            refine: 1,
            max_climb_deg: None,
            home: None,
            transit_agl_m: 5.0,
            speed_mps: None,
            survey: None,
            max_mission_items: None,
        };
        let mission = Mission {
            map,
            area,
            params,
            holes: Vec::new(),
            no_fly: Vec::new(),
            fleet: None,
        };
        let limits = Limits {
            max_fm2_cells: 1_000_000,
            ..Limits::default()
        };
        let t = Instant::now();
        let err = plan(&mission, &limits, &Control::new()).unwrap_err();
        let took = t.elapsed();
        match err {
            PlanError::Infeasible(Infeasible::Fm2(Fm2Error::TooLarge { cells, limit, .. })) => {
                assert_eq!(limit, 1_000_000);
                assert!(cells > 1400 * 1400 * 5, "{cells}");
            }
            other => panic!("{other:?}"),
        }
        assert!(took < Duration::from_secs(2), "refused after {took:?}");
    }
}
