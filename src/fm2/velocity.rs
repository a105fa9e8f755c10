//! The velocity map W of FM² and Algorithm 1's flight-level imposition.

use crate::control::Cancelled;
use crate::fmm::{EikonalSolver, FastMarching, Order, Problem, Shape, Source};
use crate::terrain::Map;

use super::ceiling::{column_ceilings, reach_columns};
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
/// window's columns. Cells above each column's ceiling ([`column_ceilings`]) are left
/// at 0 too: the wave need not fill the window's whole height over valleys.
pub fn flight_level_speeds(
    map: &Map,
    window: &Window,
    w2: &[f64],
    level_m: f64,
    p1: f64,
    p2: f64,
    floor: f64,
) -> Vec<f64> {
    let reach = reach_columns(map.cell_size());
    let ceilings = column_ceilings(map, window, w2, level_m, reach);
    speeds_under(map, window, w2, level_m, [p1, p2, floor], Some(&ceilings))
}

/// [`flight_level_speeds`] under the given ceilings (first map layer left at 0 per
/// column), or up to the window's top with `None`.
fn speeds_under(
    map: &Map,
    window: &Window,
    w2: &[f64],
    level_m: f64,
    [p1, p2, floor]: [f64; 3],
    ceilings: Option<&[usize]>,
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
            let ceiling = ceilings.map_or(window.k0 + nz, |c| c[i + nx * j]);
            for k in first..ceiling {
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

    /// The ceilings leave the arrival times on every column's flight layer and the
    /// descended path as the whole window gives them, on two terrains with the
    /// example's area and others' angles, while solving on far fewer cells.
    #[test]
    fn ceilings_keep_the_flight_layer_times_and_the_path_on_fewer_cells() {
        use crate::fmm::{self, DescentSettings};
        use crate::terrain::{synthetic_elevation, SyntheticTerrain};
        let area = crate::examples::paper()
            .area
            .polygon
            .expect("the example's area");
        for (seed, alpha) in [(7, 349.5), (42, 270.0), (21, 30.0)] {
            let t = SyntheticTerrain {
                seed,
                ..SyntheticTerrain::default()
            };
            let elevation = synthetic_elevation(&t);
            let map = Map::new(t.width, t.height, t.layers, 10.0, 0.0, elevation).unwrap();
            let line = crate::coverage::zigzag(&area, alpha, 80.0).polyline(2.0);
            let cols = Window::around(&map, &line, 30.0);
            let (wx, wy) = (cols.shape.nx, cols.shape.ny);
            let mask =
                crate::fm2::corridor_mask(wx, wy, 10.0, &cols.local_polyline(&map, &line), 20.0);
            let win = cols.with_layers_for(&map, &mask, 10.0);
            let w2 = velocity_2d(&mask, wx, wy, 10.0, 0.5, &|| false).unwrap();
            let settings = [0.5, 1.3, 1e-3];
            let whole = speeds_under(&map, &win, &w2, 10.0, settings, None);
            let capped = flight_level_speeds(&map, &win, &w2, 10.0, 0.5, 1.3, 1e-3);
            let free = |v: &[f64]| v.iter().filter(|s| **s > 0.0).count();
            assert!(
                (free(&capped) as f64) < 0.8 * free(&whole) as f64,
                "seed {seed}: {} of {} cells",
                free(&capped),
                free(&whole)
            );
            let last = *line.last().unwrap();
            let goal = crate::fm2::flight_point(&map, last, 10.0).unwrap();
            let g = win.to_grid(&map, goal);
            let times = |speed: &[f64]| {
                let src = fmm::point_source(
                    win.shape,
                    10.0,
                    speed,
                    [g[0] * 10.0, g[1] * 10.0, g[2] * 10.0],
                );
                fmm::arrival_times(win.shape, 10.0, speed, &src)
            };
            let (a, b) = (times(&whole), times(&capped));
            let mut worst = 0.0f64;
            for (n, &inside) in mask.iter().enumerate() {
                let (i, j) = (win.i0 + n % wx, win.j0 + n / wx);
                let Some(k) = map.flight_layer(i, j, 10.0).filter(|_| inside) else {
                    continue;
                };
                let c = win.index((i, j, k)).unwrap();
                assert!(
                    a[c].is_finite() && b[c].is_finite(),
                    "seed {seed} ({i}, {j})"
                );
                worst = worst.max((b[c] - a[c]).abs() / a[c].max(1.0));
            }
            assert!(
                worst < 1e-6,
                "seed {seed}: flight-layer times differ by {worst}"
            );
            let start = crate::fm2::flight_point(&map, line[0], 10.0).unwrap();
            let s0 = win.to_grid(&map, start);
            let path =
                |t: &[f64]| fmm::descend(win.shape, t, s0, g, &DescentSettings::default()).unwrap();
            let (pa, pb) = (path(&a), path(&b));
            let lift = |p: [f64; 3]| win.to_metres(&map, p);
            let pa: Vec<[f64; 3]> = pa.into_iter().map(lift).collect();
            let dev = pb
                .into_iter()
                .map(|q| crate::geometry::distance_to_polyline(lift(q), &pa))
                .fold(0.0f64, f64::max);
            assert!(dev < 0.01, "seed {seed}: the path moves by {dev} m");
        }
    }
}
