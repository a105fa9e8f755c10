//! The priority queue of trial cells: an indexed 4-ary min-heap with decrease-key.
//!
//! Indexed, so a cell whose tentative time drops moves up in place instead of
//! leaving a stale duplicate: with lazy deletion a 3D solve pushed and popped each
//! cell ~3 times and the pops dominated the profile. Four children per node halve
//! the depth of a binary heap and keep siblings in one cache line. Swapping the
//! queue later only touches this file.

/// Marks a cell that is not in the heap.
const ABSENT: u32 = u32::MAX;
/// Marks a cell the solver is done with (accepted or blocked): never queued again.
/// Kept in the slot array so that one load tells both whether a neighbour still
/// needs an update and where it sits in the heap.
const DONE: u32 = u32::MAX - 1;

/// A cell's slot as read by [`TrialHeap::status`]: its place in the heap, or a mark.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Status(u32);

impl Status {
    /// Accepted or blocked: the cell takes no more updates.
    #[inline(always)]
    pub fn is_done(self) -> bool {
        self.0 == DONE
    }

    /// Never queued: no neighbour of the cell has been accepted yet.
    #[inline(always)]
    pub fn is_absent(self) -> bool {
        self.0 == ABSENT
    }
}

/// Min-heap of (time, cell), with each cell's slot tracked for decrease-key.
///
/// Cells and slots are stored as `u32`: it halves the slot array and packs the
/// entries, which the profile showed memory-bound. Grids beyond 2³² − 1 cells are far
/// past any limit the planner accepts (34 GB of times alone).
///
/// Reused across solves to keep its allocations.
#[derive(Debug, Default)]
pub(crate) struct TrialHeap {
    /// Heap-ordered entries: `entries[i].0 <= entries[child].0`.
    entries: Vec<(f64, u32)>,
    /// Slot of each cell in `entries`, or ABSENT.
    slot: Vec<u32>,
}

impl TrialHeap {
    /// Empty the heap for a grid of `cells` cells (at most 2³² − 1), keeping capacity.
    #[cfg(test)]
    pub fn reset(&mut self, cells: usize) {
        self.entries.clear();
        self.slot.clear();
        self.slot.resize(cells.min(ABSENT as usize), ABSENT);
    }

    /// Empty the heap for `free.len()` cells (at most 2³² − 2), keeping capacity;
    /// cells whose `free` flag is false start done (see [`TrialHeap::status`]).
    pub fn reset_done(&mut self, free: impl ExactSizeIterator<Item = bool>) {
        self.entries.clear();
        self.slot.clear();
        self.slot
            .extend(free.map(|f| if f { ABSENT } else { DONE }));
    }

    /// The slot of `cell`, for a later [`TrialHeap::offer`] with no heap change
    /// in between.
    #[inline(always)]
    pub fn status(&self, cell: usize) -> Status {
        Status(self.slot[cell])
    }

    /// The cell of smallest time, if any (the next [`TrialHeap::pop_done`]).
    #[inline(always)]
    pub fn peek_cell(&self) -> Option<usize> {
        self.entries.first().map(|e| e.1 as usize)
    }

    /// The slot array, for cache hints.
    #[inline(always)]
    pub fn slots(&self) -> &[u32] {
        &self.slot
    }

