//! The FM² planner: from a zigzag over a map to a smooth 3D path at the flight level.

use std::time::Instant;

use crate::control::{elapsed_ms, Cancelled, Control, Stage};
use crate::fmm::{self, DescentSettings};
use crate::terrain::Map;

use super::{corridor_mask, flight_level_speeds, velocity_2d, Window};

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
    #[error("the corridor's box needs {cells} cells, more than the limit of {limit}: split the area or use coarser cells")]
    TooLarge {
        /// Cells needed (at least: refused before the corridor is built, the fewest
        /// cells its window can hold).
        cells: u64,
        /// The limit.
        limit: u64,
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
#[derive(Debug, Clone, PartialEq)]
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
    if cells > s.max_cells {
        return Err(Fm2Error::TooLarge {
            cells,
            limit: s.max_cells,
        });
    }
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
    if cells > s.max_cells {
        return Err(Fm2Error::TooLarge {
            cells,
            limit: s.max_cells,
        });
    }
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
    follow_terrain(map, &mut points, s.flight_level_m);
    let descent = elapsed_ms(t);
    control.report(Stage::Path, 1.0);
    Ok(Fm2Path {
        points,
        start,
        goal,
        corridor_columns,
        window_cells: window.shape.len(),
        timings: Fm2Timings {
            velocity,
            flight_level,
            arrival,
            descent,
        },
    })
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

/// Terrain following below the layer's resolution (DESIGN §1.4), in three passes
/// that keep every point in free space:
/// 1. resample so no step exceeds half a cell (the descent's last move to the goal
///    and its discrete fallback moves can be longer);
/// 2. pull each point towards its target height, ground(x, y) + L_w raised to the
///    column's first free height, fully while the descent is within one cell of it
///    and fading to nothing at two cells, so the height stays continuous where the
///    wave had to leave the flight level;
/// 3. smooth the heights with a short moving average, then lift any point that
///    smoothing put below its column's free space.
///
/// Columns are blocked from the ground up, so any height above the column's first
/// free height (and below the ceiling) is free: the passes only ever need that bound.
pub(crate) fn follow_terrain(map: &Map, points: &mut Vec<[f64; 3]>, level_m: f64) {
    let c = map.cell_size();
    resample(points, 0.5 * c);
    let margin = 1e-3 * c;
    let ceiling = map.ceiling() - margin;
    let floor_at = |p: &[f64; 3]| -> f64 {
        let i = ((p[0] / c).floor().max(0.0) as usize).min(map.width() - 1);
        let j = ((p[1] / c).floor().max(0.0) as usize).min(map.height() - 1);
        map.datum() + map.blocked_layers(i, j) as f64 * c + margin
    };
    for p in points.iter_mut() {
        let target = (map.ground(p[0], p[1]) + level_m)
            .max(floor_at(p))
            .min(ceiling);
        let pull = (2.0 - (p[2] - target).abs() / c).clamp(0.0, 1.0);
        p[2] += pull * (target - p[2]);
    }
    let z: Vec<f64> = points.iter().map(|p| p[2]).collect();
    let n = z.len();
    const HALF_WINDOW: usize = 2;
    for (k, p) in points
        .iter_mut()
        .enumerate()
        .take(n.saturating_sub(1))
        .skip(1)
    {
        let (lo, hi) = (k.saturating_sub(HALF_WINDOW), (k + HALF_WINDOW).min(n - 1));
        let mean = z[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64;
        p[2] = mean.max(floor_at(p)).min(ceiling);
    }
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
