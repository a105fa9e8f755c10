//! A mission from a home point (`params.home`): the zigzag flown in the order that
//! makes the whole mission shortest, and the transit legs home → first band and
//! last band → home planned in 3D with FM² through the same map, at
//! `params.transit_agl_m` above the ground.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::control::Control;
use crate::coverage::{self, FlightOrder, Zigzag};
use crate::export::waypoints::{simplify_path_in, Waypoints};
use crate::fm2::{self, ArrivalField, Fm2Error, Fm2Path, Fm2Settings};
use crate::request::{Limits, Params};
use crate::terrain::Map;

use super::{adherence, FlightLevelReport, PlanError};

/// The transit corridor's half width is at least this many cells ...
pub const TRANSIT_MIN_RADIUS_CELLS: f64 = 10.0;

/// ... and at least this fraction of the leg's length: wide enough to go round an
/// obstacle or a hill on the straight line rather than over it.
pub const TRANSIT_RADIUS_FRACTION: f64 = 0.25;

/// The leg from home to the zigzag, as errors name it.
pub const LEG_OUT: &str = "from home to the first band";
/// The leg from the zigzag to home, as errors name it.
pub const LEG_BACK: &str = "from the last band to home";

/// The transit legs of a mission with a home.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TransitReport {
    /// Home: [x, y] in metres and the ground's height there (m, the map's datum).
    #[schema(value_type = Vec<f64>)]
    pub home: [f64; 3],
    /// Height of the legs above the ground (m).
    pub agl_m: f64,
    /// Length of the leg from home (at `agl_m` over it) to the zigzag's start (m, 3D).
    pub out_m: f64,
    /// Length of the leg from the zigzag's end back over home (m, 3D).
    pub back_m: f64,
    /// The order the zigzag is flown in: the shortest mission of the four.
    #[schema(value_type = Object)]
    pub order: FlightOrder,
    /// What the angle search minimised at the reported α: Ct plus both legs as
    /// straight lines in the plane (m).
    pub estimate_m: f64,
    /// Half width of the corridor each leg was planned in (m).
    pub corridor_radius_m: f64,
    /// Height above the ground along both legs against `agl_m` (the last metres of
    /// each leg change height to and from the flight level).
    pub flight_level: FlightLevelReport,
    /// Cells FM² solved on for both legs.
    pub fm2_cells: usize,
    /// Wall-clock time of both legs' FM² and simplification (ms).
    pub time_ms: f64,
    /// The leg out, [x, y, z] in metres: over home at `agl_m` first, the survey path's
    /// first point last.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub out: Vec<[f64; 3]>,
    /// The leg back: the survey path's last point first, over home at `agl_m` last.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub back: Vec<[f64; 3]>,
    /// The leg out simplified into mission waypoints (its ends included).
    #[schema(value_type = Vec<Vec<f64>>)]
    pub out_waypoints: Vec<[f64; 3]>,
    /// The leg back simplified into mission waypoints (its ends included).
    #[schema(value_type = Vec<Vec<f64>>)]
    pub back_waypoints: Vec<[f64; 3]>,
}

impl TransitReport {
    /// The mission items the legs add to the survey's: the take-off, the leg out's
    /// waypoints between home and the survey, the leg back's after the survey's last
    /// waypoint, and the landing (as `export::mission` writes them).
    pub fn mission_items(&self) -> usize {
        1 + self.out_waypoints.len().saturating_sub(2)
            + self.back_waypoints.len().saturating_sub(1)
            + 1
    }
}

/// The zigzag at `alpha_deg` in the order a mission flies it: DESIGN §1.2's without a
/// home, the one of least [`coverage::Candidate::estimate`] with one.
pub fn flown_zigzag(
    polygon: &[[f64; 2]],
    alpha_deg: f64,
    d: f64,
    home: Option<[f64; 2]>,
) -> (Zigzag, Option<(FlightOrder, f64)>) {
    let Some(home) = home else {
        return (coverage::zigzag(polygon, alpha_deg, d), None);
    };
    match coverage::best_candidate(polygon, alpha_deg, d, home) {
        Some(c) => (
            coverage::zigzag_in_order(polygon, alpha_deg, d, c.order),
            Some((c.order, c.estimate(home))),
        ),
        None => (coverage::zigzag(polygon, alpha_deg, d), None),
    }
}

