//! Zigzag bands for one angle and their cost Ct(α) (paper §III-A, made exact in DESIGN §1.2).
//!
//! Everything is computed in the band frame: `s` along u(α) = (cos α, sin α) and
//! `t` along n(α) = (−sin α, cos α), with `t` measured from the polygon's tangent
//! line of smallest offset. Strip i (0-based here, 1-based in the paper) covers
//! t ∈ [i·D, (i+1)·D]; its band flies at t = (i + ½)·D over the strip's extent
//! along `s`, widened at each turn to the outer value of the two bands it joins.
//! [`cost`] and [`zigzag`] share [`layout`] and [`walk`], so they agree exactly.

use std::cell::RefCell;
use std::f64::consts::PI;

/// Most bands the core lays out for one angle. Beyond it (a spacing absurdly small
/// for the area) [`cost`] is `f64::INFINITY` and [`zigzag`] empty, rather than
/// allocating without bound.
pub const MAX_BANDS: usize = 1_000_000;

/// Most segments [`Arc::points`] uses for one arc, whatever the step asked for.
pub const MAX_ARC_SEGMENTS: usize = 100_000;

/// Fewest segments [`Arc::points`] uses for one arc.
pub const MIN_ARC_SEGMENTS: usize = 8;

/// Relative slack in the band count, so that a width that is an exact multiple of
/// D (up to rounding) does not get a spurious extra band of zero useful width.
const BAND_COUNT_RTOL: f64 = 1e-9;

/// Below this |cos α| the two ends of band 1 have the same x (up to rounding), and
/// the start is chosen by the larger y instead (DESIGN §1.2).
const START_TIE_COS: f64 = 1e-12;

/// Strip buffers up to this many bands are kept per thread between [`cost`] calls,
/// so the DE objective does not allocate; larger ones are freed after use.
const KEPT_BUFFER_BANDS: usize = 4096;

/// One straight band of the zigzag, flown from `start` to `end` (metres, map frame).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Band {
    /// Where the UAV enters the band.
    pub start: [f64; 2],
    /// Where the UAV leaves the band (the start of the next arc, if any).
    pub end: [f64; 2],
}

impl Band {
    /// Length of the band in metres.
    pub fn length(&self) -> f64 {
        crate::geometry::dist2(self.start, self.end)
    }
}

/// The zigzag (boustrophedon) path over a polygon for one band angle.
///
/// Bands are in flight order; band i+1 is joined to band i by a semicircle of
/// diameter `spacing_m` (see [`Zigzag::arcs`]). An empty `bands` means the input
/// was degenerate, and then `cost_m` is `f64::INFINITY`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Zigzag {
    /// Band angle α in degrees, from the x axis (east) towards y (north), as given.
    pub alpha_deg: f64,
    /// Distance D between neighbouring bands (the camera's swath width), metres.
    pub spacing_m: f64,
    /// The bands in flight order.
    pub bands: Vec<Band>,
    /// Σ band lengths, metres.
    pub band_length_m: f64,
    /// Σ arc lengths, (bands − 1)·π·D/2, metres.
    pub arc_length_m: f64,
    /// Ct(α) = `band_length_m` + `arc_length_m`; equal to [`cost`] for the same input.
    pub cost_m: f64,
    /// Unit direction of flight of band 1; band i flies along (−1)^(i−1) times this.
    /// Kept because a band can be of zero length, and the arcs still need their side.
    /// `[0, 0]` for an empty zigzag.
    pub heading: [f64; 2],
}

/// A turn between two consecutive bands: a semicircle of diameter D that bulges
/// outwards, in the direction of flight of the band that ends there.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Arc {
    /// Centre of the semicircle (midway between `from` and `to`).
    pub centre: [f64; 2],
    /// Radius, D/2.
    pub radius: f64,
    /// End of the band before the turn.
    pub from: [f64; 2],
    /// Start of the band after the turn.
    pub to: [f64; 2],
    /// Unit vector of the outward direction: the arc's farthest point is
    /// `centre + radius·bulge`.
    pub bulge: [f64; 2],
}

