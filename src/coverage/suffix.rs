//! The footprints of a held path's suffixes, so that a replan, whose path is a new
//! head followed by a suffix of the old path, measures only its head again.

use super::footprint::{footprint_coverage, proper_area, segments, sweep, y_range, PathRows, Rows};
use super::zigzag::open_ring;
use crate::control::{Cancelled, Control, Stage};

/// One chunk's merged intervals on one row.
#[derive(Debug, Clone, Copy)]
struct Span {
    lo: f64,
    hi: f64,
    chunk: u32,
}

/// The held area: its ring, its size (m²), and the rows every footprint of it is
/// measured on.
#[derive(Debug, Clone)]
struct HeldArea {
    ring: Vec<[f64; 2]>,
    area: f64,
    rows: Rows,
    range: std::ops::Range<usize>,
}

/// For each row of the area, the intervals photographed by each
/// [`SuffixFootprints::CHUNK`] points of a path, tagged with their chunk: the
/// footprint of the suffix from chunk j on is the union of the spans tagged j or
/// later. Linear in the path: a chunk adds about one span per row it covers.
#[derive(Debug, Clone, Default)]
pub struct SuffixFootprints {
    half_width_m: f64,
    /// `None` when the area is degenerate.
    area: Option<HeldArea>,
    /// Points of the path.
    len: usize,
    /// Chunks of the path.
    chunks: usize,
    /// Spans of row `range.start + i` are `spans[offsets[i]..offsets[i + 1]]`.
    offsets: Vec<usize>,
    spans: Vec<Span>,
}

impl SuffixFootprints {
    /// Points between the starts of two suffixes.
    pub const CHUNK: usize = 128;

    /// The suffix footprints of `path_xy` over `polygon` for a camera half width;
    /// polls `control` on every row of every chunk.
    pub fn new(
        polygon: &[[f64; 2]],
        path_xy: &[[f64; 2]],
        half_width_m: f64,
        control: &Control,
    ) -> Result<Self, Cancelled> {
        let len = path_xy.len();
        let ring = open_ring(polygon);
        let mut me = Self {
            half_width_m,
            len,
            ..Self::default()
        };
        let Some(area) = proper_area(ring) else {
            return Ok(me);
        };
        let (p_lo, p_hi) = y_range(ring);
        let rows = Rows::new(p_lo, p_hi, half_width_m, p_lo, p_hi);
        let range = rows.range(p_lo, p_hi);
        if half_width_m > 0.0 && half_width_m.is_finite() {
            me.chunks = len.div_ceil(Self::CHUNK);
            let mut tagged: Vec<(usize, Span)> = Vec::new();
            let mut spans = Vec::new();
            for j in 0..me.chunks {
                control.report(Stage::Hold, j as f64 / me.chunks as f64);
                // Each chunk takes the next one's first point, so no step is left out.
                let chunk = &path_xy[j * Self::CHUNK..((j + 1) * Self::CHUNK + 1).min(len)];
                let mut path = PathRows::new(segments(chunk, half_width_m), half_width_m);
                let Some((f_lo, f_hi)) = path.y_range() else {
                    continue;
                };
                for i in rows.range(f_lo.max(p_lo), f_hi.min(p_hi)) {
                    control.checkpoint()?;
                    spans.clear();
                    path.push_intervals(rows.y(i), &mut spans);
                    super::footprint::merge(&mut spans);
                    tagged.extend(spans.iter().map(|s| {
                        let span = Span {
                            lo: s[0],
                            hi: s[1],
                            chunk: j as u32,
                        };
                        (i, span)
                    }));
                }
            }
            (me.offsets, me.spans) = by_row(tagged, range.clone());
        }
        control.report(Stage::Hold, 1.0);
        me.area = Some(HeldArea {
            ring: ring.to_vec(),
            area,
            rows,
            range,
        });
        Ok(me)
    }

    /// Area and covered fraction of the held polygon (as [`footprint_coverage`]) for
    /// a path whose last `shared` points are the last `shared` points of the held
    /// path; polls `control` on every row.
    pub fn coverage(
        &self,
        path_xy: &[[f64; 2]],
        shared: usize,
        control: &Control,
    ) -> Result<(f64, f64), Cancelled> {
        let Some(held) = &self.area else {
            return Ok((0.0, 0.0));
        };
        if !(self.half_width_m > 0.0 && self.half_width_m.is_finite()) {
            return Ok((held.area, 0.0));
        }
        let shared = shared.min(path_xy.len()).min(self.len);
        // The first suffix start inside the shared tail; the head runs up to it.
        let tail = self.len - shared;
        let j = tail.div_ceil(Self::CHUNK);
        if j >= self.chunks {
            return footprint_coverage(&held.ring, path_xy, self.half_width_m, control);
        }
        let head_end = path_xy.len() - shared + (j * Self::CHUNK - tail);
        let r = self.half_width_m;
        let mut head = PathRows::new(segments(&path_xy[..=head_end], r), r);
        let start = held.range.start;
        let fraction = sweep(
            &held.ring,
            held.rows,
            held.range.clone(),
            control,
            |i, y, out| {
                head.push_intervals(y, out);
                let k = i - start;
                out.extend(
                    self.spans[self.offsets[k]..self.offsets[k + 1]]
                        .iter()
                        .filter(|s| s.chunk as usize >= j)
                        .map(|s| [s.lo, s.hi]),
                );
            },
        )?;
        Ok((held.area, fraction))
    }