/// The half width of the corridor around a straight leg from `a` to `b`.
pub fn transit_radius(map: &Map, a: [f64; 2], b: [f64; 2]) -> f64 {
    (TRANSIT_RADIUS_FRACTION * crate::geometry::dist2(a, b))
        .max(TRANSIT_MIN_RADIUS_CELLS * map.cell_size())
}

/// Both legs between `home` and the survey `path` (planned already), with FM² in a
/// corridor around each straight leg ([`transit_radius`]), at `p.transit_agl_m`; or,
/// given a `field` towards the same point over home, both by descent on it (the leg
/// out is the descent from the survey's first point, reversed).
pub fn plan_transit(
    map: &Map,
    p: &Params,
    limits: &Limits,
    home: [f64; 2],
    (order, estimate_m): (FlightOrder, f64),
    (path, field): (&Fm2Path, Option<&HomeField>),
    control: &Control,
) -> Result<TransitReport, PlanError> {
    let t0 = std::time::Instant::now();
    let survey = super::fm2_settings(p, limits);
    let agl = p.transit_agl_m;
    let (Some(&first), Some(&last)) = (path.points.first(), path.points.last()) else {
        return Err(PlanError::from(Fm2Error::EmptyZigzag));
    };
    let over_home = over_home(map, home, agl)?;
    let (out, back, radius) = match field.filter(|f| f.over_home == over_home) {
        Some(f) => {
            let mut out = f
                .leg_from(map, first)
                .map_err(|e| PlanError::from_transit(LEG_OUT, e))?;
            out.points.reverse();
            let back = f
                .leg_from(map, last)
                .map_err(|e| PlanError::from_transit(LEG_BACK, e))?;
            (out, back, f.reach_m)
        }
        None => {
            let out = leg(map, &survey, agl, over_home, first, control)
                .map_err(|e| PlanError::from_transit(LEG_OUT, e))?;
            let back = leg(map, &survey, agl, last, over_home, control)
                .map_err(|e| PlanError::from_transit(LEG_BACK, e))?;
            let radius = transit_radius(map, home, [first[0], first[1]]).max(transit_radius(
                map,
                [last[0], last[1]],
                home,
            ));
            (out, back, radius)
        }
    };
    let fm2_cells = match field {
        Some(_) => out.window_cells,
        None => out.window_cells + back.window_cells,
    };
    let simplify = |points: &[[f64; 3]]| -> Result<Waypoints, PlanError> {
        Ok(simplify_path_in(
            map,
            points,
            agl,
            p.waypoint_tolerance_m,
            control,
        )?)
    };
    let out_waypoints = simplify(&out.points)?.points;
    let back_waypoints = simplify(&back.points)?.points;
    let both: Vec<[f64; 3]> = out.points.iter().chain(&back.points).copied().collect();
    Ok(TransitReport {
        home: [home[0], home[1], map.ground(home[0], home[1])],
        agl_m: agl,
        out_m: crate::geometry::length3(&out.points),
        back_m: crate::geometry::length3(&back.points),
        order,
        estimate_m,
        corridor_radius_m: radius,
        flight_level: adherence(map, agl, &both),
        fm2_cells,
        time_ms: crate::control::elapsed_ms(t0),
        out: out.points,
        back: back.points,
        out_waypoints,
        back_waypoints,
    })
}

