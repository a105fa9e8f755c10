//! The replan's infeasible outcomes as plan errors: one function for each, so that
//! each becomes its typed variant in one place.

use crate::fm2::Fm2Error;
use crate::plan::PlanError;

/// New obstacle `obstacle` closes the corridor near `at` (m): no free way along the
/// zigzag passes it.
pub(super) fn obstacle_closes_corridor(obstacle: usize, at: [f64; 2]) -> PlanError {
    PlanError::Infeasible {
        pointer: format!("/obstacles/{obstacle}"),
        message: format!(
            "obstacle {obstacle} closes the corridor near ({:.1}, {:.1}) m: no free way along the zigzag passes it",
            at[0], at[1]
        ),
    }
}

/// FM² from the UAV's position failed: to the goal on the old map, or to the rejoin
/// point with no new obstacle to blame. A cancelled FM² is a cancelled replan.
pub(super) fn from_position(e: Fm2Error) -> PlanError {
    match e {
        Fm2Error::Cancelled => PlanError::Cancelled,
        e => PlanError::Infeasible {
            pointer: "/position".into(),
            message: e.to_string(),
        },
    }
}
