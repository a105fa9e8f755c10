//! The FM² planner: from a zigzag over a map to a smooth 3D path at the flight level.

use std::time::Instant;

use crate::control::{elapsed_ms, Cancelled, Control, Stage};
use crate::fmm::{self, DescentSettings};
use crate::terrain::Map;

use super::{corridor_mask, flight_level_speeds, velocity_2d, PlanningGrid, Window};

/// FM² settings (DESIGN §1.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fm2Settings {
    /// Flight level L_w above the ground (m).
    pub flight_level_m: f64,
    /// Exponent on the flight layer.
    pub p1: f64,
    /// Exponent elsewhere.
    pub p2: f64,
    /// Half width of the corridor W0 (m).
    pub corridor_radius_m: f64,
    /// Largest speed of W.
    pub w_max: f64,
    /// Speeds below this are raised to it, so the wave passes everywhere in the corridor.
    pub speed_floor: f64,
    /// Most cells the corridor's window may hold.
    pub max_cells: u64,
    /// Planning cells per DEM cell along each axis: 1 plans on the DEM's grid, an odd
    /// m > 1 on a [`PlanningGrid`] of cells m times smaller over the corridor's box.
    pub refine: usize,
    /// Steepest climb or descent of the path (degrees from the horizontal), if bounded.
    pub max_climb_deg: Option<f64>,
}

/// Why no path could be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Fm2Error {
    /// The zigzag runs off the map, so its corridor is cut by the map's edge.
    #[error("the zigzag leaves the map near ({x:.1}, {y:.1}) m: keep the area at least D/2 plus the corridor radius inside the map's edge")]
    LeavesMap {
        /// Where (m).
        x: f64,
        /// Where (m).
        y: f64,
    },
    /// The start or the goal has no free cell at the flight level.
    #[error("the {what} at ({x:.1}, {y:.1}) m lies inside terrain or an obstacle up to the top of the grid")]
    Blocked {
        /// "start" or "goal".
        what: &'static str,
        /// Where (m).
        x: f64,
        /// Where (m).
        y: f64,
    },
    /// Terrain or obstacles close the corridor between start and goal.
    #[error("terrain or obstacles cut the corridor near ({x:.1}, {y:.1}) m: no free way along the zigzag reaches the goal")]
    CorridorCut {
        /// Where the zigzag first becomes unreachable, seen from the goal (m).
        x: f64,
        /// Where (m).
        y: f64,
    },
    /// The corridor's window is larger than the deployment allows.
    #[error("the corridor's box needs {cells} cells of {cell_m:.3} m, more than the FM² cell limit of {limit} (--max-fm2-cells, FM2COVER_MAX_FM2_CELLS): split the area, widen the band spacing or use coarser cells")]
    TooLarge {
        /// Cells needed (at least: refused before the corridor is built, the fewest
        /// cells its window can hold).
        cells: u64,
        /// The limit.
        limit: u64,
        /// The planning cell's edge (m).
        cell_m: f64,
    },
    /// The zigzag has no points, so there is no start or goal.
    #[error("gradient descent failed: empty zigzag")]
    EmptyZigzag,
    /// Gradient descent failed (a defect: the arrival times always lead to the goal).
    #[error("gradient descent failed: {0}")]
    Descent(#[from] fmm::DescentError),
    /// Cancelled at a checkpoint.
    #[error("cancelled")]
    Cancelled,
}

impl From<Cancelled> for Fm2Error {
    fn from(_: Cancelled) -> Self {
        Self::Cancelled
    }
}

/// Wall-clock time of each FM² step, in milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Fm2Timings {
    /// W0 and the 2D velocity map.
    pub velocity: f64,
    /// Algorithm 1: the 3D speeds with the flight level.
    pub flight_level: f64,
    /// Arrival times from the goal.
    pub arrival: f64,
    /// Gradient descent and terrain following.
    pub descent: f64,
}

/// The planned path and what FM² worked on.
#[derive(Debug, Clone)]
pub struct Fm2Path {
    /// Points (x, y, z) in metres, start first, goal last.
    pub points: Vec<[f64; 3]>,
    /// The start: the zigzag's first point at the flight level.
    pub start: [f64; 3],
    /// The goal: the zigzag's last point at the flight level.
    pub goal: [f64; 3],
    /// Columns in the corridor W0.
    pub corridor_columns: usize,
    /// Cells of the window FM² solved on (corridor box × usable layers).
    pub window_cells: usize,
    /// The planning cell's edge (m): the DEM's, or the [`PlanningGrid`]'s.
    pub cell_m: f64,
    /// The finer grid FM² planned on, when the settings asked for one.
    pub planning: Option<PlanningGrid>,
    /// Step timings.
    pub timings: Fm2Timings,
}

