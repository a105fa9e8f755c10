//! The new path: the old path up to where it leaves it, the local FM²'s head, and the
//! old path again from the rejoin point to the goal.

use super::detour::DetourStretch;
use super::old_path::OldPath;
use super::request::Input;
use super::span::Span;
use crate::fm2::{Fm2Path, Fm2Timings};

/// The new path from the UAV to the goal, and how it is made of the old one.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct NewPath {
    /// The path, from the UAV to the goal.
    pub points: Vec<[f64; 3]>,
    /// Arc length along the zigzag where it rejoins the old path (m): the UAV's
    /// progress when nothing changed.
    pub rejoin_s: f64,
    /// Index in [`OldPath::rest`] of the rejoin point (0 when nothing changed).
    pub rejoin: usize,
    /// Index in [`OldPath::full`] where the old tail kept as it is begins.
    pub tail_start: usize,
    /// The local FM², when one ran.
    pub local: Option<LocalFm2>,
    /// The blocked stretches and their ways, when the replan detoured.
    pub detour: Option<Vec<DetourStretch>>,
}

/// One stretch of the old path replaced: its span, and the new points from its start
/// to its rejoin point.
#[derive(Debug, Clone)]
pub(super) struct Piece {
    pub span: Span,
    pub points: Vec<[f64; 3]>,
}

/// What the local FM² reports besides its points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct LocalFm2 {
    /// Columns of its corridor.
    pub corridor_columns: usize,
    /// Cells it solved on.
    pub cells: usize,
    /// Its step timings.
    pub timings: Fm2Timings,
}

/// Nothing ahead changed: the UAV, then the rest of the old path after its nearest
/// point.
pub(super) fn unchanged(input: &Input<'_>, old: &OldPath<'_>) -> NewPath {
    NewPath {
        points: std::iter::once(input.position)
            .chain(old.rest().iter().skip(1).copied())
            .collect(),
        rejoin_s: input.progress,
        rejoin: 0,
        tail_start: old.from + 1,
        local: None,
        detour: None,
    }
}

/// The UAV and the old path up to the span's start (when FM² does not start at the
/// UAV), the local FM²'s points to the rejoin point, and the old path after it.
pub(super) fn join(input: &Input<'_>, old: &OldPath<'_>, span: &Span, local: Fm2Path) -> NewPath {
    let rest = old.rest();
    let (leave, k) = (span.leave, span.rejoin);
    let mut points = Vec::with_capacity(leave + local.points.len() + rest.len() - k);
    if leave > 0 {
        points.push(input.position);
        points.extend_from_slice(&rest[1..leave]);
    }
    points.extend(local.points);
    points.extend(rest.iter().skip(k + 1).copied());
    NewPath {
        points,
        rejoin_s: span.rejoin_s,
        rejoin: k,
        tail_start: old.from + k + 1,
        local: Some(LocalFm2 {
            corridor_columns: local.corridor_columns,
            cells: local.window_cells,
            timings: local.timings,
        }),
        detour: None,
    }
}

/// The UAV, then for each piece in order the old path kept up to its start and its
/// new points, then the old path after the last rejoin point.
pub(super) fn join_pieces(
    input: &Input<'_>,
    old: &OldPath<'_>,
    pieces: Vec<Piece>,
    local: LocalFm2,
    stretches: Vec<DetourStretch>,
) -> NewPath {
    let rest = old.rest();
    let mut points = Vec::with_capacity(rest.len());
    let mut kept = 1;
    let mut last = (0, input.progress);
    for (n, piece) in pieces.into_iter().enumerate() {
        let leave = piece.span.leave;
        if n == 0 && leave > 0 {
            points.push(input.position);
        }
        if leave > 0 {
            points.extend_from_slice(&rest[kept.min(leave)..leave]);
        }
        points.extend(piece.points);
        kept = piece.span.rejoin + 1;
        last = (piece.span.rejoin, piece.span.rejoin_s);
    }
    points.extend(rest.iter().skip(kept).copied());
    NewPath {
        points,
        rejoin_s: last.1,
        rejoin: last.0,
        tail_start: old.from + last.0 + 1,
        local: Some(local),
        detour: Some(stretches),
    }
}
