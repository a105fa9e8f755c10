//! The replan's answer: a plan's fields for the new path, and what changed against
//! the old one.

use std::time::Instant;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::held::Held;
use super::missed::DetourReport;
use super::ms;
use super::old_path::OldPath;
use super::request::Input;
use super::splice::NewPath;
use crate::control::{Cancelled, Control, Stage};
use crate::coverage;
use crate::export::waypoints::{self, Waypoints};
use crate::geometry::{dist3, distance_to_segment, length3};
use crate::plan::{self, CostAngle, CoverageReport, DeReport, PlanResult, Timings};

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
    /// Whether the old path came from the held job (`plan_id`) or the request's
    /// `old_path` instead of a new FM².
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
    /// The detours, when the replan left the corridor's FM² for one: the way chosen
    /// for each blocked stretch, the length added and the area left uncovered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detour: Option<DetourReport>,
}

/// When the replan started and what its steps took before the report (ms).
#[derive(Debug, Clone, Copy)]
pub(super) struct Clock {
    /// The replan's start.
    pub start: Instant,
    /// Checking the request.
    pub validate: f64,
    /// Finding the old path.
    pub old_path: f64,
    /// Finding the span and the local FM².
    pub fm2: f64,
}

/// The answer for `new`, measured against `old`: lengths, where it leaves and rejoins
/// the old path, flight-level adherence, waypoints and coverage.
pub(super) fn build(
    input: &Input<'_>,
    held: Held<'_>,
    old: &OldPath<'_>,
    new: NewPath,
    detour: Option<DetourReport>,
    clock: Clock,
    control: &Control,
) -> Result<ReplanResult, Cancelled> {
    let t = Instant::now();
    let (map, p) = (&input.mission.map, &input.mission.params);
    let shared = old.full.len().saturating_sub(new.tail_start);
    let path_length_m = length3(&new.points);
    let changes = changes(input, held, old, &new, shared, path_length_m, clock);
    let flight_level = plan::adherence(map, p.flight_level_m, &new.points);
    let waypoints = waypoints(input, held, old, &new.points, shared);
    let xy: Vec<[f64; 2]> = new.points.iter().map(|q| [q[0], q[1]]).collect();
    let (area_m2, covered_fraction) = match held {
        Held::Plan(h) => h.footprints.coverage(&xy, shared, control)?,
        _ => coverage::footprint_coverage(
            input.mission.area.vertices(),
            &xy,
            p.band_spacing_m / 2.0,
            control,
        )?,
    };
    let zigzag_outside_m = match held.result() {
        Some(r) => r.coverage.zigzag_outside_m,
        None => {
            coverage::outside_length(input.mission.area.vertices(), input.along.line(), control)?.0
        }
    };
    let metrics = ms(t);
    control.report(Stage::Done, 1.0);
    let local = new.local;
    let ft = local.map(|l| l.timings).unwrap_or_default();
    let zz = &input.zigzag;
    Ok(ReplanResult {
        plan: PlanResult {
            alpha_deg: input.alpha_deg,
            cost_m: zz.cost_m,
            zigzag: input.along.line().to_vec(),
            bands: zz.bands.clone(),
            band_spacing_m: p.band_spacing_m,
            path: new.points,
            path_length_m,
            de: de_report(held, input),
            optimum: held.result().and_then(|r| r.optimum),
            flight_level,
            coverage: CoverageReport {
                area_m2,
                covered_fraction,
                zigzag_outside_m,
            },
            waypoints,
            corridor_columns: local.map_or(0, |l| l.corridor_columns),
            fm2_cells: changes.local_fm2_cells,
            grid: plan::grid_report(map, p.refine),
            area: input.mission.area.vertices().to_vec(),
            origin: map.origin().copied(),
            transit: None,
            mission_length_m: None,
            timings_ms: Timings {
                validate: clock.validate,
                de: 0.0,
                optimum: 0.0,
                fm2: clock.fm2,
                velocity: ft.velocity,
                flight_level: ft.flight_level,
                arrival: ft.arrival,
                descent: ft.descent,
                metrics,
                total: ms(clock.start),
            },
            survey: None,
            fleet: None,
            exclusions: None,
        },
        changes,
        detour,
    })
}

/// What changed. The spliced tail (the last `shared` points) is the old path itself:
/// only the head can differ, and only from the old path's stretch up to the rejoin
/// point.
fn changes(
    input: &Input<'_>,
    held: Held<'_>,
    old: &OldPath<'_>,
    new: &NewPath,
    shared: usize,
    path_length_m: f64,
    clock: Clock,
) -> ReplanChanges {
    let old_rest = old.rest();
    let old_local = &old_rest[..(new.rejoin + 1).min(old_rest.len())];
    let cell = input.mission.map.cell_size();
    let mut near = 0;
    let mut far = |q: &[f64; 3]| !near_polyline(*q, old_local, cell, &mut near);
    let head = &new.points[..new.points.len() - shared];
    let leaves_old_at = head.iter().find(|q| far(q)).copied();
    let rejoins_old_at = head.iter().rev().find(|q| far(q)).copied();
    ReplanChanges {
        added_length_m: path_length_m - length3(old_rest),
        leaves_old_at,
        rejoins_old_at,
        progress_m: input.progress,
        rejoin_progress_m: new.rejoin_s,
        obstacles_used: input.obstacles.len(),
        reused_plan: !matches!(held, Held::Nothing) || input.old_path.is_some(),
        reused_map: matches!(held, Held::Plan(_)),
        local_fm2_cells: new.local.map_or(0, |l| l.cells),
        old_path_ms: clock.old_path,
    }
}

/// The new path's waypoints: the old waypoints kept along the shared tail when the
/// old plan's are known, else the whole new path simplified.
fn waypoints(
    input: &Input<'_>,
    held: Held<'_>,
    old: &OldPath<'_>,
    path: &[[f64; 3]],
    shared: usize,
) -> Waypoints {
    let p = &input.mission.params;
    let (map, level, tolerance) = (&input.new_map, p.flight_level_m, p.waypoint_tolerance_m);
    match held.result() {
        Some(r) => waypoints::splice(map, path, shared, &old.full, &r.waypoints, level, tolerance),
        None => waypoints::simplify_path(map, path, level, tolerance),
    }
}

/// The DE report of the plan being flown, whose α the replan keeps: no DE runs in a
/// replan. Without that plan (no `plan_id`, no `--plan`) there is none to give, and
/// the report says that no DE ran: no evaluations, no population, no generations,
/// and in every row the one α flown with its cost.
fn de_report(held: Held<'_>, input: &Input<'_>) -> DeReport {
    if let Some(r) = held.result() {
        return r.de.clone();
    }
    let flown = CostAngle {
        cost_m: input.zigzag.cost_m,
        alpha_deg: input.alpha_deg,
    };
    DeReport {
        evaluations: 0,
        best: flown,
        worst: flown,
        median: flown,
        mean: flown,
        population: 0,
        generations: 0,
        seed: input.mission.params.de.seed,
    }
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
