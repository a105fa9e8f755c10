//! The Fast Marching Method: first-order upwind eikonal solver on a 2D or 3D grid.
//!
//! Solves |∇T|·F = 1 with 4-neighbour (2D) or 6-neighbour (3D) upwind differences
//! (Sethian 1996), accepting cells in increasing time from a heap, O(N log N).
//! Second-order differences are the default: first order, even started from an
//! exact ball around a point source, misses DESIGN §1.4's accuracy bounds (9.2 %
//! max / 3.7 % mean in 3D against 6.9 % / 2.2 %); the tests record both.

use super::heap::TrialHeap;
use super::Shape;
use crate::control::Cancelled;

/// A cell where the front starts, at a given time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Source {
    /// Linear index of the cell (see [`Shape::index`]).
    pub index: usize,
    /// Arrival time at that cell (metres / speed, like every time here).
    pub time: f64,
}

/// One eikonal problem: grid, cell size, speeds and sources.
#[derive(Debug, Clone, Copy)]
pub struct Problem<'a> {
    /// Cell counts.
    pub shape: Shape,
    /// Cell edge length in metres.
    pub h: f64,
    /// Speed per cell, indexed like [`Shape::index`]. Zero, negative, non-finite or
    /// missing (slice shorter than the grid) means blocked.
    pub speed: &'a [f64],
    /// Where the front starts. Sources outside the grid, on blocked cells or with a
    /// non-finite time are ignored; a cell given twice keeps the smaller time.
    pub sources: &'a [Source],
}

/// An eikonal solver strategy. Callers go through [`arrival_times`] and friends, so
/// an implementation may change its heap, storage precision or band restriction
/// without touching them.
pub trait EikonalSolver {
    /// Arrival times of `problem`, INFINITY where unreached or blocked.
    ///
    /// With `stop = Some(c)` the solve ends as soon as cell `c` is accepted. Cells
    /// accepted by then hold their final times; cells are accepted in increasing
    /// time, so these are the cells whose final time is below `times[c]` (exactly so
    /// in first order; second order can, rarely, lower a cell below the front). The
    /// rest hold a tentative time, an upper bound on the final one, or INFINITY. A
    /// `stop` cell that is never accepted (outside, blocked, unreachable) gives the
    /// full solve.
    ///
    /// `cancel` is polled every 65 536 accepted cells; once it returns true the
    /// solve ends with `Err(Cancelled)`.
    fn solve(
        &mut self,
        problem: &Problem<'_>,
        stop: Option<usize>,
        cancel: &dyn Fn() -> bool,
    ) -> Result<Vec<f64>, Cancelled>;
}

/// How often (in accepted cells, a power of two) the cancel hook is polled.
const CANCEL_EVERY: usize = 1 << 16;

/// The classic Fast Marching Method with an indexed 4-ary heap of trial cells.
///
/// The grid is padded, so the upwind reads need no bounds tests; each cell's heap
/// slot doubles as its state; a neighbour never queued takes the one-axis update
/// without reading its other axes (its other neighbours are all still open).
/// Where the time goes: the heap's sift-down (about a third of a solve: a chain of
/// loads and compares from each level to the next) and branch mispredictions in the
/// updates (whether a neighbour is open, which side is upwind, how many axes the
/// quadratic takes), not memory: a grid that fits in L2 is no faster per cell.
/// Its speed against scikit-fmm is measured by `benches/skfmm_compare.py` (README,
/// "Performance"); the variants timed against it and not kept are in
/// docs/DECISIONS.md, "FMM speed".
///
/// Keeps its scratch buffers between solves, so reuse one instance for repeated
/// solves on similar grids.
#[derive(Debug, Default)]
pub struct FastMarching {
    order: Order,
    heap: TrialHeap,
    /// Time to cross each cell, h / F: computed in one vectorisable pass because the
    /// division in the update sat on the critical path (each cell is updated ~3 times).
    cross: Vec<f64>,
}

/// Order of the upwind finite differences.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Order {
    /// First-order upwind, the plain 4/6-neighbour scheme: robust, but from a point
    /// source it overestimates diagonals by up to ~5 % (2D) / ~9 % (3D) at 10 cells.
    First,
    /// Second-order upwind where two accepted upwind cells exist, first order
    /// elsewhere (next to sources, walls and grid edges).
    #[default]
    Second,
}

impl FastMarching {
    /// A solver of the default order ([`Order::Second`]) with empty scratch buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// A solver using finite differences of the given order.
    pub fn with_order(order: Order) -> Self {
        Self {
            order,
            ..Self::default()
        }
    }
}

