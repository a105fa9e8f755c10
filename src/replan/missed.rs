//! What a detour costs: its added length, and the part of the area the old path's
//! detoured stretches photographed that the new path no longer does (m² and
//! GeoJSON); with `cover_missed`, the extra legs that fly the missed band again.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::around::passable;
use super::detour::{DetourStretch, Way};
use super::near::NearGrid;
use super::old_path::OldPath;
use super::request::Input;
use super::splice::NewPath;
use crate::control::{Cancelled, Control};
use crate::fm2::detour::{self as planar, Blocked};
use crate::fm2::Window;
use crate::geometry::{dist2, inside_ring, length3};

/// Samples of the uncovered area per cell along each axis.
const SAMPLES_PER_CELL: f64 = 2.0;

/// A detour's account.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DetourReport {
    /// The blocked stretches, in flight order, and the way chosen for each.
    pub stretches: Vec<DetourStretch>,
    /// Length the detours and the extra legs add to the old path (m).
    pub added_length_m: f64,
    /// Area of the polygon that the old path's detoured stretches photographed (within
    /// half a band spacing) and the new path does not, extra legs flown (m²; sampled
    /// at half a cell).
    pub uncovered_m2: f64,
    /// That area as a GeoJSON MultiPolygon (lon/lat with `map.origin`, else local
    /// metres), one rectangle per run of samples along x.
    #[schema(value_type = Object)]
    pub uncovered: serde_json::Value,
    /// The extra legs flown with `cover_missed`, in flight order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_legs: Vec<ExtraLeg>,
    /// Stretches of missed band that `cover_missed` could not reach.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub unreached_legs: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// An extra leg: from a detour's rejoin point to a missed stretch of band, along it,
/// and back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExtraLeg {
    /// Where it leaves and rejoins the path (m).
    #[schema(value_type = Vec<f64>)]
    pub at: [f64; 3],
    /// The stretch of band it flies, its ends (m).
    #[schema(value_type = Vec<Vec<f64>>)]
    pub band: [[f64; 3]; 2],
    /// Its whole length (m).
    pub length_m: f64,
}

/// The detour's report for `new` (none without a detour), the extra legs first
/// inserted into it when the request asks for them.
pub(super) fn account(
    input: &Input<'_>,
    old: &OldPath<'_>,
    new: &mut NewPath,
    control: &Control,
) -> Result<Option<DetourReport>, Cancelled> {
    let Some(stretches) = new.detour.clone() else {
        return Ok(None);
    };
    let rest = old.rest();
    let old_stretches: Vec<&[[f64; 3]]> = stretches
        .iter()
        .filter_map(|s| {
            let a = rest.iter().position(|q| *q == s.leave).unwrap_or(0);
            let b = rest.iter().position(|q| *q == s.rejoin)?;
            Some(&rest[a..=b])
        })
        .collect();
    let hw = input.mission.params.band_spacing_m / 2.0;
    let mut extra_legs = Vec::new();
    let mut unreached_legs = 0;
    if input.cover_missed {
        for (s, stretch) in stretches.iter().zip(&old_stretches) {
            control.checkpoint()?;
            if s.way != Way::Around {
                continue;
            }
            match extra_leg(input, s.rejoin, stretch, &new.points, hw, control)? {
                Some((leg, points)) => {
                    if let Some(k) = new.points.iter().position(|q| *q == s.rejoin) {
                        new.points.splice(k + 1..k + 1, points);
                        extra_legs.push(leg);
                    }
                }
                None => unreached_legs += 1,
            }
        }
    }
    control.checkpoint()?;
    let (uncovered_m2, rects) = uncovered(input, &old_stretches, &new.points, hw);
    let added_length_m = stretches
        .iter()
        .map(|s| s.length_m - s.old_length_m)
        .sum::<f64>()
        + extra_legs.iter().map(|l| l.length_m).sum::<f64>();
    Ok(Some(DetourReport {
        stretches,
        added_length_m,
        uncovered_m2,
        uncovered: multipolygon(input, &rects),
        extra_legs,
        unreached_legs,
    }))
}

