//! The replan's infeasible outcomes as typed plan errors, one function for each.

use crate::fm2::Fm2Error;
use crate::plan::{Infeasible, PlanError};

/// New obstacle `obstacle` closes the corridor near `at` (m): no free way along the
/// zigzag passes it.
pub(super) fn obstacle_closes_corridor(obstacle: usize, at: [f64; 2]) -> PlanError {
    Infeasible::ObstacleClosesCorridor {
        obstacle,
        x: at[0],
        y: at[1],
    }
    .into()
}

/// The corridor is cut near `at` (m) with no new obstacle to blame.
pub(super) fn corridor_cut(at: [f64; 2]) -> PlanError {
    Infeasible::CorridorCut { x: at[0], y: at[1] }.into()
}

/// FM² from the UAV's position failed: to the goal on the old map, or to the rejoin
/// point. A cancelled FM² is a cancelled replan.
pub(super) fn from_position(e: Fm2Error) -> PlanError {
    PlanError::from_position(e)
}
