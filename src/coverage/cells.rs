//! Bands over an area with holes and no-fly zones, grouped into cells.
//!
//! The region to cover is the area minus its wide holes and the no-fly zones grown by
//! their margins. For one angle, each strip of width D gets the pieces of the strip's
//! projection onto the band direction (the paper's bv-line extent, per connected
//! part): a band reaches as far as anything of its strip is left to cover, over a
//! hole if need be (holes may be overflown). Band lines never run through the cut
//! (what the UAV may not enter: the zones' blocked columns); where the centre line
//! is cut, the rest of the piece goes to lines nearer the strip's edges when it is
//! long enough to be worth a band. Consecutive strips' pieces that overlap one to
//! one form a cell (the boustrophedon decomposition: a cell ends where the number of
//! pieces changes); a cell is flown as a zigzag of its pieces, joined by turns from
//! one end to the next.
//!
//! A hole that holds no disc of diameter D (its inward offset by D/2 is empty) is
//! narrower than a band: bands fly over it instead of being split into slivers.

use geo::{Area, BooleanOps, Buffer, LineString, MultiPolygon, Polygon};

/// A ring as a `geo` polygon without holes.
pub fn geo_polygon(ring: &[[f64; 2]]) -> Polygon {
    Polygon::new(
        LineString::from(ring.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
        vec![],
    )
}

/// What bands cover and what they may not cross, in the map frame.
#[derive(Debug, Clone)]
pub struct Region {
    /// Rings of the region to cover (even-odd): area − wide holes − grown zones.
    cover: Vec<Vec<[f64; 2]>>,
    /// Rings (even-odd) of what no band line runs through.
    cut: Vec<Vec<[f64; 2]>>,
    /// Distance (m) band ends keep from the cut along the band.
    inset: f64,
    /// Holes narrower than a band, flown over.
    pub overflown_holes: usize,
    /// Area of the region to cover (m²).
    pub area_m2: f64,
}

/// Rings of a multipolygon, exterior and interiors, without closing duplicates.
pub fn rings_of(m: &MultiPolygon) -> Vec<Vec<[f64; 2]>> {
    let ring = |l: &geo::LineString| {
        let mut r: Vec<[f64; 2]> = l.0.iter().map(|c| [c.x, c.y]).collect();
        if r.len() > 1 && r.first() == r.last() {
            r.pop();
        }
        r
    };
    m.0.iter()
        .flat_map(|p| std::iter::once(ring(p.exterior())).chain(p.interiors().iter().map(ring)))
        .collect()
}

impl Region {
    /// The region of `outer` minus `holes` wider than `d` and minus `zones` (rings of
    /// the zones grown by their margins); band lines never cross `cut` (even-odd
    /// rings) and their ends keep `inset` metres from it.
    pub fn new(
        outer: &[[f64; 2]],
        holes: &[&[[f64; 2]]],
        zones: &[Vec<[f64; 2]>],
        cut: Vec<Vec<[f64; 2]>>,
        inset: f64,
        d: f64,
    ) -> Self {
        let mut out: Vec<Polygon> = zones.iter().map(|z| geo_polygon(z)).collect();
        let mut overflown = 0;
        for h in holes {
            let p = geo_polygon(h);
            if p.buffer(-d / 2.0).unsigned_area() > 0.0 {
                out.push(p);
            } else {
                overflown += 1;
            }
        }
        let outer = MultiPolygon::new(vec![geo_polygon(outer)]);
        let cover = if out.is_empty() {
            outer
        } else {
            outer.difference(&geo::unary_union(&out))
        };
        Self {
            area_m2: cover.unsigned_area(),
            cover: rings_of(&cover),
            cut,
            inset: inset.max(0.0),
            overflown_holes: overflown,
        }
    }
}

/// One straight band piece in the map frame, flown from `a` to `b` or back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// The strip's index (from the tangent line of smallest offset).
    pub strip: usize,
    /// End of smaller offset along the band direction.
    pub a: [f64; 2],
    /// End of larger offset.
    pub b: [f64; 2],
}

