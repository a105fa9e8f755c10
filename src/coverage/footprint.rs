//! The camera footprint of a path over the area, measured on scanlines across the
//! path's main direction (x or y): on each row, the intervals the path's capsules
//! (segment ⊕ disc of the half width) cut from the row, merged and intersected with
//! the polygon's own intervals.
//!
//! A boolean union of the buffered path (geo) took 10 s and more on large plans and
//! could not be interrupted; here the work is Σ over rows of the edges and segments
//! that span the row, and the caller's [`Control`] is polled on every row. Rows are
//! half width / 16 high (D/32), and the covered fraction is the covered length over
//! the polygon's length summed over the same rows, scaled by the exact area of the
//! slab the rows span: exactly 1 where the footprint holds the whole area, exact
//! where the covered length is linear in y, 0.17 % high on a lone disc (its top and
//! bottom), and within one row's height along an edge parallel to the rows.

use std::f64::consts::PI;

use super::zigzag::open_ring;
use crate::control::{Cancelled, Control};

/// Tolerance of the path simplification before measuring, as a fraction of the
/// half width: the footprint's edge moves by at most 1.5 times this, which changes
/// the covered area by far less than the 0.1 % the planner cares about, while a
/// dense path (a flown path has a point every 0.4 cells) shrinks to its corners.
const SIMPLIFY_FRACTION: f64 = 0.002;

/// Rows per half width: the row height is `half_width / ROWS_PER_HALF_WIDTH`. On the
/// bench areas 16 rows are within 3·10⁻⁵ of 512 rows' covered fraction, as 32 were,
/// at half the cost.
const ROWS_PER_HALF_WIDTH: f64 = 16.0;

/// Most rows measured: a tiny half width over a tall area gets taller rows
/// instead of unbounded work.
const MAX_ROWS: f64 = 131_072.0;

/// Twice the signed area of a ring, about its first vertex (for precision), halved
/// and made positive: the area in m² (0 for a degenerate ring).
pub(crate) fn ring_area(ring: &[[f64; 2]]) -> f64 {
    let Some(&p0) = ring.first() else { return 0.0 };
    let mut a2 = 0.0;
    for k in 0..ring.len() {
        let (p, q) = (ring[k], ring[(k + 1) % ring.len()]);
        a2 += (p[0] - p0[0]) * (q[1] - p0[1]) - (q[0] - p0[0]) * (p[1] - p0[1]);
    }
    let a = 0.5 * a2.abs();
    if a.is_finite() {
        a
    } else {
        0.0
    }
}

/// Rows of height `h`: row i is measured on the line y = y0 + (i + ½)·h.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rows {
    y0: f64,
    h: f64,
}

impl Rows {
    /// The rows of a footprint of `half_width` over an area from `y_lo` to `y_hi`,
    /// to be measured between `from` and `to` (where both the area and the path
    /// are): rows of at most half_width / 16 tiling [y_lo, y_hi]; if that is more
    /// than [`MAX_ROWS`], rows of half_width / 16 from `y_lo` when there are few
    /// enough between `from` and `to`, else [`MAX_ROWS`] rows tiling [from, to].
    pub(crate) fn new(y_lo: f64, y_hi: f64, half_width: f64, from: f64, to: f64) -> Self {
        let h = half_width / ROWS_PER_HALF_WIDTH;
        let all = ((y_hi - y_lo) / h).ceil().max(1.0);
        if all <= MAX_ROWS {
            Self {
                y0: y_lo,
                h: (y_hi - y_lo) / all,
            }
        } else if (to - from) / h <= MAX_ROWS {
            Self { y0: y_lo, h }
        } else {
            Self {
                y0: from,
                h: (to - from) / MAX_ROWS,
            }
        }
    }

