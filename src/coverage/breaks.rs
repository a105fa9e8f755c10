//! Where Ct(α) breaks: the angles at which the band count changes (a jump of at
//! least one arc, πD/2) and the angles at which the bands are parallel to an edge
//! (a kink, and for convex areas the usual place of the minimum).
//!
//! The band count is ⌈w(α)/D⌉, with w(α) the area's width across the bands: the
//! spread of n(α)·p over the vertices, equal to that of the convex hull. Between two
//! hull-edge directions the extreme vertices are fixed, so w(α) = n(α)·(p_max − p_min)
//! = R·cos(α − β) there, and w(α) = mD has the closed-form roots β ± acos(mD/R).

use super::zigzag::{axes, dot, open_ring};

/// Most band-count breakpoints returned. Past it the band count is in the tens of
/// thousands, where one arc is a negligible part of Ct, and the rest are dropped.
pub const MAX_COUNT_BREAKS: usize = 1 << 16;

/// Every angle in [0°, 360°) at which Ct(α) over `polygon` with band spacing
/// `spacing_m` breaks: each edge's direction and its opposite, and each α where the
/// width across the bands is a whole multiple of the spacing (up to
/// [`MAX_COUNT_BREAKS`] of those), sorted. Empty for degenerate input.
///
/// ```
/// use fm2cover::coverage::breakpoints;
/// // A 300 × 100 rectangle with D = 120: the width across the bands,
/// // 300·|sin α| + 100·|cos α|, crosses 120 and 240 twice in each quadrant.
/// let rect = [[0.0, 0.0], [300.0, 0.0], [300.0, 100.0], [0.0, 100.0]];
/// let b = breakpoints(&rect, 120.0);
/// for edge in [0.0, 90.0, 180.0, 270.0] {
///     assert!(b.contains(&edge));
/// }
/// let width = |a: f64| 300.0 * a.to_radians().sin().abs() + 100.0 * a.to_radians().cos().abs();
/// let counts: Vec<f64> = b.iter().copied().filter(|a| a % 90.0 != 0.0).collect();
/// assert_eq!(counts.len(), 8);
/// for a in counts {
///     let m = (width(a) / 120.0).round();
///     assert!((width(a) - m * 120.0).abs() < 1e-9, "{a}: {}", width(a));
/// }
/// ```
pub fn breakpoints(polygon: &[[f64; 2]], spacing_m: f64) -> Vec<f64> {
    let ring = open_ring(polygon);
    if ring.len() < 3
        || !(spacing_m.is_finite() && spacing_m > 0.0)
        || ring.iter().any(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Vec::new();
    }
    let mut out = edge_directions(ring);
    let hull = convex_hull(ring);
    if hull.len() >= 3 {
        out.extend(count_changes(&hull, &edge_directions(&hull), spacing_m));
    }
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

/// Each edge's direction in [0°, 360°) and its opposite; zero-length edges skipped.
fn edge_directions(ring: &[[f64; 2]]) -> Vec<f64> {
    let mut out = Vec::with_capacity(2 * ring.len());
    for (k, &a) in ring.iter().enumerate() {
        let b = ring[(k + 1) % ring.len()];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        if dx != 0.0 || dy != 0.0 {
            let d = dy.atan2(dx).to_degrees();
            out.push(deg360(d));
            out.push(deg360(d + 180.0));
        }
    }
    out
}

/// The angles where the width is a multiple of `spacing` (see the module doc), given
/// the hull and its edge directions (which bound the arcs of fixed extreme vertices).
fn count_changes(hull: &[[f64; 2]], events: &[f64], spacing: f64) -> Vec<f64> {
    let mut events = events.to_vec();
    events.sort_by(f64::total_cmp);
    events.dedup();
    let mut out = Vec::new();
    for (k, &from) in events.iter().enumerate() {
        // The arc [from, to), unwrapped past 360° for the last one.
        let to = events.get(k + 1).copied().unwrap_or(events[0] + 360.0);
        if to <= from {
            continue;
        }
        let (_, n) = axes(0.5 * (from + to));
        let spread = |p: &[f64; 2]| dot(*p, n);
        let by = |a: &&[f64; 2], b: &&[f64; 2]| spread(a).total_cmp(&spread(b));
        let (Some(hi), Some(lo)) = (hull.iter().max_by(by), hull.iter().min_by(by)) else {
            continue;
        };
        // w(α) = n(α)·d = R·cos(α − β) with R = |d| and β = atan2(−d_x, d_y).
        let d = [hi[0] - lo[0], hi[1] - lo[1]];
        let r = d[0].hypot(d[1]);
        let beta = (-d[0]).atan2(d[1]).to_degrees();
        let width = |a: f64| r * (a - beta).to_radians().cos();
        let (mut w_lo, mut w_hi) = (width(from).min(width(to)), width(from).max(width(to)));
        if cos_arc_contains(beta, from, to) {
            w_hi = r;
        }
        w_lo = w_lo.max(0.0);
        let (m_lo, m_hi) = ((w_lo / spacing).ceil(), (w_hi / spacing).floor());
        let mut m = m_lo.max(1.0);
        while m <= m_hi {
            if out.len() >= MAX_COUNT_BREAKS {
                return out;
            }
            let half = (m * spacing / r).clamp(-1.0, 1.0).acos().to_degrees();
            for a in [beta - half, beta + half] {
                // The root as an angle within the arc, if it is one.
                let a = from + (a - from).rem_euclid(360.0);
                if a >= from && a <= to {
                    out.push(deg360(a));
                }
            }
            m += 1.0;
        }
    }
    out
}

/// Whether β (or β + k·360°) lies in [from, to].
fn cos_arc_contains(beta: f64, from: f64, to: f64) -> bool {
    from + (beta - from).rem_euclid(360.0) <= to
}

/// An angle in degrees wrapped into [0, 360).
fn deg360(a: f64) -> f64 {
    let r = a.rem_euclid(360.0);
    if r >= 360.0 {
        0.0
    } else {
        r
    }
}

/// The convex hull, counter-clockwise, without collinear points (Andrew's monotone
/// chain).
fn convex_hull(ring: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts = ring.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in [pts.clone(), pts.into_iter().rev().collect()] {
        let floor = hull.len();
        for p in pass {
            while hull.len() >= floor + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop(); // the last point of each chain starts the other
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_an_l_shape_drops_the_inner_corner() {
        let l = [
            [0.0, 0.0],
            [600.0, 0.0],
            [600.0, 200.0],
            [250.0, 200.0],
            [250.0, 500.0],
            [0.0, 500.0],
        ];
        let hull = convex_hull(&l);
        assert_eq!(hull.len(), 5);
        assert!(!hull.contains(&[250.0, 200.0]));
    }

    /// At every band-count breakpoint the width is a multiple of D, and between
    /// consecutive breakpoints the band count found by a fine sweep is constant.
    #[test]
    fn band_counts_change_only_at_the_breakpoints_of_a_concave_area() {
        let poly = [
            [0.0, 0.0],
            [600.0, 40.0],
            [640.0, 260.0],
            [300.0, 180.0],
            [260.0, 520.0],
            [-30.0, 430.0],
        ];
        let d = 70.0;
        let width = |a: f64| {
            let (_, n) = axes(a);
            let t: Vec<f64> = poly.iter().map(|p| dot(*p, n)).collect();
            t.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - t.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let b = breakpoints(&poly, d);
        let mut count_changes = 0;
        for w in b.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            let bands = |a: f64| (width(a) / d).ceil();
            let first = bands(lo + 1e-7 * (hi - lo).max(1e-9));
            for k in 1..100 {
                let a = lo + (hi - lo) * k as f64 / 100.0;
                assert_eq!(bands(a), first, "between {lo} and {hi}, at {a}");
            }
        }
        for &a in &b {
            let m = (width(a) / d).round();
            if (width(a) - m * d).abs() < 1e-6 {
                count_changes += 1;
            }
        }
        assert!(count_changes >= 8, "{count_changes} of {b:?}");
    }

    #[test]
    fn degenerate_input_has_no_breakpoints() {
        let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(breakpoints(&tri[..2], 1.0).is_empty());
        assert!(breakpoints(&tri, 0.0).is_empty());
        assert!(breakpoints(&[[0.0, 0.0], [f64::NAN, 0.0], [0.0, 1.0]], 1.0).is_empty());
    }
}
