//! Detours: each stretch of the old path that the new obstacles block is replaced by
//! the shorter of two ways, the corridor's FM² (which climbs over what has a top,
//! when overfly is allowed) and the way around outside the corridor ([`around`]).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::around::{self, Around, DetourWindow};
use super::local;
use super::obstacles::Blocker;
use super::old_path::OldPath;
use super::request::Input;
use super::span::{self, Changed, Span};
use super::splice::{self, LocalFm2, NewPath, Piece};
use crate::control::Control;
use crate::fm2::{Fm2Path, Fm2Settings, Fm2Timings};
use crate::geometry::length3;
use crate::plan::{Infeasible, PlanError};

/// Which way a stretch is flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Way {
    /// The corridor's FM² in 3D: along the zigzag, over what has a top.
    Corridor,
    /// Around, outside the corridor, at the flight level.
    Around,
}

/// One blocked stretch and the way chosen for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DetourStretch {
    /// The way flown.
    pub way: Way,
    /// Indices in the request's `obstacles` of the new obstacles on this stretch.
    pub obstacles: Vec<usize>,
    /// Indices in the request's `no_fly` of the zones on this stretch.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub no_fly: Vec<usize>,
    /// Where it leaves the old path (m).
    #[schema(value_type = Vec<f64>)]
    pub leave: [f64; 3],
    /// Where it rejoins the old path (m).
    #[schema(value_type = Vec<f64>)]
    pub rejoin: [f64; 3],
    /// The length of the way flown from `leave` to `rejoin` (m).
    pub length_m: f64,
    /// The old path's length between the two (m).
    pub old_length_m: f64,
    /// The corridor's way's length, when it found one (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub corridor_length_m: Option<f64>,
    /// The way around's length, when it found one (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub around_length_m: Option<f64>,
    /// The window the way around was found in.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window: Option<DetourWindow>,
}

/// The legacy span's corridor FM², already run: reused when the stretches are that one
/// span.
pub(super) type Tried = (Span, Result<Fm2Path, PlanError>);

/// The new path through every blocked stretch of `changed`, each by its shorter way.
/// A stretch with neither way is a 422 naming an obstacle on it and the detour
/// window's limit.
pub(super) fn plan(
    input: &Input<'_>,
    old: &OldPath<'_>,
    changed: &Changed,
    settings: &Fm2Settings,
    control: &Control,
    tried: Option<Tried>,
) -> Result<NewPath, PlanError> {
    let stretches = span::stretches(input, old, changed);
    let mut tried = tried.filter(|(span, _)| stretches.len() == 1 && stretches[0].0 == *span);
    let mut pieces = Vec::with_capacity(stretches.len());
    let mut reports = Vec::with_capacity(stretches.len());
    let mut local = LocalFm2 {
        corridor_columns: 0,
        cells: 0,
        timings: Fm2Timings::default(),
    };
    for (span, run) in &stretches {
        let corridor = match tried.take() {
            Some((_, r)) => r,
            None => local::solve(input, span, run, settings, control),
        };
        let corridor = match corridor {
            Ok(path) => Some(path),
            Err(PlanError::Infeasible(_)) => None,
            Err(e) => return Err(e),
        };
        let around = around::solve(input, span, run, settings, control)?;
        let (piece, report) = choose(input, old, span, run, corridor, around, &mut local)?;
        pieces.push(piece);
        reports.push(report);
    }
    Ok(splice::join_pieces(input, old, pieces, local, reports))
}

/// The shorter of the two ways for one stretch, or the 422 when neither exists.
fn choose(
    input: &Input<'_>,
    old: &OldPath<'_>,
    span: &Span,
    run: &Changed,
    corridor: Option<Fm2Path>,
    around: Around,
    local: &mut LocalFm2,
) -> Result<(Piece, DetourStretch), PlanError> {
    let corridor_length_m = corridor.as_ref().map(|p| length3(&p.points));
    let (around_points, window, limit_m) = match around {
        Around::Found { points, window } => (Some(points), Some(window), None),
        Around::NoWay { limit_m } => (None, None, Some(limit_m)),
    };
    let around_length_m = around_points.as_deref().map(length3);
    let take_around = match (corridor_length_m, around_length_m) {
        (Some(c), Some(a)) => a < c,
        (None, Some(_)) => true,
        (_, None) => false,
    };
    let (way, points) = match (take_around, corridor, around_points) {
        (true, _, Some(points)) => (Way::Around, points),
        (false, Some(path), _) => {
            local.corridor_columns += path.corridor_columns;
            local.cells += path.window_cells;
            add_timings(&mut local.timings, &path.timings);
            (Way::Corridor, path.points)
        }
        _ => return Err(no_detour(input, run, limit_m.unwrap_or(0.0))),
    };
    if let Some(w) = &window {
        local.cells += w.cells;
    }
    let rest = old.rest();
    let report = DetourStretch {
        way,
        obstacles: blockers_of(input, run, Blocker::Obstacle),
        no_fly: blockers_of(input, run, Blocker::NoFly),
        leave: span.start,
        rejoin: span.rejoin_point,
        length_m: length3(&points),
        old_length_m: length3(&rest[span.leave..=span.rejoin]),
        corridor_length_m,
        around_length_m,
        window,
    };
    Ok((
        Piece {
            span: *span,
            points,
        },
        report,
    ))
}

fn add_timings(sum: &mut Fm2Timings, t: &Fm2Timings) {
    sum.velocity += t.velocity;
    sum.flight_level += t.flight_level;
    sum.arrival += t.arrival;
    sum.descent += t.descent;
}

/// The request indices of the obstacles (or zones) that meet the stretch's changed
/// columns.
fn blockers_of(input: &Input<'_>, run: &Changed, kind: Blocker) -> Vec<usize> {
    input
        .obstacles
        .iter()
        .zip(&run.touching)
        .filter(|(o, t)| **t && o.blocker == kind)
        .map(|(o, _)| o.index)
        .collect()
}

/// No way past the stretch: the 422 names the first obstacle on it (along the
/// zigzag), where it blocks, and the limit.
fn no_detour(input: &Input<'_>, run: &Changed, limit_m: f64) -> PlanError {
    let c = input.new_map.cell_size();
    let first = run.columns.iter().find(|col| !col.obstacles.is_empty());
    let (at, n) = match first {
        Some(col) => (col.at, col.obstacles[0]),
        None => (run.columns.first().map_or((0, 0), |col| col.at), 0),
    };
    let (index, blocker) = input
        .obstacles
        .get(n)
        .map_or((0, Blocker::Obstacle), |o| (o.index, o.blocker));
    let (what, field) = blocker.names();
    Infeasible::NoDetour {
        what,
        field,
        index,
        limit_m,
        x: (at.0 as f64 + 0.5) * c,
        y: (at.1 as f64 + 0.5) * c,
    }
    .into()
}