impl EikonalSolver for FastMarching {
    fn solve(
        &mut self,
        problem: &Problem<'_>,
        stop: Option<usize>,
        cancel: &dyn Fn() -> bool,
    ) -> Result<Vec<f64>, Cancelled> {
        let Problem {
            shape,
            h,
            speed,
            sources,
        } = *problem;
        let n = shape.len();
        // A cell size that is not a positive length makes every time meaningless:
        // report nothing reached rather than NaNs.
        // The heap stores cells as u32; a grid that large is far past any limit.
        if n == 0 || n >= u32::MAX as usize || !(h.is_finite() && h > 0.0) {
            return Ok(vec![f64::INFINITY; n]);
        }
        let pad = Padded::new(shape);
        if pad.len >= (u32::MAX - 1) as usize {
            return Ok(vec![f64::INFINITY; n]);
        }

        // Time to cross each cell, INFINITY on blocked cells and on the border.
        let cross = &mut self.cross;
        cross.clear();
        cross.resize(pad.len, f64::INFINITY);
        for k in 0..shape.nz {
            for j in 0..shape.ny {
                let o = shape.index(0, j, k);
                let p = pad.index(0, j, k);
                let row = speed.get(o.min(speed.len())..(o + shape.nx).min(speed.len()));
                for (c, &f) in cross[p..p + shape.nx].iter_mut().zip(row.unwrap_or(&[])) {
                    // A tiny speed can overflow h / f to INFINITY: blocked as well.
                    if f.is_finite() && f > 0.0 {
                        *c = h / f;
                    }
                }
            }
        }
        let heap = &mut self.heap;
        heap.reset_done(cross.iter().map(|r| r.is_finite()));
        // Accepted times; INFINITY on every cell not accepted yet, so the update reads
        // its upwind neighbours without looking at their state.
        let mut t = vec![f64::INFINITY; pad.len];

        for s in sources {
            if s.index < n && s.time.is_finite() {
                let (i, j, k) = shape.coords(s.index);
                let p = pad.index(i, j, k);
                let st = heap.status(p);
                if !st.is_done() {
                    heap.offer(s.time, p, st);
                }
            }
        }
        let stop = stop.filter(|&c| c < n).map(|c| {
            let (i, j, k) = shape.coords(c);
            pad.index(i, j, k)
        });
        let (sy, sz) = (pad.sy, pad.sz);
        match (self.order, shape.nz > 1) {
            (Order::First, false) => {
                march::<false, false>(&mut t, cross, heap, sy, sz, stop, cancel)
            }
            (Order::First, true) => march::<false, true>(&mut t, cross, heap, sy, sz, stop, cancel),
            (Order::Second, false) => {
                march::<true, false>(&mut t, cross, heap, sy, sz, stop, cancel)
            }
            (Order::Second, true) => march::<true, true>(&mut t, cross, heap, sy, sz, stop, cancel),
        }?;
        // Cells still queued after an early stop keep their tentative time.
        for (time, p) in heap.queued() {
            t[p] = time;
        }
        // Drop the border in place: each row moves down, never onto a row not yet moved.
        for k in 0..shape.nz {
            for j in 0..shape.ny {
                let p = pad.index(0, j, k);
                t.copy_within(p..p + shape.nx, shape.index(0, j, k));
            }
        }
        t.truncate(n);
        t.shrink_to_fit();
        Ok(t)
    }
}

/// The grid with one border cell on each side (and none along z in 2D), marked
/// blocked, so that every neighbour of a free cell is in range: the border replaces
/// all bounds tests. One cell is enough for second order too: a cell two steps away
/// is read only through an accepted, hence free, cell between.
#[derive(Debug, Clone, Copy)]
struct Padded {
    nx: usize,
    ny: usize,
    /// Layer offset of the first grid layer: 1 in 3D, 0 in 2D.
    z0: usize,
    sy: usize,
    sz: usize,
    len: usize,
}

impl Padded {
    fn new(shape: Shape) -> Self {
        let (nx, ny) = (shape.nx + 2, shape.ny + 2);
        let z0 = usize::from(shape.nz > 1);
        let nz = shape.nz + 2 * z0;
        Self {
            nx,
            ny,
            z0,
            sy: nx,
            sz: nx * ny,
            len: nx.saturating_mul(ny).saturating_mul(nz),
        }
    }

    /// Padded index of grid cell (i, j, k).
    #[inline]
    fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (i + 1) + self.nx * ((j + 1) + self.ny * (k + self.z0))
    }
}

/// Accept cells in increasing time until the heap empties or `stop` is accepted.
/// `t` holds accepted times (INFINITY elsewhere), `cross` h / F, on the padded grid
/// of strides `sy`, `sz` (`sz` unused in 2D).
#[inline(never)]
fn march<const SECOND: bool, const D3: bool>(
    t: &mut [f64],
    cross: &[f64],
    heap: &mut TrialHeap,
    sy: usize,
    sz: usize,
    stop: Option<usize>,
    cancel: &dyn Fn() -> bool,
) -> Result<(), Cancelled> {
    let mut accepted = 0usize;
    while let Some((tc, c)) = heap.pop_done() {
        t[c] = tc;
        accepted += 1;
        if accepted % CANCEL_EVERY == 0 && cancel() {
            return Err(Cancelled);
        }
        if Some(c) == stop {
            break;
        }
        // The next cell to accept is known now, unless one of these updates beats
        // it: fetch its neighbourhood while this one is worked on.
        if let Some(next) = heap.peek_cell() {
            let offs: &[usize] = if D3 { &[sy, sz] } else { &[sy] };
            for &o in offs {
                for q in [next.wrapping_sub(o), next + o] {
                    prefetch(t, q);
                    prefetch(cross, q);
                    prefetch(heap.slots(), q);
                }
            }
        }
        let t = &*t;
        visit::<SECOND, D3>(t, cross, heap, tc, c, c - 1, sy, sz);
        visit::<SECOND, D3>(t, cross, heap, tc, c, c + 1, sy, sz);
        visit::<SECOND, D3>(t, cross, heap, tc, c, c - sy, sy, sz);
        visit::<SECOND, D3>(t, cross, heap, tc, c, c + sy, sy, sz);
        if D3 {
            visit::<SECOND, D3>(t, cross, heap, tc, c, c - sz, sy, sz);
            visit::<SECOND, D3>(t, cross, heap, tc, c, c + sz, sy, sz);
        }
    }
    Ok(())
}

