//! Waypoints from the dense FM² path: 3D Douglas–Peucker with a guard that keeps each
//! simplified segment in free space and at the flight level.
//!
//! The dense path has a point every half cell or less: thousands of points, more
//! than an autopilot's mission store holds and far more than it needs. Douglas–Peucker
//! keeps the points that the path's shape needs within a tolerance. Cutting a
//! corner can still clip a ridge or sag below the flight level between two points
//! that are themselves fine, so each candidate segment is also sampled against the
//! map, and split at its farthest point when a sample fails.

use serde::{Deserialize, Serialize};

use crate::control::{Cancelled, Control};
use crate::geometry::{dist2, dist3, distance_to_segment};
use crate::terrain::Map;

/// The default tolerance as a fraction of the cell size: a quarter cell (2.5 m on the
/// paper's 10 m grid), well below the flight level's layer.
pub const DEFAULT_TOLERANCE_CELLS: f64 = 0.25;

/// Candidate segments are sampled this many cells apart (and at both ends).
const SAMPLE_STEP_CELLS: f64 = 0.25;

/// The default tolerance (m) on a grid of `cell_size_m` cells.
pub fn default_tolerance(cell_size_m: f64) -> f64 {
    DEFAULT_TOLERANCE_CELLS * cell_size_m
}

/// The simplified path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Waypoints {
    /// The waypoints, [x, y, z] in metres in the local frame (z in the map's vertical
    /// datum); the first and last are the dense path's ends.
    pub points: Vec<[f64; 3]>,
    /// Index of each waypoint in the dense path.
    pub path_indices: Vec<usize>,
    /// Points of the dense path.
    pub dense_points: usize,
    /// The tolerance used (m).
    pub tolerance_m: f64,
    /// Worst 3D distance of a dense point from the simplified polyline (m), measured
    /// to the segment that replaces it: an upper bound of the distance to the whole
    /// polyline, and never above `tolerance_m`.
    pub max_deviation_m: f64,
    /// Segments between waypoints that are neighbours on the dense path and cross a
    /// blocked cell: the dense path's own step does (the planner guarantees free
    /// points, not free steps), and no simplification can help there. 0 when every
    /// segment is in free space.
    pub blocked_steps: usize,
    /// Ground height under the first waypoint (m, the map's datum): the home position
    /// of the mission files, and the reference of relative altitudes. `None` for an
    /// empty path.
    pub home_ground_m: Option<f64>,
}

/// Simplify `path` (flown `flight_level_m` above the ground of `map`) to waypoints
/// no farther than `tolerance_m` from it in 3D.
///
/// A segment between two kept points is accepted when every dense point between them
/// lies within the tolerance, when every grid cell it crosses is free (walked cell by
/// cell, exactly), and when samples along it every quarter cell have a flight-level
/// error |z − (ground + level)| at most the nearest dense point's error plus the
/// tolerance. Otherwise it is split: at the dense point farthest from it when too
/// far, else at the dense point nearest to where it fails. Segments between
/// neighbouring dense points are the path itself and always accepted (those that
/// cross a blocked cell are counted in [`Waypoints::blocked_steps`]).
///
/// A negative or NaN tolerance counts as 0. Never panics: an empty path gives no
/// waypoints, a one-point path one.
///
/// ```
/// use fm2cover::export::waypoints::simplify_path;
/// use fm2cover::terrain::Map;
///
/// let map = Map::new(20, 5, 10, 10.0, 0.0, vec![0.0; 100]).unwrap();
/// let line: Vec<[f64; 3]> = (0..=30).map(|k| [10.0 + 5.0 * k as f64, 25.0, 10.0]).collect();
/// let w = simplify_path(&map, &line, 10.0, 2.5);
/// assert_eq!(w.points, vec![line[0], line[30]]);
/// ```
pub fn simplify_path(
    map: &Map,
    path: &[[f64; 3]],
    flight_level_m: f64,
    tolerance_m: f64,
) -> Waypoints {
    // A fresh control is never cancelled; were it, every point would be kept.
    simplify(
        map,
        path,
        flight_level_m,
        tolerance_m,
        true,
        &Control::new(),
    )
    .unwrap_or_else(|Cancelled| every_point(map, path, tolerance_m))
}

