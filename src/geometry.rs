//! Distances and lengths on bare coordinate arrays (`[x, y]`, `[x, y, z]`): the few
//! formulas the stages share.
//!
//! Points are arrays rather than a point type so that paths, zigzags and polygons
//! pass through without conversion. Every function is total: empty and one-point
//! inputs have a defined answer, and none of them panics.

/// Distance between two points of the plane.
///
/// ```
/// assert_eq!(fm2cover::geometry::dist2([0.0, 0.0], [3.0, 4.0]), 5.0);
/// ```
#[inline]
pub fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Distance between two points in space.
///
/// ```
/// assert_eq!(fm2cover::geometry::dist3([1.0, 1.0, 1.0], [3.0, 4.0, 7.0]), 7.0);
/// ```
#[inline]
pub fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

/// Distance in space from `p` to the segment a–b: to the foot of the perpendicular
/// when it falls on the segment, else to the nearer end (to `a` when a = b).
///
/// ```
/// use fm2cover::geometry::distance_to_segment;
///
/// let (a, b) = ([0.0, 0.0, 0.0], [10.0, 0.0, 0.0]);
/// assert_eq!(distance_to_segment([5.0, 3.0, 4.0], a, b), 5.0);
/// assert_eq!(distance_to_segment([13.0, 4.0, 0.0], a, b), 5.0);
/// ```
#[inline]
pub fn distance_to_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1] + (p[2] - a[2]) * d[2]) / len2)
            .clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist3(p, [a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]])
}

/// Distance in space from `p` to the nearest segment of the polyline `line`; to its
/// point when it has one, and infinite when it is empty.
///
/// ```
/// use fm2cover::geometry::distance_to_polyline;
///
/// let l = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]];
/// assert_eq!(distance_to_polyline([12.0, 5.0, 0.0], &l), 2.0);
/// assert_eq!(distance_to_polyline([0.0, 0.0, 0.0], &[]), f64::INFINITY);
/// ```
pub fn distance_to_polyline(p: [f64; 3], line: &[[f64; 3]]) -> f64 {
    if line.len() == 1 {
        return dist3(p, line[0]);
    }
    line.windows(2)
        .map(|w| distance_to_segment(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// Length of a polyline in the plane: the sum of its segments (0 for fewer than two
/// points).
///
/// ```
/// assert_eq!(fm2cover::geometry::length2(&[[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]]), 9.0);
/// ```
pub fn length2(line: &[[f64; 2]]) -> f64 {
    line.windows(2).map(|w| dist2(w[0], w[1])).sum()
}

/// Length of a path in space: the sum of its steps (0 for fewer than two points).
///
/// ```
/// assert_eq!(fm2cover::geometry::length3(&[[0.0, 0.0, 0.0], [0.0, 3.0, 4.0]]), 5.0);
/// ```
pub fn length3(path: &[[f64; 3]]) -> f64 {
    path.windows(2).map(|w| dist3(w[0], w[1])).sum()
}

/// Whether `p` is inside the ring `ring` (even-odd rule; the ring open or closed).
///
/// ```
/// let square = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
/// assert!(fm2cover::geometry::inside_ring(&square, [1.0, 1.0]));
/// assert!(!fm2cover::geometry::inside_ring(&square, [3.0, 1.0]));
/// ```
pub fn inside_ring(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    let n = ring.len();
    for k in 0..n {
        let (a, b) = (ring[k], ring[(k + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_are_symmetric_and_zero_only_between_equal_points() {
        let (a, b) = ([1.5, -2.0, 7.0], [-4.0, 3.25, 0.5]);
        assert_eq!(dist3(a, b), dist3(b, a));
        assert_eq!(
            dist2([a[0], a[1]], [b[0], b[1]]),
            dist2([b[0], b[1]], [a[0], a[1]])
        );
        assert_eq!(dist3(a, a), 0.0);
        assert!(dist3(a, b) > 0.0);
        let expected = (5.5f64.powi(2) + 5.25f64.powi(2) + 6.5f64.powi(2)).sqrt();
        assert!((dist3(a, b) - expected).abs() < 1e-12);
    }

    #[test]
    fn a_segment_is_measured_to_its_foot_inside_and_to_its_ends_outside() {
        let (a, b) = ([0.0, 0.0, 0.0], [0.0, 0.0, 10.0]);
        // The foot of the perpendicular lies on the segment.
        assert_eq!(distance_to_segment([3.0, 4.0, 6.0], a, b), 5.0);
        // Beyond either end: the distance to that end.
        assert_eq!(distance_to_segment([0.0, 3.0, -4.0], a, b), 5.0);
        assert_eq!(distance_to_segment([0.0, 4.0, 13.0], a, b), 5.0);
        // Points of the segment are at 0, whichever end it is given from.
        assert_eq!(distance_to_segment([0.0, 0.0, 2.5], b, a), 0.0);
        // A degenerate segment is its point.
        assert_eq!(distance_to_segment([3.0, 4.0, 0.0], a, a), 5.0);
    }

    #[test]
    fn a_polyline_is_measured_to_its_nearest_segment() {
        let l = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]];
        assert_eq!(distance_to_polyline([5.0, -1.0, 0.0], &l), 1.0);
        assert_eq!(distance_to_polyline([11.0, 9.0, 0.0], &l), 1.0);
        assert_eq!(distance_to_polyline([10.0, 5.0, 0.0], &l), 0.0);
        // Never farther than any one of its segments or vertices.
        let p = [4.0, 7.0, 2.0];
        let d = distance_to_polyline(p, &l);
        assert!(l.iter().all(|q| d <= dist3(p, *q)));
        assert!(l
            .windows(2)
            .all(|w| d <= distance_to_segment(p, w[0], w[1])));
        // One point, and none.
        assert_eq!(distance_to_polyline([0.0, 3.0, 4.0], &l[..1]), 5.0);
        assert_eq!(distance_to_polyline(p, &[]), f64::INFINITY);
    }

    #[test]
    fn lengths_add_up_the_segments_and_are_zero_below_two_points() {
        let square = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 0.0]];
        assert_eq!(length2(&square), 8.0);
        assert_eq!(length2(&square[..1]), 0.0);
        assert_eq!(length2(&[]), 0.0);
        let path = [[0.0, 0.0, 0.0], [1.0, 2.0, 2.0], [1.0, 2.0, 5.0]];
        assert_eq!(length3(&path), 6.0);
        assert_eq!(length3(&path[..1]), 0.0);
        // Lifting a plane polyline to z = const keeps its length.
        let lifted: Vec<[f64; 3]> = square.iter().map(|p| [p[0], p[1], 7.0]).collect();
        assert_eq!(length3(&lifted), length2(&square));
    }
}