/// Hint the cache to fetch the line of `t[i]`; no effect if `i` is out of range.
#[inline(always)]
fn prefetch<T>(t: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(x) = t.get(i) {
        // SAFETY: a prefetch has no architectural effect; the address is valid.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                (x as *const T).cast(),
            )
        };
    }
}

/// Update neighbour `m` of cell `c`, just accepted at time `tc`, unless it is done
/// (accepted or blocked, border included), and queue the new time if it is lower.
///
/// A neighbour never queued before has no accepted neighbour but `c`: every cell
/// accepted earlier queued its free neighbours. Its other axes read INFINITY, so
/// its update is the one-axis one from `c`, computed here without reading them
/// (with the same arithmetic as [`update`], so the time is the same to the bit).
/// A third of all updates are of this kind.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn visit<const SECOND: bool, const D3: bool>(
    t: &[f64],
    cross: &[f64],
    heap: &mut TrialHeap,
    tc: f64,
    c: usize,
    m: usize,
    sy: usize,
    sz: usize,
) {
    let st = heap.status(m);
    if st.is_done() {
        return;
    }
    let r = cross[m];
    let cand = if st.is_absent() {
        let one_axis = tc + r;
        if SECOND {
            // The cell beyond `c`, seen from `m`: in range, as `c` is free.
            let beyond = (2 * c).wrapping_sub(m);
            debug_assert!(beyond < t.len());
            // SAFETY: as said just above.
            let tq = unsafe { *t.get_unchecked(beyond) };
            let b = weighted_axis(tc, tq);
            let none = (f64::INFINITY, 1.0);
            weighted([b, none, none], r).unwrap_or(one_axis)
        } else {
            one_axis
        }
    } else {
        update::<SECOND, D3>(t, m, sy, sz, r)
    };
    if cand < f64::INFINITY {
        heap.offer(cand, m, st);
    }
}

/// Upwind value along one axis of stride `s` at cell `m`: the smaller accepted
/// neighbour a, and the (b, c) of the weighted update (see [`update`]).
#[inline(always)]
fn axis<const SECOND: bool>(t: &[f64], m: usize, s: usize) -> (f64, (f64, f64)) {
    debug_assert!(m >= s && m + s < t.len());
    // SAFETY: `m` is a free cell, so not on the border: both neighbours are in range.
    let (lo, hi) = unsafe { (*t.get_unchecked(m - s), *t.get_unchecked(m + s)) };
    let (v, beyond) = if lo <= hi {
        (lo, m.wrapping_sub(2 * s))
    } else {
        (hi, m + 2 * s)
    };
    let mut b = (v, 1.0);
    // `beyond` is in range once `v` is finite: the cell between is accepted, so free.
    if SECOND && v < f64::INFINITY {
        debug_assert!(beyond < t.len());
        // SAFETY: as said just above.
        let tq = unsafe { *t.get_unchecked(beyond) };
        b = weighted_axis(v, tq);
    }
    (v, b)
}

/// The (b, c) of one axis in the weighted update (see [`update`]), from the upwind
/// neighbour's time `v` and the time `tq` of the cell beyond it: second order where
/// that cell is accepted and not later (tq ≤ v), first order otherwise.
#[inline(always)]
fn weighted_axis(v: f64, tq: f64) -> (f64, f64) {
    if tq <= v {
        ((4.0 * v - tq) / 3.0, 2.25)
    } else {
        (v, 1.0)
    }
}

/// The upwind quadratic update of free cell `m` from its accepted neighbours,
/// with `r = h / F` the time to cross the cell.
///
/// Per axis the smaller accepted neighbour a_d counts; axes are added in increasing
/// a_d while the solution exceeds the next a_d, solving Σ (T − a_d)² = r². With
/// `SECOND`, an axis whose next cell beyond a_d is accepted and not later (T₂ ≤ a_d)
/// uses the second-order one-sided difference (3T − 4a_d + T₂)/2h instead, i.e.
/// Σ c_d (T − b_d)² = r² with c_d = 9/4 and b_d = (4a_d − T₂)/3 (Sethian 1999,
/// as scikit-fmm's order 2); where that quadratic has no real root the first-order
/// value stands.
#[inline(always)]
fn update<const SECOND: bool, const D3: bool>(
    t: &[f64],
    m: usize,
    sy: usize,
    sz: usize,
    r: f64,
) -> f64 {
    let (ax, bx) = axis::<SECOND>(t, m, 1);
    let (ay, by) = axis::<SECOND>(t, m, sy);
    let (az, bz) = if D3 {
        axis::<SECOND>(t, m, sz)
    } else {
        (f64::INFINITY, (f64::INFINITY, 1.0))
    };
    if SECOND {
        weighted([bx, by, bz], r).unwrap_or_else(|| first_order([ax, ay, az], r))
    } else {
        first_order([ax, ay, az], r)
    }
}

/// Sort three (value, payload) pairs by value with a three-comparator network.
#[inline(always)]
fn sort3<T: Copy>(v: &mut [T; 3], key: impl Fn(&T) -> f64) {
    if key(&v[0]) > key(&v[1]) {
        v.swap(0, 1);
    }
    if key(&v[1]) > key(&v[2]) {
        v.swap(1, 2);
    }
    if key(&v[0]) > key(&v[1]) {
        v.swap(0, 1);
    }
}