    /// Every queued (time, cell), in heap order.
    pub fn queued(&self) -> impl Iterator<Item = (f64, usize)> + '_ {
        self.entries.iter().map(|&(t, c)| (t, c as usize))
    }

    /// Queue `cell` at `time`, or lower its time if it is queued already (a time
    /// that is not lower is ignored). `cell` must be below the `reset` size.
    #[inline]
    #[cfg(test)]
    pub fn push_or_decrease(&mut self, time: f64, cell: usize) {
        self.offer(time, cell, self.status(cell));
    }

    /// [`TrialHeap::push_or_decrease`] with the slot already read by
    /// [`TrialHeap::status`]; `cell` must not be done.
    #[inline(always)]
    pub fn offer(&mut self, time: f64, cell: usize, status: Status) {
        let s = status.0;
        debug_assert!(s != DONE);
        // A new or lowered time rarely passes its parent: test that here, and call
        // the loop only when it does.
        let i = if s == ABSENT {
            self.entries.push((time, cell as u32));
            self.entries.len() - 1
        } else if time < self.entries[s as usize].0 {
            self.entries[s as usize].0 = time;
            s as usize
        } else {
            return;
        };
        if i > 0 && self.entries[(i - 1) / 4].0 > time {
            self.sift_up(i);
        } else {
            self.slot[cell] = i as u32;
        }
    }

    /// Remove and return the entry of smallest time.
    #[inline]
    #[cfg(test)]
    pub fn pop(&mut self) -> Option<(f64, usize)> {
        self.pop_marking(ABSENT)
    }

    /// [`TrialHeap::pop`] that marks the cell done.
    #[inline]
    pub fn pop_done(&mut self) -> Option<(f64, usize)> {
        self.pop_marking(DONE)
    }

    #[inline(always)]
    fn pop_marking(&mut self, mark: u32) -> Option<(f64, usize)> {
        let last = self.entries.pop()?;
        let top = if self.entries.is_empty() {
            last
        } else {
            let top = self.entries[0];
            self.entries[0] = last;
            self.sift_down(0);
            top
        };
        self.slot[top.1 as usize] = mark;
        Some((top.0, top.1 as usize))
    }

    /// Move the entry at `i` up to its place, shifting parents down into the hole.
    #[inline(never)]
    fn sift_up(&mut self, mut i: usize) {
        let e = self.entries[i];
        while i > 0 {
            let parent = (i - 1) / 4;
            let p = self.entries[parent];
            if p.0 <= e.0 {
                break;
            }
            self.entries[i] = p;
            self.slot[p.1 as usize] = i as u32;
            i = parent;
        }
        self.entries[i] = e;
        self.slot[e.1 as usize] = i as u32;
    }

    /// Move the entry at `i` down to its place, shifting the smallest child up.
    ///
    /// The smallest child is the first of smallest time, found by a tournament when
    /// all four exist (the usual case): two independent compares, then one.
    #[inline]
    fn sift_down(&mut self, mut i: usize) {
        let len = self.entries.len();
        let e = self.entries[i];
        loop {
            let first = 4 * i + 1;
            let (best, best_t) = if first + 4 <= len {
                // Index arithmetic rather than `if`s, so that the compiler emits
                // conditional moves: these compares are coin flips for a predictor.
                // The pair minima are kept as values (min instructions), not loaded
                // again through their index: that load sat on the chain from one
                // level to the next. The time of the winner is loaded again only
                // for the break test below, a predicted branch, off that chain.
                let c = &self.entries[first..first + 4];
                let (k0, k1, k2, k3) = (c[0].0, c[1].0, c[2].0, c[3].0);
                let b01 = usize::from(k1 < k0);
                let b23 = 2 + usize::from(k3 < k2);
                let t01 = if k1 < k0 { k1 } else { k0 };
                let t23 = if k3 < k2 { k3 } else { k2 };
                let right = usize::from(t23 < t01);
                let b = b01 + right * (b23 - b01);
                (first + b, c[b].0)
            } else if first < len {
                let mut best = first;
                let mut best_t = self.entries[first].0;
                for c in first + 1..len {
                    let t = self.entries[c].0;
                    if t < best_t {
                        best = c;
                        best_t = t;
                    }
                }
                (best, best_t)
            } else {
                break;
            };
            if e.0 <= best_t {
                break;
            }
            let child = self.entries[best];
            self.entries[i] = child;
            self.slot[child.1 as usize] = i as u32;
            i = best;
        }
        self.entries[i] = e;
        self.slot[e.1 as usize] = i as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_increasing_time_with_decrease_key() {
        let mut h = TrialHeap::default();
        h.reset(10);
        for (t, i) in [
            (3.0, 0),
            (1.0, 1),
            (2.0, 2),
            (1.5, 3),
            (0.5, 4),
            (7.0, 5),
            (6.0, 6),
        ] {
            h.push_or_decrease(t, i);
        }
        h.push_or_decrease(0.25, 5); // decrease: 5 now first
        h.push_or_decrease(9.0, 1); // not lower: ignored
        let order: Vec<(f64, usize)> = std::iter::from_fn(|| h.pop()).collect();
        assert_eq!(
            order,
            vec![
                (0.25, 5),
                (0.5, 4),
                (1.0, 1),
                (1.5, 3),
                (2.0, 2),
                (3.0, 0),
                (6.0, 6)
            ]
        );
        // A popped cell can be queued again; reset empties.
        h.push_or_decrease(4.0, 4);
        assert_eq!(h.pop(), Some((4.0, 4)));
        h.push_or_decrease(1.0, 9);
        h.reset(10);
        assert_eq!(h.pop(), None);
    }

    #[test]
    fn matches_a_sort_on_many_random_operations() {
        // A small LCG keeps the test dependency-free and deterministic.
        let mut x: u64 = 12345;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as usize
        };
        let n = 500;
        let mut h = TrialHeap::default();
        h.reset(n);
        let mut best = vec![f64::INFINITY; n];
        for _ in 0..3000 {
            let (c, t) = (next() % n, (next() % 10_000) as f64);
            h.push_or_decrease(t, c);
            best[c] = best[c].min(t);
        }
        let mut expected: Vec<(f64, usize)> = best
            .iter()
            .enumerate()
            .filter(|(_, t)| t.is_finite())
            .map(|(c, &t)| (t, c))
            .collect();
        expected.sort_by(|a, b| a.0.total_cmp(&b.0));
        let got: Vec<(f64, usize)> = std::iter::from_fn(|| h.pop()).collect();
        assert_eq!(got.len(), expected.len());
        for (g, e) in got.iter().zip(&expected) {
            assert_eq!(g.0, e.0);
            assert_eq!(best[g.1], g.0);
        }
    }
}
