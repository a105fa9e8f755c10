//! Replanning in flight (the paper's fourth contribution): a new path from where the
//! UAV is, around obstacles that appeared, along the rest of the zigzag.
//!
//! No DE runs: the band angle is the plan's. The old path is kept where nothing
//! changed; FM² runs only on the stretch of corridor between a point of the old path
//! a margin before the first column the new obstacles change (or the UAV, when that
//! is nearer) and one a margin past the last (the rejoin point), with the wave
//! stopped as soon as it reaches the start. The old path is kept on both sides. A
//! job held by the service also keeps its parsed map and what else a replan needs
//! ([`HeldPlan`]), so that a replan naming it recomputes nothing else.

use std::sync::Arc;
use std::time::{Instant, SystemTime};

use geo::{Buffer, LineString, Polygon};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::control::{Control, Stage};
use crate::coverage;
use crate::fm2::{self, Fm2Error, Window};
use crate::geometry::{dist3, distance_to_polyline, distance_to_segment, length3};
use crate::plan::{self, CostAngle, DeReport, PlanError, PlanResult, Timings};
use crate::request::{
    AreaPolygon, AreaSpec, FieldError, InvalidRequest, Limits, MapSpec, ParamsSpec, PlanRequest,
    Problem,
};
use crate::terrain::Obstacle;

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
}

/// What the replan changed against the old path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ReplanChanges {
    /// New path length minus the old path's, both from the UAV to the goal (m).
    pub added_length_m: f64,
    /// First point where the new path is more than a cell from the old one.
    #[schema(value_type = Option<Vec<f64>>)]
    pub leaves_old_at: Option<[f64; 3]>,
    /// Last point where it is more than a cell from the old one.
    #[schema(value_type = Option<Vec<f64>>)]
    pub rejoins_old_at: Option<[f64; 3]>,
    /// Where along the zigzag (m) the UAV was taken to be.
    pub progress_m: f64,
    /// Where along the zigzag (m) the new path joins the old one; equal to
    /// `progress_m` when no new obstacle touched the rest of the corridor.
    pub rejoin_progress_m: f64,
    /// New obstacles taken into account (not expired).
    pub obstacles_used: usize,
    /// Whether the old path came from the held job (`plan_id`) instead of a new FM².
    pub reused_plan: bool,
    /// Whether the held job's parsed map, zigzag and path footprints were reused too
    /// (a job still held within the memory budget); otherwise the map was parsed
    /// again.
    pub reused_map: bool,
    /// Cells the local FM² solved on.
    pub local_fm2_cells: usize,
    /// Time to get the old path (ms): reading the held plan, or a new FM² without the
    /// new obstacles.
    pub old_path_ms: f64,
}

/// A replan's answer: a plan's fields for the path from the UAV to the goal, and
/// what changed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ReplanResult {
    /// The plan from the UAV's position.
    #[serde(flatten)]
    pub plan: PlanResult,
    /// What changed.
    pub changes: ReplanChanges,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn invalid(pointer: &str, message: impl Into<String>) -> PlanError {
    PlanError::Invalid(InvalidRequest(vec![FieldError::new(pointer, message)]))
}

/// A finished plan kept for replanning: besides its result, what a replan of it
/// reuses instead of recomputing (the parsed map, the zigzag, where the old path
/// runs along it, and the footprints of the old path's suffixes). Built once when a
/// job ends, before it shows as succeeded.
#[derive(Debug)]
pub struct HeldPlan {
    request: PlanRequest,
    problem: Problem,
    result: Arc<PlanResult>,
    zigzag: coverage::Zigzag,
    line: Vec<[f64; 2]>,
    params: Vec<f64>,
    footprints: coverage::SuffixFootprints,
    build_ms: f64,
}

impl HeldPlan {
    /// Keep `result`, planned from `request` (already parsed into `problem`).
    pub fn new(request: PlanRequest, problem: Problem, result: Arc<PlanResult>) -> Self {
        let t = Instant::now();
        let p = &problem.params;
        let zigzag = coverage::zigzag(problem.area.vertices(), result.alpha_deg, p.band_spacing_m);
        let line = zigzag.polyline(2.0);
        let params = Along::new(&line).project_path(&result.path);
        let xy: Vec<[f64; 2]> = result.path.iter().map(|q| [q[0], q[1]]).collect();
        let footprints =
            coverage::SuffixFootprints::new(problem.area.vertices(), &xy, p.band_spacing_m / 2.0);
        Self {
            request,
            problem,
            result,
            zigzag,
            line,
            params,
            footprints,
            build_ms: ms(t),
        }
    }

