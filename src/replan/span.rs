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
    /// The changed columns ahead, in order along the zigzag.
    pub columns: Vec<Column>,
}

/// A changed column ahead of the UAV.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Column {
    /// Arc length along the zigzag of its centre's nearest point (m).
    pub s: f64,
    /// The map column (i, j).
    pub at: (usize, usize),
    /// Positions in [`Input::obstacles`] of the obstacles that meet it.
    pub obstacles: Vec<usize>,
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
    let mut columns = Vec::new();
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
        let meeting: Vec<usize> = polygons
            .iter()
            .enumerate()
            .filter(|(_, rings)| rings.iter().any(|r| cell.intersects(r)))
            .map(|(n, _)| n)
            .collect();
        for &n in &meeting {
            touching[n] = true;
        }
        let s = along
            .project([(i as f64 + 0.5) * c, (j as f64 + 0.5) * c])
            .0;
        if s >= input.progress - p.corridor_radius_m {
            span = Some(span.map_or((s, s), |(a, b)| (a.min(s), b.max(s))));
            columns.push(Column {
                s,
                at: (i, j),
                obstacles: meeting,
            });
        }
    }
    columns.sort_by(|a, b| a.s.total_cmp(&b.s));
    span.map(|(first, last)| Changed {
        first,
        last,
        touching,
        columns,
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
    let fallback = Span::from_uav(input, old, 0);
    find_after(input, old, changed, None).unwrap_or(fallback)
}

/// The changed columns in stretches, each with its span: a stretch ends where the
/// next changed column lies more than two margins (a corridor radius and a band
/// spacing each) further along the zigzag, and stretches whose spans would meet, or
/// between which the old path crosses a changed column, are one. So an obstacle
/// across two bands is passed on each band, and one at a turn once.
pub(super) fn stretches(
    input: &Input<'_>,
    old: &OldPath<'_>,
    changed: &Changed,
) -> Vec<(Span, Changed)> {
    let p = &input.mission.params;
    let margin = p.corridor_radius_m + p.band_spacing_m;
    let mut out: Vec<(Span, Changed)> = Vec::new();
    let mut open: Option<Changed> = None;
    for column in &changed.columns {
        match open.as_mut() {
            Some(run) if column.s - run.last <= 2.0 * margin => run.add(column),
            _ => {
                if let Some(run) = open.take() {
                    close(input, old, &mut out, run);
                }
                open = Some(Changed::starting(column, input.obstacles.len()));
            }
        }
    }
    if let Some(run) = open {
        close(input, old, &mut out, run);
    }
    out
}

/// Give the finished stretch `run` its span after the previous stretch's, or make it
/// one with the previous when they cannot be kept apart.
fn close(input: &Input<'_>, old: &OldPath<'_>, out: &mut Vec<(Span, Changed)>, run: Changed) {
    let after = out.last().map(|(span, _)| span.rejoin);
    match find_after(input, old, &run, after) {
        Some(span) if after.is_none_or(|a| span.leave > a) => out.push((span, run)),
        // Without a stretch before, a span always exists (from the UAV).
        _ => {
            if let Some((_, mut previous)) = out.pop() {
                for column in &run.columns {
                    previous.add(column);
                }
                close(input, old, out, previous);
            }
        }
    }
}

impl Changed {
    /// A stretch of one changed column.
    fn starting(column: &Column, obstacles: usize) -> Self {
        let mut run = Self {
            first: column.s,
            last: column.s,
            touching: vec![false; obstacles],
            columns: Vec::new(),
        };
        run.add(column);
        run
    }

    /// Add a changed column further along the zigzag.
    fn add(&mut self, column: &Column) {
        self.first = self.first.min(column.s);
        self.last = self.last.max(column.s);
        for &n in &column.obstacles {
            self.touching[n] = true;
        }
        self.columns.push(column.clone());
    }
}

impl Span {
    /// The span that starts at the UAV and rejoins at `rejoin`.
    fn from_uav(input: &Input<'_>, old: &OldPath<'_>, rejoin: usize) -> Self {
        let (rest, params) = (old.rest(), old.rest_params());
        Span {
            leave: 0,
            start: input.position,
            start_s: input.progress,
            rejoin,
            rejoin_point: rest[rejoin],
            rejoin_s: params[rejoin].min(input.along.total),
        }
    }
}

/// The span of `changed` whose kept old path runs from index `after` of the rest of
/// the old path (the previous stretch's rejoin point; `None`: from the UAV). The old
/// path is kept up to the leave point only if no point of it from there lies over a
/// changed column (one behind the UAV along the zigzag may): otherwise the span
/// starts at the UAV, or, after another stretch, there is none (`None`).
fn find_after(
    input: &Input<'_>,
    old: &OldPath<'_>,
    changed: &Changed,
    after: Option<usize>,
) -> Option<Span> {
    let p = &input.mission.params;
    let (rest, params) = (old.rest(), old.rest_params());
    let total = input.along.total;
    let margin = p.corridor_radius_m + p.band_spacing_m;
    let target = (changed.last + margin).min(total);
    let rejoin = params
        .iter()
        .position(|s| *s >= target)
        .unwrap_or(rest.len() - 1);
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
    let from = after.unwrap_or(0);
    let kept = leave >= from && rest[from..=leave].iter().all(unchanged);
    match (kept, after) {
        (true, _) if leave > 0 => Some(Span {
            leave,
            start: rest[leave],
            start_s: params[leave],
            rejoin,
            rejoin_point: rest[rejoin],
            rejoin_s: params[rejoin].min(total),
        }),
        (_, None) => Some(Span::from_uav(input, old, rejoin)),
        _ => None,
    }
}
