//! Gradient descent on arrival times: from a start down −∇T to the goal (DESIGN §1.4).
//!
//! Positions are in cell units: cell i spans [i, i + 1) and its centre is i + ½.
//! Each cell's gradient component is the upwind difference towards its smaller free
//! neighbour, as in the eikonal update, so blocked (INFINITY) cells are never read:
//! central differences across a wall push a path into it, and zero derivatives at
//! walls leave it oscillating at steps (both seen in a prototype).

use super::Shape;
use crate::geometry::dist3;

/// How the descent steps and when it stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DescentSettings {
    /// Length of one gradient step, in cells; must lie in (0, 0.5].
    pub step: f64,
    /// The path ends (appending the goal) once this close to the goal, in cells.
    pub goal_tolerance: f64,
    /// Most iterations before giving up with [`DescentError::MaxSteps`].
    pub max_steps: usize,
}

impl Default for DescentSettings {
    fn default() -> Self {
        Self {
            step: 0.4,
            goal_tolerance: 1.0,
            max_steps: 1_000_000,
        }
    }
}

/// Why no path came out of [`descend`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DescentError {
    /// `times` does not have one value per cell.
    #[error("times has {got} values for a grid of {expected} cells")]
    TimesLength {
        /// Cells in the grid.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// The settings are out of range (step outside (0, 0.5], tolerance negative or NaN).
    #[error("invalid descent settings: step {step} (must be in (0, 0.5]), goal tolerance {goal_tolerance}")]
    InvalidSettings {
        /// The step given.
        step: f64,
        /// The goal tolerance given.
        goal_tolerance: f64,
    },
    /// The start lies outside the grid.
    #[error("start {0:?} lies outside the grid")]
    StartOutside([f64; 3]),
    /// The start lies in a blocked or unreached cell (time INFINITY).
    #[error("start {0:?} lies in a blocked or unreached cell")]
    StartBlocked([f64; 3]),
    /// The goal lies outside the grid.
    #[error("goal {0:?} lies outside the grid")]
    GoalOutside([f64; 3]),
    /// The goal lies in a blocked or unreached cell (time INFINITY).
    #[error("goal {0:?} lies in a blocked or unreached cell")]
    GoalBlocked([f64; 3]),
    /// The descent reached a minimum of T away from the goal (another source).
    #[error("descent stopped at a local minimum {at:?}, {distance} cells from the goal")]
    LocalMinimum {
        /// Where it stopped, in cells.
        at: [f64; 3],
        /// Distance to the goal, in cells.
        distance: f64,
    },
    /// The goal was not reached within `max_steps` iterations.
    #[error("goal not reached within {0} steps")]
    MaxSteps(usize),
}

/// A continuous step must lower T by at least this fraction of step·|∇T|, so a path
/// crawling along a ridge or bouncing at a wall falls back to discrete moves.
const SUFFICIENT_DECREASE: f64 = 0.1;