impl Arc {
    /// Length of the semicircle, π·radius.
    pub fn length(&self) -> f64 {
        PI * self.radius
    }

    /// Points along the arc from `from` to `to` (both included, exactly), at most
    /// `max_step_m` apart along the arc and with at least [`MIN_ARC_SEGMENTS`]
    /// segments. A step that is not positive and finite gives the minimum; the count
    /// is capped at [`MAX_ARC_SEGMENTS`].
    pub fn points(&self, max_step_m: f64) -> Vec<[f64; 2]> {
        let segments = arc_segments(self.length(), max_step_m);
        let mut out = Vec::with_capacity(segments + 1);
        self.push_points(segments, true, &mut out);
        out
    }

    /// Pushes the arc's points for `segments` segments; the endpoints only when asked,
    /// as the polyline already holds them as band ends.
    fn push_points(&self, segments: usize, with_ends: bool, out: &mut Vec<[f64; 2]>) {
        if with_ends {
            out.push(self.from);
        }
        // Unit vector from the centre to `from`; the arc turns from it through `bulge`.
        let r = self.radius;
        let m = if r > 0.0 {
            [
                (self.from[0] - self.centre[0]) / r,
                (self.from[1] - self.centre[1]) / r,
            ]
        } else {
            [0.0, 0.0]
        };
        for k in 1..segments {
            let th = PI * k as f64 / segments as f64;
            let (sn, cs) = th.sin_cos();
            out.push([
                self.centre[0] + r * (cs * m[0] + sn * self.bulge[0]),
                self.centre[1] + r * (cs * m[1] + sn * self.bulge[1]),
            ]);
        }
        if with_ends {
            out.push(self.to);
        }
    }
}

impl Zigzag {
    /// An empty zigzag (degenerate input): no bands, infinite cost.
    fn empty(alpha_deg: f64, spacing_m: f64) -> Self {
        Zigzag {
            alpha_deg,
            spacing_m,
            bands: Vec::new(),
            band_length_m: 0.0,
            arc_length_m: 0.0,
            cost_m: f64::INFINITY,
            heading: [0.0; 2],
        }
    }

    /// True when the input was degenerate and there is nothing to fly.
    pub fn is_empty(&self) -> bool {
        self.bands.is_empty()
    }

    /// Where the flight starts: band 1's start. `[NaN, NaN]` for an empty zigzag.
    pub fn start(&self) -> [f64; 2] {
        self.bands.first().map_or([f64::NAN; 2], |b| b.start)
    }

    /// Where the flight ends: the last band's end. `[NaN, NaN]` for an empty zigzag.
    pub fn end(&self) -> [f64; 2] {
        self.bands.last().map_or([f64::NAN; 2], |b| b.end)
    }

    /// The turns between consecutive bands, in flight order (one fewer than bands).
    pub fn arcs(&self) -> Vec<Arc> {
        let mut dir = self.heading;
        self.bands
            .windows(2)
            .map(|w| {
                let arc = Arc {
                    centre: [
                        0.5 * (w[0].end[0] + w[1].start[0]),
                        0.5 * (w[0].end[1] + w[1].start[1]),
                    ],
                    radius: 0.5 * self.spacing_m,
                    from: w[0].end,
                    to: w[1].start,
                    bulge: dir,
                };
                dir = [-dir[0], -dir[1]];
                arc
            })
            .collect()
    }

    /// The flown polyline: band 1 start, band 1 end, arc samples, band 2 start, …,
    /// last band end. Arcs are sampled as by [`Arc::points`] with `max_step_m`.
    /// Empty for an empty zigzag.
    pub fn polyline(&self, max_step_m: f64) -> Vec<[f64; 2]> {
        let arcs = self.arcs();
        let per_arc = arcs
            .first()
            .map_or(0, |a| arc_segments(a.length(), max_step_m));
        let mut out = Vec::with_capacity(2 * self.bands.len() + arcs.len() * per_arc);
        for (i, band) in self.bands.iter().enumerate() {
            if let Some(arc) = i.checked_sub(1).and_then(|j| arcs.get(j)) {
                arc.push_points(per_arc, false, &mut out);
            }
            out.push(band.start);
            out.push(band.end);
        }
        out
    }
}

