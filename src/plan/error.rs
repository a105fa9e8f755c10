//! Why a plan failed: invalid values, no way for a valid request, or a cancel. Each
//! failure is a typed value down to the stage that found it; it becomes text and a
//! JSON Pointer only for the wire ([`PlanError::field_errors`]).

use crate::control::Cancelled;
use crate::fm2::Fm2Error;
use crate::optimize::{DeError, ScanError};
use crate::request::{FieldError, InvalidRequest};

/// Why a plan failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Values in the request are unusable (each with its JSON pointer).
    #[error(transparent)]
    Invalid(#[from] InvalidRequest),
    /// The request is valid but no path exists (start in rock, corridor cut off, …).
    #[error(transparent)]
    Infeasible(#[from] Infeasible),
    /// Cancelled at a checkpoint.
    #[error("cancelled")]
    Cancelled,
}

/// Why a valid request has no plan: where and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Infeasible {
    /// FM² found no way for the plan (the [`Fm2Error`] says why and where on the map).
    /// Never [`Fm2Error::Cancelled`]: that is [`PlanError::Cancelled`].
    #[error(transparent)]
    Fm2(Fm2Error),
    /// DE could not run with these settings. Never [`DeError::Cancelled`].
    #[error(transparent)]
    Optimiser(DeError),
    /// The deterministic angle search could not run on this angle range. Never
    /// [`ScanError::Cancelled`].
    #[error(transparent)]
    Scan(ScanError),
    /// A transit leg between home and the zigzag has no plan (the [`Fm2Error`] says
    /// why: too many cells for the FM² cell limit, a corridor cut, …). Never
    /// [`Fm2Error::Cancelled`].
    #[error("the transit leg {leg}: {error}")]
    Transit {
        /// "from home to the first band" or "from the last band to home".
        leg: &'static str,
        /// Why.
        error: Fm2Error,
    },
    /// Replan: new obstacle `obstacle` (its index in the request) closes the corridor
    /// near (x, y).
    #[error("obstacle {obstacle} closes the corridor near ({x:.1}, {y:.1}) m: no free way along the zigzag passes it")]
    ObstacleClosesCorridor {
        /// The obstacle's index in the replan request's `obstacles`.
        obstacle: usize,
        /// Where the corridor was cut (m).
        x: f64,
        /// Where (m).
        y: f64,
    },
    /// Replan: a new obstacle or no-fly zone closes the corridor near (x, y), and no
    /// detour around it lies within the detour window's limit.
    #[error("{what} {index} closes the corridor near ({x:.1}, {y:.1}) m, and no way around it lies within {limit_m:.0} m of the blocked stretch (the detour window's limit)")]
    NoDetour {
        /// "obstacle" or "no-fly zone".
        what: &'static str,
        /// The request's array: "obstacles" or "no_fly".
        field: &'static str,
        /// Its index in that array.
        index: usize,
        /// How far around the blocked stretch the detour was sought (m).
        limit_m: f64,
        /// Where the corridor was cut (m).
        x: f64,
        /// Where (m).
        y: f64,
    },
    /// Replan: the corridor is cut near (x, y), and by none of the new obstacles.
    #[error("the corridor is cut near ({x:.1}, {y:.1}) m")]
    CorridorCut {
        /// Where (m).
        x: f64,
        /// Where (m).
        y: f64,
    },
    /// Replan: FM² from the UAV's position found no way (why and where in the
    /// [`Fm2Error`]). Never [`Fm2Error::Cancelled`].
    #[error(transparent)]
    FromPosition(Fm2Error),
}

impl Infeasible {
    /// The JSON pointer of the request field to change.
    pub fn pointer(&self) -> String {
        let pointer = match self {
            Self::Fm2(e) => match e {
                Fm2Error::LeavesMap { .. } | Fm2Error::TooLarge { .. } => "/area/polygon",
                Fm2Error::Blocked { .. } => "/params/flight_level_m",
                Fm2Error::CorridorCut { .. } => "/params/corridor_radius_m",
                Fm2Error::EmptyZigzag | Fm2Error::Descent(_) | Fm2Error::Cancelled => "",
            },
            Self::Transit { .. } => "/params/home",
            Self::Optimiser(_) => "/params/de",
            Self::Scan(_) => "/params/angle_range_deg",
            Self::ObstacleClosesCorridor { obstacle, .. } => {
                return format!("/obstacles/{obstacle}")
            }
            Self::NoDetour { field, index, .. } => return format!("/{field}/{index}"),
            Self::CorridorCut { .. } | Self::FromPosition(_) => "/position",
        };
        pointer.into()
    }

    /// The field to change and why, as the wire shows it.
    pub fn field_error(&self) -> FieldError {
        FieldError::new(self.pointer(), self.to_string())
    }
}

impl From<Cancelled> for PlanError {
    fn from(_: Cancelled) -> Self {
        Self::Cancelled
    }
}

/// FM² of the plan: infeasible, unless it was cancelled.
impl From<Fm2Error> for PlanError {
    fn from(e: Fm2Error) -> Self {
        match e {
            Fm2Error::Cancelled => Self::Cancelled,
            e => Self::Infeasible(Infeasible::Fm2(e)),
        }
    }
}

/// DE: infeasible settings, unless it was cancelled.
impl From<DeError> for PlanError {
    fn from(e: DeError) -> Self {
        match e {
            DeError::Cancelled => Self::Cancelled,
            e => Self::Infeasible(Infeasible::Optimiser(e)),
        }
    }
}

