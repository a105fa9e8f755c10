//! Plane geometry of polygon rings, nothing request-specific: the shoelace area and
//! the self-intersection test.

/// Shoelace area, positive for counter-clockwise rings.
pub fn signed_area(ring: &[[f64; 2]]) -> f64 {
    let n = ring.len();
    0.5 * (0..n)
        .map(|k| {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// The first pair of non-adjacent edges that touch or cross, if any. Quadratic,
/// which is fine for the vertex limit; a sweep would pay off only far beyond it.
pub fn self_intersection(ring: &[[f64; 2]]) -> Option<(usize, usize)> {
    use geo::{Intersects, Line};
    let n = ring.len();
    let edge = |k: usize| {
        Line::new(
            (ring[k][0], ring[k][1]),
            (ring[(k + 1) % n][0], ring[(k + 1) % n][1]),
        )
    };
    let boxes: Vec<_> = (0..n)
        .map(|k| crate::terrain::map::bbox(&[ring[k], ring[(k + 1) % n]]))
        .collect();
    for a in 0..n {
        for b in a + 1..n {
            let adjacent = b == a + 1 || (a == 0 && b == n - 1);
            let (la, ha) = boxes[a];
            let (lb, hb) = boxes[b];
            if la[0] > hb[0] || lb[0] > ha[0] || la[1] > hb[1] || lb[1] > ha[1] {
                continue;
            }
            if adjacent {
                // Adjacent edges share a vertex; they must not overlap beyond it.
                let (shared, p, q) = if b == a + 1 {
                    (ring[b], ring[a], ring[(b + 1) % n])
                } else {
                    (ring[a], ring[(a + 1) % n], ring[b])
                };
                let (u, v) = (
                    [p[0] - shared[0], p[1] - shared[1]],
                    [q[0] - shared[0], q[1] - shared[1]],
                );
                let cross = u[0] * v[1] - u[1] * v[0];
                let dot = u[0] * v[0] + u[1] * v[1];
                if cross.abs() <= 1e-12 * (u[0].hypot(u[1]) * v[0].hypot(v[1])) && dot > 0.0 {
                    return Some((a, b));
                }
            } else if edge(a).intersects(&edge(b)) {
                return Some((a, b));
            }
        }
    }
    None
}
