//! Coverage metrics of a zigzag over the area: its band rectangles' coverage and
//! its notch crossings (DESIGN §1.2, §1.5). The path's footprint is in
//! [`footprint`](super::footprint), its length outside in [`clip`](super::clip).

use geo::{Area, BooleanOps, Coord, LineString, Polygon};

use super::zigzag::{axes, dot, open_ring, Zigzag};

/// Fraction of the polygon's area inside the union of the zigzag's band rectangles:
/// each band's flown extent along u times its strip of width D across. This is the
/// camera footprint of the bands alone (no arcs, no round caps) and is 1 up to
/// rounding for any polygon, convex or not, by construction of the bands. Returns 0
/// for a degenerate polygon or an empty zigzag.
pub fn strip_coverage(polygon: &[[f64; 2]], zigzag: &Zigzag) -> f64 {
    let Some(area_poly) = to_polygon(polygon) else {
        return 0.0;
    };
    let area = area_poly.unsigned_area();
    let (u, n) = axes(zigzag.alpha_deg);
    let half = 0.5 * zigzag.spacing_m;
    // Strips overlap only on their boundaries, so the union's area is the sum.
    let covered: f64 = zigzag
        .bands
        .iter()
        .map(|b| {
            let (s0, s1) = (dot(b.start, u), dot(b.end, u));
            let t = 0.5 * (dot(b.start, n) + dot(b.end, n));
            let (lo, hi) = (s0.min(s1), s0.max(s1));
            let p = |s: f64, t: f64| Coord {
                x: s * u[0] + t * n[0],
                y: s * u[1] + t * n[1],
            };
            let rect = Polygon::new(
                LineString::new(vec![
                    p(lo, t - half),
                    p(hi, t - half),
                    p(hi, t + half),
                    p(lo, t + half),
                ]),
                Vec::new(),
            );
            area_poly.intersection(&rect).unsigned_area()
        })
        .sum();
    (covered / area).clamp(0.0, 1.0)
}

/// Length of the bands flown across notches: the parts of each band that lie
/// outside the polygon between the band's first and last point inside it (metres).
/// Zero for convex polygons (up to rounding); the turn extensions beyond the
/// polygon's ends are not counted (see [`outside_length`] for everything outside).
/// Exact: each band's line is intersected with the polygon's edges.
pub fn notch_length(polygon: &[[f64; 2]], zigzag: &Zigzag) -> f64 {
    let ring = open_ring(polygon);
    if ring.len() < 3 || ring.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return 0.0;
    }
    let (u, n) = axes(zigzag.alpha_deg);
    let mut crossings = Vec::new();
    let mut total = 0.0;
    for band in &zigzag.bands {
        let t = 0.5 * (dot(band.start, n) + dot(band.end, n));
        let (s0, s1) = (dot(band.start, u), dot(band.end, u));
        let (lo, hi) = (s0.min(s1), s0.max(s1));
        // Half-open rule (as in point-in-polygon tests): a vertex on the line counts
        // once for the edges that cross, never for an edge that only touches.
        crossings.clear();
        for k in 0..ring.len() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            let (ta, tb) = (dot(a, n), dot(b, n));
            if (ta > t) != (tb > t) {
                let (sa, sb) = (dot(a, u), dot(b, u));
                crossings.push(sa + (sb - sa) * ((t - ta) / (tb - ta)));
            }
        }
        crossings.sort_by(f64::total_cmp);
        let (mut first, mut last, mut inside) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
        for pair in crossings.chunks_exact(2) {
            let (a, b) = (pair[0].max(lo), pair[1].min(hi));
            if a < b {
                first = first.min(a);
                last = last.max(b);
                inside += b - a;
            }
        }
        if first < last {
            total += ((last - first) - inside).max(0.0);
        }
    }
    total
}

/// The ring as a geo polygon, or `None` if degenerate.
fn to_polygon(polygon: &[[f64; 2]]) -> Option<Polygon<f64>> {
    let ring = open_ring(polygon);
    if ring.len() < 3 || ring.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return None;
    }
    let poly = Polygon::new(
        LineString::new(ring.iter().map(|p| Coord { x: p[0], y: p[1] }).collect()),
        Vec::new(),
    );
    (poly.unsigned_area() > 0.0).then_some(poly)
}