/// First-order update from the per-axis upwind values `a`.
#[inline(always)]
fn first_order(mut a: [f64; 3], r: f64) -> f64 {
    sort3(&mut a, |x| *x);
    let [a0, a1, a2] = a;
    // One axis: T = a0 + r.
    let t1 = a0 + r;
    if t1 <= a1 {
        return t1;
    }
    // Two axes: (T − a0)² + (T − a1)² = r². Reaching here means a1 − a0 < r, so the
    // discriminant 2r² − (a1 − a0)² is positive.
    let d = a1 - a0;
    let t2 = 0.5 * (a0 + a1 + (2.0 * r * r - d * d).max(0.0).sqrt());
    if t2 <= a2 {
        return t2;
    }
    // Three axes: 3T² − 2ΣaT + Σa² − r² = 0, larger root.
    let s = a0 + a1 + a2;
    let q = a0 * a0 + a1 * a1 + a2 * a2;
    (s + (s * s - 3.0 * (q - r * r)).max(0.0).sqrt()) / 3.0
}

/// Update from per-axis (b_d, c_d): Σ c_d (T − b_d)² = r², adding axes in increasing
/// b_d while the solution exceeds the next one; `None` if a needed root is complex.
#[inline(always)]
fn weighted(mut b: [(f64, f64); 3], r: f64) -> Option<f64> {
    sort3(&mut b, |x| x.0);
    let (mut sa, mut sb, mut sc) = (0.0, 0.0, 0.0);
    let mut sol = f64::INFINITY;
    for (bv, cv) in b {
        if sol <= bv {
            break;
        }
        sa += cv;
        sb += cv * bv;
        sc += cv * bv * bv;
        let disc = sb * sb - sa * (sc - r * r);
        if disc < 0.0 {
            return None;
        }
        sol = (sb + disc.sqrt()) / sa;
    }
    Some(sol)
}

/// Arrival times from `sources` over `speed` on a grid of cell size `h` metres:
/// INFINITY where unreached or blocked.
///
/// See [`Problem`] for how invalid input is treated (it never panics). A cell size
/// that is not finite and positive reaches no cell.
///
/// ```
/// use fm2cover::fmm::{arrival_times, Shape, Source};
/// let shape = Shape::new(5, 1, 1);
/// let t = arrival_times(shape, 2.0, &[1.0; 5], &[Source { index: 0, time: 0.0 }]);
/// assert_eq!(t, vec![0.0, 2.0, 4.0, 6.0, 8.0]);
/// ```
pub fn arrival_times(shape: Shape, h: f64, speed: &[f64], sources: &[Source]) -> Vec<f64> {
    arrival_times_until(shape, h, speed, sources, None)
}

/// [`arrival_times`] that stops once cell `stop` is accepted.
///
/// Cells accepted before `stop` (those of smaller time) hold final times; the
/// others hold an upper bound (tentative) or INFINITY. See [`EikonalSolver::solve`].
pub fn arrival_times_until(
    shape: Shape,
    h: f64,
    speed: &[f64],
    sources: &[Source],
    stop: Option<usize>,
) -> Vec<f64> {
    let never = || false;
    match arrival_times_cancellable(shape, h, speed, sources, stop, &never) {
        Ok(t) => t,
        // `never` cannot cancel; an all-unreached answer keeps this path panic-free.
        Err(Cancelled) => vec![f64::INFINITY; shape.len()],
    }
}

/// [`arrival_times_until`] that polls `cancel` every 65 536 accepted cells and
/// returns `Err(Cancelled)` once it says so.
pub fn arrival_times_cancellable(
    shape: Shape,
    h: f64,
    speed: &[f64],
    sources: &[Source],
    stop: Option<usize>,
    cancel: &dyn Fn() -> bool,
) -> Result<Vec<f64>, Cancelled> {
    let problem = Problem {
        shape,
        h,
        speed,
        sources,
    };
    FastMarching::new().solve(&problem, stop, cancel)
}

/// Radius, in cells, of the ball around a point source whose times are set exactly.
///
/// The upwind schemes are exact for plane waves; their error comes from the front's
/// curvature, which is largest at the source. Exact times on a small ball remove
/// most of it (second order: 3D max error beyond 10 cells 5.7 % with radius 1,
/// 2.2 % with radius 2, no better with 3; measured figures in the tests below).
const POINT_SOURCE_RADIUS: f64 = 2.0;

