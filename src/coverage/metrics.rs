//! Coverage metrics of a flown path over the area: camera footprint, length flown
//! outside the area, and the zigzag's notch crossings (DESIGN §1.2, §1.5).

use geo::{
    Area, BooleanOps, Buffer, Coord, Euclidean, Length, LineString, MultiLineString, MultiPolygon,
    Point, Polygon, Simplify,
};

use super::zigzag::{axes, dot, open_ring, Zigzag};
use crate::control::{Cancelled, Control, Stage};

/// Tolerance of the path simplification before buffering, as a fraction of the
/// half width: the footprint's edge moves by at most this much, which changes the
/// covered area by far less than the 0.1 % the planner cares about, while a dense
/// path (thousands of points on arcs) shrinks to a few hundred.
const SIMPLIFY_FRACTION: f64 = 0.01;

/// Fraction of the polygon's area within `half_width_m` of the 2D polyline
/// `path_xy`: the camera footprint of the flown path (buffer by D/2, round caps and
/// joins). Returns (area of the polygon in m², covered fraction in [0, 1]).
///
/// The path is simplified first (tolerance 1 % of the half width) to keep dense
/// paths fast. Non-finite points split the path. A polygon that is degenerate
/// (fewer than 3 vertices, zero area, non-finite) gives (0, 0); an empty path or a
/// half width that is not positive and finite gives (area, 0).
pub fn footprint_coverage(
    polygon: &[[f64; 2]],
    path_xy: &[[f64; 2]],
    half_width_m: f64,
) -> (f64, f64) {
    let Some(area_poly) = to_polygon(polygon) else {
        return (0.0, 0.0);
    };
    let area = area_poly.unsigned_area();
    if !(half_width_m > 0.0 && half_width_m.is_finite()) {
        return (area, 0.0);
    }
    let footprint = footprint(path_xy, half_width_m);
    (area, covered_fraction(&area_poly, area, &footprint))
}

/// The camera footprint of `path_xy`: the path (simplified within 1 % of the half
/// width) buffered by `half_width_m` with round caps and joins. Empty for an empty
/// path; `half_width_m` must be positive and finite.
fn footprint(path_xy: &[[f64; 2]], half_width_m: f64) -> MultiPolygon {
    let tolerance = SIMPLIFY_FRACTION * half_width_m;
    let mut lines = Vec::new();
    let mut footprint = MultiPolygon::new(Vec::new());
    for piece in split_finite(path_xy) {
        if piece.len() == 1 {
            // A single point still photographs a disc.
            let disc = Point::from(piece[0]).buffer(half_width_m);
            footprint = footprint.union(&disc);
        } else {
            lines.push(LineString::new(piece).simplify(tolerance));
        }
    }
    if !lines.is_empty() {
        let buffered = MultiLineString::new(lines).buffer(half_width_m);
        footprint = union(footprint, &buffered);
    }
    footprint
}

fn union(a: MultiPolygon, b: &MultiPolygon) -> MultiPolygon {
    if a.0.is_empty() {
        b.clone()
    } else if b.0.is_empty() {
        a
    } else {
        a.union(b)
    }
}

fn covered_fraction(area_poly: &Polygon, area: f64, footprint: &MultiPolygon) -> f64 {
    if footprint.0.is_empty() {
        return 0.0;
    }
    let covered = area_poly.intersection(footprint).unsigned_area();
    (covered / area).clamp(0.0, 1.0)
}

/// The camera footprints of a path's chunks of [`SuffixFootprints::CHUNK`] points,
/// each clipped to the area, built once for a held plan so that a replan, whose path
/// is a new head followed by a suffix of the old path, buffers only its head: the
/// suffix's footprint is the union of the chunks it holds.
///
/// Buffering is the expensive part of [`footprint_coverage`] (in a probe of the
/// example, buffering half the path took about ten times a union of two halves), so
/// the whole footprint is never rebuilt for a replan. The chunks are kept, not the
/// suffixes: their vertices grow linearly with the path, where one union per suffix
/// start grows with its square (8.95 GB for a 2048 × 2048 map at D = 41 m). A replan
/// unites the chunks of its suffix pairwise, as a balanced tree.
#[derive(Debug, Clone, Default)]
pub struct SuffixFootprints {
    half_width_m: f64,
    /// The area, and its size (m²); `None` when degenerate.
    area: Option<(Polygon, f64)>,
    /// Points of the path.
    len: usize,
    /// `chunks[j]`: footprint of `path[j * CHUNK..=(j + 1) * CHUNK]`, clipped to the
    /// area (a replan then clips only its head).
    chunks: Vec<MultiPolygon>,
}

impl SuffixFootprints {
    /// Points between the starts of two suffixes.
    pub const CHUNK: usize = 128;