/// Ct(α): the length in metres of the zigzag over `polygon` with bands at
/// `alpha_deg` degrees and `spacing_m` apart, bands plus arcs (DESIGN §1.2).
///
/// This is the DE objective: it allocates nothing for up to a few thousand bands
/// (a per-thread strip buffer is reused) and is O(vertices + bands). It equals
/// `zigzag(polygon, alpha_deg, spacing_m).cost_m` exactly.
///
/// Degenerate input — fewer than 3 vertices, zero area, non-finite values,
/// spacing ≤ 0, or more than [`MAX_BANDS`] bands — gives `f64::INFINITY`.
///
/// ```
/// use fm2cover::coverage::cost;
/// let rect = [[0.0, 0.0], [500.0, 0.0], [500.0, 300.0], [0.0, 300.0]];
/// // 4 bands of 500 m (4·80 ≥ 300) and 3 semicircles of diameter 80 m.
/// let expected = 4.0 * 500.0 + 3.0 * std::f64::consts::PI * 40.0;
/// assert!((cost(&rect, 0.0, 80.0) - expected).abs() < 1e-9);
/// ```
pub fn cost(polygon: &[[f64; 2]], alpha_deg: f64, spacing_m: f64) -> f64 {
    thread_local! {
        static STRIPS: RefCell<Vec<[f64; 2]>> = const { RefCell::new(Vec::new()) };
    }
    let run = |strips: &mut Vec<[f64; 2]>| match layout(polygon, alpha_deg, spacing_m, strips) {
        Some(frame) => {
            let (bands, arcs) = walk(&frame, strips, |_, _, _| {});
            bands + arcs
        }
        None => f64::INFINITY,
    };
    STRIPS.with(|cell| match cell.try_borrow_mut() {
        Ok(mut strips) => {
            let c = run(&mut strips);
            if strips.capacity() > KEPT_BUFFER_BANDS {
                *strips = Vec::new();
            }
            c
        }
        // Only reachable by re-entrance, which `run` does not do; stay correct anyway.
        Err(_) => run(&mut Vec::new()),
    })
}

/// The zigzag over `polygon` with bands at `alpha_deg` degrees and `spacing_m` apart
/// (DESIGN §1.2): bands in flight order, starting at the end of band 1 with the
/// larger x (on a tie, the larger y), and their cost Ct(α).
///
/// The polygon is a simple ring, clockwise or counter-clockwise, convex or not,
/// without the closing duplicate (a repeated first vertex at the end is ignored).
/// Degenerate input (see [`cost`]) gives an empty zigzag with infinite cost.
pub fn zigzag(polygon: &[[f64; 2]], alpha_deg: f64, spacing_m: f64) -> Zigzag {
    let mut strips = Vec::new();
    match layout(polygon, alpha_deg, spacing_m, &mut strips) {
        Some(frame) => from_strips(&frame, &strips, alpha_deg),
        None => Zigzag::empty(alpha_deg, spacing_m),
    }
}

/// The zigzag walked over laid-out strips in `frame` (see [`layout`], [`walk`]).
pub(crate) fn from_strips(frame: &Frame, strips: &[[f64; 2]], alpha_deg: f64) -> Zigzag {
    let spacing_m = frame.spacing;
    let mut bands = Vec::with_capacity(strips.len());
    let (band_length_m, arc_length_m) = walk(frame, strips, |i, s0, s1| {
        let t = frame.t0 + (i as f64 + 0.5) * frame.spacing;
        bands.push(Band {
            start: frame.point(s0, t),
            end: frame.point(s1, t),
        });
    });
    let h = if frame.first_towards_minus_s {
        -1.0
    } else {
        1.0
    };
    Zigzag {
        alpha_deg,
        spacing_m,
        bands,
        band_length_m,
        arc_length_m,
        cost_m: band_length_m + arc_length_m,
        heading: [h * frame.u[0], h * frame.u[1]],
    }
}

