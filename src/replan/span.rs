//! The span of the old path to replace: the columns of the rest of the corridor the
//! new obstacles change, and the points where the new path leaves and rejoins the
//! old one around them.

use geo::Intersects;

use super::obstacles::polygon_of;
use super::old_path::OldPath;
use super::request::Input;
use crate::fm2::{self, Window};

/// What the new obstacles change along the rest of the corridor.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Changed {
    /// Arc length along the zigzag of the first changed column (m).
    pub first: f64,
    /// Arc length along the zigzag of the last changed column (m).
    pub last: f64,
    /// For each obstacle of [`Input::obstacles`], whether it meets a changed column:
    /// only those can close the corridor.
    pub touching: Vec<bool>,
}

/// The columns of the corridor around the rest of the zigzag whose blocked layers
/// the new obstacles change; `None` when they change none ahead of the UAV. Only
/// columns under a new obstacle can differ, so only those are looked at.
pub(super) fn changed_columns(input: &Input<'_>) -> Option<Changed> {
    let (map, p) = (&input.mission.map, &input.mission.params);
    let c = map.cell_size();
    let along = &input.along;
    let ring_points: Vec<[f64; 2]> = input
        .obstacles
        .iter()
        .flat_map(|o| o.inflated.iter().flatten().copied())
        .collect();
    if ring_points.is_empty() {
        return None;
    }
    let polygons: Vec<Vec<geo::Polygon>> = input
        .obstacles
        .iter()
        .map(|o| o.inflated.iter().map(|r| polygon_of(r)).collect())
        .collect();
    let rest_line = along.sub_line(input.progress, along.total, None);
    let cols = Window::around(map, &ring_points, c);
    let mask = fm2::corridor_mask(
        cols.shape.nx,
        cols.shape.ny,
        c,
        &cols.local_polyline(map, &rest_line),
        p.corridor_radius_m,
    );
    let mut span: Option<(f64, f64)> = None;
    let mut touching = vec![false; input.obstacles.len()];
    for (n, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (i, j) = (cols.i0 + n % cols.shape.nx, cols.j0 + n / cols.shape.nx);
        if !input.column_changed(i, j) {
            continue;
        }
        let cell = geo::Rect::new(
            (i as f64 * c, j as f64 * c),
            ((i + 1) as f64 * c, (j + 1) as f64 * c),
        );
        for (t, rings) in touching.iter_mut().zip(&polygons) {
            *t = *t || rings.iter().any(|r| cell.intersects(r));
        }
        let s = along
            .project([(i as f64 + 0.5) * c, (j as f64 + 0.5) * c])
            .0;
        if s >= input.progress - p.corridor_radius_m {
            span = Some(span.map_or((s, s), |(a, b)| (a.min(s), b.max(s))));
        }
    }
    span.map(|(first, last)| Changed {
        first,
        last,
        touching,
    })
}

/// Where the new path leaves the old one and where it rejoins it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Span {
    /// Index in [`OldPath::rest`] of the point FM² starts from; 0 when it starts at
    /// the UAV itself.
    pub leave: usize,
    /// Where FM² starts: that point, or the UAV.
    pub start: [f64; 3],
    /// Arc length along the zigzag of the start (m).
    pub start_s: f64,
    /// Index in [`OldPath::rest`] of the rejoin point, FM²'s goal.
    pub rejoin: usize,
    /// The rejoin point.
    pub rejoin_point: [f64; 3],
    /// Arc length along the zigzag of the rejoin point (m).
    pub rejoin_s: f64,
}

/// The span around the changed columns: it leaves the old path a corridor's width
/// plus a band's spacing before the first change, and rejoins it as far past the
/// last one, so the wave has room to go round and come back to the flight level.
pub(super) fn find(input: &Input<'_>, old: &OldPath<'_>, changed: &Changed) -> Span {
    let p = &input.mission.params;
    let (rest, params) = (old.rest(), old.rest_params());
    let total = input.along.total;
    let margin = p.corridor_radius_m + p.band_spacing_m;
    let target = (changed.last + margin).min(total);
    let rejoin = params
        .iter()
        .position(|s| *s >= target)
        .unwrap_or(rest.len() - 1);
    let (rejoin_point, rejoin_s) = (rest[rejoin], params[rejoin].min(total));
    // The old path is kept up to the leave point only if no point of it lies over a
    // changed column (one behind the UAV along the zigzag may).
    let leave = params
        .iter()
        .take(rejoin + 1)
        .position(|s| *s > changed.first - margin)
        .unwrap_or(0)
        .saturating_sub(1);
    let unchanged = |q: &[f64; 3]| {
        input
            .new_map
            .cell_of(*q)
            .is_some_and(|(i, j, _)| !input.column_changed(i, j))
    };
    let leave = if rest[..=leave].iter().all(unchanged) {
        leave
    } else {
        0
    };
    let (start, start_s) = if leave == 0 {
        (input.position, input.progress)
    } else {
        (rest[leave], params[leave])
    };
    Span {
        leave,
        start,
        start_s,
        rejoin,
        rejoin_point,
        rejoin_s,
    }
}
