//! A replan request: its wire types, and every field checked at once into the
//! [`Input`] the other steps trust.

use std::borrow::Cow;
use std::time::SystemTime;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::along::Along;
use super::held::{check_held, Held};
use super::obstacles::{add_to_map, check_obstacles, CheckedObstacle, Moving, UsedObstacle};
use super::ARC_STEP_M;
use crate::coverage::Zigzag;
use crate::geometry::dist2;
use crate::request::{
    AreaSpec, FieldError, InvalidRequest, Limits, MapSpec, Mission, NoFlySpec, NoFlyZone,
    ParamsSpec, PlanRequest,
};
use crate::terrain::Map;

/// Where the UAV is: `[x, y, z]` in the map frame (metres), or WGS84 with an
/// absolute altitude (needs `map.origin`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum PositionSpec {
    /// Local metres, z in the map's vertical datum.
    Local([f64; 3]),
    /// Longitude and latitude in degrees, altitude in metres (the map's datum).
    Geo {
        /// Longitude (degrees).
        lon: f64,
        /// Latitude (degrees).
        lat: f64,
        /// Altitude (metres, the map's vertical datum).
        alt_m: f64,
    },
}

/// An obstacle that appeared during the flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NewObstacle {
    /// Vertices in the local frame (metres).
    #[schema(value_type = Vec<Vec<f64>>)]
    pub polygon: Vec<[f64; 2]>,
    /// Absolute height of the top (metres, the map's datum).
    pub top_m: f64,
    /// When it stops mattering (RFC 3339); an obstacle already expired is ignored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expires_at: Option<String>,
    /// Its ground velocity [vx, vy] (m/s, east and north): the replan keeps clear of
    /// the volume it sweeps while the UAV flies past it at `params.speed_mps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Vec<f64>>)]
    pub velocity_mps: Option<[f64; 2]>,
}

/// A replan request: the plan's own map, area and parameters, its α, the UAV's
/// position and the new obstacles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplanRequest {
    /// The original request's map.
    pub map: MapSpec,
    /// The original request's area.
    pub area: AreaSpec,
    /// The original request's parameters.
    #[serde(default)]
    pub params: ParamsSpec,
    /// α of the plan being flown (degrees).
    pub alpha_deg: f64,
    /// Where the UAV is now.
    pub position: PositionSpec,
    /// How far along the zigzag the UAV is (metres along Ct); by default the
    /// zigzag's point nearest to the position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub progress_m: Option<f64>,
    /// The obstacles that appeared.
    #[serde(default)]
    pub obstacles: Vec<NewObstacle>,
    /// The id of the job whose plan is being flown, if the service still holds it:
    /// its path is reused instead of recomputed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_id: Option<String>,
    /// Clearance kept from new obstacles (default one cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance_m: Option<f64>,
    /// How far the UAV may be from the zigzag (default the corridor radius).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_offset_m: Option<f64>,
    /// The path being flown, `[[x, y, z]]` (a result's `path`, or its
    /// `waypoints.points`), in place of `plan_id`: the replan then runs no FM² of the
    /// old plan, and needs no job held by this replica.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Vec<Vec<f64>>>)]
    pub old_path: Option<Vec<[f64; 3]>>,
    /// Fly the stretch of band that a detour leaves uncovered after the obstacle, as
    /// an extra leg from the rejoin point and back, where it can be reached (default
    /// false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cover_missed: Option<bool>,
    /// Zones never entered at any height (the plan's `no_fly`, and any new): the new
    /// path keeps out of each and its margin, detouring where the old path enters one.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "crate::request::object::objects"
    )]
    pub no_fly: Vec<NoFlySpec>,
}

/// A replan request checked: the plan being flown, where the UAV is along it, and
/// the map with the new obstacles. `'h` borrows from the held plan, if any.
#[derive(Debug)]
pub(super) struct Input<'h> {
    /// The plan's map, area and parameters.
    pub mission: Cow<'h, Mission>,
    /// α of the plan being flown (degrees).
    pub alpha_deg: f64,
    /// The zigzag being flown at α.
    pub zigzag: Cow<'h, Zigzag>,
    /// Arc length along the zigzag's flown polyline.
    pub along: Along<'h>,
    /// Where the UAV is (m).
    pub position: [f64; 3],
    /// Where along the zigzag the UAV is taken to be (m).
    pub progress: f64,
    /// The plan's map with the new obstacles, grown by the clearance.
    pub new_map: Map,
    /// The new obstacles that have not expired.
    pub obstacles: Vec<UsedObstacle>,
    /// `params.allow_overfly` as given: `None` keeps the corridor's FM² wherever it
    /// finds a way, and detours only where it does not.
    pub overfly: Option<bool>,
    /// Whether to fly the stretch a detour misses as an extra leg.
    pub cover_missed: bool,
    /// The request's `old_path`, its steps at most half a cell.
    pub old_path: Option<Vec<[f64; 3]>>,
    /// The no-fly zones.
    pub no_fly: Vec<NoFlyZone>,
}

