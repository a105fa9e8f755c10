//! How high FM² lets the wave climb over each column: a few layers above the highest
//! flight layer nearby, so the arrival times are solved on the cells a path can use
//! rather than on the whole height of the window.
//!
//! The window's top is set by the corridor's highest flight layer (see
//! [`HEADROOM_LAYERS`]); over a valley that leaves tens of free layers above the
//! ground that only slow speeds (w^p2) fill. The wave runs fastest on the flight
//! layer, so the arrival time of a cell near it comes from cells below or beside it,
//! never from those far above: dropping them leaves the times the descent reads
//! unchanged, except where a path would rather bridge a valley wider than the
//! neighbourhood at the height of its rims (docs/DECISIONS.md, "Fast on every area").

use crate::terrain::Map;

use super::window::{Window, HEADROOM_LAYERS};

/// How far (m) a column's neighbours raise its ceiling: a path leaving a ridge for a
/// valley descends over the next columns from the ridge's height. 80 m (8 cells of
/// the paper's 10 m) keeps the example's path bitwise and the bench areas' within a
/// millimetre of the whole window's (docs/DECISIONS.md, "Fast on every area").
pub const CEILING_REACH_M: f64 = 80.0;

/// [`CEILING_REACH_M`] in columns of `cell_m`, at least one.
pub fn reach_columns(cell_m: f64) -> usize {
    ((CEILING_REACH_M / cell_m).ceil() as usize).max(1)
}

/// For each column of `window` (row-major over its columns) with `w2 > 0`, the
/// first map layer above the cells FM² keeps: [`HEADROOM_LAYERS`] above the highest
/// flight layer among the corridor's columns within `reach` columns (a square),
/// capped at the window's top. 0 for columns outside the corridor.
pub fn column_ceilings(
    map: &Map,
    window: &Window,
    w2: &[f64],
    level_m: f64,
    reach: usize,
) -> Vec<usize> {
    let (nx, ny) = (window.shape.nx, window.shape.ny);
    let top = window.k0 + window.shape.nz;
    let flight: Vec<usize> = (0..nx * ny)
        .map(|n| {
            let (i, j) = (window.i0 + n % nx, window.j0 + n / nx);
            if w2[n] > 0.0 {
                map.flight_layer(i, j, level_m).map_or(top, |k| k + 1)
            } else {
                0
            }
        })
        .collect();
    // The square's maximum, separably: along x, then along y.
    let along_x = running_max(&flight, nx, ny, reach, 1, nx);
    let square = running_max(&along_x, ny, nx, reach, nx, 1);
    square
        .iter()
        .zip(w2)
        .map(|(&k, &w)| {
            if w > 0.0 {
                (k + HEADROOM_LAYERS).min(top)
            } else {
                0
            }
        })
        .collect()
}

/// The maximum of `v` within `reach` along one axis: `len` cells a line, `lines`
/// lines, the cell at position p of line l at index p·`step` + l·`stride`. A
/// monotone queue per line: linear whatever the reach.
fn running_max(
    v: &[usize],
    len: usize,
    lines: usize,
    reach: usize,
    step: usize,
    stride: usize,
) -> Vec<usize> {
    let mut out = vec![0; v.len()];
    // Positions whose values decrease from front to back.
    let mut queue = std::collections::VecDeque::with_capacity(2 * reach + 2);
    for l in 0..lines {
        let at = |p: usize| v[p * step + l * stride];
        queue.clear();
        let mut next = 0; // the next position to enter the queue
        for p in 0..len {
            while next < len && next <= p + reach {
                while queue.back().is_some_and(|&q| at(q) <= at(next)) {
                    queue.pop_back();
                }
                queue.push_back(next);
                next += 1;
            }
            while queue.front().is_some_and(|&q| q + reach < p) {
                queue.pop_front();
            }
            out[p * step + l * stride] = queue.front().map_or(0, |&q| at(q));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_running_max_takes_the_square_around_each_cell() {
        // Random values on 13 × 7: the monotone queues against a brute-force square.
        let (nx, ny) = (13, 7);
        let v: Vec<usize> = (0..nx * ny).map(|n| (n * 7919 + 13) % 23).collect();
        for reach in [1, 2, 3, 9] {
            let x = running_max(&v, nx, ny, reach, 1, nx);
            let sq = running_max(&x, ny, nx, reach, nx, 1);
            for j in 0..ny {
                for i in 0..nx {
                    let want = (0..nx * ny)
                        .filter(|n| (n % nx).abs_diff(i) <= reach && (n / nx).abs_diff(j) <= reach)
                        .map(|n| v[n])
                        .max()
                        .unwrap();
                    assert_eq!(sq[i + nx * j], want, "reach {reach} at ({i}, {j})");
                }
            }
        }
    }
}
