//! Arc length along the zigzag's flown polyline: where a point projects onto it, and
//! the point or the stretch of it at given arc lengths.

use std::borrow::Cow;

use crate::geometry::dist2;

/// A polyline with the arc length at each vertex.
#[derive(Debug)]
pub(super) struct Along<'a> {
    line: Cow<'a, [[f64; 2]]>,
    cumulative: Vec<f64>,
    /// The polyline's length (m).
    pub total: f64,
}

impl<'a> Along<'a> {
    /// Arc lengths along `line`, borrowed (a held plan's) or owned.
    pub fn new(line: impl Into<Cow<'a, [[f64; 2]]>>) -> Self {
        let line = line.into();
        let mut cumulative = Vec::with_capacity(line.len());
        let mut s = 0.0;
        for (n, q) in line.iter().enumerate() {
            if n > 0 {
                s += dist2(*q, line[n - 1]);
            }
            cumulative.push(s);
        }
        Self {
            line,
            cumulative,
            total: s,
        }
    }

    /// The polyline's vertices.
    pub fn line(&self) -> &[[f64; 2]] {
        &self.line
    }

    /// (arc length, distance) of the point of the polyline nearest to `p`.
    pub fn project(&self, p: [f64; 2]) -> (f64, f64) {
        let (s, d, _) = self.project_in(p, 0, self.line.len());
        (s, d)
    }

    /// Arc lengths of a path that follows the polyline in order: each point is
    /// projected onto the segments near the previous point's, and onto all of them
    /// when that window's best is far off, so the cost stays linear.
    pub fn project_path(&self, path: &[[f64; 3]]) -> Vec<f64> {
        const BEHIND: usize = 8;
        const AHEAD: usize = 64;
        let mut segment: usize = 0;
        path.iter()
            .map(|q| {
                let p = [q[0], q[1]];
                let lo = segment.saturating_sub(BEHIND);
                let near = self.project_in(p, lo, segment + AHEAD);
                let (s, _, n) = if near.1 > 50.0 {
                    self.project_in(p, 0, self.line.len())
                } else {
                    near
                };
                segment = n;
                s
            })
            .collect()
    }

    /// (arc length, distance, segment) of the nearest point on the segments that
    /// start at vertices [lo, hi).
    fn project_in(&self, p: [f64; 2], lo: usize, hi: usize) -> (f64, f64, usize) {
        let hi = (hi + 1).min(self.line.len());
        let lo = lo.min(hi);
        let mut best = (0.0, f64::INFINITY, lo);
        for (n, w) in self.line[lo..hi].windows(2).enumerate() {
            let n = n + lo;
            let (a, b) = (w[0], w[1]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (ex, ey) = (a[0] + t * d[0] - p[0], a[1] + t * d[1] - p[1]);
            let squared = ex * ex + ey * ey;
            if squared < best.1 {
                best = (t, squared, n);
            }
        }
        let (t, squared, n) = best;
        if squared.is_finite() {
            let (a, b) = (self.line[n], self.line[n + 1]);
            (self.cumulative[n] + t * dist2(a, b), squared.sqrt(), n)
        } else {
            (0.0, f64::INFINITY, lo)
        }
    }

    /// The point at arc length `s` (clamped to the polyline).
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        let n = self
            .cumulative
            .partition_point(|v| *v <= s)
            .clamp(1, self.line.len().max(2) - 1);
        let (a, b) = (self.line[n - 1], self.line[n.min(self.line.len() - 1)]);
        let len = self.cumulative[n.min(self.line.len() - 1)] - self.cumulative[n - 1];
        let t = if len > 0.0 {
            ((s - self.cumulative[n - 1]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// The polyline between arc lengths `from` and `to`, optionally preceded by `lead`.
    pub fn sub_line(&self, from: f64, to: f64, lead: Option<[f64; 2]>) -> Vec<[f64; 2]> {
        let mut out: Vec<[f64; 2]> = lead.into_iter().collect();
        out.push(self.point_at(from));
        for (q, s) in self.line.iter().zip(&self.cumulative) {
            if *s > from && *s < to {
                out.push(*q);
            }
        }
        out.push(self.point_at(to));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L: 10 m east, then 10 m north.
    fn ell() -> Along<'static> {
        Along::new(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    }

    #[test]
    fn points_project_to_their_arc_length_and_back() {
        let a = ell();
        assert_eq!(a.total, 20.0);
        assert_eq!(a.project([4.0, -3.0]), (4.0, 3.0));
        assert_eq!(a.project([12.0, 5.0]), (15.0, 2.0));
        assert_eq!(a.point_at(15.0), [10.0, 5.0]);
        // Beyond either end: the end.
        assert_eq!(a.point_at(-1.0), [0.0, 0.0]);
        assert_eq!(a.point_at(99.0), [10.0, 10.0]);
        // A path along it, in order, gets increasing arc lengths.
        let path = [[1.0, 0.5, 0.0], [9.0, 0.5, 0.0], [9.5, 8.0, 0.0]];
        assert_eq!(a.project_path(&path), vec![1.0, 9.0, 18.0]);
    }

    #[test]
    fn a_sub_line_runs_between_two_arc_lengths_through_the_vertices_between() {
        let a = ell();
        let s = a.sub_line(5.0, 15.0, Some([5.0, 1.0]));
        assert_eq!(s, vec![[5.0, 1.0], [5.0, 0.0], [10.0, 0.0], [10.0, 5.0]]);
        assert_eq!(a.sub_line(2.0, 4.0, None), vec![[2.0, 0.0], [4.0, 0.0]]);
    }
}