    /// Time it took to build what a replan reuses (ms).
    pub fn build_ms(&self) -> f64 {
        self.build_ms
    }

    /// Memory held beyond the result (bytes, estimated): the map's columns (~24 bytes
    /// each, as in the limits), the request's own grid, the zigzag, the arc lengths
    /// and the footprints.
    pub fn bytes(&self) -> usize {
        let map = &self.problem.map;
        let columns = map.width() * map.height();
        let spec = &self.request.map;
        let request_grid = spec.elevation_m.as_ref().map_or(0, |e| 8 * e.len())
            + spec.esri_ascii.as_ref().map_or(0, String::len);
        24 * columns
            + request_grid
            + 16 * self.line.len()
            + 8 * self.params.len()
            + 16 * self.footprints.vertices()
            + 1024
    }
}

/// The old plan a replan starts from.
#[derive(Debug, Clone, Copy)]
enum Held<'a> {
    /// Nothing held: the old path is an FM² of the rest of the zigzag on the old map.
    Nothing,
    /// Only a plan's result (the command line's `--plan`): its path is reused.
    Result(&'a PlanResult),
    /// A held job: its path and everything in [`HeldPlan`] are reused.
    Plan(&'a HeldPlan),
}

/// Replan. `held` is the held job's result when `plan_id` named one (see
/// [`replan_held`] for a job held with its [`HeldPlan`]).
pub fn replan(
    req: &ReplanRequest,
    limits: &Limits,
    control: &Control,
    held: Option<&PlanResult>,
) -> Result<ReplanResult, PlanError> {
    replan_with(
        req,
        limits,
        control,
        held.map_or(Held::Nothing, Held::Result),
    )
}

/// Replan against a held job: the request's map, area, parameters and α must be
/// the job's.
pub fn replan_held(
    req: &ReplanRequest,
    limits: &Limits,
    control: &Control,
    held: &HeldPlan,
) -> Result<ReplanResult, PlanError> {
    replan_with(req, limits, control, Held::Plan(held))
}

/// The request's map, area and parameters against the held job's, and its α
/// against the held plan's: a replan of another plan would splice two paths that
/// do not meet.
fn check_held(req: &ReplanRequest, held: Held<'_>) -> Result<(), PlanError> {
    let (result, request) = match held {
        Held::Nothing => return Ok(()),
        Held::Result(r) => (r, None),
        Held::Plan(h) => (&*h.result, Some(&h.request)),
    };
    if let Some(r) = request {
        for (pointer, same) in [
            ("/map", r.map == req.map),
            ("/area", r.area == req.area),
            ("/params", r.params == req.params),
        ] {
            if !same {
                return Err(invalid(
                    pointer,
                    "differs from the held plan's (plan_id): send the request the plan was made from",
                ));
            }
        }
    }
    if (result.alpha_deg - req.alpha_deg).abs() > ALPHA_MATCH_DEG {
        return Err(invalid(
            "/alpha_deg",
            format!(
                "{}° is not the held plan's α ({}°)",
                req.alpha_deg, result.alpha_deg
            ),
        ));
    }
    Ok(())
}

/// How far the request's α may be from the held plan's (degrees): a decimal
/// rendering of it, not another angle.
const ALPHA_MATCH_DEG: f64 = 1e-9;

fn replan_with(
    req: &ReplanRequest,
    limits: &Limits,
    control: &Control,
    held: Held<'_>,
) -> Result<ReplanResult, PlanError> {
    let t0 = Instant::now();
    control.report(Stage::Validate, 0.0);
    if !req.alpha_deg.is_finite() {
        return Err(invalid("/alpha_deg", "must be a finite number of degrees"));
    }
    check_held(req, held)?;
    let parsed;
    let problem = match held {
        Held::Plan(h) => &h.problem,
        _ => {
            let base = PlanRequest {
                map: req.map.clone(),
                area: req.area.clone(),
                params: req.params.clone(),
            };
            parsed = base.parse(limits)?;
            &parsed
        }
    };
    let p = &problem.params;
    let map = &problem.map;
    let c = map.cell_size();
    let position = match req.position {
        PositionSpec::Local(q) => q,
        PositionSpec::Geo { lon, lat, alt_m } => {
            let origin = map
                .origin()
                .ok_or_else(|| invalid("/map/origin", "a lon/lat position needs map.origin"))?;
            let [x, y] = origin.to_local(lon, lat);
            [x, y, alt_m]
        }
    };
    if !position.iter().all(|v| v.is_finite()) {
        return Err(invalid("/position", "coordinates must be finite numbers"));
    }
    let clearance = req.clearance_m.unwrap_or(c);
    if !(clearance.is_finite() && clearance >= 0.0) {
        return Err(invalid(
            "/clearance_m",
            "must be a non-negative number of metres",
        ));
    }
    let max_offset = req.max_offset_m.unwrap_or(p.corridor_radius_m);
    if !(max_offset.is_finite() && max_offset >= 0.0) || max_offset > p.corridor_radius_m {
        return Err(invalid(
            "/max_offset_m",
            format!(
                "must be between 0 and the corridor radius ({} m)",
                p.corridor_radius_m
            ),
        ));
    }

    // The new map: the plan's, with the new obstacles inflated by the clearance.
    let now = SystemTime::now();
    let mut new_map = map.clone();
    let mut used = Vec::new();
    for (n, o) in req.obstacles.iter().enumerate() {
        let at = format!("/obstacles/{n}");
        if let Some(when) = &o.expires_at {
            let expiry = humantime::parse_rfc3339_weak(when).map_err(|e| {
                invalid(
                    &format!("{at}/expires_at"),
                    format!("not an RFC 3339 time: {e}"),
                )
            })?;
            if expiry <= now {
                continue;
            }
        }
        if !o.top_m.is_finite() {
            return Err(invalid(&format!("{at}/top_m"), "must be a finite number"));
        }
        let ring = AreaPolygon::parse(&o.polygon, &format!("{at}/polygon"), limits.max_vertices)
            .map_err(|e| PlanError::Invalid(InvalidRequest(vec![e])))?;
        let rings = inflate(ring.vertices(), clearance);
        for inflated in &rings {
            new_map.add_obstacle(Obstacle {
                polygon: inflated.clone(),
                top_m: o.top_m + clearance,
            });
        }
        used.push((n, rings));
    }
    if !new_map.is_free_point(position) {
        return Err(invalid(
            "/position",
            format!(
                "({:.1}, {:.1}, {:.1}) lies outside the map, in terrain or in an obstacle",
                position[0], position[1], position[2]
            ),
        ));
    }

    // The zigzag of the plan being flown and where the UAV is along it.
    let (own_zz, own_line);
    let (zz, line) = match held {
        Held::Plan(h) => (&h.zigzag, &h.line[..]),
        _ => {
            own_zz = coverage::zigzag(problem.area.vertices(), req.alpha_deg, p.band_spacing_m);
            own_line = own_zz.polyline(2.0);
            (&own_zz, &own_line[..])
        }
    };
    let along = Along::new(line);
    let progress = match req.progress_m {
        Some(s) if !(s.is_finite() && (0.0..=along.total + 1e-6).contains(&s)) => {
            return Err(invalid(
                "/progress_m",
                format!(
                    "must be between 0 and the zigzag's length ({:.1} m)",
                    along.total
                ),
            ))
        }
        Some(s) => s,
        None => along.project([position[0], position[1]]).0,
    };
    let on_line = along.point_at(progress);
    let offset = (on_line[0] - position[0]).hypot(on_line[1] - position[1]);
    if offset > max_offset + 1e-9 {
        return Err(invalid(
            "/position",
            format!("{offset:.1} m from the zigzag at {progress:.1} m along it: more than the {max_offset} m allowed"),
        ));
    }
    let validate = ms(t0);
    control.checkpoint()?;

    let settings = plan::fm2_settings(p, limits);
    let fm2_error = |e: Fm2Error| PlanError::Infeasible {
        pointer: "/position".into(),
        message: e.to_string(),
    };

    // The old path from the UAV on: the held plan's, or FM² on the old map.
    let t = Instant::now();
    let (own_path, own_params);
    let (old_full, old_params): (&[[f64; 3]], &[f64]) = match held {
        Held::Plan(h) => (&h.result.path, &h.params),
        Held::Result(r) => {
            own_params = along.project_path(&r.path);
            (&r.path, &own_params)
        }
        Held::Nothing => {
            let rest = along.sub_line(progress, along.total, Some([position[0], position[1]]));
            let goal = fm2::flight_point(map, *line.last().unwrap_or(&on_line), p.flight_level_m)
                .ok_or_else(|| {
                fm2_error(Fm2Error::Blocked {
                    what: "goal",
                    x: 0.0,
                    y: 0.0,
                })
            })?;
            own_path = fm2::solve_between(map, &rest, &settings, control, position, goal, true)
                .map_err(fm2_error)?
                .points;
            own_params = along.project_path(&own_path);
            (&own_path, &own_params)
        }
    };
    if old_full.is_empty() || old_full.len() != old_params.len() {
        return Err(invalid("/plan_id", "the held plan has no path"));
    }
    let from = nearest_index(old_full, position, old_params, progress);
    let old_rest = &old_full[from..];
    let old_rest_params = &old_params[from..];
    let old_ms = ms(t);
    control.checkpoint()?;

    // Which columns of the rest of the corridor did the new obstacles change? Only
    // columns under a new obstacle can differ, so only those are looked at.
    let rest_line = along.sub_line(progress, along.total, None);
    let column_changed =
        |i: usize, j: usize| new_map.blocked_layers(i, j) != map.blocked_layers(i, j);
    // Arc lengths of the first and last changed column along the rest of the zigzag.
    let mut changed: Option<(f64, f64)> = None;
    // Which new obstacles touch those columns: only they can close the corridor.
    let mut touching = vec![false; used.len()];
    let ring_points: Vec<[f64; 2]> = used
        .iter()
        .flat_map(|(_, rings)| rings.iter().flatten().copied())
        .collect();
    if !ring_points.is_empty() {
        let cols = Window::around(map, &ring_points, c);
        let mask = fm2::corridor_mask(
            cols.shape.nx,
            cols.shape.ny,
            c,
            &cols.local_polyline(map, &rest_line),
            p.corridor_radius_m,
        );
        for (n, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            let (i, j) = (cols.i0 + n % cols.shape.nx, cols.j0 + n / cols.shape.nx);
            if column_changed(i, j) {
                let cell = geo::Rect::new(
                    (i as f64 * c, j as f64 * c),
                    ((i + 1) as f64 * c, (j + 1) as f64 * c),
                );
                for (t, (_, rings)) in touching.iter_mut().zip(&used) {
                    *t = *t
                        || rings
                            .iter()
                            .any(|r| geo::Intersects::intersects(&cell, &polygon_of(r)));
                }
                let s = along
                    .project([(i as f64 + 0.5) * c, (j as f64 + 0.5) * c])
                    .0;
                if s >= progress - p.corridor_radius_m {
                    changed = Some(changed.map_or((s, s), |(a, b)| (a.min(s), b.max(s))));
                }
            }
        }
    }

    let t = Instant::now();
    control.report(Stage::Arrival, 0.0);
    // The new path is a new head followed by the old path from `tail_start` on.
    let (path, rejoin, rejoin_index, tail_start, local_cells, timings) = match changed {
        None => (
            std::iter::once(position)
                .chain(old_rest.iter().skip(1).copied())
                .collect::<Vec<_>>(),
            progress,
            0,
            from + 1,
            0,
            None,
        ),
        Some((first, last)) => {
            // Leave the old path a corridor's width plus a band's spacing before the
            // first change, and rejoin it as far past the last one, so the wave has
            // room to go round and come back to the flight level.
            let margin = p.corridor_radius_m + p.band_spacing_m;
            let target = (last + margin).min(along.total);
            let k = old_rest_params
                .iter()
                .position(|s| *s >= target)
                .unwrap_or(old_rest.len() - 1);
            let (rejoin_point, rejoin_s) = (old_rest[k], old_rest_params[k].min(along.total));
            // The old path is kept up to the leave point only if no point of it lies
            // over a changed column (one behind the UAV along the zigzag may).
            let leave = old_rest_params
                .iter()
                .take(k + 1)
                .position(|s| *s > first - margin)
                .unwrap_or(0)
                .saturating_sub(1);
            let unchanged = |q: &[f64; 3]| {
                new_map
                    .cell_of(*q)
                    .is_some_and(|(i, j, _)| !column_changed(i, j))
            };
            let leave = if old_rest[..=leave].iter().all(unchanged) {
                leave
            } else {
                0
            };
            let (start, start_s) = if leave == 0 {
                (position, progress)
            } else {
                (old_rest[leave], old_rest_params[leave])
            };
            let mut local = along.sub_line(start_s, rejoin_s, Some([start[0], start[1]]));
            local.push([rejoin_point[0], rejoin_point[1]]);
            let solved = fm2::solve_between(
                &new_map,
                &local,
                &settings,
                control,
                start,
                rejoin_point,
                true,
            )
            .map_err(|e| match e {
                Fm2Error::CorridorCut { x, y } => {
                    let candidates: Vec<usize> = used
                        .iter()
                        .zip(&touching)
                        .filter(|(_, t)| **t)
                        .map(|((n, _), _)| *n)
                        .collect();
                    blocking_obstacle(req, &candidates, [x, y])
                }
                other => fm2_error(other),
            })?;
            let mut path = Vec::with_capacity(leave + solved.points.len() + old_rest.len() - k);
            if leave > 0 {
                path.push(position);
                path.extend_from_slice(&old_rest[1..leave]);
            }
            path.extend(solved.points);
            path.extend(old_rest.iter().skip(k + 1).copied());
            (
                path,
                rejoin_s,
                k,
                from + k + 1,
                solved.window_cells,
                Some(solved.timings),
            )
        }
    };
    let fm2_ms = ms(t);

    let t = Instant::now();
    let shared = old_full.len().saturating_sub(tail_start);
    let (path_length_m, old_length) = (length3(&path), length3(old_rest));
    // The spliced tail is the old path itself: only the local part can differ, and
    // only from the old path's stretch up to the rejoin point.
    let local_len = path.len() - shared;
    let old_local = &old_rest[..(rejoin_index + 1).min(old_rest.len())];
    let mut near = 0;
    let mut far = |q: &[f64; 3]| !near_polyline(*q, old_local, c, &mut near);
    let local = &path[..local_len];
    let leaves_old_at = local.iter().find(|q| far(q)).copied();
    let rejoins_old_at = local.iter().rev().find(|q| far(q)).copied();
    let changes = ReplanChanges {
        added_length_m: path_length_m - old_length,
        leaves_old_at,
        rejoins_old_at,
        old_path_ms: old_ms,
        progress_m: progress,
        rejoin_progress_m: rejoin,
        obstacles_used: used.len(),
        reused_plan: !matches!(held, Held::Nothing),
        reused_map: matches!(held, Held::Plan(_)),
        local_fm2_cells: local_cells,
    };
    let flight_level = plan::adherence(map, p.flight_level_m, &path);
    let waypoints = match held {
        Held::Plan(h) => Some(&h.result.waypoints),
        Held::Result(r) => Some(&r.waypoints),
        Held::Nothing => None,
    }
    .map_or_else(
        || {
            crate::export::waypoints::simplify_path(
                &new_map,
                &path,
                p.flight_level_m,
                p.waypoint_tolerance_m,
            )
        },
        |old| {
            crate::export::waypoints::splice(
                &new_map,
                &path,
                shared,
                old_full,
                old,
                p.flight_level_m,
                p.waypoint_tolerance_m,
            )
        },
    );
    let xy: Vec<[f64; 2]> = path.iter().map(|q| [q[0], q[1]]).collect();
    let half = p.band_spacing_m / 2.0;
    let (area_m2, covered_fraction) = match held {
        Held::Plan(h) => h.footprints.coverage(&xy, shared),
        _ => coverage::footprint_coverage(problem.area.vertices(), &xy, half),
    };
    let metrics = ms(t);
    control.report(Stage::Done, 1.0);
    let ft = timings.unwrap_or_default();
    let cost = zz.cost_m;
    let row = CostAngle {
        cost_m: cost,
        alpha_deg: req.alpha_deg,
    };
    Ok(ReplanResult {
        plan: PlanResult {
            alpha_deg: req.alpha_deg,
            cost_m: cost,
            zigzag: line.to_vec(),
            bands: zz.bands.clone(),
            band_spacing_m: p.band_spacing_m,
            path,
            path_length_m,
            de: DeReport {
                evaluations: 0,
                best: row,
                worst: row,
                median: row,
                mean: row,
                population: 0,
                generations: 0,
                seed: p.de.seed,
            },
            flight_level,
            coverage: plan::CoverageReport {
                area_m2,
                covered_fraction,
                zigzag_outside_m: 0.0,
            },
            waypoints,
            corridor_columns: 0,
            fm2_cells: local_cells,
            grid: plan::grid_report(map),
            area: problem.area.vertices().to_vec(),
            origin: map.origin().copied(),
            timings_ms: Timings {
                validate,
                de: 0.0,
                fm2: fm2_ms,
                velocity: ft.velocity,
                flight_level: ft.flight_level,
                arrival: ft.arrival,
                descent: ft.descent,
                metrics,
                total: ms(t0),
            },
        },
        changes,
    })
}

/// Whether `p` is within `within` of the polyline, searching outward from the
/// segment `hint` (updated to the one found): consecutive points of a path that
/// follows the polyline find their segment at once.
fn near_polyline(p: [f64; 3], line: &[[f64; 3]], within: f64, hint: &mut usize) -> bool {
    if line.len() < 2 {
        return line.first().is_some_and(|q| dist3(p, *q) <= within);
    }
    let segments = line.len() - 1;
    let start = (*hint).min(segments - 1);
    let near = |n: usize| distance_to_segment(p, line[n], line[n + 1]) <= within;
    for step in 0..segments {
        let behind = start.checked_sub(step).filter(|_| step > 0);
        for n in [Some(start + step), behind]
            .into_iter()
            .flatten()
            .filter(|&n| n < segments)
        {
            if near(n) {
                *hint = n;
                return true;
            }
        }
    }
    false
}

/// Of the obstacles that touch the corridor, the one nearest to where it was cut, as
/// a 422 naming its index.
fn blocking_obstacle(req: &ReplanRequest, used: &[usize], at: [f64; 2]) -> PlanError {
    let nearest = used
        .iter()
        .map(|&n| {
            let ring: Vec<[f64; 3]> = req.obstacles[n]
                .polygon
                .iter()
                .map(|v| [v[0], v[1], 0.0])
                .collect();
            let mut closed = ring.clone();
            closed.extend(ring.first().copied());
            (n, distance_to_polyline([at[0], at[1], 0.0], &closed))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(n, _)| n);
    match nearest {
        Some(n) => PlanError::Infeasible {
            pointer: format!("/obstacles/{n}"),
            message: format!(
                "obstacle {n} closes the corridor near ({:.1}, {:.1}) m: no free way along the zigzag passes it",
                at[0], at[1]
            ),
        },
        None => PlanError::Infeasible {
            pointer: "/position".into(),
            message: format!("the corridor is cut near ({:.1}, {:.1}) m", at[0], at[1]),
        },
    }
}

/// The polygon grown by `by` metres (its exterior rings).
fn polygon_of(ring: &[[f64; 2]]) -> Polygon {
    Polygon::new(
        LineString::from(ring.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
        vec![],
    )
}

fn inflate(ring: &[[f64; 2]], by: f64) -> Vec<Vec<[f64; 2]>> {
    if by <= 0.0 {
        return vec![ring.to_vec()];
    }
    let poly = polygon_of(ring);
    let grown: Vec<Vec<[f64; 2]>> = poly
        .buffer(by)
        .0
        .iter()
        .map(|p| p.exterior().0.iter().map(|c| [c.x, c.y]).collect())
        .filter(|r: &Vec<[f64; 2]>| r.len() >= 3)
        .collect();
    if grown.is_empty() {
        vec![ring.to_vec()]
    } else {
        grown
    }
}

/// The old path's point nearest to the UAV among those not behind it along the zigzag.
fn nearest_index(path: &[[f64; 3]], p: [f64; 3], params: &[f64], progress: f64) -> usize {
    path.iter()
        .zip(params)
        .enumerate()
        .filter(|(_, (_, s))| **s >= progress - 1.0)
        .min_by(|a, b| dist3(*a.1 .0, p).total_cmp(&dist3(*b.1 .0, p)))
        .map_or(0, |(n, _)| n)
}

/// Arc length along a polyline.
struct Along<'a> {
    line: &'a [[f64; 2]],
    cumulative: Vec<f64>,
    total: f64,
}

impl<'a> Along<'a> {
    fn new(line: &'a [[f64; 2]]) -> Self {
        let mut cumulative = Vec::with_capacity(line.len());
        let mut s = 0.0;
        for (n, q) in line.iter().enumerate() {
            if n > 0 {
                s += (q[0] - line[n - 1][0]).hypot(q[1] - line[n - 1][1]);
            }
            cumulative.push(s);
        }
        Self {
            line,
            cumulative,
            total: s,
        }
    }

    /// (arc length, distance) of the point of the polyline nearest to `p`.
    fn project(&self, p: [f64; 2]) -> (f64, f64) {
        let (s, d, _) = self.project_in(p, 0, self.line.len());
        (s, d)
    }

    /// Arc lengths of a path that follows the polyline in order: each point is
    /// projected onto the segments near the previous point's, and onto all of them
    /// when that window's best is far off, so the cost stays linear.
    fn project_path(&self, path: &[[f64; 3]]) -> Vec<f64> {
        const BEHIND: usize = 8;
        const AHEAD: usize = 64;
        let mut segment: usize = 0;
        path.iter()
            .map(|q| {
                let p = [q[0], q[1]];
                let lo = segment.saturating_sub(BEHIND);
                let near = self.project_in(p, lo, segment + AHEAD);
                let (s, _, n) = if near.1 > 50.0 {
                    self.project_in(p, 0, self.line.len())
                } else {
                    near
                };
                segment = n;
                s
            })
            .collect()
    }

    /// (arc length, distance, segment) of the nearest point on the segments that
    /// start at vertices [lo, hi).
    fn project_in(&self, p: [f64; 2], lo: usize, hi: usize) -> (f64, f64, usize) {
        let hi = (hi + 1).min(self.line.len());
        let lo = lo.min(hi);
        let mut best = (0.0, f64::INFINITY, lo);
        for (n, w) in self.line[lo..hi].windows(2).enumerate() {
            let n = n + lo;
            let (a, b) = (w[0], w[1]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (ex, ey) = (a[0] + t * d[0] - p[0], a[1] + t * d[1] - p[1]);
            let dist2 = ex * ex + ey * ey;
            if dist2 < best.1 {
                best = (t, dist2, n);
            }
        }
        let (t, dist2, n) = best;
        if dist2.is_finite() {
            let (a, b) = (self.line[n], self.line[n + 1]);
            (
                self.cumulative[n] + t * (b[0] - a[0]).hypot(b[1] - a[1]),
                dist2.sqrt(),
                n,
            )
        } else {
            (0.0, f64::INFINITY, lo)
        }
    }

    fn point_at(&self, s: f64) -> [f64; 2] {
        let n = self
            .cumulative
            .partition_point(|v| *v <= s)
            .clamp(1, self.line.len().max(2) - 1);
        let (a, b) = (self.line[n - 1], self.line[n.min(self.line.len() - 1)]);
        let len = self.cumulative[n.min(self.line.len() - 1)] - self.cumulative[n - 1];
        let t = if len > 0.0 {
            ((s - self.cumulative[n - 1]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// The polyline between arc lengths `from` and `to`, optionally preceded by `lead`.
    fn sub_line(&self, from: f64, to: f64, lead: Option<[f64; 2]>) -> Vec<[f64; 2]> {
        let mut out: Vec<[f64; 2]> = lead.into_iter().collect();
        out.push(self.point_at(from));
        for (q, s) in self.line.iter().zip(&self.cumulative) {
            if *s > from && *s < to {
                out.push(*q);
            }
        }
        out.push(self.point_at(to));
        out
    }
}