/// The longest run of the old stretch's points after its last blocked one that the new
/// path passes farther than half the half width from (so about half their footprint
/// is missed), if it is at least a cell long.
fn missed_run(
    input: &Input<'_>,
    stretch: &[[f64; 3]],
    path: &[[f64; 3]],
    hw: f64,
) -> Option<(usize, usize)> {
    let map = &input.new_map;
    let level = input.mission.params.flight_level_m;
    let near = NearGrid::new(&near_points(path, stretch, hw), 0.5 * hw);
    let missed = |q: &[f64; 3]| {
        let flyable = map
            .cell_of(*q)
            .is_some_and(|(i, j, _)| passable(input, level, i, j));
        flyable && !near.any_within(xy(*q))
    };
    // Only the band after the obstacle: past the stretch's last blocked point.
    let after = stretch
        .iter()
        .rposition(|q| {
            map.cell_of(*q)
                .is_none_or(|(i, j, _)| !passable(input, level, i, j))
        })
        .map_or(0, |n| n + 1);
    let mut best: Option<(usize, usize)> = None;
    let mut start = None;
    for (n, q) in stretch.iter().enumerate().skip(after) {
        match (missed(q), start) {
            (true, None) => start = Some(n),
            (false, Some(a)) => {
                best = longer(best, (a, n - 1), stretch);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        best = longer(best, (a, stretch.len() - 1), stretch);
    }
    best.filter(|&(a, b)| dist2(xy(stretch[a]), xy(stretch[b])) >= map.cell_size())
}

fn longer(
    best: Option<(usize, usize)>,
    run: (usize, usize),
    line: &[[f64; 3]],
) -> Option<(usize, usize)> {
    let len = |(a, b): (usize, usize)| length3(&line[a..=b]);
    match best {
        Some(b) if len(b) >= len(run) => Some(b),
        _ => Some(run),
    }
}

fn xy(p: [f64; 3]) -> [f64; 2] {
    [p[0], p[1]]
}

/// An extra leg and the points it inserts after its rejoin point.
type Leg = (ExtraLeg, Vec<[f64; 3]>);

/// The extra leg for one stretch: from `at` around what is blocked to the missed
/// run's nearer end, along it, and back to `at`; `None` when there is no missed run
/// or no way to it within the detour window's limit.
fn extra_leg(
    input: &Input<'_>,
    at: [f64; 3],
    stretch: &[[f64; 3]],
    path: &[[f64; 3]],
    hw: f64,
    control: &Control,
) -> Result<Option<Leg>, Cancelled> {
    let Some((a, b)) = missed_run(input, stretch, path, hw) else {
        return Ok(None);
    };
    let mut band = stretch[a..=b].to_vec();
    if dist2(xy(band[band.len() - 1]), xy(at)) < dist2(xy(band[0]), xy(at)) {
        band.reverse();
    }
    let (first, last) = (band[0], band[band.len() - 1]);
    let Some(out) = planar_way(input, at, first, control)? else {
        return Ok(None);
    };
    let Some(back) = planar_way(input, last, at, control)? else {
        return Ok(None);
    };
    let mut points = out;
    points.extend_from_slice(&band[1..]);
    points.extend_from_slice(&back[1..]);
    // `at` itself is already in the path: the leg's points are those after it.
    points.remove(0);
    let mut full = vec![at];
    full.extend_from_slice(&points);
    let leg = ExtraLeg {
        at,
        band: [first, last],
        length_m: length3(&full),
    };
    Ok(Some((leg, points)))
}

/// A planar way between two points at the flight level around what is blocked, in a
/// window of the detour's limit around them.
fn planar_way(
    input: &Input<'_>,
    a: [f64; 3],
    b: [f64; 3],
    control: &Control,
) -> Result<Option<Vec<[f64; 3]>>, Cancelled> {
    let map = &input.new_map;
    let c = map.cell_size();
    let level = input.mission.params.flight_level_m;
    let reach = input.mission.params.band_spacing_m;
    let win = Window::around(map, &[xy(a), xy(b)], reach);
    let (nx, ny) = (win.shape.nx, win.shape.ny);
    let cells: Vec<bool> = (0..nx * ny)
        .map(|n| !passable(input, level, win.i0 + n % nx, win.j0 + n / nx))
        .collect();
    let (x0, y0) = (win.i0 as f64 * c, win.j0 as f64 * c);
    let grid = Blocked {
        nx,
        ny,
        cell: c,
        cells: &cells,
    };
    let cancel = || control.is_cancelled();
    let local = |p: [f64; 3]| [p[0] - x0, p[1] - y0];
    let Some(way) = planar::around(grid, local(a), local(b), 2.0 * c, &cancel)? else {
        return Ok(None);
    };
    let mut points: Vec<[f64; 3]> = way.iter().map(|p| [p[0] + x0, p[1] + y0, 0.0]).collect();
    let n = points.len();
    points[0] = a;
    points[n - 1] = b;
    crate::fm2::planner::follow_terrain(map, &mut points, level, None, true);
    Ok(points
        .iter()
        .all(|p| map.is_free_point(*p))
        .then_some(points))
}

/// Points of `path` within the bounding box of `around` grown by `reach`.
fn near_points(path: &[[f64; 3]], around: &[[f64; 3]], reach: f64) -> Vec<[f64; 3]> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in around {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d] - reach);
            hi[d] = hi[d].max(p[d] + reach);
        }
    }
    path.iter()
        .filter(|p| (0..2).all(|d| p[d] >= lo[d] && p[d] <= hi[d]))
        .copied()
        .collect()
}

