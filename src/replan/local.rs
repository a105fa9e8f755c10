//! The local FM²: on the map with the new obstacles, along the zigzag from the
//! span's start to its rejoin point only, the wave stopped once it reaches the start.

use super::infeasible::{corridor_cut, from_position, obstacle_closes_corridor};
use super::request::Input;
use super::span::{Changed, Span};
use crate::control::Control;
use crate::fm2::{self, Fm2Error, Fm2Path, Fm2Settings};
use crate::geometry::distance_to_polyline;
use crate::plan::PlanError;

/// FM² over the span. A corridor the new obstacles cut names the obstacle nearest to
/// the cut among those that meet a changed column.
pub(super) fn solve(
    input: &Input<'_>,
    span: &Span,
    changed: &Changed,
    settings: &Fm2Settings,
    control: &Control,
) -> Result<Fm2Path, PlanError> {
    let (start, rejoin) = (span.start, span.rejoin_point);
    let mut local = input
        .along
        .sub_line(span.start_s, span.rejoin_s, Some([start[0], start[1]]));
    local.push([rejoin[0], rejoin[1]]);
    fm2::solve_between(
        &input.new_map,
        &local,
        settings,
        control,
        start,
        rejoin,
        true,
    )
    .map_err(|e| match e {
        Fm2Error::CorridorCut { x, y } => blocking_obstacle(input, changed, [x, y]).map_or_else(
            || corridor_cut([x, y]),
            |n| obstacle_closes_corridor(n, [x, y]),
        ),
        other => from_position(other),
    })
}

/// Of the new obstacles that meet a changed column, the index (in the request) of
/// the one whose polygon is nearest to `at`.
fn blocking_obstacle(input: &Input<'_>, changed: &Changed, at: [f64; 2]) -> Option<usize> {
    let at = [at[0], at[1], 0.0];
    input
        .obstacles
        .iter()
        .zip(&changed.touching)
        .filter(|(_, touching)| **touching)
        .map(|(o, _)| {
            let mut ring: Vec<[f64; 3]> = o.ring.iter().map(|v| [v[0], v[1], 0.0]).collect();
            ring.extend(ring.first().copied());
            (o.index, distance_to_polyline(at, &ring))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(n, _)| n)
}
