//! The classic FM² in the plane (the seed's Fig. 4, Garrido et al.): a way between
//! two points around blocked cells, for a detour that leaves the zigzag's corridor.
//!
//! W is the distance to the nearest blocked cell (a 2D FMM from all of them),
//! saturated: W = min(1, d / d_sat). Unsaturated, the path keeps to the middle of the
//! free space, as far from every obstacle as the window allows, and a wide window
//! makes a long detour; saturated, it keeps about d_sat of room where it can and is
//! otherwise the shortest way (the saturated variant of FM² in the robotics
//! literature). The arrival times from the goal over W, and the gradient descent
//! from the start, are FM²'s own.

use crate::control::Cancelled;
use crate::fmm::{
    self, DescentSettings, EikonalSolver, FastMarching, Order, Problem, Shape, Source,
};

/// A planar grid of columns: `nx × ny` cells of `cell` metres, row-major, `true` where
/// the detour may not pass.
#[derive(Debug, Clone, Copy)]
pub struct Blocked<'a> {
    /// Columns along x.
    pub nx: usize,
    /// Columns along y.
    pub ny: usize,
    /// The cell's edge (m).
    pub cell: f64,
    /// Row-major, `nx × ny`.
    pub cells: &'a [bool],
}

/// The way from `start` to `goal` (metres in the grid's frame, its south-west corner
/// at 0) around the blocked cells, its points at most half a cell apart; `None` when
/// either lies in a blocked cell or outside the grid, or no way joins them.
/// `saturation_m` is d_sat.
pub fn around(
    grid: Blocked<'_>,
    start: [f64; 2],
    goal: [f64; 2],
    saturation_m: f64,
    cancel: &dyn Fn() -> bool,
) -> Result<Option<Vec<[f64; 2]>>, Cancelled> {
    let Blocked {
        nx,
        ny,
        cell,
        cells,
    } = grid;
    let shape = Shape::new(nx, ny, 1);
    if shape.is_empty() || cells.len() != shape.len() {
        return Ok(None);
    }
    let speed = speeds(grid, saturation_m, cancel)?;
    let index = |p: [f64; 2]| {
        let (i, j) = ((p[0] / cell).floor(), (p[1] / cell).floor());
        let inside = i >= 0.0 && j >= 0.0 && (i as usize) < nx && (j as usize) < ny;
        inside
            .then(|| i as usize + nx * j as usize)
            .filter(|n| !cells[*n])
    };
    let (Some(from), Some(_)) = (index(start), index(goal)) else {
        return Ok(None);
    };
    let sources = fmm::point_source(shape, cell, &speed, [goal[0], goal[1], 0.0]);
    let times = fmm::arrival_times_cancellable(shape, cell, &speed, &sources, Some(from), cancel)?;
    if !times[from].is_finite() {
        return Ok(None);
    }
    let grid_units = |p: [f64; 2]| [p[0] / cell, p[1] / cell, 0.5];
    let settings = DescentSettings {
        max_steps: 40 * (nx + ny) + 20 * nx * ny,
        ..DescentSettings::default()
    };
    let Ok(path) = fmm::descend(
        shape,
        &times,
        grid_units(start),
        grid_units(goal),
        &settings,
    ) else {
        return Ok(None);
    };
    let mut points: Vec<[f64; 2]> = path.iter().map(|q| [q[0] * cell, q[1] * cell]).collect();
    if let Some(p) = points.first_mut() {
        *p = start;
    }
    if let Some(p) = points.last_mut() {
        *p = goal;
    }
    Ok(Some(points))
}

/// W: min(1, d / d_sat) from the distance d to the nearest blocked cell, 0 on blocked
/// cells, 1 everywhere when nothing is blocked.
fn speeds(
    grid: Blocked<'_>,
    saturation_m: f64,
    cancel: &dyn Fn() -> bool,
) -> Result<Vec<f64>, Cancelled> {
    let Blocked {
        nx,
        ny,
        cell,
        cells,
    } = grid;
    let shape = Shape::new(nx, ny, 1);
    let sources: Vec<Source> = cells
        .iter()
        .enumerate()
        .filter(|(_, b)| **b)
        .map(|(index, _)| Source { index, time: 0.0 })
        .collect();
    let unit = vec![1.0; shape.len()];
    // First order, as for the corridor's W: the sources fill regions, whose fronts
    // leave as plane waves that the first-order update gets exact along the axes.
    let problem = Problem {
        shape,
        h: cell,
        speed: &unit,
        sources: &sources,
    };
    let d = FastMarching::with_order(Order::First).solve(&problem, None, cancel)?;
    let sat = saturation_m.max(cell);
    Ok(d.iter()
        .zip(cells)
        .map(|(d, b)| match (*b, d.is_finite()) {
            (true, _) => 0.0,
            (false, true) => (d / sat).min(1.0),
            (false, false) => 1.0,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::length2;

    /// A square block of side `side` cells centred in a `n × n` grid.
    fn block(n: usize, side: usize) -> Vec<bool> {
        let lo = (n - side) / 2;
        (0..n * n)
            .map(|k| {
                let (i, j) = (k % n, k / n);
                (lo..lo + side).contains(&i) && (lo..lo + side).contains(&j)
            })
            .collect()
    }

    #[test]
    fn the_way_round_a_block_is_near_the_shortest_and_never_enters_it() {
        // 60 × 60 cells of 10 m, a block of 20 cells (200 m) in the middle; from the
        // west to the east of it.
        let (n, c) = (60, 10.0);
        let cells = block(n, 20);
        let grid = Blocked {
            nx: n,
            ny: n,
            cell: c,
            cells: &cells,
        };
        // A little off the block's centre line: exactly on it the start sits on the
        // ridge of the arrival times behind the block, which the descent follows to
        // the block's face before it turns.
        let (a, b) = ([105.0, 285.0], [495.0, 310.0]);
        let way = around(grid, a, b, 2.0 * c, &|| false).unwrap().unwrap();
        assert_eq!((way[0], *way.last().unwrap()), (a, b));
        for p in &way {
            let (i, j) = ((p[0] / c) as usize, (p[1] / c) as usize);
            assert!(!cells[i + n * j], "{p:?} in the block");
        }
        // The shortest way round the block's corners (200..400 on both axes), over
        // its top or under its bottom.
        let d = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
        let shortest = [200.0, 400.0]
            .map(|y| d(a, [200.0, y]) + 200.0 + d([400.0, y], b))
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        let len = length2(&way);
        assert!(
            len >= shortest && len <= 1.1 * shortest,
            "{len:.1} m against {shortest:.1} m"
        );
    }

    #[test]
    fn no_way_through_a_wall_across_the_grid() {
        let (n, c) = (30, 10.0);
        let cells: Vec<bool> = (0..n * n).map(|k| k % n == 15).collect();
        let grid = Blocked {
            nx: n,
            ny: n,
            cell: c,
            cells: &cells,
        };
        let way = around(grid, [55.0, 150.0], [255.0, 150.0], 20.0, &|| false).unwrap();
        assert!(way.is_none());
        // A start in the wall is no way either.
        let way = around(grid, [155.0, 150.0], [255.0, 150.0], 20.0, &|| false).unwrap();
        assert!(way.is_none());
    }
}