/// The path from `start` down the arrival times `times` to `goal`, both in cell units.
///
/// The path begins with `start` and ends with `goal`; every point lies in a cell of
/// finite time and T (interpolated) strictly decreases along it, except possibly at
/// the appended goal. Steps are `settings.step` long, moving along −∇T with ∇T
/// interpolated (trilinear, bilinear in 2D) from the upwind gradients of the
/// surrounding finite-time cells. When such a step would leave free space or not
/// lower T enough, the path moves instead to the centre of the neighbouring free
/// cell (26-neighbourhood, 8 in 2D) of smallest time below the current one,
/// preferring cells reachable without cutting a blocked corner; that move is split
/// into `step`-long pieces when every piece stays free and lowers T, otherwise taken
/// in one jump of at most ~2.6 cells. On a 2D grid (nz == 1) z is ignored and set
/// to 0.5 in every returned point.
pub fn descend(
    shape: Shape,
    times: &[f64],
    start: [f64; 3],
    goal: [f64; 3],
    settings: &DescentSettings,
) -> Result<Vec<[f64; 3]>, DescentError> {
    if times.len() != shape.len() {
        return Err(DescentError::TimesLength {
            expected: shape.len(),
            got: times.len(),
        });
    }
    let DescentSettings {
        step,
        goal_tolerance,
        max_steps,
    } = *settings;
    // Written positively so that NaN fails the check.
    let valid = step > 0.0 && step <= 0.5 && goal_tolerance >= 0.0;
    if !valid {
        return Err(DescentError::InvalidSettings {
            step,
            goal_tolerance,
        });
    }
    let field = Field { shape, times };
    let flat = |mut p: [f64; 3]| {
        if shape.is_2d() {
            p[2] = 0.5;
        }
        p
    };
    let (start, goal) = (flat(start), flat(goal));
    let Some(goal_cell) = shape.cell_of(goal) else {
        return Err(DescentError::GoalOutside(goal));
    };
    if !field.cell_time(goal_cell).is_finite() {
        return Err(DescentError::GoalBlocked(goal));
    }
    if shape.cell_of(start).is_none() {
        return Err(DescentError::StartOutside(start));
    }
    let Some(mut tp) = field.time_at(start) else {
        return Err(DescentError::StartBlocked(start));
    };

    let mut p = start;
    let mut path = vec![start];
    for _ in 0..max_steps {
        if dist3(p, goal) <= goal_tolerance {
            path.push(goal);
            return Ok(path);
        }
        let g = field.gradient(p);
        let norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if norm > 0.0 && norm.is_finite() {
            let q = flat([
                p[0] - step * g[0] / norm,
                p[1] - step * g[1] / norm,
                p[2] - step * g[2] / norm,
            ]);
            if let Some(tq) = field.time_at(q) {
                if tq < tp - SUFFICIENT_DECREASE * step * norm {
                    p = q;
                    tp = tq;
                    path.push(q);
                    continue;
                }
            }
        }
        // Discrete fallback: it lands on a cell centre of strictly smaller time, so
        // no cell is a fallback target twice and the descent cannot cycle.
        match field.lowest_neighbour(p, tp) {
            Some((q, tq)) => {
                field.push_segment(&mut path, p, tp, q, step);
                p = q;
                tp = tq;
            }
            None => {
                // A minimum of T: the goal if it is in this cell, else another source.
                if shape.cell_of(p) == Some(goal_cell) {
                    path.push(goal);
                    return Ok(path);
                }
                return Err(DescentError::LocalMinimum {
                    at: p,
                    distance: dist3(p, goal),
                });
            }
        }
    }
    Err(DescentError::MaxSteps(max_steps))
}

/// Read access to a time field with the interpolation rules of the descent.
struct Field<'a> {
    shape: Shape,
    times: &'a [f64],
}