/// The columns of the corridor's box around `polyline`, once the fewest cells its
/// window can hold ([`Window::cells_at_least`]) are known to be within
/// `s.max_cells`: a window too large is refused from the polyline's bounding box
/// alone, before the corridor is rasterised or anything is allocated for it.
pub fn check_window_size(
    map: &Map,
    polyline: &[[f64; 2]],
    s: &Fm2Settings,
) -> Result<Window, Fm2Error> {
    let columns = Window::around(map, polyline, s.corridor_radius_m + map.cell_size());
    let cells = columns.cells_at_least(map, polyline, s.flight_level_m);
    within_cells(cells, s, map.cell_size())?;
    Ok(columns)
}

/// Plan the FM² path along `zigzag` (the flown polyline, bands and sampled arcs).
pub fn plan_path(
    map: &Map,
    zigzag: &[[f64; 2]],
    s: &Fm2Settings,
    control: &Control,
) -> Result<Fm2Path, Fm2Error> {
    let [ex, ey] = map.extent();
    if let Some(p) = zigzag
        .iter()
        .find(|p| !(0.0..ex).contains(&p[0]) || !(0.0..ey).contains(&p[1]))
    {
        return Err(Fm2Error::LeavesMap { x: p[0], y: p[1] });
    }
    if s.refine > 1 {
        return on_planning_grid(map, zigzag, s, |grid, line, unit| {
            plan_path(&grid.map, line, unit, control)
        });
    }
    let (Some(&first), Some(&last)) = (zigzag.first(), zigzag.last()) else {
        return Err(Fm2Error::EmptyZigzag);
    };
    let start = flight_point(map, first, s.flight_level_m).ok_or(Fm2Error::Blocked {
        what: "start",
        x: first[0],
        y: first[1],
    })?;
    let goal = flight_point(map, last, s.flight_level_m).ok_or(Fm2Error::Blocked {
        what: "goal",
        x: last[0],
        y: last[1],
    })?;

    solve_between(map, zigzag, s, control, start, goal, false)
}