    /// The rows whose cells [y0 + i·h, y0 + (i + 1)·h] meet [from, to].
    pub(crate) fn range(&self, from: f64, to: f64) -> std::ops::Range<usize> {
        let first = ((from - self.y0) / self.h).floor().max(0.0);
        let last = ((to - self.y0) / self.h).ceil();
        // `as` saturates; the row count is bounded by construction.
        first as usize..(last.max(first)) as usize
    }

    /// The y of the cells' bounds: (lower bound of row `first`, upper of `last − 1`).
    pub(crate) fn span(&self, rows: &std::ops::Range<usize>) -> (f64, f64) {
        (
            self.y0 + rows.start as f64 * self.h,
            self.y0 + rows.end as f64 * self.h,
        )
    }

    pub(crate) fn y(&self, i: usize) -> f64 {
        self.y0 + (i as f64 + 0.5) * self.h
    }

    /// A row's height.
    pub(crate) fn height(&self) -> f64 {
        self.h
    }
}

/// The polygon's intervals on each row, from a sweep over its edges sorted by
/// their lower end: each row sees only the edges that span it.
pub(crate) struct PolygonRows {
    /// Edges as (y_min, y_max, a, b), by y_min.
    edges: Vec<(f64, f64, [f64; 2], [f64; 2])>,
    next: usize,
    active: Vec<usize>,
    xs: Vec<f64>,
}

impl PolygonRows {
    pub(crate) fn new(ring: &[[f64; 2]]) -> Self {
        let mut edges: Vec<_> = (0..ring.len())
            .map(|k| {
                let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
                (a[1].min(b[1]), a[1].max(b[1]), a, b)
            })
            .filter(|e| e.0 < e.1)
            .collect();
        edges.sort_by(|p, q| p.0.total_cmp(&q.0));
        Self {
            edges,
            next: 0,
            active: Vec::new(),
            xs: Vec::new(),
        }
    }

    /// Fills `out` with the polygon's intervals on the line `y`, in order. Rows
    /// must be asked for in increasing `y`. An edge counts when y_min ≤ y < y_max
    /// (the half-open rule: a vertex on the line is counted once or not at all).
    pub(crate) fn intervals(&mut self, y: f64, out: &mut Vec<[f64; 2]>) {
        while self.next < self.edges.len() && self.edges[self.next].0 <= y {
            self.active.push(self.next);
            self.next += 1;
        }
        let edges = &self.edges;
        self.active.retain(|&k| edges[k].1 > y);
        self.xs.clear();
        for &k in &self.active {
            let (_, _, a, b) = edges[k];
            self.xs
                .push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
        }
        self.xs.sort_by(f64::total_cmp);
        out.clear();
        out.extend(self.xs.chunks_exact(2).map(|p| [p[0], p[1]]));
    }
}

/// The path's capsules on each row, from a sweep over its segments sorted by their
/// lower end (less the half width).
pub(crate) struct PathRows {
    r: f64,
    /// Segments (a single point is a segment of zero length), by y_min − r, with
    /// what their cuts need computed once.
    capsules: Vec<Capsule>,
    next: usize,
    /// The capsules that span the row, in path order.
    active: Vec<usize>,
}

impl PathRows {
    /// The capsules of `segments` with half width `r` (positive, finite).
    pub(crate) fn new(segments: Vec<[[f64; 2]; 2]>, r: f64) -> Self {
        let mut capsules: Vec<Capsule> = segments
            .iter()
            .enumerate()
            .map(|(n, s)| Capsule::new(s[0], s[1], r, n))
            .collect();
        capsules.sort_by(|p, q| p.y_min.total_cmp(&q.y_min));
        Self {
            r,
            capsules,
            next: 0,
            active: Vec::new(),
        }
    }

    /// The y range of the footprint, or `None` if there is no segment.
    pub(crate) fn y_range(&self) -> Option<(f64, f64)> {
        let lo = self.capsules.first()?;
        let hi = self
            .capsules
            .iter()
            .map(|c| c.y_max)
            .fold(f64::NEG_INFINITY, f64::max);
        Some((lo.y_min - self.r, hi + self.r))
    }

