//! Differential Evolution, generic over the objective, and a deterministic 1-D global
//! search (grid and breakpoints, then golden-section refinement).

pub mod de;
pub mod global;
pub mod statistics;

pub use de::{
    minimize, minimize_serial, Boundary, Bounds, DeError, DeOutcome, DeSettings, Evaluation,
    MIN_POPULATION,
};
pub use global::{
    minimize_scan, minimize_scan_within, refine, Interval, ScanError, ScanOutcome, ScanSettings,
};
pub use statistics::Statistics;

#[cfg(test)]
mod tests;