/// The band frame of one (polygon, α, D).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    /// Band direction u(α).
    pub(crate) u: [f64; 2],
    /// Offset direction n(α).
    pub(crate) n: [f64; 2],
    /// Smallest offset of the polygon along n: the tangent line the strips start from.
    pub(crate) t0: f64,
    /// D.
    pub(crate) spacing: f64,
    /// Band 1 flies towards −s (it starts at its s_max end).
    pub(crate) first_towards_minus_s: bool,
}

impl Frame {
    /// Map-frame point of band-frame coordinates (s, t), t absolute (not from t0).
    pub(crate) fn point(&self, s: f64, t: f64) -> [f64; 2] {
        [s * self.u[0] + t * self.n[0], s * self.u[1] + t * self.n[1]]
    }
}

/// The ring without a closing duplicate.
pub(crate) fn open_ring(polygon: &[[f64; 2]]) -> &[[f64; 2]] {
    match polygon {
        [first, .., last] if polygon.len() > 1 && first == last => &polygon[..polygon.len() - 1],
        _ => polygon,
    }
}

/// Lays out the strips of (polygon, α, D): fills `strips[i]` with [s_min, s_max] of
/// (polygon ∩ strip i) and returns the frame, or `None` for degenerate input.
pub(crate) fn layout(
    polygon: &[[f64; 2]],
    alpha_deg: f64,
    spacing: f64,
    strips: &mut Vec<[f64; 2]>,
) -> Option<Frame> {
    let ring = open_ring(polygon);
    if ring.len() < 3 || !alpha_deg.is_finite() || !spacing.is_finite() || spacing <= 0.0 {
        return None;
    }
    let (u, n) = axes(alpha_deg);
    let [cos, sin] = u;

    // One pass: finiteness, offsets range, twice the signed area (about the first
    // vertex, for precision) and the bounding box, to reject zero-area rings.
    let p0 = ring[0];
    let (mut t_min, mut t_max) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut area2 = 0.0;
    for (k, &p) in ring.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let t = dot(p, n);
        t_min = t_min.min(t);
        t_max = t_max.max(t);
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
        let q = ring[(k + 1) % ring.len()];
        area2 += (p[0] - p0[0]) * (q[1] - p0[1]) - (q[0] - p0[0]) * (p[1] - p0[1]);
    }
    let diag2 = (hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2);
    // Collinear or repeated vertices: no area to cover. The threshold is relative so
    // that it does not depend on the units' scale.
    if area2.is_nan() || area2.abs() <= 1e-12 * diag2 {
        return None;
    }

    let ratio = (t_max - t_min) / spacing;
    if !ratio.is_finite() || ratio > MAX_BANDS as f64 {
        return None;
    }
    // Smallest nb with nb·D ≥ width (the paper's extra band b_{n+1}), at least one.
    let nb = ((ratio - BAND_COUNT_RTOL * ratio).ceil() as usize).max(1);
    let last = nb - 1;

    strips.clear();
    strips.resize(nb, [f64::INFINITY, f64::NEG_INFINITY]);

    // The extreme s over polygon ∩ strip is reached at a vertex inside the strip or
    // where an edge crosses one of its two boundary lines, so taking s at each
    // vertex and at each boundary crossing, for the strips on both sides, is exact.
    // Strips are treated as open: a vertex on a boundary counts for the strip its
    // edge goes into, not the one it only touches, and edges parallel to the bands
    // are skipped, since their endpoints are reached through the neighbouring edges
    // and, lying on a boundary, they only touch the other strip in a set of zero
    // area. The last strip takes everything above it, so that the band-count slack
    // cannot drop a vertex. Each edge costs O(1 + strips it spans).
    let closing = ring[ring.len() - 1];
    let (mut sa, mut ta) = (dot(closing, u), dot(closing, n) - t_min);
    for &b in ring {
        let (sb, tb) = (dot(b, u), dot(b, n) - t_min);
        if ta != tb {
            let (e_lo, s_lo, e_hi, s_hi) = if ta < tb {
                (ta, sa, tb, sb)
            } else {
                (tb, sb, ta, sa)
            };
            // `as` saturates; the width check above bounds these by MAX_BANDS.
            let i_lo = ((e_lo / spacing).floor() as usize).min(last);
            let i_hi = ((e_hi / spacing).ceil() as usize)
                .saturating_sub(1)
                .min(last)
                .max(i_lo);
            widen(&mut strips[i_lo], s_lo);
            widen(&mut strips[i_hi], s_hi);
            let slope = (s_hi - s_lo) / (e_hi - e_lo);
            // Boundary k lies between strips k − 1 and k.
            for k in i_lo + 1..=i_hi {
                let s = s_lo + slope * (k as f64 * spacing - e_lo);
                widen(&mut strips[k - 1], s);
                widen(&mut strips[k], s);
            }
        }
        (sa, ta) = (sb, tb);
    }
    // A polygon with area crosses every open strip below its width, so no strip is
    // empty; checked anyway because the core must not emit nonsense on rounding.
    if strips
        .iter()
        .any(|e| e[0].is_nan() || e[1].is_nan() || e[0] > e[1])
    {
        return None;
    }

    // Start at band 1's end with the larger x; on a tie, the larger y. Along band 1,
    // x grows with s iff cos α > 0 (and y iff sin α > 0).
    let first_towards_minus_s = if cos.abs() >= START_TIE_COS {
        cos > 0.0
    } else {
        sin > 0.0
    };
    Some(Frame {
        u,
        n,
        t0: t_min,
        spacing,
        first_towards_minus_s,
    })
}