/// Sources for a continuous point at `centre_metres` (x, y, z in metres; z ignored in
/// 2D): every cell whose centre lies within 2 cells of it, with the exact time
/// (Euclidean distance over the local speed).
///
/// Cell (i, j, k) has its centre at ((i + ½)h, (j + ½)h, (k + ½)h). The exact times
/// need straight lines to the point through free cells, so if any cell touching that
/// ball is blocked only the containing cell is returned. The local speed is the mean
/// slowness of the containing cell and the target cell, exact on uniform speed.
/// Returns no source when the point lies outside the grid or in a blocked cell, or
/// when `h` is not finite and positive.
pub fn point_source(shape: Shape, h: f64, speed: &[f64], centre_metres: [f64; 3]) -> Vec<Source> {
    if !(h.is_finite() && h > 0.0) {
        return Vec::new();
    }
    let two_d = shape.is_2d();
    let mut p = centre_metres.map(|x| x / h);
    if two_d {
        p[2] = 0.5;
    }
    let Some((ci, cj, ck)) = shape.cell_of(p) else {
        return Vec::new();
    };
    let free = |idx: usize| matches!(speed.get(idx), Some(&f) if f.is_finite() && f > 0.0);
    let c = shape.index(ci, cj, ck);
    if !free(c) {
        return Vec::new();
    }
    let slowness_c = 1.0 / speed[c];
    let dist = |i: usize, j: usize, k: usize| {
        let d = [
            i as f64 + 0.5 - p[0],
            j as f64 + 0.5 - p[1],
            k as f64 + 0.5 - p[2],
        ];
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    };
    let r = POINT_SOURCE_RADIUS;
    // Cells whose closest point is within r of p: the union of cells the ball touches.
    let range = |x: f64, n: usize| {
        let lo = (x - r - 1.0).floor().max(0.0) as usize;
        let hi = ((x + r + 1.0).ceil() as usize).min(n);
        lo..hi
    };
    let gap = |x: f64, i: usize| ((x - (i as f64 + 0.5)).abs() - 0.5).max(0.0);
    let kr = if two_d { 0..1 } else { range(p[2], shape.nz) };
    let mut ball = Vec::new();
    let mut all_free = true;
    for k in kr {
        for j in range(p[1], shape.ny) {
            for i in range(p[0], shape.nx) {
                let gz = if two_d { 0.0 } else { gap(p[2], k) };
                let g = gap(p[0], i).powi(2) + gap(p[1], j).powi(2) + gz * gz;
                if g > r * r {
                    continue;
                }
                let idx = shape.index(i, j, k);
                if !free(idx) {
                    all_free = false;
                } else if dist(i, j, k) <= r {
                    ball.push((idx, dist(i, j, k)));
                }
            }
        }
    }
    if !all_free {
        return vec![Source {
            index: c,
            time: dist(ci, cj, ck) * h * slowness_c,
        }];
    }
    ball.into_iter()
        .map(|(idx, d)| Source {
            index: idx,
            time: d * h * 0.5 * (slowness_c + 1.0 / speed[idx]),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::dist2;

    /// Centre of cell `idx` in metres.
    fn centre(shape: Shape, h: f64, idx: usize) -> [f64; 3] {
        let (i, j, k) = shape.coords(idx);
        [
            (i as f64 + 0.5) * h,
            (j as f64 + 0.5) * h,
            (k as f64 + 0.5) * h,
        ]
    }

    fn euclid(shape: Shape, a: [f64; 3], b: [f64; 3]) -> f64 {
        let dz = if shape.is_2d() { 0.0 } else { a[2] - b[2] };
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + dz * dz).sqrt()
    }

    /// Max and mean of |T − d| / d over the cells farther than `min_cells` from every
    /// point, d being the distance to the nearest point (unit speed).
    fn rel_error(
        shape: Shape,
        h: f64,
        t: &[f64],
        points: &[[f64; 3]],
        min_cells: f64,
    ) -> (f64, f64) {
        let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
        for (idx, &ti) in t.iter().enumerate() {
            let c = centre(shape, h, idx);
            let d = points
                .iter()
                .map(|&p| euclid(shape, c, p))
                .fold(f64::INFINITY, f64::min);
            if d > min_cells * h {
                let e = (ti - d).abs() / d;
                max = max.max(e);
                sum += e;
                n += 1;
            }
        }
        assert!(n > 0, "no cell beyond {min_cells} cells");
        (max, sum / n as f64)
    }

    fn solve_point(shape: Shape, h: f64, speed: &[f64], p: [f64; 3]) -> Vec<f64> {
        let src = point_source(shape, h, speed, p);
        assert!(!src.is_empty());
        arrival_times(shape, h, speed, &src)
    }

    // DESIGN §1.4 bounds (scikit-fmm order 1, beyond 10 cells): 3D max 6.9 %, mean
    // 2.2 %; 2D max 4.6 %, mean 0.7 %. Measured with the default solver (second
    // order, exact ball of radius 2 cells):
    //   61³, centred point:      max 2.23 %, mean 0.31 %
    //   61³, off-centre point:   max 3.07 %, mean 0.37 %
    //   201², centred point:     max 2.23 %, mean 0.24 %
    //   201², off-centre point:  max 2.71 %, mean 0.26 %
    #[test]
    fn one_source_3d_is_within_design_bounds() {
        let shape = Shape::new(61, 61, 61);
        let h = 10.0;
        let speed = vec![1.0; shape.len()];
        for (p, max_bound, mean_bound) in [
            ([30.5, 30.5, 30.5], 0.025, 0.004),
            ([30.2, 30.7, 30.9], 0.033, 0.0045),
        ] {
            let p = p.map(|x| x * h);
            let t = solve_point(shape, h, &speed, p);
            let (max, mean) = rel_error(shape, h, &t, &[p], 10.0);
            assert!(max <= max_bound && max <= 0.069, "3D max {max} at {p:?}");
            assert!(
                mean <= mean_bound && mean <= 0.022,
                "3D mean {mean} at {p:?}"
            );
        }
    }

    #[test]
    fn one_source_2d_is_within_design_bounds() {
        let shape = Shape::new(201, 201, 1);
        let h = 10.0;
        let speed = vec![1.0; shape.len()];
        for (p, max_bound, mean_bound) in [
            ([100.5, 100.5, 0.5], 0.025, 0.003),
            ([100.2, 100.7, 0.5], 0.03, 0.003),
        ] {
            let p = p.map(|x| x * h);
            let t = solve_point(shape, h, &speed, p);
            let (max, mean) = rel_error(shape, h, &t, &[p], 10.0);
            assert!(max <= max_bound && max <= 0.046, "2D max {max} at {p:?}");
            assert!(
                mean <= mean_bound && mean <= 0.007,
                "2D mean {mean} at {p:?}"
            );
        }
    }

    // Why second order is the default: plain first order, even from the same exact
    // ball, misses the DESIGN bounds. Measured: 61³ max 9.22 %, mean 3.74 %;
    // 201² max 5.57 %, mean 1.15 %.
    #[test]
    fn first_order_overestimates_diagonals_as_documented() {
        for (shape, p, max_expected, mean_expected) in [
            (Shape::new(61, 61, 61), [30.5, 30.5, 30.5], 0.0922, 0.0374),
            (Shape::new(201, 201, 1), [100.5, 100.5, 0.5], 0.0557, 0.0115),
        ] {
            let speed = vec![1.0; shape.len()];
            let src = point_source(shape, 1.0, &speed, p);
            let problem = Problem {
                shape,
                h: 1.0,
                speed: &speed,
                sources: &src,
            };
            let t = FastMarching::with_order(Order::First)
                .solve(&problem, None, &|| false)
                .expect("never cancelled");
            let (max, mean) = rel_error(shape, 1.0, &t, &[p], 10.0);
            assert!((max - max_expected).abs() < 1e-3, "first-order max {max}");
            assert!(
                (mean - mean_expected).abs() < 1e-3,
                "first-order mean {mean}"
            );
            // First order never undershoots the distance.
            assert!(t
                .iter()
                .enumerate()
                .all(|(i, &ti)| { ti >= euclid(shape, centre(shape, 1.0, i), p) - 1e-9 }));
        }
    }

    /// Geodesic length around the top of a wall x ∈ [x0, x0 + 1), y < y_top (cell
    /// units) from `s` (left of it) to `q` (right of it), both below y_top: straight
    /// to the corner (x0, y_top), across the wall's top, straight to `q`.
    fn around_wall(s: [f64; 2], q: [f64; 2], x0: f64, y_top: f64) -> f64 {
        dist2(s, [x0, y_top]) + 1.0 + dist2([x0 + 1.0, y_top], q)
    }

    #[test]
    fn time_behind_a_wall_is_the_detour_length_2d() {
        let shape = Shape::new(121, 121, 1);
        let (x0, y_top) = (60usize, 81usize);
        let speed: Vec<f64> = (0..shape.len())
            .map(|c| {
                let (i, j, _) = shape.coords(c);
                if i == x0 && j < y_top {
                    0.0
                } else {
                    1.0
                }
            })
            .collect();
        let s = [30.5, 60.5];
        let t = solve_point(shape, 1.0, &speed, [s[0], s[1], 0.5]);
        let mut worst = 0.0f64;
        for q in [
            [90.5, 60.5],
            [90.5, 30.5],
            [75.5, 10.5],
            [110.5, 70.5],
            [65.5, 50.5],
        ] {
            let exact = around_wall(s, q, x0 as f64, y_top as f64);
            let got = t[shape.index(q[0] as usize, q[1] as usize, 0)];
            worst = worst.max((got - exact).abs() / exact);
        }
        // Measured: worst 1.61 % over these targets (DESIGN 2D bound 4.6 %).
        assert!(
            worst <= 0.025,
            "worst relative error behind the wall {worst}"
        );
    }

    #[test]
    fn time_behind_a_wall_is_the_detour_length_3d() {
        // A slab x ∈ [20, 21), every y, z < 25: the geodesic over its top edge, seen
        // along y, is the 2D detour in x–z; y adds in quadrature (the slab unrolls).
        let shape = Shape::new(41, 41, 41);
        let speed: Vec<f64> = (0..shape.len())
            .map(|c| {
                let (i, _, k) = shape.coords(c);
                if i == 20 && k < 25 {
                    0.0
                } else {
                    1.0
                }
            })
            .collect();
        let s = [10.5, 20.5, 10.5];
        let t = solve_point(shape, 1.0, &speed, s);
        let mut worst = 0.0f64;
        for q in [[30.5, 20.5, 10.5], [30.5, 30.5, 5.5], [35.5, 8.5, 20.5]] {
            let xz = around_wall([s[0], s[2]], [q[0], q[2]], 20.0, 25.0);
            let exact = (xz * xz + (q[1] - s[1]).powi(2)).sqrt();
            let got = t[shape.index(q[0] as usize, q[1] as usize, q[2] as usize)];
            worst = worst.max((got - exact).abs() / exact);
        }
        // Measured: worst 3.16 % over these targets (DESIGN 3D bound 6.9 %).
        assert!(
            worst <= 0.04,
            "worst relative error behind the wall {worst}"
        );
    }

    #[test]
    fn blocked_cells_and_enclosed_cells_stay_unreached() {
        // A closed cubic shell of blocked cells (Chebyshev radius 3 around (14,14,14)).
        let shape = Shape::new(21, 21, 21);
        let cheb = |c: usize| {
            let (i, j, k) = shape.coords(c);
            let d = |x: usize| (x as isize - 14).unsigned_abs();
            d(i).max(d(j)).max(d(k))
        };
        let speed: Vec<f64> = (0..shape.len())
            .map(|c| if cheb(c) == 3 { 0.0 } else { 1.0 })
            .collect();
        let t = solve_point(shape, 1.0, &speed, [3.5, 3.5, 3.5]);
        for (c, &tc) in t.iter().enumerate() {
            match cheb(c) {
                0..=3 => assert_eq!(tc, f64::INFINITY, "cell {:?}", shape.coords(c)),
                _ => assert!(tc.is_finite(), "cell {:?}", shape.coords(c)),
            }
        }
        // A source inside reaches only the inside.
        let t = solve_point(shape, 1.0, &speed, [14.5, 14.5, 14.5]);
        for (c, &tc) in t.iter().enumerate() {
            assert_eq!(tc.is_finite(), cheb(c) < 3, "cell {:?}", shape.coords(c));
        }
    }

    #[test]
    fn several_sources_give_the_minimum_over_sources() {
        let shape = Shape::new(201, 201, 1);
        let speed = vec![1.0; shape.len()];
        let points = [[40.5, 40.5, 0.5], [160.2, 60.7, 0.5], [90.5, 170.5, 0.5]];
        let src: Vec<Source> = points
            .iter()
            .flat_map(|&p| point_source(shape, 1.0, &speed, p))
            .collect();
        let t = arrival_times(shape, 1.0, &speed, &src);
        let (max, mean) = rel_error(shape, 1.0, &t, &points, 10.0);
        // Measured: max 2.71 %, mean 0.35 % (DESIGN 2D bounds 4.6 %, 0.7 %).
        assert!(max <= 0.03 && mean <= 0.005, "max {max}, mean {mean}");
    }

    #[test]
    fn slow_region_doubles_the_time_across_it() {
        // A plane wave from column 0; speed 0.5 from column 50 on.
        let shape = Shape::new(100, 4, 1);
        let speed: Vec<f64> = (0..shape.len())
            .map(|c| if shape.coords(c).0 >= 50 { 0.5 } else { 1.0 })
            .collect();
        let src: Vec<Source> = (0..4)
            .map(|j| Source {
                index: shape.index(0, j, 0),
                time: 0.0,
            })
            .collect();
        let h = 10.0;
        let t = arrival_times(shape, h, &speed, &src);
        let at = |i| t[shape.index(i, 2, 0)];
        approx::assert_relative_eq!(at(40) - at(10), 30.0 * h, max_relative = 1e-9);
        approx::assert_relative_eq!(at(95) - at(65), 2.0 * 30.0 * h, max_relative = 1e-6);
        // The continuous answer at cell 50's centre is 49.5 h + 0.5 h / 0.5 = 50.5 h;
        // the jump is resolved to within half a cell of slowness.
        assert!((at(50) - 50.5 * h).abs() <= 0.5 * h, "T(50) = {}", at(50));

        // A point source whose ray crosses the interface at right angles.
        let shape = Shape::new(201, 201, 1);
        let speed: Vec<f64> = (0..shape.len())
            .map(|c| if shape.coords(c).0 >= 100 { 0.5 } else { 1.0 })
            .collect();
        let t = solve_point(shape, 1.0, &speed, [50.5, 100.5, 0.5]);
        let exact = 49.5 + 2.0 * 50.5;
        let got = t[shape.index(150, 100, 0)];
        // Measured: 150.5 to 1e-10 (a normal ray is a 1D problem, exact here).
        assert!(
            (got - exact).abs() / exact <= 0.01,
            "T = {got}, exact {exact}"
        );
    }

    #[test]
    fn stopping_early_leaves_earlier_cells_final() {
        let shape = Shape::new(40, 30, 5);
        let speed: Vec<f64> = (0..shape.len())
            .map(|c| 0.3 + (c % 7) as f64 * 0.1)
            .collect();
        let src = point_source(shape, 2.0, &speed, [10.0, 10.0, 5.0]);
        let full = arrival_times(shape, 2.0, &speed, &src);
        let stop = shape.index(30, 20, 3);
        let part = arrival_times_until(shape, 2.0, &speed, &src, Some(stop));
        assert_eq!(part[stop], full[stop]);
        for c in 0..shape.len() {
            if full[c] <= full[stop] {
                assert_eq!(part[c], full[c], "cell {c}");
            } else {
                assert!(part[c] >= full[c], "cell {c}: tentative below final");
            }
        }
        assert!(
            part.iter().any(|t| t.is_infinite()),
            "stopped before the end"
        );
        // A stop cell that is never accepted gives the full solve.
        assert_eq!(
            arrival_times_until(shape, 2.0, &speed, &src, Some(usize::MAX)),
            full
        );
    }

    #[test]
    fn cancel_hook_stops_large_solves() {
        let shape = Shape::new(100, 100, 10);
        let speed = vec![1.0; shape.len()];
        let src = [Source {
            index: 0,
            time: 0.0,
        }];
        let calls = std::cell::Cell::new(0);
        let cancel = || {
            calls.set(calls.get() + 1);
            true
        };
        let got = arrival_times_cancellable(shape, 1.0, &speed, &src, None, &cancel);
        assert_eq!(got, Err(Cancelled));
        assert_eq!(calls.get(), 1);
        // Never polled below 65 536 accepted cells.
        let small = Shape::new(10, 10, 10);
        let got = arrival_times_cancellable(small, 1.0, &speed[..1000], &src, None, &cancel);
        assert!(got.is_ok());
        assert_eq!(calls.get(), 1);
    }

    #[test]
    fn invalid_input_is_ignored_not_fatal() {
        let shape = Shape::new(5, 5, 1);
        let mut speed = vec![1.0; 25];
        speed[12] = 0.0;
        speed[13] = f64::NAN;
        speed[14] = -1.0;
        let src = [
            Source {
                index: 99,
                time: 0.0,
            },
            Source {
                index: 12,
                time: 0.0,
            },
            Source {
                index: 0,
                time: f64::NAN,
            },
            Source {
                index: 24,
                time: 1.0,
            },
            Source {
                index: 24,
                time: 3.0,
            },
        ];
        let t = arrival_times(shape, 1.0, &speed, &src);
        assert_eq!(t[24], 1.0);
        for c in [12, 13, 14] {
            assert_eq!(t[c], f64::INFINITY);
        }
        assert_eq!(t[23], 2.0);
        // Missing speeds are blocked; bad cell sizes reach nothing.
        let t = arrival_times(shape, 1.0, &speed[..20], &src);
        assert!(t[20..].iter().all(|x| x.is_infinite()));
        for h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(arrival_times(shape, h, &speed, &src)
                .iter()
                .all(|x| x.is_infinite()));
            assert!(point_source(shape, h, &speed, [1.0, 1.0, 0.5]).is_empty());
        }
        assert!(arrival_times(Shape::new(0, 3, 3), 1.0, &[], &src).is_empty());
        // Point sources outside or in a blocked cell give nothing; beside a blocked
        // cell only the containing cell.
        assert!(point_source(shape, 1.0, &speed, [-1.0, 1.0, 0.5]).is_empty());
        assert!(point_source(shape, 1.0, &speed, [2.5, 2.5, 0.5]).is_empty());
        let near = point_source(shape, 1.0, &speed, [1.5, 2.5, 0.5]);
        assert_eq!(
            near,
            vec![Source {
                index: 11,
                time: 0.0
            }]
        );
        assert_eq!(
            point_source(Shape::new(9, 9, 1), 1.0, &[1.0; 81], [4.5, 4.5, 0.5]).len(),
            13
        );
    }

    /// The solver's shortcuts against a textbook loop on random grids.
    mod against_a_textbook_loop {
        use super::*;
        use proptest::prelude::*;
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;

        /// Fast marching as first written down: a state per cell, std's binary heap
        /// with stale entries skipped instead of decrease-key, and the full update
        /// (`update`, the scheme under test elsewhere) of every open neighbour of
        /// each accepted cell, none of the solver's shortcuts (never-queued cells,
        /// the indexed 4-ary heap, the prefetch).
        fn textbook(
            shape: Shape,
            h: f64,
            speed: &[f64],
            sources: &[Source],
            order: Order,
        ) -> Vec<f64> {
            let pad = Padded::new(shape);
            let d3 = shape.nz > 1;
            let mut cross = vec![f64::INFINITY; pad.len];
            let mut t = vec![f64::INFINITY; pad.len];
            let mut best = vec![f64::INFINITY; pad.len];
            let mut heap = BinaryHeap::new();
            for (n, &f) in speed.iter().enumerate() {
                let (i, j, k) = shape.coords(n);
                if f > 0.0 {
                    cross[pad.index(i, j, k)] = h / f;
                }
            }
            for s in sources {
                let (i, j, k) = shape.coords(s.index);
                let p = pad.index(i, j, k);
                if s.time < best[p] {
                    best[p] = s.time;
                    // Non-negative times order as their bits do.
                    heap.push(Reverse((s.time.to_bits(), p)));
                }
            }
            let offs: &[usize] = if d3 {
                &[1, pad.sy, pad.sz]
            } else {
                &[1, pad.sy]
            };
            while let Some(Reverse((bits, c))) = heap.pop() {
                let tc = f64::from_bits(bits);
                if t[c].is_finite() || tc > best[c] {
                    continue;
                }
                t[c] = tc;
                for &o in offs {
                    for m in [c - o, c + o] {
                        if t[m].is_finite() || cross[m].is_infinite() {
                            continue;
                        }
                        let (sy, sz, r) = (pad.sy, pad.sz, cross[m]);
                        let cand = match (order, d3) {
                            (Order::First, false) => update::<false, false>(&t, m, sy, sz, r),
                            (Order::First, true) => update::<false, true>(&t, m, sy, sz, r),
                            (Order::Second, false) => update::<true, false>(&t, m, sy, sz, r),
                            (Order::Second, true) => update::<true, true>(&t, m, sy, sz, r),
                        };
                        if cand < best[m] {
                            best[m] = cand;
                            heap.push(Reverse((cand.to_bits(), m)));
                        }
                    }
                }
            }
            (0..shape.len())
                .map(|n| {
                    let (i, j, k) = shape.coords(n);
                    t[pad.index(i, j, k)]
                })
                .collect()
        }

        fn grid() -> impl Strategy<Value = (Shape, f64, Vec<f64>, Vec<usize>)> {
            (1usize..12, 1usize..12, prop_oneof![Just(1usize), 2usize..9]).prop_flat_map(
                |(nx, ny, nz)| {
                    let shape = Shape::new(nx, ny, nz);
                    let n = shape.len();
                    // Speeds drawn from a continuum, so that no two cells tie in
                    // time: the order among equal times is the heap's to choose,
                    // and second order depends on it.
                    let cell = prop_oneof![1 => Just(0.0), 4 => 0.2f64..=3.0];
                    let sources = proptest::collection::vec(0..n, 1..4);
                    (
                        Just(shape),
                        0.5f64..5.0,
                        proptest::collection::vec(cell, n),
                        sources,
                    )
                },
            )
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(400))]
            #[test]
            fn both_orders_give_the_textbook_times_to_the_bit(
                (shape, h, speed, cells) in grid()
            ) {
                let sources: Vec<Source> = cells
                    .iter()
                    .enumerate()
                    .filter(|&(_, &c)| speed[c] > 0.0)
                    .map(|(i, &c)| Source { index: c, time: 0.37 * i as f64 })
                    .collect();
                let problem = Problem { shape, h, speed: &speed, sources: &sources };
                for order in [Order::First, Order::Second] {
                    let ours = FastMarching::with_order(order)
                        .solve(&problem, None, &|| false)
                        .unwrap();
                    let reference = textbook(shape, h, &speed, &sources, order);
                    for n in 0..shape.len() {
                        prop_assert_eq!(
                            ours[n].to_bits(),
                            reference[n].to_bits(),
                            "{:?} at {:?}: {} against {}",
                            order, shape.coords(n), ours[n], reference[n]
                        );
                    }
                }
            }
        }
    }
}