/// The uncovered area: samples at half a cell inside the polygon, within `hw` of an
/// old stretch and farther than `hw` from every point of the new path (its points are
/// at most half a cell apart). Gives m² and the runs of samples along x as
/// rectangles [x0, y0, x1, y1].
fn uncovered(
    input: &Input<'_>,
    stretches: &[&[[f64; 3]]],
    path: &[[f64; 3]],
    hw: f64,
) -> (f64, Vec<[f64; 4]>) {
    let ring = input.mission.area.vertices();
    let g = input.new_map.cell_size() / SAMPLES_PER_CELL;
    let mut rects = Vec::new();
    let mut count = 0usize;
    for stretch in stretches {
        let near = near_points(path, stretch, 2.0 * hw);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in *stretch {
            for d in 0..2 {
                lo[d] = lo[d].min(p[d] - hw);
                hi[d] = hi[d].max(p[d] + hw);
            }
        }
        let (old_near, new_near) = (NearGrid::new(stretch, hw), NearGrid::new(&near, hw));
        // A sample never lies in a rectangle of its own stretch (they are on earlier
        // rows, or behind it on its row).
        let earlier = rects.len();
        let (nx, ny) = (
            ((hi[0] - lo[0]) / g).ceil() as usize,
            ((hi[1] - lo[1]) / g).ceil() as usize,
        );
        for j in 0..ny {
            let y = lo[1] + (j as f64 + 0.5) * g;
            let mut run: Option<f64> = None;
            for i in 0..=nx {
                let x = lo[0] + (i as f64 + 0.5) * g;
                let q = [x, y];
                let missed = i < nx
                    && inside_ring(ring, q)
                    && old_near.any_within(q)
                    && !new_near.any_within(q)
                    && !in_earlier(&rects[..earlier], q);
                match (missed, run) {
                    (true, None) => run = Some(x),
                    (false, Some(x0)) => {
                        rects.push([x0 - g / 2.0, y - g / 2.0, x - g / 2.0, y + g / 2.0]);
                        run = None;
                    }
                    _ => {}
                }
                count += usize::from(missed);
            }
        }
    }
    (count as f64 * g * g, rects)
}

/// Whether a sample already lies in a rectangle of an earlier stretch.
fn in_earlier(rects: &[[f64; 4]], q: [f64; 2]) -> bool {
    rects
        .iter()
        .any(|r| q[0] > r[0] && q[0] < r[2] && q[1] > r[1] && q[1] < r[3])
}

/// The rectangles as a GeoJSON MultiPolygon.
fn multipolygon(input: &Input<'_>, rects: &[[f64; 4]]) -> serde_json::Value {
    let origin = input.new_map.origin();
    let at = |x: f64, y: f64| match origin {
        Some(o) => o.to_lon_lat(x, y),
        None => [x, y],
    };
    let polygons: Vec<serde_json::Value> = rects
        .iter()
        .map(|r| {
            let ring = [
                at(r[0], r[1]),
                at(r[2], r[1]),
                at(r[2], r[3]),
                at(r[0], r[3]),
                at(r[0], r[1]),
            ];
            serde_json::json!([ring])
        })
        .collect();
    serde_json::json!({"type": "MultiPolygon", "coordinates": polygons})
}