/// Walks the bands in flight order over the strip extents, calling
/// `band(i, s_start, s_end)` for each, and returns (Σ band lengths, Σ arc lengths).
///
/// Band 1's start and the last band's end take their own strip's value; at each
/// turn both bands end on a common perpendicular at the outer value of the two
/// (min of the s_min on the −s side, max of the s_max on the +s side).
pub(crate) fn walk(
    frame: &Frame,
    strips: &[[f64; 2]],
    mut band: impl FnMut(usize, f64, f64),
) -> (f64, f64) {
    let nb = strips.len();
    let mut towards_minus = frame.first_towards_minus_s;
    let mut s_start = match strips.first() {
        Some(e) if towards_minus => e[1],
        Some(e) => e[0],
        None => return (0.0, 0.0),
    };
    let mut total = 0.0;
    for i in 0..nb {
        let own = strips[i];
        let s_end = match strips.get(i + 1) {
            Some(next) if towards_minus => own[0].min(next[0]),
            Some(next) => own[1].max(next[1]),
            None if towards_minus => own[0],
            None => own[1],
        };
        total += (s_end - s_start).abs();
        band(i, s_start, s_end);
        s_start = s_end;
        towards_minus = !towards_minus;
    }
    let arcs = (nb - 1) as f64 * (PI * frame.spacing / 2.0);
    (total, arcs)
}

/// Widens a strip's [s_min, s_max] to include `s`.
#[inline]
fn widen(strip: &mut [f64; 2], s: f64) {
    strip[0] = strip[0].min(s);
    strip[1] = strip[1].max(s);
}

/// u(α) = (cos α, sin α) and n(α) = (−sin α, cos α) for α in degrees.
pub(crate) fn axes(alpha_deg: f64) -> ([f64; 2], [f64; 2]) {
    let (sin, cos) = alpha_deg.to_radians().sin_cos();
    ([cos, sin], [-sin, cos])
}

/// Segments for an arc of `length` sampled at most `max_step` apart.
fn arc_segments(length: f64, max_step: f64) -> usize {
    if max_step.is_nan() || max_step <= 0.0 || max_step.is_infinite() {
        return MIN_ARC_SEGMENTS;
    }
    // `as` saturates on huge or NaN values; the clamp keeps the count sane.
    ((length / max_step).ceil() as usize).clamp(MIN_ARC_SEGMENTS, MAX_ARC_SEGMENTS)
}

pub(crate) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
