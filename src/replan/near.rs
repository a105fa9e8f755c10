//! Points bucketed in squares, to ask whether any lies within a distance of a
//! sample by looking only at the squares around it: the uncovered area's samples
//! against the old stretch and the new path, linear where a scan of every point
//! per sample was quadratic.

use crate::geometry::dist2;

/// Most squares per point: a few far-apart points get larger squares, not a grid
/// that outgrows them.
const SQUARES_PER_POINT: usize = 4;

/// The points in squares of side at least `reach`, so that every point within
/// `reach` of a sample lies in one of the 3 × 3 squares around the sample's.
#[derive(Debug)]
pub(super) struct NearGrid {
    reach: f64,
    lo: [f64; 2],
    side: f64,
    nx: usize,
    ny: usize,
    /// Points of square k are `points[start[k]..start[k + 1]]`.
    start: Vec<usize>,
    points: Vec<[f64; 2]>,
}

impl NearGrid {
    /// The grid of the plane points of `path` for distances up to `reach` (> 0).
    pub fn new(path: &[[f64; 3]], reach: f64) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in path {
            for d in 0..2 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        if path.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        // A hair over `reach`: two points within it are never two squares apart,
        // whatever the rounding of their squares' indices.
        let mut side = reach * (1.0 + 1e-9) + f64::MIN_POSITIVE;
        let count = |side: f64, d: usize| ((hi[d] - lo[d]) / side).floor() as usize + 1;
        let most = SQUARES_PER_POINT * path.len() + 16;
        while count(side, 0).saturating_mul(count(side, 1)) > most {
            side *= 2.0;
        }
        let (nx, ny) = (count(side, 0), count(side, 1));
        let mut me = Self {
            reach,
            lo,
            side,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            points: vec![[0.0; 2]; path.len()],
        };
        let squares: Vec<usize> = path.iter().map(|p| me.square(p[0], p[1])).collect();
        for &k in &squares {
            me.start[k + 1] += 1;
        }
        for k in 1..me.start.len() {
            me.start[k] += me.start[k - 1];
        }
        let mut fill = me.start.clone();
        for (p, &k) in path.iter().zip(&squares) {
            me.points[fill[k]] = [p[0], p[1]];
            fill[k] += 1;
        }
        me
    }

    /// The square of a point inside the points' bounding box.
    fn square(&self, x: f64, y: f64) -> usize {
        let i = (((x - self.lo[0]) / self.side).floor() as usize).min(self.nx - 1);
        let j = (((y - self.lo[1]) / self.side).floor() as usize).min(self.ny - 1);
        i + j * self.nx
    }

    /// Whether some point lies within the reach of `q` (`dist2(p, q) ≤ reach`,
    /// exactly as a scan of every point would find).
    pub fn any_within(&self, q: [f64; 2]) -> bool {
        let r = self.reach;
        let (fx, fy) = (
            (q[0] - self.lo[0]) / self.side,
            (q[1] - self.lo[1]) / self.side,
        );
        // Squares one past the sample's, clamped to the grid; none when the sample
        // is farther than a square outside it.
        let span = |f: f64, n: usize| -> Option<(usize, usize)> {
            let f = f.floor();
            if f < -1.0 || f > n as f64 {
                return None;
            }
            let c = f as isize;
            let a = (c - 1).max(0) as usize;
            let b = ((c + 1).max(0) as usize).min(n - 1);
            (a <= b).then_some((a, b))
        };
        let (Some((i0, i1)), Some((j0, j1))) = (span(fx, self.nx), span(fy, self.ny)) else {
            return false;
        };
        // The squared distance decides unless it is within rounding of r², where
        // `dist2` itself does.
        let (below, above) = (r * r * (1.0 - 1e-12), r * r * (1.0 + 1e-12));
        for j in j0..=j1 {
            let row = j * self.nx;
            for p in &self.points[self.start[row + i0]..self.start[row + i1 + 1]] {
                let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
                let d2 = dx * dx + dy * dy;
                if d2 < below || (d2 <= above && dist2(*p, q) <= r) {
                    return true;
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scan of every point: what the grid must answer.
    fn scan(points: &[[f64; 3]], q: [f64; 2], r: f64) -> bool {
        points.iter().any(|p| dist2([p[0], p[1]], q) <= r)
    }

    #[test]
    fn the_grid_answers_as_a_scan_of_every_point() {
        // A spiral of points, and samples on a finer lattice around it, some exactly
        // at the reach (3-4-5 offsets).
        let points: Vec<[f64; 3]> = (0..400)
            .map(|k| {
                let t = k as f64 * 0.05;
                [100.0 + 3.0 * t * t.cos(), 50.0 + 3.0 * t * t.sin(), 7.0]
            })
            .chain([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]])
            .collect();
        for r in [0.5, 5.0, 40.0] {
            let grid = NearGrid::new(&points, r);
            let mut hits = 0;
            for j in -20..=140 {
                for i in -20..=200 {
                    let q = [i as f64 * 0.75, j as f64 * 0.75];
                    let expected = scan(&points, q, r);
                    assert_eq!(grid.any_within(q), expected, "{q:?} r {r}");
                    hits += usize::from(expected);
                }
            }
            assert!(hits > 0);
        }
        // Exactly at the reach: [0, 0] and [3, 4] are 5 apart.
        let grid = NearGrid::new(&points, 5.0);
        assert!(grid.any_within([0.0, 0.0]) && scan(&points, [6.0, 8.0], 5.0));
        assert!(grid.any_within([6.0, 8.0]));
        assert!(!NearGrid::new(&[], 5.0).any_within([0.0, 0.0]));
    }
}