    /// Pushes onto `out` the intervals the capsules cut from the line `y`, those of
    /// consecutive capsules along the path that overlap already joined (unsorted,
    /// not all merged: their union is the capsules'). Rows must be asked for in
    /// increasing `y`.
    pub(crate) fn push_intervals(&mut self, y: f64, out: &mut Vec<[f64; 2]>) {
        let r = self.r;
        let capsules = &self.capsules;
        while self.next < capsules.len() && capsules[self.next].y_min - r <= y {
            let order = capsules[self.next].order;
            let at = self.active.partition_point(|&k| capsules[k].order < order);
            self.active.insert(at, self.next);
            self.next += 1;
        }
        self.active.retain(|&k| capsules[k].y_max + r >= y);
        let first = out.len();
        for s in self
            .active
            .iter()
            .filter_map(|&k| capsules[k].interval(r, y))
        {
            // The path's next capsule mostly overlaps the last: one span for both
            // (the same union), so that fewer are sorted.
            let joined = out.len() > first;
            match out.last_mut() {
                Some(last) if joined && s[0] <= last[1] && last[0] <= s[1] => {
                    *last = [last[0].min(s[0]), last[1].max(s[1])];
                }
                _ => out.push(s),
            }
        }
    }
}

/// A segment's capsule: its ends, its y range, and its two sides (the segment moved
/// by the radius along either normal; none for a segment of zero length).
struct Capsule {
    a: [f64; 2],
    b: [f64; 2],
    y_min: f64,
    y_max: f64,
    sides: Option<[[[f64; 2]; 2]; 2]>,
    /// Its place along the path.
    order: usize,
}

impl Capsule {
    fn new(a: [f64; 2], b: [f64; 2], r: f64, order: usize) -> Self {
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = d[0].hypot(d[1]);
        let sides = (len > 0.0).then(|| {
            let n = [-d[1] / len * r, d[0] / len * r];
            [1.0, -1.0].map(|sign: f64| {
                [
                    [a[0] + sign * n[0], a[1] + sign * n[1]],
                    [b[0] + sign * n[0], b[1] + sign * n[1]],
                ]
            })
        });
        Self {
            a,
            b,
            y_min: a[1].min(b[1]),
            y_max: a[1].max(b[1]),
            sides,
            order,
        }
    }

    /// The interval that the capsule with radius `r` cuts from the line `y`.
    ///
    /// The capsule is convex, so the cut is one interval, and its ends lie on the
    /// discs at `a` and `b` or on the two sides of the rectangle between them: the
    /// hull of the discs' chords and of the sides' crossings is the cut.
    fn interval(&self, r: f64, y: f64) -> Option<[f64; 2]> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut take = |x: f64| {
            lo = lo.min(x);
            hi = hi.max(x);
        };
        for p in [self.a, self.b] {
            let dy = y - p[1];
            if dy.abs() <= r {
                let w = (r * r - dy * dy).max(0.0).sqrt();
                take(p[0] - w);
                take(p[0] + w);
            }
        }
        for [p, q] in self.sides.iter().flatten() {
            if (p[1] - y) * (q[1] - y) <= 0.0 && p[1] != q[1] {
                take(p[0] + (y - p[1]) / (q[1] - p[1]) * (q[0] - p[0]));
            }
        }
        (lo <= hi).then_some([lo, hi])
    }
}

/// Sorts `spans` and merges the overlapping ones in place.
pub(crate) fn merge(spans: &mut Vec<[f64; 2]>) {
    // Unstable: spans of equal start merge the same in either order.
    spans.sort_unstable_by(|p, q| p[0].total_cmp(&q[0]));
    let mut out = 0;
    for k in 0..spans.len() {
        let s = spans[k];
        if out > 0 && s[0] <= spans[out - 1][1] {
            spans[out - 1][1] = spans[out - 1][1].max(s[1]);
        } else {
            spans[out] = s;
            out += 1;
        }
    }
    spans.truncate(out);
}