/// [`simplify_path`], polling `control` before each split (a flown path of a
/// million points takes seconds).
pub fn simplify_path_in(
    map: &Map,
    path: &[[f64; 3]],
    flight_level_m: f64,
    tolerance_m: f64,
    control: &Control,
) -> Result<Waypoints, Cancelled> {
    simplify(map, path, flight_level_m, tolerance_m, true, control)
}

/// Every point of `path` as a waypoint: the simplification that leaves nothing out.
fn every_point(map: &Map, path: &[[f64; 3]], tolerance_m: f64) -> Waypoints {
    Waypoints {
        points: path.to_vec(),
        path_indices: (0..path.len()).collect(),
        dense_points: path.len(),
        tolerance_m: tolerance_m.max(0.0),
        max_deviation_m: 0.0,
        blocked_steps: 0,
        home_ground_m: path.first().map(|p| map.ground(p[0], p[1])),
    }
}

/// Waypoints of `path` when its last `shared` points are the last ones of
/// `old_path`, already simplified to `old` (a replan splices a new head onto the
/// old path): the head is simplified up to the first old waypoint in the shared
/// tail, and the old waypoints from there on are kept after a check on `map`.
///
/// Gives what [`simplify_path`] guarantees: every kept old segment is walked again
/// cell by cell on `map` (which may hold new obstacles), and the deviation of its
/// dense points is measured again. The ground is the same in both maps, so the
/// flight-level samples still hold. Any kept segment that is no longer free, or an
/// `old` made for another path or tolerance, gives the whole [`simplify_path`].
pub fn splice(
    map: &Map,
    path: &[[f64; 3]],
    shared: usize,
    old_path: &[[f64; 3]],
    old: &Waypoints,
    flight_level_m: f64,
    tolerance_m: f64,
) -> Waypoints {
    let full = || simplify_path(map, path, flight_level_m, tolerance_m);
    let (n, old_len) = (path.len(), old_path.len());
    let shared = shared.min(n).min(old_len);
    let same_old = old.dense_points == old_len
        && old.tolerance_m == tolerance_m.max(0.0)
        && old.path_indices.len() == old.points.len()
        && old.path_indices.last() == Some(&(old_len.wrapping_sub(1)));
    if shared == 0 || !same_old {
        return full();
    }
    let tail = old_len - shared;
    let Some(q) = old.path_indices.iter().position(|&k| k >= tail) else {
        return full();
    };
    let to_new = |k: usize| n - shared + (k - tail);
    let mut max_deviation = 0.0f64;
    let mut blocked_steps = 0;
    for w in old.path_indices[q..].windows(2) {
        let (i, j) = (w[0], w[1]);
        let (a, b) = (old_path[i], old_path[j]);
        if first_blocked(map, a, b).is_some() {
            if j != i + 1 {
                return full();
            }
            blocked_steps += 1;
        }
        for p in &old_path[i + 1..j] {
            max_deviation = max_deviation.max(distance_to_segment(*p, a, b));
        }
    }
    let mut out = simplify_path(
        map,
        &path[..=to_new(old.path_indices[q])],
        flight_level_m,
        tolerance_m,
    );
    out.points.extend_from_slice(&old.points[q + 1..]);
    out.path_indices
        .extend(old.path_indices[q + 1..].iter().map(|&k| to_new(k)));
    out.dense_points = n;
    out.max_deviation_m = out.max_deviation_m.max(max_deviation);
    out.blocked_steps += blocked_steps;
    out
}