/// FM² along `polyline` from `start` to `goal` (both free points in metres): the
/// corridor around the polyline, its window, the speeds, arrival times from the goal
/// and the descent from the start. With `stop_at_start` the wave stops as soon as it
/// reaches the start's cell: cells accepted by then hold final times and every other
/// cell a time no lower than the start's, so the descent is unchanged.
pub fn solve_between(
    map: &Map,
    polyline: &[[f64; 2]],
    s: &Fm2Settings,
    control: &Control,
    start: [f64; 3],
    goal: [f64; 3],
    stop_at_start: bool,
) -> Result<Fm2Path, Fm2Error> {
    if s.refine > 1 {
        return on_planning_grid(map, polyline, s, |grid, line, unit| {
            let (a, b) = (grid.to_local(start), grid.to_local(goal));
            solve_between(&grid.map, line, unit, control, a, b, stop_at_start)
        });
    }
    let c = map.cell_size();
    let zigzag = polyline;
    let first = zigzag.first().copied().unwrap_or([start[0], start[1]]);
    let t = Instant::now();
    control.report(Stage::Velocity, 0.0);
    // Work on the corridor's box only: everything outside it is blocked anyway.
    let columns = check_window_size(map, zigzag, s)?;
    control.checkpoint()?;
    let (wx, wy) = (columns.shape.nx, columns.shape.ny);
    let mask = corridor_mask(
        wx,
        wy,
        c,
        &columns.local_polyline(map, zigzag),
        s.corridor_radius_m,
    );
    control.checkpoint()?;
    let corridor_columns = mask.iter().filter(|m| **m).count();
    let window = columns.with_layers_for(map, &mask, s.flight_level_m);
    let cells = window.shape.len() as u64;
    within_cells(cells, s, c)?;
    control.checkpoint()?;
    let w2 = velocity_2d(&mask, wx, wy, c, s.w_max, &|| control.is_cancelled())?;
    let velocity = elapsed_ms(t);
    control.checkpoint()?;

    let t = Instant::now();
    let speed = flight_level_speeds(
        map,
        &window,
        &w2,
        s.flight_level_m,
        s.p1,
        s.p2,
        s.speed_floor,
    );
    let flight_level = elapsed_ms(t);
    control.report(Stage::Velocity, 1.0);
    control.checkpoint()?;

    let t = Instant::now();
    control.report(Stage::Arrival, 0.0);
    let shape = window.shape;
    let g = window.to_grid(map, goal);
    let sources = fmm::point_source(shape, c, &speed, [g[0] * c, g[1] * c, g[2] * c]);
    let cancelled = || control.is_cancelled();
    let stop = if stop_at_start {
        map.cell_of(start).and_then(|cell| window.index(cell))
    } else {
        None
    };
    let times = fmm::arrival_times_cancellable(shape, c, &speed, &sources, stop, &cancelled)?;
    let arrival = elapsed_ms(t);
    control.report(Stage::Arrival, 1.0);

    let t = Instant::now();
    control.report(Stage::Path, 0.0);
    let at = |p: [f64; 3]| {
        map.cell_of(p)
            .and_then(|cell| window.index(cell))
            .map_or(f64::INFINITY, |n| times[n])
    };
    if !at(start).is_finite() {
        // Walk back from the goal to the first point of the zigzag the wave missed.
        let cut = zigzag
            .iter()
            .rev()
            .find(|p| flight_point(map, **p, s.flight_level_m).is_none_or(|q| !at(q).is_finite()))
            .copied()
            .unwrap_or(first);
        return Err(Fm2Error::CorridorCut {
            x: cut[0],
            y: cut[1],
        });
    }
    let settings = DescentSettings {
        max_steps: 40 * (shape.nx + shape.ny + shape.nz) + 20 * corridor_columns,
        ..DescentSettings::default()
    };
    let path = fmm::descend(shape, &times, window.to_grid(map, start), g, &settings)?;
    let mut points: Vec<[f64; 3]> = path.into_iter().map(|q| window.to_metres(map, q)).collect();
    if let Some(p) = points.first_mut() {
        *p = start;
    }
    if let Some(p) = points.last_mut() {
        *p = goal;
    }
    follow_terrain(
        map,
        &mut points,
        s.flight_level_m,
        s.max_climb_deg,
        stop_at_start,
    );
    let (start, goal) = (
        points.first().copied().unwrap_or(start),
        points.last().copied().unwrap_or(goal),
    );
    let descent = elapsed_ms(t);
    control.report(Stage::Path, 1.0);
    Ok(Fm2Path {
        points,
        start,
        goal,
        corridor_columns,
        window_cells: window.shape.len(),
        cell_m: c,
        planning: None,
        timings: Fm2Timings {
            velocity,
            flight_level,
            arrival,
            descent,
        },
    })
}

/// FM² on the [`PlanningGrid`] around `polyline`: `solve` runs on the grid's map with
/// the polyline in its frame and settings for that grid (no further refinement), and
/// the path and any place an error names come back in the DEM's frame.
fn on_planning_grid(
    map: &Map,
    polyline: &[[f64; 2]],
    s: &Fm2Settings,
    solve: impl FnOnce(&PlanningGrid, &[[f64; 2]], &Fm2Settings) -> Result<Fm2Path, Fm2Error>,
) -> Result<Fm2Path, Fm2Error> {
    let grid = PlanningGrid::around(map, polyline, s)?;
    let line: Vec<[f64; 2]> = polyline.iter().map(|p| grid.to_local2(*p)).collect();
    let unit = Fm2Settings { refine: 1, ..*s };
    let back = |x: f64, y: f64| grid.to_map([x, y, 0.0]);
    let mut path = solve(&grid, &line, &unit).map_err(|e| match e {
        Fm2Error::LeavesMap { x, y } => {
            let [x, y, _] = back(x, y);
            Fm2Error::LeavesMap { x, y }
        }
        Fm2Error::Blocked { what, x, y } => {
            let [x, y, _] = back(x, y);
            Fm2Error::Blocked { what, x, y }
        }
        Fm2Error::CorridorCut { x, y } => {
            let [x, y, _] = back(x, y);
            Fm2Error::CorridorCut { x, y }
        }
        other => other,
    })?;
    for p in &mut path.points {
        *p = grid.to_map(*p);
    }
    path.start = grid.to_map(path.start);
    path.goal = grid.to_map(path.goal);
    path.planning = Some(grid);
    Ok(path)
}

