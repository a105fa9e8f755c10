//! Lines against a polygon: how much of a polyline lies inside it, from the exact
//! crossings of each segment with the polygon's edges, found through an R-tree.
//!
//! A boolean clip of the whole line (geo's `clip`) took ~2 s for one band against a
//! 10,000-vertex star and could not be interrupted. Here each segment costs
//! O(log E + k) for the k edges whose boxes it meets, and the caller polls its
//! [`Control`] between segments.

use rstar::{RTree, RTreeObject, SelectionFunction, AABB};

use super::zigzag::open_ring;
use crate::control::{Cancelled, Control};

/// Segments measured between two checkpoints.
const SEGMENTS_PER_CHECKPOINT: usize = 64;

/// One edge of the polygon, as the R-tree holds it.
#[derive(Debug, Clone, Copy)]
struct Edge {
    a: [f64; 2],
    b: [f64; 2],
}

impl RTreeObject for Edge {
    type Envelope = AABB<[f64; 2]>;

    fn envelope(&self) -> Self::Envelope {
        AABB::from_corners(self.a, self.b)
    }
}

/// Selects the boxes that the closed segment `a`–`b` meets (Liang–Barsky clipping
/// of the segment's parameter range against the box).
struct AlongSegment {
    a: [f64; 2],
    d: [f64; 2],
}

impl SelectionFunction<Edge> for AlongSegment {
    fn should_unpack_parent(&self, envelope: &AABB<[f64; 2]>) -> bool {
        let (lo, hi) = (envelope.lower(), envelope.upper());
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for c in 0..2 {
            if self.d[c] == 0.0 {
                if self.a[c] < lo[c] || self.a[c] > hi[c] {
                    return false;
                }
                continue;
            }
            let (u, v) = (
                (lo[c] - self.a[c]) / self.d[c],
                (hi[c] - self.a[c]) / self.d[c],
            );
            t0 = t0.max(u.min(v));
            t1 = t1.min(u.max(v));
            if t0 > t1 {
                return false;
            }
        }
        true
    }

    fn should_unpack_leaf(&self, leaf: &Edge) -> bool {
        self.should_unpack_parent(&leaf.envelope())
    }
}

/// The edges of a simple polygon, indexed for segment and point queries.
pub(crate) struct EdgeIndex {
    tree: RTree<Edge>,
    /// Largest x of any vertex: where a ray towards +x leaves the polygon.
    x_max: f64,
}

impl EdgeIndex {
    /// The index of `ring`'s edges, or `None` for a degenerate ring (fewer than 3
    /// vertices, a non-finite vertex, or no area).
    pub(crate) fn new(ring: &[[f64; 2]]) -> Option<Self> {
        let ring = open_ring(ring);
        super::footprint::proper_area(ring)?;
        let edges: Vec<Edge> = (0..ring.len())
            .map(|k| Edge {
                a: ring[k],
                b: ring[(k + 1) % ring.len()],
            })
            .collect();
        let x_max = ring.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
        Some(Self {
            tree: RTree::bulk_load(edges),
            x_max,
        })
    }

    /// Whether `p` is inside (crossing number of a ray towards +x, with the
    /// half-open rule at vertices). A point on the boundary may go either way.
    pub(crate) fn contains(&self, p: [f64; 2]) -> bool {
        let ray = AABB::from_corners(p, [self.x_max.max(p[0]), p[1]]);
        let mut inside = false;
        for e in self.tree.locate_in_envelope_intersecting(&ray) {
            let (a, b) = (e.a, e.b);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if x > p[0] {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Length of the segment `a`–`b` inside the polygon. `ts` is scratch space.
    ///
    /// The crossings are counted along the segment's own line with the half-open
    /// rule (an edge crosses when its ends lie strictly on one side and on or beyond
    /// the other), as a ray-casting test would, so that inside and outside alternate
    /// between consecutive crossings even through vertices. One point, the middle of
    /// the longest piece (the farthest from any crossing), is tested; the others
    /// follow by parity.
    fn inside_length(&self, a: [f64; 2], b: [f64; 2], ts: &mut Vec<f64>) -> f64 {
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        if len2 == 0.0 {
            return 0.0;
        }
        ts.clear();
        ts.push(0.0);
        for e in self
            .tree
            .locate_with_selection_function(AlongSegment { a, d })
        {
            let sa = cross(d, [e.a[0] - a[0], e.a[1] - a[1]]);
            let sb = cross(d, [e.b[0] - a[0], e.b[1] - a[1]]);
            if (sa > 0.0) != (sb > 0.0) {
                let w = sa / (sa - sb);
                let p = [
                    e.a[0] + w * (e.b[0] - e.a[0]),
                    e.a[1] + w * (e.b[1] - e.a[1]),
                ];
                let t = ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2;
                if t > 0.0 && t < 1.0 {
                    ts.push(t);
                }
            }
        }
        ts.push(1.0);
        ts.sort_by(f64::total_cmp);
        let longest = (0..ts.len() - 1)
            .max_by(|&i, &j| (ts[i + 1] - ts[i]).total_cmp(&(ts[j + 1] - ts[j])))
            .unwrap_or(0);
        let mid = 0.5 * (ts[longest] + ts[longest + 1]);
        let inside_at_longest = self.contains([a[0] + mid * d[0], a[1] + mid * d[1]]);
        let inside: f64 = (0..ts.len() - 1)
            .filter(|&i| inside_at_longest == ((i % 2) == (longest % 2)))
            .map(|i| ts[i + 1] - ts[i])
            .sum();
        inside * len2.sqrt()
    }
}

fn cross(u: [f64; 2], v: [f64; 2]) -> f64 {
    u[0] * v[1] - u[1] * v[0]
}

/// Length of the polyline `path_xy` lying outside the polygon, and its total length
/// (metres). For a zigzag this counts the arcs, the turn extensions and the notch
/// crossings of concave areas. Non-finite points split the path; a degenerate
/// polygon counts the whole path as outside. Polls `control` every few dozen
/// segments.
pub fn outside_length(
    polygon: &[[f64; 2]],
    path_xy: &[[f64; 2]],
    control: &Control,
) -> Result<(f64, f64), Cancelled> {
    let index = EdgeIndex::new(polygon);
    let mut ts = Vec::new();
    let (mut total, mut inside) = (0.0, 0.0);
    let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    for (k, w) in path_xy.windows(2).enumerate() {
        if k % SEGMENTS_PER_CHECKPOINT == 0 {
            control.checkpoint()?;
        }
        let (a, b) = (w[0], w[1]);
        if !(finite(&a) && finite(&b)) {
            continue;
        }
        total += crate::geometry::dist2(a, b);
        if let Some(index) = &index {
            inside += index.inside_length(a, b, &mut ts);
        }
    }
    // Rounding must never report more outside than flown, nor less than nothing.
    Ok(((total - inside).clamp(0.0, total), total))
}