/// The angle search of the plan: infeasible, unless it was cancelled.
impl From<ScanError> for PlanError {
    fn from(e: ScanError) -> Self {
        match e {
            ScanError::Cancelled => Self::Cancelled,
            e => Self::Infeasible(Infeasible::Scan(e)),
        }
    }
}

impl PlanError {
    /// A transit leg's FM² failed: infeasible, unless it was cancelled.
    pub fn from_transit(leg: &'static str, e: Fm2Error) -> Self {
        match e {
            Fm2Error::Cancelled => Self::Cancelled,
            error => Self::Infeasible(Infeasible::Transit { leg, error }),
        }
    }

    /// A replan's FM² from the UAV's position failed: infeasible, unless it was
    /// cancelled.
    pub fn from_position(e: Fm2Error) -> Self {
        match e {
            Fm2Error::Cancelled => Self::Cancelled,
            e => Self::Infeasible(Infeasible::FromPosition(e)),
        }
    }

    /// The field errors, for a problem document.
    pub fn field_errors(&self) -> Vec<FieldError> {
        match self {
            Self::Invalid(InvalidRequest(errors)) => errors.clone(),
            Self::Infeasible(why) => vec![why.field_error()],
            Self::Cancelled => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmm::DescentError;

    /// What the wire shows for each way a valid request has no plan.
    #[test]
    fn each_infeasible_plan_has_its_pointer_and_words() {
        let cases = [
            (
                Infeasible::Fm2(Fm2Error::LeavesMap { x: 1.0, y: 2.0 }),
                "/area/polygon",
                "the zigzag leaves the map near (1.0, 2.0) m: keep the area at least D/2 plus the corridor radius inside the map's edge",
            ),
            (
                Infeasible::Fm2(Fm2Error::TooLarge { cells: 9, limit: 8, cell_m: 10.0 }),
                "/area/polygon",
                "the corridor's box needs 9 cells of 10.000 m, more than the FM² cell limit of 8 (--max-fm2-cells, FM2COVER_MAX_FM2_CELLS): split the area, widen the band spacing or use coarser cells",
            ),
            (
                Infeasible::Fm2(Fm2Error::Blocked { what: "start", x: 1.0, y: 2.0 }),
                "/params/flight_level_m",
                "the start at (1.0, 2.0) m lies inside terrain or an obstacle up to the top of the grid",
            ),
            (
                Infeasible::Fm2(Fm2Error::CorridorCut { x: 1.0, y: 2.0 }),
                "/params/corridor_radius_m",
                "terrain or obstacles cut the corridor near (1.0, 2.0) m: no free way along the zigzag reaches the goal",
            ),
            (
                Infeasible::Fm2(Fm2Error::Descent(DescentError::MaxSteps(7))),
                "",
                "gradient descent failed: goal not reached within 7 steps",
            ),
            (
                Infeasible::Fm2(Fm2Error::EmptyZigzag),
                "",
                "gradient descent failed: empty zigzag",
            ),
            (
                Infeasible::Transit {
                    leg: "from home to the first band",
                    error: Fm2Error::TooLarge { cells: 9, limit: 8, cell_m: 10.0 },
                },
                "/params/home",
                "the transit leg from home to the first band: the corridor's box needs 9 cells of 10.000 m, more than the FM² cell limit of 8 (--max-fm2-cells, FM2COVER_MAX_FM2_CELLS): split the area, widen the band spacing or use coarser cells",
            ),
            (
                Infeasible::Optimiser(DeError::NoGenerations),
                "/params/de",
                "generations must be at least 1",
            ),
            (
                Infeasible::ObstacleClosesCorridor { obstacle: 3, x: 1.0, y: 2.0 },
                "/obstacles/3",
                "obstacle 3 closes the corridor near (1.0, 2.0) m: no free way along the zigzag passes it",
            ),
            (
                Infeasible::CorridorCut { x: 1.0, y: 2.0 },
                "/position",
                "the corridor is cut near (1.0, 2.0) m",
            ),
            (
                Infeasible::FromPosition(Fm2Error::CorridorCut { x: 1.0, y: 2.0 }),
                "/position",
                "terrain or obstacles cut the corridor near (1.0, 2.0) m: no free way along the zigzag reaches the goal",
            ),
        ];
        for (why, pointer, message) in cases {
            assert_eq!(
                PlanError::from(why).field_errors(),
                [FieldError::new(pointer, message)]
            );
        }
    }

    #[test]
    fn a_cancelled_stage_is_a_cancelled_plan_not_an_infeasible_one() {
        assert_eq!(PlanError::from(Fm2Error::Cancelled), PlanError::Cancelled);
        assert_eq!(PlanError::from(DeError::Cancelled), PlanError::Cancelled);
        assert_eq!(
            PlanError::from_position(Fm2Error::Cancelled),
            PlanError::Cancelled
        );
        assert!(matches!(
            PlanError::from(Fm2Error::CorridorCut { x: 0.0, y: 0.0 }),
            PlanError::Infeasible(Infeasible::Fm2(_))
        ));
        assert!(matches!(
            PlanError::from_position(Fm2Error::CorridorCut { x: 0.0, y: 0.0 }),
            PlanError::Infeasible(Infeasible::FromPosition(_))
        ));
    }
}