    /// What [`new`](Self::new) would hold for these arguments, in the units of
    /// [`vertices`](Self::vertices), from the path alone (linear, nothing built).
    ///
    /// A run of a chunk whose y goes one way photographs one interval per row (the
    /// discs along a connected curve that crosses the row's band once cut the row in
    /// overlapping intervals); see [`bound`] for the turns.
    pub fn estimate(polygon: &[[f64; 2]], path_xy: &[[f64; 2]], half_width_m: f64) -> usize {
        let ring = open_ring(polygon);
        if proper_area(ring).is_none() {
            return 0;
        }
        if !(half_width_m > 0.0 && half_width_m.is_finite()) {
            return ring.len();
        }
        let (p_lo, p_hi) = y_range(ring);
        let rows = Rows::new(p_lo, p_hi, half_width_m, p_lo, p_hi);
        let area_rows = rows.range(p_lo, p_hi).len();
        let mut spans = 0;
        for chunk in path_xy.chunks(Self::CHUNK) {
            let ys = || chunk.iter().map(|q| q[1]).filter(|y| y.is_finite());
            let (lo, hi) = ys().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                (a.min(y), b.max(y))
            });
            if lo > hi {
                continue;
            }
            let covered = rows
                .range((lo - half_width_m).max(p_lo), (hi + half_width_m).min(p_hi))
                .len();
            spans += bound(ys(), covered, half_width_m, rows.height());
        }
        let bytes = std::mem::size_of::<Span>() * spans
            + std::mem::size_of::<usize>() * (area_rows + 1)
            + 16 * ring.len();
        bytes.div_ceil(16)
    }

    /// Memory held, in units of 16 bytes (for memory accounting).
    pub fn vertices(&self) -> usize {
        let bytes = std::mem::size_of::<Span>() * self.spans.len()
            + std::mem::size_of::<usize>() * self.offsets.len()
            + 16 * self.area.as_ref().map_or(0, |a| a.ring.len());
        bytes.div_ceil(16)
    }
}

/// Rows times runs of `ys` that go one way, as a bound on a chunk's spans: a turn
/// back by more than `tolerance` starts a run, one by less adds its own rows (a
/// wiggle of δ can split only the rows within δ of where it turned, `row` high).
fn bound(ys: impl Iterator<Item = f64>, rows: usize, tolerance: f64, row: f64) -> usize {
    let (mut runs, mut extra, mut dir) = (1, 0, 0.0_f64);
    let (mut extreme, mut back) = (f64::NAN, 0.0_f64);
    for y in ys {
        if extreme.is_nan() {
            extreme = y;
            continue;
        }
        let step = y - extreme;
        if dir == 0.0 {
            if step.abs() > tolerance {
                (dir, extreme) = (step.signum(), y);
            }
        } else if step * dir >= 0.0 {
            if back > 0.0 {
                extra += (back / row).ceil() as usize + 2;
            }
            (extreme, back) = (y, 0.0);
        } else if -step * dir > tolerance {
            (runs, dir, extreme, back) = (runs + 1, -dir, y, 0.0);
        } else {
            back = back.max(-step * dir);
        }
    }
    if back > 0.0 {
        extra += (back / row).ceil() as usize + 2;
    }
    rows * runs + extra
}

/// The spans grouped by row (a counting sort): offsets for each row of `range`.
fn by_row(tagged: Vec<(usize, Span)>, range: std::ops::Range<usize>) -> (Vec<usize>, Vec<Span>) {
    let mut offsets = vec![0usize; range.len() + 1];
    for (i, _) in &tagged {
        offsets[i - range.start + 1] += 1;
    }
    for k in 1..offsets.len() {
        offsets[k] += offsets[k - 1];
    }
    let mut fill = offsets.clone();
    let mut spans = vec![
        Span {
            lo: 0.0,
            hi: 0.0,
            chunk: 0
        };
        tagged.len()
    ];
    for (i, s) in tagged {
        let k = i - range.start;
        spans[fill[k]] = s;
        fill[k] += 1;
    }
    (offsets, spans)
}