/// FM² from `from` to `to` (3D points) in the corridor around the straight leg
/// between them, at `agl` above the ground, on the map's own cells: both ends keep
/// their heights, so the leg joins the survey path where it starts or ends.
fn leg(
    map: &Map,
    survey: &Fm2Settings,
    agl: f64,
    from: [f64; 3],
    to: [f64; 3],
    control: &Control,
) -> Result<Fm2Path, Fm2Error> {
    let (a, b) = ([from[0], from[1]], [to[0], to[1]]);
    let s = Fm2Settings {
        flight_level_m: agl,
        corridor_radius_m: transit_radius(map, a, b),
        refine: 1,
        ..*survey
    };
    // The survey path may lie on a finer planning grid, whose free space reaches into
    // the map's blocked cells: FM² then aims at the flight point over it, and the leg
    // is joined to the path's own point at the end.
    let free = |q: [f64; 3], xy: [f64; 2]| {
        if map.is_free_point(q) {
            Some(q)
        } else {
            fm2::flight_point(map, xy, agl)
        }
    };
    let start = free(from, a).ok_or(Fm2Error::Blocked {
        what: "start",
        x: a[0],
        y: a[1],
    })?;
    let goal = free(to, b).ok_or(Fm2Error::Blocked {
        what: "goal",
        x: b[0],
        y: b[1],
    })?;
    let mut path = fm2::solve_between(map, &[a, b], &s, control, start, goal, true)?;
    if start != from {
        path.points.insert(0, from);
    }
    if goal != to {
        path.points.push(to);
    }
    Ok(path)
}

/// One FM² arrival field towards the point over a home at `transit_agl_m`, over the
/// box around home and every point a leg may reach, widened by the largest
/// [`transit_radius`] of those legs: each leg is a descent on it.
#[derive(Debug, Clone)]
pub struct HomeField {
    field: ArrivalField,
    over_home: [f64; 3],
    /// How far the box reaches beyond home and the legs' far ends (m).
    pub reach_m: f64,
    agl: f64,
}

impl HomeField {
    /// The field from `home` over the box around it and `ends` (the legs' far ends
    /// in the plane), for the mission's parameters `p`.
    pub fn new(
        map: &Map,
        p: &Params,
        limits: &Limits,
        home: [f64; 2],
        ends: &[[f64; 2]],
        control: &Control,
    ) -> Result<Self, PlanError> {
        let agl = p.transit_agl_m;
        let over_home = over_home(map, home, agl)?;
        let reach_m = ends
            .iter()
            .map(|e| transit_radius(map, home, *e))
            .fold(transit_radius(map, home, home), f64::max);
        let s = Fm2Settings {
            flight_level_m: agl,
            corridor_radius_m: reach_m,
            refine: 1,
            ..super::fm2_settings(p, limits)
        };
        let mut points = vec![home];
        points.extend_from_slice(ends);
        let field = ArrivalField::new(map, &points, reach_m, &s, over_home, control)
            .map_err(|e| PlanError::from_transit(LEG_OUT, e))?;
        Ok(HomeField {
            field,
            over_home,
            reach_m,
            agl,
        })
    }

    /// Cells the field was solved on.
    pub fn cells(&self) -> usize {
        self.field.cells()
    }

    /// The leg from `from` (a survey path's end) to the point over home, as [`leg`]
    /// joins it: from the flight point over `from` when `from` itself is not free.
    fn leg_from(&self, map: &Map, from: [f64; 3]) -> Result<Fm2Path, Fm2Error> {
        let xy = [from[0], from[1]];
        let start = if map.is_free_point(from) {
            from
        } else {
            fm2::flight_point(map, xy, self.agl).ok_or(Fm2Error::Blocked {
                what: "start",
                x: xy[0],
                y: xy[1],
            })?
        };
        let mut path = self.field.path_from(map, start)?;
        if start != from {
            path.points.insert(0, from);
        }
        Ok(path)
    }
}

/// The flight point over home at `agl`, or why there is none (the leg out's start).
fn over_home(map: &crate::terrain::Map, home: [f64; 2], agl: f64) -> Result<[f64; 3], PlanError> {
    fm2::flight_point(map, home, agl).ok_or_else(|| {
        PlanError::from_transit(
            LEG_OUT,
            Fm2Error::Blocked {
                what: "start",
                x: home[0],
                y: home[1],
            },
        )
    })
}