/// The point over (x, y) at the flight level: ground + L_w when that cell is free,
/// else the middle of the column's flight layer (the first free layer above).
pub fn flight_point(map: &Map, xy: [f64; 2], level_m: f64) -> Option<[f64; 3]> {
    let c = map.cell_size();
    let (i, j) = ((xy[0] / c).floor(), (xy[1] / c).floor());
    if i < 0.0 || j < 0.0 || i as usize >= map.width() || j as usize >= map.height() {
        return None;
    }
    let (i, j) = (i as usize, j as usize);
    let k = map.flight_layer(i, j, level_m)?;
    let ideal = [xy[0], xy[1], map.ground(xy[0], xy[1]) + level_m];
    if map.cell_of(ideal) == Some((i, j, k)) {
        Some(ideal)
    } else {
        Some([xy[0], xy[1], map.datum() + (k as f64 + 0.5) * c])
    }
}

/// Terrain following below the layer's resolution (DESIGN §1.4), in passes that keep
/// every point in free space:
/// 1. resample so no step exceeds half a cell (the descent's last move to the goal
///    and its discrete fallback moves can be longer);
/// 2. put each point at its target height: ground(x, y) + L_w, raised to the
///    column's first free height and kept below the ceiling. The descent's own
///    height is not kept: where the wave crossed a valley high above the flight
///    level, the path dives with the ground;
/// 3. lift points so that no step climbs or descends more steeply than
///    `max_climb_deg` (or [`DEFAULT_MAX_CLIMB_DEG`]), which turns the vertical jumps
///    of the free height at obstacles and terrain steps into ramps.
///
/// Columns are blocked from the ground up, so any height above the column's first
/// free height (and below the ceiling) is free: the passes only ever raise a point
/// above its target. With `pin_ends` the first and the last point keep their height
/// (a replan joins them to the old path); otherwise they are lifted like the others.
pub(crate) fn follow_terrain(
    map: &Map,
    points: &mut Vec<[f64; 3]>,
    level_m: f64,
    max_climb_deg: Option<f64>,
    pin_ends: bool,
) {
    let c = map.cell_size();
    resample(points, 0.5 * c);
    let margin = 1e-3 * c;
    let ceiling = map.ceiling() - margin;
    let floor_at = |p: &[f64; 3]| -> f64 {
        let i = ((p[0] / c).floor().max(0.0) as usize).min(map.width() - 1);
        let j = ((p[1] / c).floor().max(0.0) as usize).min(map.height() - 1);
        map.datum() + map.blocked_layers(i, j) as f64 * c + margin
    };
    let n = points.len();
    for (k, p) in points.iter_mut().enumerate() {
        if pin_ends && (k == 0 || k + 1 == n) {
            continue;
        }
        p[2] = (map.ground(p[0], p[1]) + level_m)
            .max(floor_at(p))
            .min(ceiling);
    }
    let slope = max_climb_deg
        .unwrap_or(DEFAULT_MAX_CLIMB_DEG)
        .to_radians()
        .tan();
    limit_climb(points, slope, pin_ends);
}

/// Without `params.max_climb_deg`, the steepest step terrain following leaves: steep
/// enough to hug any slope the grid's free space allows at the flight level, not a
/// wall (a layer's jump over half a cell is 63°).
pub const DEFAULT_MAX_CLIMB_DEG: f64 = 70.0;

/// Raise heights to the lowest profile at or above them whose steps rise or fall
/// at most `slope` times their horizontal length: z_i ← max_j (z_j − slope · s_ij),
/// s_ij the horizontal distance along the path, in one pass each way. Only raises,
/// and never above the highest height given. With `pin_ends` the first and last
/// heights are kept (and steps next to them may stay steeper).
fn limit_climb(points: &mut [[f64; 3]], slope: f64, pin_ends: bool) {
    let n = points.len();
    if n < 2 {
        return;
    }
    let (lo, hi) = if pin_ends { (1, n - 1) } else { (0, n) };
    let run = |a: &[f64; 3], b: &[f64; 3]| (b[0] - a[0]).hypot(b[1] - a[1]);
    for k in 1..n {
        let lowest = points[k - 1][2] - slope * run(&points[k - 1], &points[k]);
        if (lo..hi).contains(&k) && points[k][2] < lowest {
            points[k][2] = lowest;
        }
    }
    for k in (0..n - 1).rev() {
        let lowest = points[k + 1][2] - slope * run(&points[k], &points[k + 1]);
        if (lo..hi).contains(&k) && points[k][2] < lowest {
            points[k][2] = lowest;
        }
    }
}

