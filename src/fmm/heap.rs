//! The priority queue of trial cells: an indexed 4-ary min-heap with decrease-key.
//!
//! Indexed, so a cell whose tentative time drops moves up in place instead of
//! leaving a stale duplicate: with lazy deletion a 3D solve pushed and popped each
//! cell ~3 times and the pops dominated the profile. Four children per node halve
//! the depth of a binary heap and keep siblings in one cache line. Swapping the
//! queue later only touches this file.

/// Marks a cell that is not in the heap.
const ABSENT: u32 = u32::MAX;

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
    pub fn reset(&mut self, cells: usize) {
        self.entries.clear();
        self.slot.clear();
        self.slot.resize(cells.min(ABSENT as usize), ABSENT);
    }

    /// Queue `cell` at `time`, or lower its time if it is queued already (a time
    /// that is not lower is ignored). `cell` must be below the `reset` size.
    #[inline]
    pub fn push_or_decrease(&mut self, time: f64, cell: usize) {
        let s = self.slot[cell];
        if s == ABSENT {
            self.entries.push((time, cell as u32));
            self.sift_up(self.entries.len() - 1);
        } else if time < self.entries[s as usize].0 {
            self.entries[s as usize].0 = time;
            self.sift_up(s as usize);
        }
    }

    /// Remove and return the entry of smallest time.
    #[inline]
    pub fn pop(&mut self) -> Option<(f64, usize)> {
        let last = self.entries.pop()?;
        let top = if self.entries.is_empty() {
            last
        } else {
            let top = self.entries[0];
            self.entries[0] = last;
            self.sift_down(0);
            top
        };
        self.slot[top.1 as usize] = ABSENT;
        Some((top.0, top.1 as usize))
    }

    /// Move the entry at `i` up to its place, shifting parents down into the hole.
    #[inline]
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
    #[inline]
    fn sift_down(&mut self, mut i: usize) {
        let len = self.entries.len();
        let e = self.entries[i];
        loop {
            let first = 4 * i + 1;
            if first >= len {
                break;
            }
            let end = (first + 4).min(len);
            let mut best = first;
            let mut best_t = self.entries[first].0;
            for c in first + 1..end {
                let t = self.entries[c].0;
                if t < best_t {
                    best = c;
                    best_t = t;
                }
            }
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
