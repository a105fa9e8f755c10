//! Going around: the classic FM² in the plane ([`fm2::detour`]) from a span's start
//! to its rejoin point, outside the corridor, in a window around the blocked stretch
//! grown until a way exists, then lifted to the flight level above the ground.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::request::Input;
use super::span::{Changed, Span};
use crate::control::Control;
use crate::fm2::detour::{self, Blocked};
use crate::fm2::planner::follow_terrain;
use crate::fm2::{Fm2Settings, Window};
use crate::plan::PlanError;

/// The window's reach starts at a band spacing beyond the blocked stretch and its
/// leave and rejoin points, and doubles up to this many band spacings.
pub const REACH_LIMIT_SPACINGS: f64 = 8.0;

/// d_sat of the detour's velocity map, in cells: the way keeps about this much room
/// from what is blocked where it can (the clearance is already in the blocked cells).
const SATURATION_CELLS: f64 = 2.0;

/// The window a detour was found in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DetourWindow {
    /// Its columns along x and y.
    pub columns: [usize; 2],
    /// Its cells (columns: the detour is planned in the plane).
    pub cells: usize,
    /// How far it reaches beyond the blocked stretch and the leave and rejoin points (m).
    pub reach_m: f64,
    /// Windows tried, this one included (each twice the reach of the one before).
    pub attempts: usize,
}

/// A way around, or the reach within which there is none.
#[derive(Debug)]
pub(super) enum Around {
    /// The way, from the span's start to its rejoin point, and its window.
    Found {
        points: Vec<[f64; 3]>,
        window: DetourWindow,
    },
    /// No way within this reach (m), the limit.
    NoWay { limit_m: f64 },
}

/// The limit of the window's reach for these parameters (m).
pub(super) fn reach_limit(input: &Input<'_>) -> f64 {
    REACH_LIMIT_SPACINGS * input.mission.params.band_spacing_m
}

/// Whether the detour may pass over map column (i, j) at the flight level: not a
/// column the new obstacles changed, and not one blocked up to the grid's top.
pub(super) fn passable(input: &Input<'_>, level_m: f64, i: usize, j: usize) -> bool {
    !input.column_changed(i, j) && input.new_map.flight_layer(i, j, level_m).is_some()
}

/// The way around `run` from `span`'s start to its rejoin point.
pub(super) fn solve(
    input: &Input<'_>,
    span: &Span,
    run: &Changed,
    settings: &Fm2Settings,
    control: &Control,
) -> Result<Around, PlanError> {
    let map = &input.new_map;
    let c = map.cell_size();
    let level = settings.flight_level_m;
    let mut anchors: Vec<[f64; 2]> = run
        .columns
        .iter()
        .map(|col| [(col.at.0 as f64 + 0.5) * c, (col.at.1 as f64 + 0.5) * c])
        .collect();
    let (a, b) = (span.start, span.rejoin_point);
    anchors.extend([[a[0], a[1]], [b[0], b[1]]]);
    let limit = reach_limit(input);
    let mut reach = input.mission.params.band_spacing_m.min(limit);
    let whole = (map.width(), map.height());
    for attempts in 1.. {
        let win = Window::around(map, &anchors, reach);
        let (nx, ny) = (win.shape.nx, win.shape.ny);
        if (nx * ny) as u64 > settings.max_cells {
            break;
        }
        let cells: Vec<bool> = (0..nx * ny)
            .map(|n| !passable(input, level, win.i0 + n % nx, win.j0 + n / nx))
            .collect();
        control.checkpoint()?;
        let (x0, y0) = (win.i0 as f64 * c, win.j0 as f64 * c);
        let local = |p: [f64; 3]| [p[0] - x0, p[1] - y0];
        let grid = Blocked {
            nx,
            ny,
            cell: c,
            cells: &cells,
        };
        let cancel = || control.is_cancelled();
        let saturation = SATURATION_CELLS * c;
        if let Some(way) = detour::around(grid, local(a), local(b), saturation, &cancel)? {
            let points = lift(input, settings, &way, [x0, y0], a, b);
            if points.iter().all(|p| map.is_free_point(*p)) {
                let window = DetourWindow {
                    columns: [nx, ny],
                    cells: nx * ny,
                    reach_m: reach,
                    attempts,
                };
                return Ok(Around::Found { points, window });
            }
        }
        let covers_map = win.i0 == 0 && win.j0 == 0 && (nx, ny) == whole;
        if reach >= limit || covers_map {
            break;
        }
        reach = (2.0 * reach).min(limit);
    }
    Ok(Around::NoWay { limit_m: limit })
}

/// The planar way (window metres, the window's corner at `corner`) at the flight
/// level: each point at ground + L_w, raised where the ground's blocked layers or the
/// climb bound ask, its ends the span's own points.
fn lift(
    input: &Input<'_>,
    settings: &Fm2Settings,
    way: &[[f64; 2]],
    corner: [f64; 2],
    start: [f64; 3],
    rejoin: [f64; 3],
) -> Vec<[f64; 3]> {
    let mut points: Vec<[f64; 3]> = way
        .iter()
        .map(|p| [p[0] + corner[0], p[1] + corner[1], 0.0])
        .collect();
    if let Some(p) = points.first_mut() {
        *p = start;
    }
    if let Some(p) = points.last_mut() {
        *p = rejoin;
    }
    follow_terrain(
        &input.new_map,
        &mut points,
        settings.flight_level_m,
        settings.max_climb_deg,
        true,
    );
    points
}