/// Douglas–Peucker, with or without the map guard (without: for the tests to show
/// what the guard changes).
fn simplify(
    map: &Map,
    path: &[[f64; 3]],
    flight_level_m: f64,
    tolerance_m: f64,
    guarded: bool,
    control: &Control,
) -> Result<Waypoints, Cancelled> {
    let tolerance = tolerance_m.max(0.0);
    let n = path.len();
    let home_ground_m = path.first().map(|p| map.ground(p[0], p[1]));
    if n < 2 {
        return Ok(every_point(map, path, tolerance));
    }
    let level_error = |p: &[f64; 3]| (p[2] - (map.ground(p[0], p[1]) + flight_level_m)).abs();
    let errors: Vec<f64> = path.iter().map(level_error).collect();
    let step = (SAMPLE_STEP_CELLS * map.cell_size()).max(1e-6);

    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut max_deviation = 0.0f64;
    let mut blocked_steps = 0;
    // Explicit stack: a pathological path could nest as deep as it is long.
    let mut stack = vec![(0usize, n - 1)];
    while let Some((i, j)) = stack.pop() {
        control.checkpoint()?;
        if j <= i + 1 {
            blocked_steps +=
                usize::from(j == i + 1 && first_blocked(map, path[i], path[j]).is_some());
            continue;
        }
        let (a, b) = (path[i], path[j]);
        let (far, far_d) = (i + 1..j)
            .map(|k| (k, distance_to_segment(path[k], a, b)))
            .fold((i + 1, -1.0), |best, c| if c.1 > best.1 { c } else { best });
        let failure = if far_d > tolerance {
            Some(far)
        } else if guarded {
            first_failure(map, &path[i..=j], &errors[i..=j], step, tolerance, |p| {
                level_error(&p)
            })
            .map(|k| (i + k).clamp(i + 1, j - 1))
        } else {
            None
        };
        match failure {
            None => max_deviation = max_deviation.max(far_d),
            Some(split) => {
                keep[split] = true;
                stack.push((split, j));
                stack.push((i, split));
            }
        }
    }
    let path_indices: Vec<usize> = (0..n).filter(|&k| keep[k]).collect();
    Ok(Waypoints {
        points: path_indices.iter().map(|&k| path[k]).collect(),
        path_indices,
        dense_points: n,
        tolerance_m: tolerance,
        max_deviation_m: max_deviation,
        blocked_steps,
        home_ground_m,
    })
}

/// Where the chord from `dense[0]` to its last point first enters a blocked cell or
/// leaves the flight level, as the index of the dense point nearest to that place
/// across the ground; `None` when it passes. Free space is checked exactly, cell by
/// cell; the flight level at samples every `step` metres, each against the error of
/// its nearest dense point (the flight level is a function of x–y).
fn first_failure(
    map: &Map,
    dense: &[[f64; 3]],
    dense_errors: &[f64],
    step: f64,
    tolerance: f64,
    level_error: impl Fn([f64; 3]) -> f64,
) -> Option<usize> {
    let (a, b) = (dense[0], dense[dense.len() - 1]);
    let at = |t: f64| {
        [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            a[2] + t * (b[2] - a[2]),
        ]
    };
    let nearest = |p: [f64; 3]| {
        dense
            .iter()
            .enumerate()
            .map(|(k, q)| (k, dist2([q[0], q[1]], [p[0], p[1]])))
            .fold(
                (0, f64::INFINITY),
                |best, c| if c.1 < best.1 { c } else { best },
            )
            .0
    };
    if let Some(t) = first_blocked(map, a, b) {
        return Some(nearest(at(t)));
    }
    let samples = (dist3(a, b) / step).ceil().max(1.0) as usize;
    (0..=samples).find_map(|s| {
        let p = at(s as f64 / samples as f64);
        let k = nearest(p);
        (level_error(p) > dense_errors[k] + tolerance).then_some(k)
    })
}

