//! Differential Evolution, generic over the objective.

pub mod de;
pub mod statistics;

pub use de::{
    minimize, minimize_serial, Boundary, Bounds, DeError, DeOutcome, DeSettings, Evaluation,
    MIN_POPULATION,
};
pub use statistics::Statistics;

#[cfg(test)]
mod tests;
