//! Zigzag bands for one angle, the cost Ct(α), and coverage metrics.
