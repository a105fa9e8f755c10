//! Zigzag bands for one angle, the cost Ct(α), and coverage metrics.

pub mod breaks;
pub mod cells;
pub mod clip;
pub mod ends;
pub mod footprint;
pub mod metrics;
pub mod suffix;
pub mod zigzag;

pub use breaks::breakpoints;
pub use clip::outside_length;
pub use ends::{
    best_candidate, candidates, mission_estimate, zigzag_in_order, zigzags_both_entries, Candidate,
    FlightOrder,
};
pub use footprint::footprint_coverage;
pub use metrics::{notch_length, strip_coverage};
pub use suffix::SuffixFootprints;
pub use zigzag::{cost, zigzag, Arc, Band, Zigzag, MAX_ARC_SEGMENTS, MAX_BANDS, MIN_ARC_SEGMENTS};

#[cfg(test)]
mod tests;
