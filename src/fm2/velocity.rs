//! The velocity map W of FM² and Algorithm 1's flight-level imposition.

use crate::control::Cancelled;
use crate::fmm::{EikonalSolver, FastMarching, Order, Problem, Shape, Source};
use crate::terrain::Map;

use super::Window;

/// W in 2D: the distance of each corridor cell from the nearest cell outside the
/// corridor (a 2D FMM from all of them), scaled so that the largest is `w_max`
/// (the paper's Fig. 7c–d: fastest on the zigzag's centre line). 0 outside.
///
/// 2D on purpose (DESIGN §1.4): a 3D distance to the ground would make every cell
/// high above the terrain faster than the flight level and pull the path upwards.
///
/// `cancel` is polled during the FMM (a window of millions of columns takes a
/// second); once it returns true, `Err(Cancelled)`.
pub fn velocity_2d(
    mask: &[bool],
    width: usize,
    height: usize,
    cell: f64,
    w_max: f64,
    cancel: &dyn Fn() -> bool,
) -> Result<Vec<f64>, Cancelled> {
    let shape = Shape::new(width, height, 1);
    let sources: Vec<Source> = mask
        .iter()
        .enumerate()
        .filter(|(_, inside)| !**inside)
        .map(|(index, _)| Source { index, time: 0.0 })
        .collect();
    let speed = vec![1.0; width * height];
    // First order on purpose: the sources fill a region, so the fronts leave its
    // boundary as plane waves, which the first-order update gets exact along the
    // axes (h, 2h, 3h …); the second-order update would read two source cells and
    // put the first ring at 2h/3.
    let problem = Problem {
        shape,
        h: cell,
        speed: &speed,
        sources: &sources,
    };
    let mut w = FastMarching::with_order(Order::First).solve(&problem, None, cancel)?;
    let max = w
        .iter()
        .zip(mask)
        .filter(|(t, inside)| **inside && t.is_finite())
        .map(|(t, _)| *t)
        .fold(0.0, f64::max);
    for (v, inside) in w.iter_mut().zip(mask) {
        // A corridor with no outside cell at all (it fills the map) is uniformly fast.
        *v = match (*inside, v.is_finite() && max > 0.0) {
            (false, _) => 0.0,
            (true, true) => w_max * *v / max,
            (true, false) => w_max,
        };
    }
    Ok(w)
}

/// The 3D speeds over `window`: W extruded over the layers, terrain and obstacle
/// cells 0, and Algorithm 1: w^p1 on each column's flight layer, w^p2 elsewhere,
/// clamped below at `floor` so the wave still passes. `w2` is row-major over the
/// window's columns.
pub fn flight_level_speeds(
    map: &Map,
    window: &Window,
    w2: &[f64],
    level_m: f64,
    p1: f64,
    p2: f64,
    floor: f64,
) -> Vec<f64> {
    let Shape { nx, ny, nz } = window.shape;
    let mut w = vec![0.0; nx * ny * nz];
    for j in 0..ny {
        for i in 0..nx {
            let base = w2[i + nx * j];
            if base <= 0.0 {
                continue;
            }
            let (mi, mj) = (window.i0 + i, window.j0 + j);
            let flight = map.flight_layer(mi, mj, level_m);
            let (on, off) = (base.powf(p1).max(floor), base.powf(p2).max(floor));
            let first = map.blocked_layers(mi, mj).max(window.k0);
            for k in first..window.k0 + nz {
                w[window.shape.index(i, j, k - window.k0)] =
                    if Some(k) == flight { on } else { off };
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_peaks_on_the_centre_line_and_vanishes_outside() {
        // A corridor 5 cells wide along x, rows 3..=7 of a 20 × 11 grid.
        let (w, h) = (20, 11);
        let mask: Vec<bool> = (0..w * h).map(|n| (3..=7).contains(&(n / w))).collect();
        let v = velocity_2d(&mask, w, h, 10.0, 0.5, &|| false).unwrap();
        let at = |i: usize, j: usize| v[i + w * j];
        assert_eq!(at(10, 2), 0.0);
        assert!((at(10, 5) - 0.5).abs() < 1e-12, "centre {}", at(10, 5));
        // Distances 10, 20, 30 m across the corridor: speeds 1/3, 2/3 and 1 of w_max.
        assert!((at(10, 3) - 0.5 / 3.0).abs() < 1e-9 && (at(10, 4) - 1.0 / 3.0).abs() < 1e-9);
    }
}