/// A cell: pieces of consecutive strips, one per strip.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// In strip order.
    pub pieces: Vec<Piece>,
}

impl Cell {
    /// The band ends in flight order for one of the four ways to fly the cell:
    /// strips backwards or not, first piece entered at its `b` end or its `a` end.
    pub fn flown(&self, backwards: bool, from_b: bool) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(2 * self.pieces.len());
        let n = self.pieces.len();
        for k in 0..n {
            let p = self.pieces[if backwards { n - 1 - k } else { k }];
            if (k % 2 == 0) == from_b {
                out.extend([p.b, p.a]);
            } else {
                out.extend([p.a, p.b]);
            }
        }
        out
    }
}

/// Rotate `p` by −α (band direction onto x).
fn to_band([c, s]: [f64; 2], p: [f64; 2]) -> [f64; 2] {
    [p[0] * c + p[1] * s, -p[0] * s + p[1] * c]
}

/// Rotate back.
fn from_band([c, s]: [f64; 2], q: [f64; 2]) -> [f64; 2] {
    [q[0] * c - q[1] * s, q[0] * s + q[1] * c]
}

/// Intervals of x where the horizontal line at `y` lies inside `rings` (even-odd).
fn cross_section(rings: &[Vec<[f64; 2]>], y: f64) -> Vec<(f64, f64)> {
    let mut xs = Vec::new();
    for r in rings {
        let n = r.len();
        for k in 0..n {
            let (a, b) = (r[k], r[(k + 1) % n]);
            if (a[1] > y) != (b[1] > y) {
                xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.chunks_exact(2).map(|c| (c[0], c[1])).collect()
}

/// Sorted, overlapping intervals merged.
fn merge(mut v: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(v.len());
    for (a, b) in v {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// `v` minus the intervals `cut` (both sorted and disjoint).
fn subtract(v: &[(f64, f64)], cut: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for &(mut a, b) in v {
        for &(c0, c1) in cut {
            if c1 <= a || c0 >= b {
                continue;
            }
            if c0 > a {
                out.push((a, c0));
            }
            a = a.max(c1);
        }
        if b > a {
            out.push((a, b));
        }
    }
    out
}

/// The cells of `region` for bands at `alpha_deg` spaced `d` apart.
pub fn cells(region: &Region, alpha_deg: f64, d: f64) -> Vec<Cell> {
    let (s, c) = alpha_deg.to_radians().sin_cos();
    let rot = [c, s];
    let cover: Vec<Vec<[f64; 2]>> = region
        .cover
        .iter()
        .map(|r| r.iter().map(|&p| to_band(rot, p)).collect())
        .collect();
    let cut: Vec<Vec<[f64; 2]>> = region
        .cut
        .iter()
        .map(|r| r.iter().map(|&p| to_band(rot, p)).collect())
        .collect();
    let ys = cover.iter().flatten().map(|p| p[1]);
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
        (lo.min(y), hi.max(y))
    });
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) || d.is_nan() || d <= 0.0 {
        return Vec::new();
    }
    let strips = (((y1 - y0) / d) * (1.0 - 1e-9)).ceil().max(1.0) as usize;
    // Each edge's projection, clipped to the strips it spans.
    let mut spans: Vec<Vec<(f64, f64)>> = vec![Vec::new(); strips];
    for r in &cover {
        let n = r.len();
        for k in 0..n {
            let (a, b) = (r[k], r[(k + 1) % n]);
            let (lo, hi) = (a[1].min(b[1]), a[1].max(b[1]));
            let first = (((lo - y0) / d).floor().max(0.0) as usize).min(strips - 1);
            let last = (((hi - y0) / d).floor().max(0.0) as usize).min(strips - 1);
            for (i, span) in spans.iter_mut().enumerate().take(last + 1).skip(first) {
                let (sl, sh) = (y0 + i as f64 * d, y0 + (i + 1) as f64 * d);
                let x_at = |y: f64| {
                    if (b[1] - a[1]).abs() < 1e-300 {
                        a[0]
                    } else {
                        a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
                    }
                };
                let (ya, yb) = (lo.max(sl), hi.min(sh));
                if yb < ya {
                    continue;
                }
                let (xa, xb) = if (b[1] - a[1]).abs() < 1e-300 {
                    (a[0], b[0])
                } else {
                    (x_at(ya), x_at(yb))
                };
                span.push((xa.min(xb), xa.max(xb)));
            }
        }
    }
    let mut strip_pieces: Vec<Vec<(f64, f64, f64)>> = Vec::with_capacity(strips);
    for (i, mut span) in spans.into_iter().enumerate() {
        let (sl, sh) = (y0 + i as f64 * d, y0 + (i + 1) as f64 * d);
        let eps = 1e-9 * d;
        span.extend(cross_section(&cover, sl + eps));
        span.extend(cross_section(&cover, sh - eps));
        strip_pieces.push(strip_lines(&merge(span), &cut, sl, d, region.inset));
    }
    group(&strip_pieces, |i, (a, b, y)| Piece {
        strip: i,
        a: from_band(rot, [a, y]),
        b: from_band(rot, [b, y]),
    })
}

/// Offsets (in D) from a strip's centre of the lines a band may take, in order.
const SHIFTS: [f64; 5] = [0.0, -0.25, 0.25, -0.4, 0.4];

/// Shortest part of a strip's extent (in D) that a line off the strip's centre is
/// flown for: shorter rests (beside a zone's oblique edge) are left to the caps of
/// the bands' footprints rather than split into slivers and cells of their own.
const MIN_SHIFTED: f64 = 0.25;

/// The pieces (x from, x to, line y) of one strip starting at `sl`, whose extent is
/// `extent` (sorted, disjoint): the centre line's parts clear of `cut` (band frame),
/// then lines nearer the edges for rests of at least [`MIN_SHIFTED`]·D.
fn strip_lines(
    extent: &[(f64, f64)],
    cut: &[Vec<[f64; 2]>],
    sl: f64,
    d: f64,
    inset: f64,
) -> Vec<(f64, f64, f64)> {
    let blocked = |y: f64| {
        let c: Vec<(f64, f64)> = cross_section(cut, y)
            .into_iter()
            .map(|(a, b)| (a - inset, b + inset))
            .collect();
        merge(c)
    };
    let mut left = extent.to_vec();
    let mut pieces = Vec::new();
    for (k, shift) in SHIFTS.into_iter().enumerate() {
        let y = sl + d / 2.0 + shift * d;
        let min = if k == 0 { 1e-6 * d } else { MIN_SHIFTED * d };
        left.retain(|p| p.1 - p.0 >= min);
        if left.is_empty() {
            break;
        }
        let free = subtract(&left, &blocked(y));
        left = subtract(&left, &free);
        pieces.extend(
            free.into_iter()
                .filter(|p| p.1 - p.0 >= min)
                .map(|(a, b)| (a, b, y)),
        );
    }
    pieces.sort_by(|p, q| p.0.total_cmp(&q.0));
    pieces
}

/// Boustrophedon grouping: a piece joins the open cell of the previous strip when
/// they overlap each other and nothing else.
fn group(
    strips: &[Vec<(f64, f64, f64)>],
    piece: impl Fn(usize, (f64, f64, f64)) -> Piece,
) -> Vec<Cell> {
    let overlaps = |p: (f64, f64, f64), q: (f64, f64, f64)| p.0 < q.1 && q.0 < p.1;
    let mut done: Vec<Cell> = Vec::new();
    let mut open: Vec<(usize, (f64, f64, f64))> = Vec::new(); // (cell index, last interval)
    for (i, pieces) in strips.iter().enumerate() {
        let mut next = Vec::with_capacity(pieces.len());
        for &p in pieces {
            let above: Vec<usize> = (0..open.len())
                .filter(|&k| overlaps(open[k].1, p))
                .collect();
            let joined = match above[..] {
                [k] => {
                    let q = open[k].1;
                    let single = pieces.iter().filter(|&&o| overlaps(q, o)).count() == 1;
                    single.then_some(open[k].0)
                }
                _ => None,
            };
            let cell = match joined {
                Some(c) => {
                    done[c].pieces.push(piece(i, p));
                    c
                }
                None => {
                    done.push(Cell {
                        pieces: vec![piece(i, p)],
                    });
                    done.len() - 1
                }
            };
            next.push((cell, p));
        }
        open = next;
    }
    done
}

/// Length of a polyline through `points`.
pub fn length(points: &[[f64; 2]]) -> f64 {
    crate::geometry::length2(points)
}

/// A cell's index and its band ends in flight order.
pub type Flown = (usize, Vec<[f64; 2]>);

/// The cells in a visiting order, each with its way of flying ([`Cell::flown`]),
/// greedily: from `start` (or the first cell's first end), the cell whose entry
/// is nearest by `dist` next; `dist` is `None` where no connection exists, and
/// those cells are left out (returned separately).
pub fn order(
    cells: &[Cell],
    start: Option<[f64; 2]>,
    mut dist: impl FnMut([f64; 2], [f64; 2]) -> Option<f64>,
) -> (Vec<Flown>, Vec<usize>) {
    let mut left: Vec<usize> = (0..cells.len()).collect();
    let mut out: Vec<Flown> = Vec::new();
    let mut at = start;
    let mut unreachable = Vec::new();
    while !left.is_empty() {
        let mut best: Option<(f64, usize, Vec<[f64; 2]>)> = None;
        for (slot, &c) in left.iter().enumerate() {
            for (backwards, from_b) in [(false, false), (false, true), (true, false), (true, true)]
            {
                let line = cells[c].flown(backwards, from_b);
                let cost = match at {
                    None => Some(length(&line)),
                    Some(p) => dist(p, line[0]),
                };
                if let Some(cost) = cost {
                    if best.as_ref().is_none_or(|b| cost < b.0) {
                        best = Some((cost, slot, line));
                    }
                }
            }
        }
        let Some((_, slot, line)) = best else {
            unreachable.append(&mut left);
            break;
        };
        let c = left.remove(slot);
        at = line.last().copied();
        out.push((c, line));
    }
    (out, unreachable)
}

/// The mission's length for the angle search: the cells' bands and turns plus
/// straight connections between them in the greedy order (and from and back to
/// `home` when given). Infinite when there is nothing to fly.
pub fn mission_estimate(region: &Region, alpha_deg: f64, d: f64, home: Option<[f64; 2]>) -> f64 {
    let cells = cells(region, alpha_deg, d);
    if cells.is_empty() {
        return f64::INFINITY;
    }
    let (ordered, _) = order(&cells, home, |a, b| Some(crate::geometry::dist2(a, b)));
    let mut total = 0.0;
    let mut at = home;
    for (_, line) in &ordered {
        if let Some(p) = at {
            total += crate::geometry::dist2(p, line[0]);
        }
        total += length(line);
        at = line.last().copied();
    }
    if let (Some(h), Some(p)) = (home, at) {
        total += crate::geometry::dist2(p, h);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Vec<[f64; 2]> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    #[test]
    fn a_square_without_holes_is_one_cell_of_full_width_bands() {
        let r = Region::new(&square(0.0, 0.0, 100.0), &[], &[], vec![], 0.0, 20.0);
        let c = cells(&r, 0.0, 20.0);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].pieces.len(), 5);
        for (i, p) in c[0].pieces.iter().enumerate() {
            assert!((p.a[1] - (10.0 + 20.0 * i as f64)).abs() < 1e-9, "{p:?}");
            assert!((p.b[0] - p.a[0] - 100.0).abs() < 1e-9, "{p:?}");
        }
    }

    #[test]
    fn a_wide_hole_in_the_middle_splits_the_bands_into_four_cells() {
        let hole = square(30.0, 30.0, 40.0);
        let r = Region::new(&square(0.0, 0.0, 100.0), &[&hole], &[], vec![], 0.0, 20.0);
        assert_eq!(r.overflown_holes, 0);
        assert!((r.area_m2 - (10_000.0 - 1600.0)).abs() < 1e-6);
        let c = cells(&r, 0.0, 20.0);
        // Strips 1 and 3 hold the hole's lower and upper quarters: the rest of their
        // strips needs their whole bands, which fly over the hole. Strip 2 lies in
        // the hole from 30 to 70 and is cut in two there.
        let shape: Vec<usize> = c.iter().map(|c| c.pieces.len()).collect();
        assert_eq!(shape, [2, 1, 1, 2], "{c:?}");
        for cell in &c {
            for p in &cell.pieces {
                let (x0, x1) = (p.a[0].min(p.b[0]), p.a[0].max(p.b[0]));
                let want = match (p.strip, x0 < 50.0) {
                    (2, true) => (0.0, 30.0),
                    (2, false) => (70.0, 100.0),
                    _ => (0.0, 100.0),
                };
                assert!(
                    (x0 - want.0).abs() < 1e-9 && (x1 - want.1).abs() < 1e-9,
                    "{p:?}"
                );
            }
        }
        let (ordered, unreachable) = order(&c, None, |a, b| Some(crate::geometry::dist2(a, b)));
        assert_eq!(ordered.len(), 4);
        assert!(unreachable.is_empty());
    }

    #[test]
    fn band_lines_stop_short_of_the_cut_and_rests_go_to_shifted_lines() {
        // A cut across the right half of strip 0's centre line (x 61..63, y 9..11) and one
        // over the upper half of strip 1 (y 30..40) from x = 20 on.
        let cut = vec![
            vec![[61.0, 9.0], [63.0, 9.0], [63.0, 11.0], [61.0, 11.0]],
            vec![[20.0, 30.0], [100.0, 30.0], [100.0, 40.0], [20.0, 40.0]],
        ];
        let r = Region::new(
            &[[0.0, 0.0], [100.0, 0.0], [100.0, 40.0], [0.0, 40.0]],
            &[],
            &[],
            cut,
            0.5,
            20.0,
        );
        let c = cells(&r, 0.0, 20.0);
        let mut pieces: Vec<Piece> = c.iter().flat_map(|c| c.pieces.clone()).collect();
        pieces.sort_by(|p, q| (p.strip, p.a[0]).partial_cmp(&(q.strip, q.a[0])).unwrap());
        let got: Vec<(usize, f64, f64, f64)> = pieces
            .iter()
            .map(|p| (p.strip, p.a[0], p.b[0], p.a[1]))
            .collect();
        // Strip 0: the centre line to 60.5 and from 63.5, nothing shifted (the rest
        // is 3 m, under D/4). Strip 1: its centre line (y 30) is cut from 19.5; the
        // line D/4 lower takes the rest, 80.5 m.
        let want = [
            (0, 0.0, 60.5, 10.0),
            (0, 63.5, 100.0, 10.0),
            (1, 0.0, 19.5, 30.0),
            (1, 19.5, 100.0, 25.0),
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!(
                g.0 == w.0
                    && (g.1 - w.1).abs() < 1e-9
                    && (g.2 - w.2).abs() < 1e-9
                    && (g.3 - w.3).abs() < 1e-9,
                "{got:?}"
            );
        }
    }

    #[test]
    fn a_hole_narrower_than_a_band_is_flown_over() {
        let hole = square(45.0, 45.0, 10.0);
        let r = Region::new(&square(0.0, 0.0, 100.0), &[&hole], &[], vec![], 0.0, 20.0);
        assert_eq!(r.overflown_holes, 1);
        assert_eq!(cells(&r, 0.0, 20.0).len(), 1);
    }
}