/// The parameter t ∈ [0, 1] where the segment a–b enters its first blocked (or
/// off-grid) cell, walking the cells it crosses (Amanatides & Woo's traversal);
/// `None` when every cell is free. Through an edge or a corner both neighbours are
/// visited, so touching a blocked cell counts.
pub fn first_blocked(map: &Map, a: [f64; 3], b: [f64; 3]) -> Option<f64> {
    if !a.iter().chain(&b).all(|v| v.is_finite()) {
        return Some(0.0);
    }
    let c = map.cell_size();
    let grid = |p: [f64; 3]| [p[0] / c, p[1] / c, (p[2] - map.datum()) / c];
    let (ga, gb) = (grid(a), grid(b));
    let mut cell = ga.map(|v| v.floor() as i64);
    let end = gb.map(|v| v.floor() as i64);
    let mut step = [0i64; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for k in 0..3 {
        let d = gb[k] - ga[k];
        if d != 0.0 {
            step[k] = if d > 0.0 { 1 } else { -1 };
            let boundary = if d > 0.0 { cell[k] + 1 } else { cell[k] } as f64;
            t_max[k] = (boundary - ga[k]) / d;
            t_delta[k] = 1.0 / d.abs();
        }
    }
    let free = |cell: [i64; 3]| {
        // Bounds first: `is_free` indexes the columns.
        cell.iter().all(|&v| v >= 0)
            && (cell[0] as usize) < map.width()
            && (cell[1] as usize) < map.height()
            && map.is_free(cell[0] as usize, cell[1] as usize, cell[2] as usize)
    };
    let crossings: i64 = (0..3).map(|k| (end[k] - cell[k]).abs()).sum();
    let mut t = 0.0;
    for _ in 0..=crossings {
        if !free(cell) {
            return Some(t);
        }
        if cell == end {
            break;
        }
        let k = (0..3)
            .min_by(|&x, &y| t_max[x].total_cmp(&t_max[y]))
            .unwrap_or(0);
        t = t_max[k].min(1.0);
        cell[k] += step[k];
        t_max[k] += t_delta[k];
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_map() -> Map {
        Map::new(40, 10, 20, 10.0, 0.0, vec![50.0; 400]).unwrap()
    }

    #[test]
    fn a_cancelled_control_stops_the_simplification() {
        let map = flat_map();
        let line: Vec<[f64; 3]> = (0..=60)
            .map(|k| [10.0 + 5.0 * k as f64, 50.0, 60.0])
            .collect();
        let stop = Control::new();
        stop.cancel();
        assert_eq!(
            simplify_path_in(&map, &line, 10.0, 2.5, &stop),
            Err(Cancelled)
        );
        let w = simplify_path_in(&map, &line, 10.0, 2.5, &Control::new()).unwrap();
        assert_eq!(w, simplify_path(&map, &line, 10.0, 2.5));
    }

    #[test]
    fn a_spliced_path_keeps_the_old_waypoints_of_its_tail_while_they_stay_free() {
        let map = ridge_map();
        // The old path crosses the ridge; a new head joins it at the ridge's foot.
        let old: Vec<[f64; 3]> = (0..=140)
            .map(|k| {
                let x = 20.0 + 2.5 * k as f64;
                [x, 45.0, map.ground(x, 45.0) + 10.0]
            })
            .collect();
        let mut old_w = simplify_path(&map, &old, 10.0, 2.5);
        let tail = 40;
        // One more old waypoint in the tail than simplifying needs: still valid, and
        // the mark that the tail's waypoints were kept rather than recomputed.
        let extra = old_w.path_indices.iter().position(|&k| k > 120).unwrap();
        assert!(old_w.path_indices[extra - 1] < 119);
        old_w.path_indices.insert(extra, 119);
        old_w.points.insert(extra, old[119]);
        let mut path: Vec<[f64; 3]> = (0..10)
            .map(|k| [30.0 + 5.0 * k as f64, 75.0 - 3.0 * k as f64, 60.0])
            .collect();
        path.extend_from_slice(&old[tail..]);
        let shared = old.len() - tail;
        let w = splice(&map, &path, shared, &old, &old_w, 10.0, 2.5);
        let full = simplify_path(&map, &path, 10.0, 2.5);
        let at = |k: usize| k - tail + 10;
        assert!(w.path_indices.contains(&at(119)) && !full.path_indices.contains(&at(119)));
        // Apart from it, the same as simplifying the whole new path.
        let mut without = w.clone();
        let n = without
            .path_indices
            .iter()
            .position(|&k| k == at(119))
            .unwrap();
        without.path_indices.remove(n);
        without.points.remove(n);
        assert_eq!(without.path_indices, full.path_indices);
        assert_eq!(without.points, full.points);
        assert_eq!(
            (w.dense_points, w.blocked_steps),
            (path.len(), full.blocked_steps)
        );
        assert!(w.max_deviation_m <= 2.5);
        // A new obstacle across the tail's long segment: the tail is simplified again.
        let mut blocked = map.clone();
        blocked.add_obstacle(crate::terrain::Obstacle {
            polygon: vec![[300.0, 0.0], [305.0, 0.0], [305.0, 100.0], [300.0, 100.0]],
            top_m: 200.0,
        });
        let w = splice(&blocked, &path, shared, &old, &old_w, 10.0, 2.5);
        assert_eq!(w, simplify_path(&blocked, &path, 10.0, 2.5));
        // Waypoints of another path are not used.
        let other = simplify_path(&map, &old[..100], 10.0, 2.5);
        let w = splice(&map, &path, shared, &old, &other, 10.0, 2.5);
        assert_eq!(w, simplify_path(&map, &path, 10.0, 2.5));
    }

    /// A map with a ridge across x ≈ 200 m: ground 50 m, the ridge's centre column 120 m.
    fn ridge_map() -> Map {
        let (w, h) = (40, 10);
        let elevation = (0..w * h)
            .map(|k| if k % w == 20 { 120.0 } else { 50.0 })
            .collect();
        Map::new(w, h, 20, 10.0, 0.0, elevation).unwrap()
    }

    /// A climb with bumps: ground 50 + x + 20·sin(2πx / 100 m), where the bumps'
    /// crests (the path's sharpest bends) lie on a 45° slope.
    fn bumpy_climb_map() -> Map {
        let (w, h) = (40, 10);
        let elevation = (0..w * h)
            .map(|k| {
                let x = ((k % w) as f64 + 0.5) * 10.0;
                50.0 + x + 20.0 * (2.0 * std::f64::consts::PI * x / 100.0).sin()
            })
            .collect();
        Map::new(w, h, 55, 10.0, 0.0, elevation).unwrap()
    }

    /// A dense path along y = 45 m at `level` above the ground, a point every 2 m,
    /// raised to each column's first free height as the planner does.
    fn following(map: &Map, level: f64, x_max: f64) -> Vec<[f64; 3]> {
        let c = map.cell_size();
        (0..)
            .map(|k| 30.0 + 2.0 * k as f64)
            .take_while(|&x| x <= x_max)
            .map(|x| {
                // Free over this point's neighbours too, so no dense segment cuts a corner.
                let free = [x - 2.0, x, x + 2.0]
                    .map(|v| map.blocked_layers((v / c) as usize, 4) as f64 * c)
                    .into_iter()
                    .fold(0.0, f64::max);
                [
                    x,
                    45.0,
                    (map.ground(x, 45.0) + level).max(map.datum() + free + 0.5),
                ]
            })
            .collect()
    }

    fn along(s: &[[f64; 3]], t: f64) -> [f64; 3] {
        [0, 1, 2].map(|c| s[0][c] + t * (s[1][c] - s[0][c]))
    }

    #[test]
    fn empty_and_one_point_paths_simplify_to_themselves() {
        let map = flat_map();
        let w = simplify_path(&map, &[], 10.0, 2.5);
        assert!(w.points.is_empty() && w.path_indices.is_empty());
        assert_eq!(w.home_ground_m, None);
        let p = [[100.0, 50.0, 60.0]];
        let w = simplify_path(&map, &p, 10.0, 2.5);
        assert_eq!(w.points, p.to_vec());
        assert_eq!(w.path_indices, vec![0]);
        assert_eq!(w.home_ground_m, Some(50.0));
        assert_eq!(w.max_deviation_m, 0.0);
    }

    #[test]
    fn a_straight_dense_line_simplifies_to_its_two_ends() {
        let map = flat_map();
        let line = following(&map, 10.0, 370.0);
        let w = simplify_path(&map, &line, 10.0, default_tolerance(map.cell_size()));
        assert_eq!(w.points, vec![line[0], line[line.len() - 1]]);
        assert_eq!(w.path_indices, vec![0, line.len() - 1]);
        assert!(w.max_deviation_m < 1e-9, "{}", w.max_deviation_m);
        assert_eq!(w.dense_points, line.len());
    }

    #[test]
    fn a_bad_tolerance_counts_as_zero_and_keeps_every_bend() {
        let map = flat_map();
        let zig: Vec<[f64; 3]> = (0..20)
            .map(|k| [20.0 + 10.0 * k as f64, 40.0 + 5.0 * (k % 2) as f64, 60.0])
            .collect();
        for tol in [f64::NAN, -1.0, 0.0] {
            let w = simplify_path(&map, &zig, 10.0, tol);
            assert_eq!(w.tolerance_m, 0.0);
            assert_eq!(w.points, zig);
        }
    }

    #[test]
    fn over_a_ridge_a_huge_tolerance_still_keeps_every_segment_free() {
        let map = ridge_map();
        let path = following(&map, 10.0, 370.0);
        assert!(path.iter().all(|p| map.is_free_point(*p)));
        let tol = 100.0;
        // Douglas–Peucker alone keeps the two ends and flies through the ridge.
        let bare = simplify(&map, &path, 10.0, tol, false, &Control::new()).unwrap();
        assert_eq!(bare.points.len(), 2);
        assert!(!(0..=100).all(|k| map.is_free_point(along(&bare.points, k as f64 / 100.0))));
        let w = simplify_path(&map, &path, 10.0, tol);
        assert!(w.points.len() > 2, "{:?}", w.points);
        for s in w.points.windows(2) {
            let steps = (dist3(s[0], s[1]) / 0.5).ceil() as usize;
            for k in 0..=steps {
                let p = along(s, k as f64 / steps as f64);
                assert!(map.is_free_point(p), "{p:?} on {s:?} is blocked");
            }
        }
        assert!(w.max_deviation_m <= tol);
        assert_eq!(w.points[0], path[0]);
        assert_eq!(w.points.last(), path.last());
    }

    #[test]
    fn on_a_bumpy_climb_the_level_guard_keeps_every_segment_within_the_tolerance() {
        let map = bumpy_climb_map();
        let level = 40.0;
        let path = following(&map, level, 370.0);
        let level_error = |p: [f64; 3]| (p[2] - map.ground(p[0], p[1]) - level).abs();
        // The dense path is free and exactly at the flight level.
        assert!(path
            .iter()
            .all(|p| map.is_free_point(*p) && level_error(*p) < 1e-9));
        let tol = 3.0;
        let worst = |w: &Waypoints| {
            w.points
                .windows(2)
                .flat_map(|s| (0..=50).map(move |k| along(s, k as f64 / 50.0)))
                .map(level_error)
                .fold(0.0, f64::max)
        };
        // On a slope a chord's vertical error exceeds its 3D distance.
        let bare = simplify(&map, &path, level, tol, false, &Control::new()).unwrap();
        assert!(worst(&bare) > tol, "{}", worst(&bare));
        let w = simplify_path(&map, &path, level, tol);
        assert!(worst(&w) <= tol + 1e-9, "{}", worst(&w));
        assert!(w.max_deviation_m <= tol);
        assert!(w.points.len() > bare.points.len());
        assert!(
            w.points.len() * 5 < path.len(),
            "{} of {}",
            w.points.len(),
            path.len()
        );
    }
}
