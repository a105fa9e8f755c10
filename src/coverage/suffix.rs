//! The footprints of a held path's suffixes, so that a replan, whose path is a new
//! head followed by a suffix of the old path, measures only its head again.

use super::footprint::{footprint_coverage, proper_area, segments, sweep, y_range, PathRows, Rows};
use super::zigzag::open_ring;
use crate::control::{Cancelled, Control};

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

    /// Memory held, in units of 16 bytes (for memory accounting).
    pub fn vertices(&self) -> usize {
        let bytes = std::mem::size_of::<Span>() * self.spans.len()
            + std::mem::size_of::<usize>() * self.offsets.len()
            + 16 * self.area.as_ref().map_or(0, |a| a.ring.len());
        bytes.div_ceil(16)
    }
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
