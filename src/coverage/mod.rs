//! Zigzag bands for one angle, the cost Ct(α), and coverage metrics.

pub mod breaks;
pub mod metrics;
pub mod zigzag;

pub use breaks::breakpoints;
pub use metrics::{
    footprint_coverage, notch_length, outside_length, strip_coverage, SuffixFootprints,
};
pub use zigzag::{cost, zigzag, Arc, Band, Zigzag, MAX_ARC_SEGMENTS, MAX_BANDS, MIN_ARC_SEGMENTS};

#[cfg(test)]
mod tests;