/// Length of the intersection of two sorted lists of disjoint intervals.
pub(crate) fn overlap(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let (mut i, mut j, mut total) = (0, 0, 0.0);
    while i < a.len() && j < b.len() {
        let lo = a[i][0].max(b[j][0]);
        let hi = a[i][1].min(b[j][1]);
        if hi > lo {
            total += hi - lo;
        }
        if a[i][1] < b[j][1] {
            i += 1;
        } else {
            j += 1;
        }
    }
    total
}

/// The segments of a path photographed with half width `r`: runs of finite
/// points, each simplified within [`SIMPLIFY_FRACTION`] of `r`, a lone point as a
/// segment of zero length (it still photographs a disc).
pub(crate) fn segments(path: &[[f64; 2]], r: f64) -> Vec<[[f64; 2]; 2]> {
    let mut out = Vec::new();
    let mut kept = Vec::new();
    for run in path.split(|p| !(p[0].is_finite() && p[1].is_finite())) {
        match run {
            [] => {}
            [p] => out.push([*p, *p]),
            _ => {
                simplify(run, SIMPLIFY_FRACTION * r, &mut kept);
                out.extend(kept.windows(2).map(|w| [w[0], w[1]]));
            }
        }
    }
    out
}

/// Fills `out` with the points of `run` kept so that every point left out lies
/// within 1.5·`tol` of the segment that replaces it, in one pass (the sleeve, or
/// cone-intersection, method of Zhao and Saalfeld): from each kept point, a chord
/// goes on while its direction stays within `tol` of every point passed and the
/// path does not turn back by more than `tol` along it.
fn simplify(run: &[[f64; 2]], tol: f64, out: &mut Vec<[f64; 2]>) {
    out.clear();
    let Some(&first) = run.first() else { return };
    out.push(first);
    let (mut anchor, mut last) = (first, first);
    // The directions still allowed, relative to `base` (once a point lies beyond
    // `tol`), and the farthest distance from the anchor so far.
    let (mut set, mut base, mut lo, mut hi, mut far) = (false, 0.0_f64, 0.0, 0.0, 0.0_f64);
    for &p in &run[1..] {
        let mut d = dist(anchor, p);
        let within = |d: f64, theta: f64| {
            !set || d <= tol || {
                let rel = wrap(theta - base);
                lo <= rel && rel <= hi
            }
        };
        if d < far - tol || !within(d, angle(anchor, p)) {
            // `p` leaves the sleeve: the chord ends at the last point in it.
            out.push(last);
            anchor = last;
            (set, far) = (false, 0.0);
            d = dist(anchor, p);
        }
        if d > tol {
            let (theta, half) = (angle(anchor, p), (tol / d).asin());
            if set {
                let rel = wrap(theta - base);
                lo = f64::max(lo, rel - half);
                hi = f64::min(hi, rel + half);
            } else {
                (set, base, lo, hi) = (true, theta, -half, half);
            }
        }
        far = far.max(d);
        last = p;
    }
    if out.last() != Some(&last) || out.len() == 1 {
        out.push(last);
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

fn angle(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[1] - a[1]).atan2(b[0] - a[0])
}

/// An angle difference in (−π, π].
fn wrap(a: f64) -> f64 {
    let a = a.rem_euclid(2.0 * PI);
    if a > PI {
        a - 2.0 * PI
    } else {
        a
    }
}

/// The polygon's y range.
pub(crate) fn y_range(ring: &[[f64; 2]]) -> (f64, f64) {
    ring.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[1]), hi.max(p[1]))
        })
}

