//! Where Ct(α) breaks: the angles at which the band count changes (a jump of at
//! least one arc, πD/2), at which a tip of a concave boundary crosses a strip
//! boundary (a jump of a strip's extent), and at which the bands are parallel to an
//! edge (a kink, and for convex areas the usual place of the minimum).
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
/// `spacing_m` breaks: the direction and its opposite of each edge at least D/2
/// long, each α where a boundary tip crosses a strip boundary, and each α where the
/// width across the bands is a whole multiple of the spacing (up to
/// [`MAX_COUNT_BREAKS`] of those), sorted. Empty for degenerate input.
///
/// ```
/// use fm2cover::coverage::breakpoints;
/// // A 300 × 100 rectangle with D = 120: the width across the bands,
/// // 300·|sin α| + 100·|cos α|, crosses 120 and 240 twice in each quadrant.
/// let rect = [[0.0, 0.0], [300.0, 0.0], [300.0, 100.0], [0.0, 100.0]];
/// let b = breakpoints(&rect, 120.0);
/// let near_edge = |a: f64| [0.0, 90.0, 180.0, 270.0].iter().any(|e| (a - e).abs() < 1e-9);
/// assert_eq!(b.iter().filter(|&&a| near_edge(a)).count(), 4);
/// let width = |a: f64| 300.0 * a.to_radians().sin().abs() + 100.0 * a.to_radians().cos().abs();
/// let counts: Vec<f64> = b.iter().copied().filter(|&a| !near_edge(a)).collect();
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
    let mut out = edge_directions(ring, 0.5 * spacing_m);
    let hull = convex_hull(ring);
    if hull.len() >= 3 {
        out.extend(count_changes(&hull, ring, spacing_m));
    }
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

/// The direction in [0°, 360°) and its opposite of each edge at least `min_len`
/// long. A shorter edge moves a band end by less than its length as the bands turn
/// past it, so its kink is shallow and the grid sees it; leaving it out keeps a
/// finely digitised boundary from multiplying the samples.
fn edge_directions(ring: &[[f64; 2]], min_len: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(2 * ring.len());
    for (k, &a) in ring.iter().enumerate() {
        let b = ring[(k + 1) % ring.len()];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        if dx.hypot(dy) >= min_len && (dx != 0.0 || dy != 0.0) {
            let d = dy.atan2(dx).to_degrees();
            out.push(deg360(d));
            out.push(deg360(d + 180.0));
        }
    }
    out
}

/// The angles where the width is a multiple of `spacing` (see the module doc) over
/// the counter-clockwise `hull`.
///
/// The vertex of greatest n(α)·p is h_k for α between the directions of the edges
/// into and out of h_k, each plus 180°; that of least n(α)·p for α between the two
/// directions themselves. So both change only at edge directions (and their
/// opposites), and one walk round the sorted events keeps the pair (rotating
/// calipers): O(h log h).
///
/// The same walk finds where a vertex of `ring` that is a local extreme of the
/// offset along the boundary (a tip) crosses a strip boundary: n(α)·(p − p_min) = jD.
/// In a concave area the tip then enters or leaves a strip that held none of the
/// polygon near it, so that strip's extent, and Ct, jump. Skipped when
/// vertices × hull vertices exceeds [`MAX_TIP_PAIRS`].
fn count_changes(hull: &[[f64; 2]], ring: &[[f64; 2]], spacing: f64) -> Vec<f64> {
    let h = hull.len();
    // (angle, the extreme that changes: true for the greatest, and its new vertex).
    let mut events: Vec<(f64, bool, usize)> = Vec::with_capacity(2 * h);
    for k in 0..h {
        let (a, b) = (hull[k], hull[(k + 1) % h]);
        let phi = (b[1] - a[1]).atan2(b[0] - a[0]).to_degrees();
        events.push((deg360(phi + 180.0), true, (k + 1) % h));
        events.push((deg360(phi), false, (k + 1) % h));
    }
    events.sort_by(|x, y| x.0.total_cmp(&y.0));
    let arc = |i: usize| {
        let from = events[i].0;
        let to = events.get(i + 1).map_or(events[0].0 + 360.0, |e| e.0);
        (from, to)
    };
    // The pair on the first non-empty arc, by brute force; then event by event.
    let Some(start) = (0..events.len()).find(|&i| arc(i).1 > arc(i).0) else {
        return Vec::new();
    };
    let (from, to) = arc(start);
    let (_, n) = axes(0.5 * (from + to));
    let by = |a: &usize, b: &usize| dot(hull[*a], n).total_cmp(&dot(hull[*b], n));
    let (Some(mut hi), Some(mut lo)) = ((0..h).max_by(by), (0..h).min_by(by)) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for step in 0..events.len() {
        let i = (start + step) % events.len();
        if step > 0 {
            match events[i] {
                (_, true, v) => hi = v,
                (_, false, v) => lo = v,
            }
        }
        let (from, to) = arc(i);
        if to <= from {
            continue;
        }
        if !arc_roots(hull[hi], hull[lo], from, to, spacing, &mut out) {
            break;
        }
        if ring.len().saturating_mul(h) <= MAX_TIP_PAIRS {
            let mut roots = Vec::new();
            for k in 0..ring.len() {
                roots.clear();
                arc_roots(ring[k], hull[lo], from, to, spacing, &mut roots);
                out.extend(roots.iter().filter(|&&a| is_tip(ring, k, a)));
            }
            if out.len() >= MAX_COUNT_BREAKS {
                break;
            }
        }
    }
    out
}

/// Most vertices × hull vertices for which tip crossings are derived.
pub const MAX_TIP_PAIRS: usize = 1 << 18;

/// Whether vertex `k` of `ring` is a local extreme of n(α)·p along the boundary.
fn is_tip(ring: &[[f64; 2]], k: usize, alpha: f64) -> bool {
    let (_, n) = axes(alpha);
    let len = ring.len();
    let t = dot(ring[k], n);
    let before = dot(ring[(k + len - 1) % len], n) - t;
    let after = dot(ring[(k + 1) % len], n) - t;
    before * after > 0.0
}

/// Pushes the roots of w(α) = mD on the arc [from, to] where the extreme vertices
/// are `hi` and `lo`; false once [`MAX_COUNT_BREAKS`] are out.
fn arc_roots(
    hi: [f64; 2],
    lo: [f64; 2],
    from: f64,
    to: f64,
    spacing: f64,
    out: &mut Vec<f64>,
) -> bool {
    // w(α) = n(α)·d = R·cos(α − β) with R = |d| and β = atan2(−d_x, d_y).
    let d = [hi[0] - lo[0], hi[1] - lo[1]];
    let r = d[0].hypot(d[1]);
    let beta = (-d[0]).atan2(d[1]).to_degrees();
    let width = |a: f64| r * (a - beta).to_radians().cos();
    let w_lo = width(from).min(width(to)).max(0.0);
    let w_hi = if cos_arc_contains(beta, from, to) {
        r
    } else {
        width(from).max(width(to))
    };
    let (mut m, m_hi) = ((w_lo / spacing).ceil().max(1.0), (w_hi / spacing).floor());
    while m <= m_hi {
        if out.len() >= MAX_COUNT_BREAKS {
            return false;
        }
        let half = (m * spacing / r).clamp(-1.0, 1.0).acos().to_degrees();
        for a in [beta - half, beta + half] {
            // The root as an angle within the arc, if it is one.
            let a = from + (a - from).rem_euclid(360.0);
            if a <= to {
                out.push(deg360(a));
            }
        }
        m += 1.0;
    }
    true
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