    /// The chunk footprints of `path_xy` over `polygon` for a camera half width,
    /// reported as [`Stage::Hold`] with a checkpoint per chunk.
    pub fn new(
        polygon: &[[f64; 2]],
        path_xy: &[[f64; 2]],
        half_width_m: f64,
        control: &Control,
    ) -> Result<Self, Cancelled> {
        let len = path_xy.len();
        let area = to_polygon(polygon).map(|p| {
            let a = p.unsigned_area();
            (p, a)
        });
        let mut chunks = Vec::new();
        if let (Some((area_poly, _)), true) = (
            &area,
            half_width_m > 0.0 && half_width_m.is_finite() && len > 0,
        ) {
            let starts = len.div_ceil(Self::CHUNK);
            chunks.reserve_exact(starts);
            for j in 0..starts {
                control.checkpoint()?;
                control.report(Stage::Hold, j as f64 / starts as f64);
                // Each chunk takes the next one's first point, so no step is left out.
                let chunk = &path_xy[j * Self::CHUNK..((j + 1) * Self::CHUNK + 1).min(len)];
                chunks.push(area_poly.intersection(&footprint(chunk, half_width_m)));
            }
        }
        control.report(Stage::Hold, 1.0);
        Ok(Self {
            half_width_m,
            area,
            len,
            chunks,
        })
    }

    /// Area and covered fraction of the held polygon (as [`footprint_coverage`]) for
    /// a path whose last `shared` points are the last `shared` points of the held path.
    pub fn coverage(&self, path_xy: &[[f64; 2]], shared: usize) -> (f64, f64) {
        let Some((area_poly, area)) = &self.area else {
            return (0.0, 0.0);
        };
        let area = *area;
        if !(self.half_width_m > 0.0 && self.half_width_m.is_finite()) {
            return (area, 0.0);
        }
        let shared = shared.min(path_xy.len()).min(self.len);
        // The first chunk start inside the shared tail; the head runs up to it.
        let tail = self.len - shared;
        let j = tail.div_ceil(Self::CHUNK);
        if j >= self.chunks.len() {
            let whole = footprint(path_xy, self.half_width_m);
            return (area, covered_fraction(area_poly, area, &whole));
        }
        let head_end = path_xy.len() - shared + (j * Self::CHUNK - tail);
        let head = footprint(&path_xy[..=head_end], self.half_width_m);
        let head = if head.0.is_empty() {
            head
        } else {
            area_poly.intersection(&head)
        };
        let covered = union(head, &union_all(&self.chunks[j..])).unsigned_area();
        (area, (covered / area).clamp(0.0, 1.0))
    }

    /// Vertices held (for memory accounting: 16 bytes each).
    pub fn vertices(&self) -> usize {
        self.chunks
            .iter()
            .flat_map(|m| &m.0)
            .map(|p| p.exterior().0.len() + p.interiors().iter().map(|r| r.0.len()).sum::<usize>())
            .sum()
    }
}

/// The union of `parts`, pairwise as a balanced tree: each vertex takes part in
/// about log₂(parts) unions, not in one per part.
fn union_all(parts: &[MultiPolygon]) -> MultiPolygon {
    match parts {
        [] => MultiPolygon::new(Vec::new()),
        [one] => one.clone(),
        _ => {
            let (a, b) = parts.split_at(parts.len() / 2);
            union(union_all(a), &union_all(b))
        }
    }
}

/// Length of the polyline `path_xy` lying outside the polygon, and its total length
/// (metres). For a zigzag this counts the arcs, the turn extensions and the notch
/// crossings of concave areas. Non-finite points split the path; a degenerate
/// polygon counts the whole path as outside.
pub fn outside_length(polygon: &[[f64; 2]], path_xy: &[[f64; 2]]) -> (f64, f64) {
    let lines = MultiLineString::new(
        split_finite(path_xy)
            .into_iter()
            .filter(|p| p.len() > 1)
            .map(LineString::new)
            .collect(),
    );
    let total: f64 = lines.iter().map(|l| Euclidean.length(l)).sum();
    let Some(area_poly) = to_polygon(polygon) else {
        return (total, total);
    };
    let outside: f64 = area_poly
        .clip(&lines, true)
        .iter()
        .map(|l| Euclidean.length(l))
        .sum();
    // The clipper may split and rejoin at the boundary; never report more than flown.
    (outside.min(total), total)
}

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

/// Runs of finite points, without consecutive repeats (zero-length segments only
/// confuse the buffer's joins).
fn split_finite(path: &[[f64; 2]]) -> Vec<Vec<Coord<f64>>> {
    let mut out: Vec<Vec<Coord<f64>>> = Vec::new();
    let mut run: Vec<Coord<f64>> = Vec::new();
    for p in path {
        if p[0].is_finite() && p[1].is_finite() {
            let c = Coord { x: p[0], y: p[1] };
            if run.last() != Some(&c) {
                run.push(c);
            }
        } else if !run.is_empty() {
            out.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        out.push(run);
    }
    out
}