/// The covered fraction of the polygon `ring` on `rows` within `range`: the length
/// of each row inside both the polygon and the spans that `spans_of(row, y, out)`
/// pushes (in any order, overlapping or not), over the length of the rows inside
/// the polygon. Rows are visited in increasing order; `control` is polled on every
/// row. A ratio of two sums over the same rows, so that it is exactly 1 where the
/// spans hold the whole polygon, whatever the rows' error on its area.
pub(crate) fn sweep(
    ring: &[[f64; 2]],
    rows: Rows,
    range: std::ops::Range<usize>,
    control: &Control,
    mut spans_of: impl FnMut(usize, f64, &mut Vec<[f64; 2]>),
) -> Result<f64, Cancelled> {
    let mut poly = PolygonRows::new(ring);
    let (mut inside, mut spans) = (Vec::new(), Vec::new());
    let (mut covered, mut chords) = (0.0, 0.0);
    for i in range {
        control.checkpoint()?;
        let y = rows.y(i);
        poly.intervals(y, &mut inside);
        spans.clear();
        spans_of(i, y, &mut spans);
        merge(&mut spans);
        covered += overlap(&inside, &spans);
        chords += inside.iter().map(|s| s[1] - s[0]).sum::<f64>();
    }
    Ok(if chords > 0.0 {
        (covered / chords).clamp(0.0, 1.0)
    } else {
        0.0
    })
}

/// Area (m²) of the part of `ring` with y in [lo, hi]: the ring clipped to each
/// half-plane in turn (Sutherland–Hodgman, exact for a convex clip region).
pub(crate) fn area_between(ring: &[[f64; 2]], lo: f64, hi: f64) -> f64 {
    let clip = |pts: &[[f64; 2]], keep: &dyn Fn(f64) -> bool, at: f64| {
        let mut out = Vec::with_capacity(pts.len() + 2);
        for k in 0..pts.len() {
            let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
            if keep(a[1]) {
                out.push(a);
            }
            if keep(a[1]) != keep(b[1]) {
                let w = (at - a[1]) / (b[1] - a[1]);
                out.push([a[0] + w * (b[0] - a[0]), at]);
            }
        }
        out
    };
    let above = clip(ring, &|y| y >= lo, lo);
    ring_area(&clip(&above, &|y| y <= hi, hi))
}

/// The area (m²) of a ring that is a proper polygon: at least 3 finite vertices
/// (without a closing duplicate) and some area; `None` otherwise.
pub(crate) fn proper_area(ring: &[[f64; 2]]) -> Option<f64> {
    if ring.len() < 3 || ring.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return None;
    }
    let area = ring_area(ring);
    (area > 0.0).then_some(area)
}

/// Whether the segments run mostly along the rows (x): their length along x exceeds
/// that along y.
fn runs_along_rows(segments: &[[[f64; 2]; 2]]) -> bool {
    let (along, across) = segments.iter().fold((0.0, 0.0), |(x, y), s| {
        (x + (s[1][0] - s[0][0]).abs(), y + (s[1][1] - s[0][1]).abs())
    });
    along > across
}

/// A point turned by 90° about the origin: exact in floating point, and the area,
/// the path's footprint and their overlap turn with it.
fn quarter_turn(p: [f64; 2]) -> [f64; 2] {
    [-p[1], p[0]]
}