impl Field<'_> {
    /// Time of a cell, INFINITY outside the grid.
    fn at(&self, i: isize, j: isize, k: isize) -> f64 {
        let s = self.shape;
        if i < 0 || j < 0 || k < 0 {
            return f64::INFINITY;
        }
        let (i, j, k) = (i as usize, j as usize, k as usize);
        if i >= s.nx || j >= s.ny || k >= s.nz {
            return f64::INFINITY;
        }
        self.times[s.index(i, j, k)]
    }

    fn cell_time(&self, (i, j, k): (usize, usize, usize)) -> f64 {
        self.times[self.shape.index(i, j, k)]
    }

    /// Upwind gradient of a (finite-time) cell: per axis the difference towards the
    /// strictly smaller finite neighbour, 0 if neither is smaller or on a tie (a ridge).
    fn cell_gradient(&self, i: isize, j: isize, k: isize) -> [f64; 3] {
        let t0 = self.at(i, j, k);
        let mut g = [0.0; 3];
        let axes = if self.shape.is_2d() { 2 } else { 3 };
        for (d, gd) in g.iter_mut().enumerate().take(axes) {
            let e = |s: isize| match d {
                0 => (i + s, j, k),
                1 => (i, j + s, k),
                _ => (i, j, k + s),
            };
            let (a, b, c) = e(-1);
            let lo = self.at(a, b, c);
            let (a, b, c) = e(1);
            let hi = self.at(a, b, c);
            // INFINITY is never below a finite t0, so blocked cells drop out here.
            if hi < t0 && hi < lo {
                *gd = hi - t0;
            } else if lo < t0 && lo < hi {
                *gd = t0 - lo;
            }
        }
        g
    }

    /// The finite-time cell centres around `p` with their (trilinear) weights.
    fn corners(&self, p: [f64; 3]) -> impl Iterator<Item = ((isize, isize, isize), f64)> + '_ {
        let axis = |x: f64| {
            let b = (x - 0.5).floor();
            let f = x - 0.5 - b;
            [(b as isize, 1.0 - f), (b as isize + 1, f)]
        };
        let (ax, ay) = (axis(p[0]), axis(p[1]));
        let az = if self.shape.is_2d() {
            [(0, 1.0), (0, 0.0)]
        } else {
            axis(p[2])
        };
        az.into_iter().flat_map(move |(k, wk)| {
            ay.into_iter().flat_map(move |(j, wj)| {
                ax.into_iter().filter_map(move |(i, wi)| {
                    let w = wi * wj * wk;
                    // Zero weights would turn INFINITY into NaN; skip them outright.
                    (w > 0.0 && self.at(i, j, k).is_finite()).then_some(((i, j, k), w))
                })
            })
        })
    }

    /// Interpolated time at `p`, if `p` lies in a finite-time cell.
    ///
    /// The containing cell always has weight ≥ 1/8, so the renormalised sum exists.
    fn time_at(&self, p: [f64; 3]) -> Option<f64> {
        let c = self.shape.cell_of(p)?;
        if !self.cell_time(c).is_finite() {
            return None;
        }
        let (mut sum, mut wsum) = (0.0, 0.0);
        for ((i, j, k), w) in self.corners(p) {
            sum += w * self.at(i, j, k);
            wsum += w;
        }
        Some(sum / wsum)
    }

    /// Interpolated upwind gradient at `p` (time per cell).
    fn gradient(&self, p: [f64; 3]) -> [f64; 3] {
        let (mut g, mut wsum) = ([0.0; 3], 0.0);
        for ((i, j, k), w) in self.corners(p) {
            let gc = self.cell_gradient(i, j, k);
            for d in 0..3 {
                g[d] += w * gc[d];
            }
            wsum += w;
        }
        if wsum > 0.0 {
            g.map(|x| x / wsum)
        } else {
            [0.0; 3]
        }
    }

    /// Centre and time of the lowest cell among the one holding `p` and its 26 (8 in
    /// 2D) neighbours with time below `tp`, preferring those whose box with the
    /// current cell is all free (the straight move then cuts no blocked corner).
    fn lowest_neighbour(&self, p: [f64; 3], tp: f64) -> Option<([f64; 3], f64)> {
        let (ci, cj, ck) = self.shape.cell_of(p)?;
        let (ci, cj, ck) = (ci as isize, cj as isize, ck as isize);
        let dk = if self.shape.is_2d() { 0 } else { 1 };
        let box_free = |di: isize, dj: isize, dk: isize| {
            (0..=dk.abs()).all(|a| {
                (0..=dj.abs()).all(|b| {
                    (0..=di.abs()).all(|c| {
                        self.at(
                            ci + c * di.signum(),
                            cj + b * dj.signum(),
                            ck + a * dk.signum(),
                        )
                        .is_finite()
                    })
                })
            })
        };
        for strict in [true, false] {
            let mut best: Option<((isize, isize, isize), f64)> = None;
            for z in -dk..=dk {
                for y in -1..=1 {
                    for x in -1..=1 {
                        let t = self.at(ci + x, cj + y, ck + z);
                        let lower = t < tp && best.is_none_or(|(_, bt)| t < bt);
                        if !lower {
                            continue;
                        }
                        if strict && !box_free(x, y, z) {
                            continue;
                        }
                        best = Some(((ci + x, cj + y, ck + z), t));
                    }
                }
            }
            if let Some(((i, j, k), t)) = best {
                let z = if self.shape.is_2d() {
                    0.5
                } else {
                    k as f64 + 0.5
                };
                return Some(([i as f64 + 0.5, j as f64 + 0.5, z], t));
            }
        }
        None
    }

    /// Append the move p → q: in `step`-long pieces if each lies in free space and
    /// lowers T, otherwise q alone.
    fn push_segment(&self, path: &mut Vec<[f64; 3]>, p: [f64; 3], tp: f64, q: [f64; 3], step: f64) {
        let pieces = (dist3(p, q) / step).ceil().max(1.0) as usize;
        let before = path.len();
        let mut last = tp;
        for s in 1..pieces {
            let f = s as f64 / pieces as f64;
            let x = [
                p[0] + f * (q[0] - p[0]),
                p[1] + f * (q[1] - p[1]),
                p[2] + f * (q[2] - p[2]),
            ];
            match self.time_at(x) {
                Some(t) if t < last => {
                    path.push(x);
                    last = t;
                }
                _ => {
                    path.truncate(before);
                    break;
                }
            }
        }
        // q's time is below tp, but may not be below the last piece's: drop the pieces then.
        if path.len() > before && self.time_at(q).is_none_or(|tq| tq >= last) {
            path.truncate(before);
        }
        path.push(q);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmm::{arrival_times, point_source};
    use crate::geometry::{dist2, distance_to_segment, length3};

    /// Times from a point `goal` (cell units) over `speed` with unit cells.
    fn times_from(shape: Shape, speed: &[f64], goal: [f64; 3]) -> Vec<f64> {
        arrival_times(shape, 1.0, speed, &point_source(shape, 1.0, speed, goal))
    }

    /// The invariants every successful descent keeps: starts at start, ends at goal,
    /// every point free, interpolated T strictly decreasing before the goal.
    fn check_path(shape: Shape, times: &[f64], path: &[[f64; 3]], start: [f64; 3], goal: [f64; 3]) {
        let field = Field { shape, times };
        assert!(path.len() >= 2);
        assert_eq!(path[0][..2], start[..2]);
        assert_eq!(path[path.len() - 1][..2], goal[..2]);
        let ts: Vec<f64> = path
            .iter()
            .map(|&p| field.time_at(p).expect("every point lies in a free cell"))
            .collect();
        for w in ts[..ts.len() - 1].windows(2) {
            assert!(w[1] < w[0], "T rose from {} to {}", w[0], w[1]);
        }
    }

    #[test]
    fn free_grids_descend_straight_to_the_goal() {
        let settings = DescentSettings::default();
        for (shape, start, goal) in [
            (Shape::new(61, 61, 1), [55.3, 7.9, 0.5], [20.5, 40.5, 0.5]),
            (Shape::new(61, 61, 1), [3.5, 30.5, 0.5], [57.2, 30.7, 0.5]),
            (Shape::new(31, 31, 31), [28.2, 2.5, 27.9], [10.5, 20.5, 5.5]),
            (Shape::new(31, 31, 31), [2.5, 2.5, 2.5], [28.5, 28.5, 28.5]),
        ] {
            let speed = vec![1.0; shape.len()];
            let times = times_from(shape, &speed, goal);
            let path = descend(shape, &times, start, goal, &settings).expect("a path");
            check_path(shape, &times, &path, start, goal);
            // Measured: at most 0.20 cells off the straight segment on these cases.
            let off = path
                .iter()
                .map(|&p| distance_to_segment(p, start, goal))
                .fold(0.0, f64::max);
            assert!(off <= 1.0, "path strays {off} cells from the segment");
            // Steps are `step` long; only the appended goal may be up to the tolerance away.
            let n = path.len();
            for w in path[..n - 1].windows(2) {
                assert!(dist3(w[0], w[1]) <= settings.step + 1e-9);
            }
            assert!(dist3(path[n - 2], path[n - 1]) <= settings.goal_tolerance + 1e-9);
            let straight = dist3(start, goal);
            let len = length3(&path);
            assert!(
                len <= straight * 1.02 + 1.0,
                "path {len} vs straight {straight}"
            );
        }
    }

    #[test]
    fn path_around_a_wall_stays_free_and_near_the_geodesic() {
        // Wall x ∈ [30, 31), y < 40 on a 61² grid; goal left of it, start right.
        let shape = Shape::new(61, 61, 1);
        let speed: Vec<f64> = (0..shape.len())
            .map(|c| {
                let (i, j, _) = shape.coords(c);
                if i == 30 && j < 40 {
                    0.0
                } else {
                    1.0
                }
            })
            .collect();
        let (start, goal) = ([50.5, 20.5, 0.5], [10.5, 20.5, 0.5]);
        let times = times_from(shape, &speed, goal);
        let path =
            descend(shape, &times, start, goal, &DescentSettings::default()).expect("a path");
        check_path(shape, &times, &path, start, goal);
        let geodesic = dist2([50.5, 20.5], [31.0, 40.0]) + 1.0 + dist2([30.0, 40.0], [10.5, 20.5]);
        let len = length3(&path);
        // Measured: length within 1 % of the geodesic (a path hugging the corner).
        assert!(
            (len - geodesic).abs() / geodesic <= 0.03,
            "path {len} vs geodesic {geodesic}"
        );

        // 3D: a slab x ∈ [15, 16), z < 20 across every y of a 31³ grid.
        let shape = Shape::new(31, 31, 31);
        let speed: Vec<f64> = (0..shape.len())
            .map(|c| {
                let (i, _, k) = shape.coords(c);
                if i == 15 && k < 20 {
                    0.0
                } else {
                    1.0
                }
            })
            .collect();
        let (start, goal) = ([25.5, 5.5, 5.5], [5.5, 25.5, 8.5]);
        let times = times_from(shape, &speed, goal);
        let path =
            descend(shape, &times, start, goal, &DescentSettings::default()).expect("a path");
        check_path(shape, &times, &path, start, goal);
        // The slab unrolls: the x–z detour over its top edge, with y in quadrature.
        let xz = dist2([25.5, 5.5], [16.0, 20.0]) + 1.0 + dist2([15.0, 20.0], [5.5, 8.5]);
        let geodesic = (xz * xz + 20.0f64.powi(2)).sqrt();
        let len = length3(&path);
        // Measured: 1.7 % longer than the geodesic.
        assert!(
            (len - geodesic).abs() / geodesic <= 0.03,
            "path {len} vs geodesic {geodesic}"
        );
    }

    #[test]
    fn bad_starts_goals_and_settings_are_errors() {
        let shape = Shape::new(20, 20, 1);
        let mut speed = vec![1.0; shape.len()];
        speed[shape.index(5, 5, 0)] = 0.0;
        let times = times_from(shape, &speed, [15.5, 15.5, 0.5]);
        let s = DescentSettings::default();
        let goal = [15.5, 15.5, 0.5];
        assert_eq!(
            descend(shape, &times, [5.5, 5.5, 0.5], goal, &s),
            Err(DescentError::StartBlocked([5.5, 5.5, 0.5]))
        );
        assert!(matches!(
            descend(shape, &times, [20.0, 5.5, 0.5], goal, &s),
            Err(DescentError::StartOutside(_))
        ));
        assert!(matches!(
            descend(shape, &times, [f64::NAN, 5.5, 0.5], goal, &s),
            Err(DescentError::StartOutside(_))
        ));
        assert!(matches!(
            descend(shape, &times, [1.5, 1.5, 0.5], [5.2, 5.7, 0.5], &s),
            Err(DescentError::GoalBlocked(_))
        ));
        assert!(matches!(
            descend(shape, &times, [1.5, 1.5, 0.5], [-1.0, 5.7, 0.5], &s),
            Err(DescentError::GoalOutside(_))
        ));
        assert!(matches!(
            descend(shape, &times[1..], [1.5, 1.5, 0.5], goal, &s),
            Err(DescentError::TimesLength { .. })
        ));
        for step in [0.0, 0.6, f64::NAN] {
            let bad = DescentSettings { step, ..s };
            assert!(matches!(
                descend(shape, &times, [1.5, 1.5, 0.5], goal, &bad),
                Err(DescentError::InvalidSettings { .. })
            ));
        }
        let short = DescentSettings { max_steps: 3, ..s };
        assert_eq!(
            descend(shape, &times, [1.5, 1.5, 0.5], goal, &short),
            Err(DescentError::MaxSteps(3))
        );
        // Already at the goal: start then goal.
        let near = descend(shape, &times, [15.2, 15.9, 7.0], goal, &s).expect("a path");
        assert_eq!(near, vec![[15.2, 15.9, 0.5], goal]);
    }

    #[test]
    fn descent_into_another_source_reports_a_local_minimum() {
        let shape = Shape::new(40, 20, 1);
        let speed = vec![1.0; shape.len()];
        let mut src = point_source(shape, 1.0, &speed, [5.5, 10.5, 0.5]);
        src.extend(point_source(shape, 1.0, &speed, [34.5, 10.5, 0.5]));
        let times = arrival_times(shape, 1.0, &speed, &src);
        let got = descend(
            shape,
            &times,
            [30.5, 4.5, 0.5],
            [5.5, 10.5, 0.5],
            &DescentSettings::default(),
        );
        match got {
            Err(DescentError::LocalMinimum { at, distance }) => {
                assert!(dist3(at, [34.5, 10.5, 0.5]) <= 1.0, "stopped at {at:?}");
                assert!(distance > 25.0);
            }
            other => panic!("expected a local minimum, got {other:?}"),
        }
    }

    mod random_grids {
        use super::*;
        use crate::fmm::Source;
        use proptest::prelude::*;
        use std::collections::VecDeque;

        /// Cells connected to `from` through free cells (4/6-neighbour).
        fn reachable(shape: Shape, speed: &[f64], from: usize) -> Vec<bool> {
            let mut seen = vec![false; shape.len()];
            let mut queue = VecDeque::from([from]);
            seen[from] = true;
            while let Some(c) = queue.pop_front() {
                let (i, j, k) = shape.coords(c);
                let mut next = Vec::new();
                if i > 0 {
                    next.push(shape.index(i - 1, j, k));
                }
                if i + 1 < shape.nx {
                    next.push(shape.index(i + 1, j, k));
                }
                if j > 0 {
                    next.push(shape.index(i, j - 1, k));
                }
                if j + 1 < shape.ny {
                    next.push(shape.index(i, j + 1, k));
                }
                if k > 0 {
                    next.push(shape.index(i, j, k - 1));
                }
                if k + 1 < shape.nz {
                    next.push(shape.index(i, j, k + 1));
                }
                for m in next {
                    if !seen[m] && speed[m] > 0.0 {
                        seen[m] = true;
                        queue.push_back(m);
                    }
                }
            }
            seen
        }

        fn grid() -> impl Strategy<Value = (Shape, Vec<f64>, usize)> {
            (1usize..14, 1usize..14, prop_oneof![Just(1usize), 1usize..8]).prop_flat_map(
                |(nx, ny, nz)| {
                    let shape = Shape::new(nx, ny, nz);
                    let n = shape.len();
                    let cell = prop_oneof![1 => Just(0.0), 3 => 0.01f64..=1.0];
                    (Just(shape), proptest::collection::vec(cell, n), 0..n)
                },
            )
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(300))]
            #[test]
            fn times_are_finite_exactly_where_connected_and_descent_terminates(
                (shape, mut speed, s) in grid()
            ) {
                speed[s] = speed[s].max(0.05);
                let times = arrival_times(shape, 1.0, &speed, &[Source { index: s, time: 0.0 }]);
                let reach = reachable(shape, &speed, s);
                for c in 0..shape.len() {
                    prop_assert_eq!(times[c].is_finite(), reach[c], "cell {:?}", shape.coords(c));
                    prop_assert!(times[c].is_infinite() || times[c] >= 0.0);
                }
                let (si, sj, sk) = shape.coords(s);
                let goal = [si as f64 + 0.5, sj as f64 + 0.5, sk as f64 + 0.5];
                let settings = DescentSettings { max_steps: 100_000, ..DescentSettings::default() };
                let field = Field { shape, times: &times };
                for c in (0..shape.len()).filter(|&c| reach[c]) {
                    let (i, j, k) = shape.coords(c);
                    let start = [i as f64 + 0.3, j as f64 + 0.6, k as f64 + 0.5];
                    let path = descend(shape, &times, start, goal, &settings);
                    let path = path.map_err(|e| TestCaseError::fail(format!("{e} from {start:?}")))?;
                    for p in &path {
                        prop_assert!(field.time_at(*p).is_some(), "{:?} not free", p);
                    }
                }
            }
        }
    }
}