/// The steepest climb or descent between consecutive points, in degrees from the
/// horizontal (0 for fewer than two points; 90 for a vertical step).
pub fn max_climb_deg(points: &[[f64; 3]]) -> f64 {
    points
        .windows(2)
        .map(|w| {
            let run = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            let rise = (w[1][2] - w[0][2]).abs();
            if rise == 0.0 {
                0.0
            } else {
                rise.atan2(run).to_degrees()
            }
        })
        .fold(0.0, f64::max)
}

/// Split every segment longer than `max_step` into equal pieces.
fn resample(points: &mut Vec<[f64; 3]>, max_step: f64) {
    let mut out = Vec::with_capacity(points.len());
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = crate::geometry::dist3(a, b);
        let pieces = (len / max_step).ceil().max(1.0) as usize;
        for q in 0..pieces {
            let t = q as f64 / pieces as f64;
            out.push([
                a[0] + t * (b[0] - a[0]),
                a[1] + t * (b[1] - a[1]),
                a[2] + t * (b[2] - a[2]),
            ]);
        }
    }
    if let Some(&last) = points.last() {
        out.push(last);
    }
    *points = out;
}

/// [`Fm2Error::TooLarge`] when a window of `cells` cells (of `cell_m`) is over the
/// settings' limit.
pub(super) fn within_cells(cells: u64, s: &Fm2Settings, cell_m: f64) -> Result<(), Fm2Error> {
    if cells > s.max_cells {
        return Err(Fm2Error::TooLarge {
            cells,
            limit: s.max_cells,
            cell_m,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A profile of random heights along a wandering track.
    fn profile(n: usize) -> Vec<[f64; 3]> {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut x, mut y) = (0.0, 0.0);
        (0..n)
            .map(|_| {
                x += 5.0 * next();
                y += 5.0 * (next() - 0.5);
                [x, y, 100.0 + 40.0 * next()]
            })
            .collect()
    }

    #[test]
    fn limiting_the_climb_only_raises_and_meets_the_bound() {
        let given = profile(400);
        for pin in [false, true] {
            let mut p = given.clone();
            limit_climb(&mut p, 20f64.to_radians().tan(), pin);
            let top = given.iter().map(|q| q[2]).fold(f64::MIN, f64::max);
            for (a, b) in given.iter().zip(&p) {
                assert!(b[2] >= a[2] && b[2] <= top, "{a:?} → {b:?}");
                assert_eq!((a[0], a[1]), (b[0], b[1]));
            }
            let inner = if pin { &p[1..p.len() - 1] } else { &p[..] };
            assert!(
                max_climb_deg(inner) <= 20.0 + 1e-9,
                "{}",
                max_climb_deg(inner)
            );
            // The lowest such profile: each raised point is held up by a neighbour's
            // bound, so lowering it would break the bound.
            for k in 1..p.len() - 1 {
                if p[k][2] > given[k][2] + 1e-9 {
                    let run = |a: [f64; 3], b: [f64; 3]| (b[0] - a[0]).hypot(b[1] - a[1]);
                    let held = [k - 1, k + 1].iter().any(|&m| {
                        (p[m][2] - p[k][2] - 20f64.to_radians().tan() * run(p[m], p[k])).abs()
                            < 1e-9
                    });
                    assert!(held, "point {k} raised for nothing");
                }
            }
            if pin {
                assert_eq!(p[0], given[0]);
                assert_eq!(p[p.len() - 1], given[given.len() - 1]);
            }
        }
    }

    #[test]
    fn the_steepest_step_is_measured_from_the_horizontal() {
        let p = [
            [0.0, 0.0, 0.0],
            [3.0, 4.0, 5.0],
            [3.0, 4.0, 5.0],
            [3.0, 4.0, 7.0],
        ];
        assert!((max_climb_deg(&p[..2]) - 45.0).abs() < 1e-12);
        assert_eq!(max_climb_deg(&p[1..3]), 0.0);
        assert_eq!(max_climb_deg(&p), 90.0);
        assert_eq!(max_climb_deg(&p[..1]), 0.0);
    }
}