impl Input<'_> {
    /// Whether the new obstacles changed column (i, j).
    pub fn column_changed(&self, i: usize, j: usize) -> bool {
        self.new_map.blocked_layers(i, j) != self.mission.map.blocked_layers(i, j)
    }
}

/// Check every field of `req` (the map, area and parameters with the plan request's
/// parser, against the held plan's when there is one), and give the [`Input`] or
/// all the errors found. A check that combines fields runs once each of them is
/// valid.
pub(super) fn parse<'h>(
    req: &ReplanRequest,
    limits: &Limits,
    held: Held<'h>,
) -> Result<Input<'h>, InvalidRequest> {
    let mut errors = Vec::new();
    let alpha_ok = req.alpha_deg.is_finite();
    if !alpha_ok {
        errors.push(FieldError::new(
            "/alpha_deg",
            "must be a finite number of degrees",
        ));
    }
    check_held(req, held, alpha_ok, &mut errors);
    let mission = mission(req, limits, held, &mut errors);
    let fields = Fields::parse(req, mission.as_deref(), limits, &mut errors);
    let input = match (mission, fields) {
        (Some(mission), Some(fields)) if alpha_ok => {
            locate(mission, req, fields, held, &mut errors)
        }
        _ => None,
    };
    match input {
        Some(input) if errors.is_empty() => Ok(input),
        _ => Err(InvalidRequest(errors)),
    }
}

/// The held job's parsed map, area and parameters, or the request's parsed.
fn mission<'h>(
    req: &ReplanRequest,
    limits: &Limits,
    held: Held<'h>,
    errors: &mut Vec<FieldError>,
) -> Option<Cow<'h, Mission>> {
    if let Held::Plan(h) = held {
        return Some(Cow::Borrowed(&h.mission));
    }
    let base = PlanRequest {
        map: req.map.clone(),
        area: req.area.clone(),
        params: req.params.clone(),
        no_fly: Vec::new(),
        fleet: None,
        reserve_fraction: None,
        min_separation_m: None,
    };
    match base.parse(limits) {
        Ok(mission) => Some(Cow::Owned(mission)),
        Err(InvalidRequest(e)) => {
            errors.extend(e);
            None
        }
    }
}

/// The replan's own fields, each checked on its own (against the plan's map and
/// parameters where it needs them).
struct Fields {
    position: [f64; 3],
    /// `None`: the zigzag's point nearest to the position.
    progress: Option<f64>,
    obstacles: Vec<CheckedObstacle>,
    clearance: f64,
    max_offset: f64,
    old_path: Option<Vec<[f64; 3]>>,
    no_fly: Vec<NoFlyZone>,
}

impl Fields {
    /// The fields, or `None` when one is invalid, or has its default or its bounds
    /// from a plan that did not parse (`mission` is `None`: its errors are pushed).
    fn parse(
        req: &ReplanRequest,
        mission: Option<&Mission>,
        limits: &Limits,
        errors: &mut Vec<FieldError>,
    ) -> Option<Self> {
        let position = position(req.position, mission.map(|p| &p.map), errors);
        let progress = match req.progress_m {
            Some(s) if !(s.is_finite() && s >= 0.0) => {
                errors.push(FieldError::new(
                    "/progress_m",
                    "must be a non-negative number of metres along the zigzag",
                ));
                None
            }
            given => Some(given),
        };
        let obstacles = check_obstacles(&req.obstacles, limits, SystemTime::now(), errors);
        let clearance = metres(
            "/clearance_m",
            req.clearance_m.or(mission.map(|p| p.map.cell_size())),
            None,
            errors,
        );
        let radius = mission.map(|p| p.params.corridor_radius_m);
        let max_offset = metres(
            "/max_offset_m",
            req.max_offset_m.or(radius),
            radius.map(|r| (r, "the corridor radius")),
            errors,
        );
        let old_path = match (&req.old_path, mission) {
            (None, _) => Some(None),
            (Some(path), Some(m)) => super::old_path::check(path, &m.map, errors).map(Some),
            (Some(_), None) => None,
        };
        let no_fly = match mission {
            Some(m) => super::no_fly::parse(&req.no_fly, &m.map, limits, errors),
            None => None,
        };
        Some(Self {
            no_fly: no_fly?,
            position: position?,
            progress: progress?,
            obstacles,
            clearance: clearance?,
            max_offset: max_offset?,
            old_path: old_path?,
        })
    }
}