/// Fraction of the polygon's area within `half_width_m` of the 2D polyline
/// `path_xy`: the camera footprint of the flown path (buffer by D/2, round caps and
/// joins). Returns (area of the polygon in m², covered fraction in [0, 1]).
///
/// Measured on rows (see the module's note on accuracy) across the path's main
/// direction, x or y; `control` is polled on every row. Non-finite points split the path, and a lone point photographs a
/// disc. A polygon that is degenerate (fewer than 3 vertices, zero area,
/// non-finite) gives (0, 0); an empty path or a half width that is not positive and
/// finite gives (area, 0).
pub fn footprint_coverage(
    polygon: &[[f64; 2]],
    path_xy: &[[f64; 2]],
    half_width_m: f64,
    control: &Control,
) -> Result<(f64, f64), Cancelled> {
    let ring = open_ring(polygon);
    let Some(area) = proper_area(ring) else {
        return Ok((0.0, 0.0));
    };
    if !(half_width_m > 0.0 && half_width_m.is_finite()) {
        return Ok((area, 0.0));
    }
    let mut segments = segments(path_xy, half_width_m);
    // Rows across the path's main direction: a row then meets each pass of the path
    // a few segments deep, where rows along it would meet every segment of a pass.
    let turned;
    let ring = if runs_along_rows(&segments) {
        segments.iter_mut().for_each(|s| *s = s.map(quarter_turn));
        turned = ring.iter().copied().map(quarter_turn).collect::<Vec<_>>();
        &turned[..]
    } else {
        ring
    };
    let mut path = PathRows::new(segments, half_width_m);
    let Some((f_lo, f_hi)) = path.y_range() else {
        return Ok((area, 0.0));
    };
    let (p_lo, p_hi) = y_range(ring);
    let (from, to) = (p_lo.max(f_lo), p_hi.min(f_hi));
    if from.partial_cmp(&to) != Some(std::cmp::Ordering::Less) {
        return Ok((area, 0.0));
    }
    let rows = Rows::new(p_lo, p_hi, half_width_m, from, to);
    let range = rows.range(from, to);
    let (lo, hi) = rows.span(&range);
    let fraction = sweep(ring, rows, range, control, |_, y, out| {
        path.push_intervals(y, out)
    })?;
    // The rows measure the covered fraction of the slab their cells span; the
    // slab's own area is exact.
    let slab = if lo <= p_lo && hi >= p_hi {
        area
    } else {
        area_between(ring, lo, hi)
    };
    Ok((area, (fraction * slab / area).clamp(0.0, 1.0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::distance_to_segment;
    use proptest::prelude::*;

    fn to_segment_distance(p: [f64; 2], kept: &[[f64; 2]]) -> f64 {
        let lift = |q: [f64; 2]| [q[0], q[1], 0.0];
        kept.windows(2)
            .map(|w| distance_to_segment(lift(p), lift(w[0]), lift(w[1])))
            .fold(f64::INFINITY, f64::min)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Random walks, smooth and jagged, with turns back: every point left out
        /// is within 1.5 tolerances of the kept polyline, whose ends are the run's.
        #[test]
        fn simplified_runs_stay_within_the_tolerance_of_every_point(
            steps in prop::collection::vec((-PI..PI, 0.0f64..3.0), 2..300),
            tol in 0.01f64..1.0,
        ) {
            let mut p = [0.0, 0.0];
            let mut heading = 0.0;
            let run: Vec<[f64; 2]> = std::iter::once(p)
                .chain(steps.iter().map(|&(turn, len)| {
                    heading += 0.3 * turn;
                    p = [p[0] + len * heading.cos(), p[1] + len * heading.sin()];
                    p
                }))
                .collect();
            let mut kept = Vec::new();
            simplify(&run, tol, &mut kept);
            prop_assert!(kept.len() >= 2);
            prop_assert_eq!(kept[0], run[0]);
            prop_assert_eq!(*kept.last().unwrap(), *run.last().unwrap());
            for &q in &run {
                let d = to_segment_distance(q, &kept);
                prop_assert!(d <= 1.5 * tol + 1e-9, "{:?} is {} from the kept line", q, d);
            }
        }
    }

    #[test]
    fn a_straight_dense_run_keeps_its_ends_and_a_turn_back_its_corner() {
        let run: Vec<[f64; 2]> = (0..=1000).map(|k| [0.4 * k as f64, 0.0]).collect();
        let mut kept = Vec::new();
        simplify(&run, 0.1, &mut kept);
        assert_eq!(kept, vec![[0.0, 0.0], [400.0, 0.0]]);
        // Out and back along the same line: the far end is kept.
        let back: Vec<[f64; 2]> = run
            .iter()
            .chain(run.iter().rev().skip(1).take(500))
            .copied()
            .collect();
        simplify(&back, 0.1, &mut kept);
        assert_eq!(kept, vec![[0.0, 0.0], [400.0, 0.0], [200.0, 0.0]]);
    }
}