/// The UAV's position in the map frame, when it is finite; `map` converts lon/lat
/// (`None`: the map did not parse, and a lon/lat position cannot be checked).
fn position(
    spec: PositionSpec,
    map: Option<&Map>,
    errors: &mut Vec<FieldError>,
) -> Option<[f64; 3]> {
    let position = match spec {
        PositionSpec::Local(q) => q,
        PositionSpec::Geo { lon, lat, alt_m } => {
            let Some(origin) = map?.origin() else {
                errors.push(FieldError::new(
                    "/map/origin",
                    "a lon/lat position needs map.origin",
                ));
                return None;
            };
            let [x, y] = origin.to_local(lon, lat);
            [x, y, alt_m]
        }
    };
    if position.iter().all(|v| v.is_finite()) {
        Some(position)
    } else {
        errors.push(FieldError::new(
            "/position",
            "coordinates must be finite numbers",
        ));
        None
    }
}

/// A distance field (its value, or its default when known): a finite number of
/// metres, at least 0 and, when `max` is given, at most its value (named by its
/// words in the error).
fn metres(
    pointer: &str,
    value: Option<f64>,
    max: Option<(f64, &str)>,
    errors: &mut Vec<FieldError>,
) -> Option<f64> {
    let v = value?;
    let below = max.is_none_or(|(m, _)| v <= m);
    if v.is_finite() && v >= 0.0 && below {
        return Some(v);
    }
    let message = match max {
        Some((m, what)) => format!("must be between 0 and {what} ({m} m)"),
        None => "must be a non-negative number of metres".into(),
    };
    errors.push(FieldError::new(pointer, message));
    None
}

/// The checks that combine fields: the UAV must be in free space on the map with
/// the new obstacles, and within `max_offset_m` of the zigzag where it is along it,
/// and `progress_m` no farther than the zigzag's end. `None` when it is farther.
fn locate<'h>(
    mission: Cow<'h, Mission>,
    req: &ReplanRequest,
    fields: Fields,
    held: Held<'h>,
    errors: &mut Vec<FieldError>,
) -> Option<Input<'h>> {
    let alpha_deg = req.alpha_deg;
    let position = fields.position;
    let (zigzag, along) = match held {
        Held::Plan(h) => (Cow::Borrowed(&h.zigzag), Along::new(&h.line)),
        _ => {
            let p = &mission.params;
            let (zz, _) = crate::plan::transit::flown_zigzag(
                mission.area.vertices(),
                alpha_deg,
                p.band_spacing_m,
                p.home,
            );
            let line = zz.polyline(ARC_STEP_M);
            (Cow::Owned(zz), Along::new(line))
        }
    };
    let progress = match fields.progress {
        Some(s) if s > along.total + 1e-6 => None,
        Some(s) => Some(s),
        None => Some(along.project([position[0], position[1]]).0),
    };
    let overfly = req.params.allow_overfly;
    let moving = Moving {
        along: &along,
        progress: progress.unwrap_or(0.0),
        speed_mps: mission.params.speed_mps,
        margin_m: mission.params.corridor_radius_m + mission.params.band_spacing_m,
        step_m: mission.map.cell_size(),
    };
    let (mut new_map, mut obstacles) = add_to_map(
        &mission.map,
        fields.obstacles,
        fields.clearance,
        overfly != Some(false),
        &moving,
    );
    obstacles.extend(super::no_fly::add_to_map(&mut new_map, &fields.no_fly));
    let before = errors.len();
    crate::request::check_clear_of(
        &fields.no_fly,
        [position[0], position[1]],
        "/no_fly",
        "the UAV's position",
        errors,
    );
    if errors.len() == before && !new_map.is_free_point(position) {
        errors.push(FieldError::new(
            "/position",
            format!(
                "({:.1}, {:.1}, {:.1}) lies outside the map, in terrain or in an obstacle",
                position[0], position[1], position[2]
            ),
        ));
    }
    if progress.is_none() {
        errors.push(FieldError::new(
            "/progress_m",
            format!(
                "must be between 0 and the zigzag's length ({:.1} m)",
                along.total
            ),
        ));
    }
    if let Some(progress) = progress {
        let on_line = along.point_at(progress);
        let offset = dist2(on_line, [position[0], position[1]]);
        if offset > fields.max_offset + 1e-9 {
            errors.push(FieldError::new(
                "/position",
                format!(
                    "{offset:.1} m from the zigzag at {progress:.1} m along it: more than the {} m allowed",
                    fields.max_offset
                ),
            ));
        }
    }
    Some(Input {
        mission,
        alpha_deg,
        zigzag,
        along,
        position,
        progress: progress?,
        new_map,
        obstacles,
        overfly,
        cover_missed: req.cover_missed.unwrap_or(false),
        old_path: fields.old_path,
        no_fly: fields.no_fly,
    })
}
