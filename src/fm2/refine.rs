//! The planning grid when the band spacing needs cells finer than the DEM's: the
//! corridor's box only, resampled from the DEM's bilinear ground, so FM²'s memory and
//! time grow with the corridor's window and not with a refined copy of the whole map.

use crate::terrain::{Map, Obstacle};

use super::{Fm2Error, Fm2Settings, Window};

/// A finer map over the columns of the corridor's box: `factor` planning cells per
/// DEM cell along each axis, its (0, 0) at `offset` in the DEM's frame.
///
/// `factor` is odd and the box starts on a DEM cell edge, so every DEM cell centre is
/// a planning cell centre. The DEM's ground is bilinear between its centres, hence
/// bilinear on each patch between planning centres: the planning map's ground is the
/// DEM's exactly (to rounding), and so are its blocked columns (DESIGN §1.1) and the
/// adherence measured on either.
#[derive(Debug, Clone)]
pub struct PlanningGrid {
    /// The planning map, in its own frame.
    pub map: Map,
    /// Where its (0, 0) lies in the DEM's frame (m).
    pub offset: [f64; 2],
    /// Planning cells per DEM cell along each axis.
    pub factor: usize,
}

impl PlanningGrid {
    /// The planning grid around `polyline` at `s.refine` cells per DEM cell, after
    /// checking that its columns alone (at least one layer each) fit `s.max_cells`.
    pub fn around(map: &Map, polyline: &[[f64; 2]], s: &Fm2Settings) -> Result<Self, Fm2Error> {
        let m = s.refine.max(1);
        let c = map.cell_size();
        let cf = c / m as f64;
        let cols = Window::around(map, polyline, s.corridor_radius_m + c);
        let (nx, ny) = (cols.shape.nx * m, cols.shape.ny * m);
        let columns = (nx as u64).saturating_mul(ny as u64);
        if columns > s.max_cells {
            return Err(Fm2Error::TooLarge {
                cells: columns,
                limit: s.max_cells,
                cell_m: cf,
            });
        }
        let offset = [cols.i0 as f64 * c, cols.j0 as f64 * c];
        let elevation = (0..nx * ny)
            .map(|n| {
                let x = offset[0] + ((n % nx) as f64 + 0.5) * cf;
                let y = offset[1] + ((n / nx) as f64 + 0.5) * cf;
                map.ground(x, y)
            })
            .collect();
        let layers = map.layers().saturating_mul(m);
        let first = polyline.first().copied().unwrap_or_default();
        let mut fine = Map::new(nx, ny, layers, cf, map.datum(), elevation).map_err(|_| {
            // Only an empty box fails: the polyline lies off the map.
            Fm2Error::LeavesMap {
                x: first[0],
                y: first[1],
            }
        })?;
        let [ex, ey] = fine.extent();
        for o in map.obstacles() {
            let polygon: Vec<[f64; 2]> = o
                .polygon
                .iter()
                .map(|p| [p[0] - offset[0], p[1] - offset[1]])
                .collect();
            let (lo, hi) = crate::terrain::map::bbox(&polygon);
            if hi[0] >= 0.0 && hi[1] >= 0.0 && lo[0] <= ex && lo[1] <= ey {
                fine.add_obstacle(Obstacle {
                    polygon,
                    top_m: o.top_m,
                });
            }
        }
        Ok(Self {
            map: fine,
            offset,
            factor: m,
        })
    }

    /// A DEM-frame x–y point in the planning frame.
    pub fn to_local2(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0] - self.offset[0], p[1] - self.offset[1]]
    }

    /// A DEM-frame point in the planning frame.
    pub fn to_local(&self, p: [f64; 3]) -> [f64; 3] {
        [p[0] - self.offset[0], p[1] - self.offset[1], p[2]]
    }

    /// A planning-frame point in the DEM's frame.
    pub fn to_map(&self, p: [f64; 3]) -> [f64; 3] {
        [p[0] + self.offset[0], p[1] + self.offset[1], p[2]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{synthetic_elevation, SyntheticTerrain};

    fn settings(refine: usize, max_cells: u64) -> Fm2Settings {
        Fm2Settings {
            flight_level_m: 10.0,
            p1: 0.5,
            p2: 1.3,
            corridor_radius_m: 10.0,
            w_max: 0.5,
            speed_floor: 1e-3,
            max_cells,
            refine,
            max_climb_deg: None,
        }
    }

    fn mountains() -> Map {
        let t = SyntheticTerrain::default();
        let e = synthetic_elevation(&t);
        let mut map = Map::new(t.width, t.height, t.layers, t.cell_size_m, 0.0, e).unwrap();
        map.add_obstacle(Obstacle {
            polygon: vec![[402.0, 297.0], [431.0, 297.0], [431.0, 318.0]],
            top_m: map.max_elevation() + 25.0,
        });
        map
    }

    /// The planning map's ground is the DEM's bilinear ground, its free cells lie
    /// above that ground everywhere over them, and every cell free on the DEM's grid
    /// is free on the planning grid (finer columns and layers only ever block less).
    #[test]
    fn the_planning_grid_has_the_dems_ground_and_no_less_free_space() {
        let map = mountains();
        let line = [[300.0, 250.0], [700.0, 330.0], [650.0, 420.0]];
        let grid = PlanningGrid::around(&map, &line, &settings(3, u64::MAX)).unwrap();
        let fine = &grid.map;
        let c = map.cell_size();
        assert_eq!(grid.factor, 3);
        assert!((fine.cell_size() - c / 3.0).abs() < 1e-12);
        // The DEM columns within the corridor radius plus a cell (20 m) of the line's box.
        assert_eq!(grid.offset, [280.0, 230.0]);
        let [ex, ey] = fine.extent();
        let cf = fine.cell_size();
        let steps = 240;
        let mut worst = 0.0f64;
        for a in 0..=steps {
            for b in 0..=steps {
                // Inside the outermost planning centres, where the planning map's
                // ground is interpolated and not held flat.
                let x = cf / 2.0 + (ex - cf) * a as f64 / steps as f64;
                let y = cf / 2.0 + (ey - cf) * b as f64 / steps as f64;
                let [mx, my, _] = grid.to_map([x, y, 0.0]);
                let g = map.ground(mx, my);
                worst = worst.max((fine.ground(x, y) - g).abs());
                let (i, j) = ((x / cf) as usize, (y / cf) as usize);
                let bottom = fine.datum() + fine.blocked_layers(i, j) as f64 * cf;
                assert!(
                    g <= bottom + 1e-9,
                    "ground {g} above the free cells at {x}, {y}"
                );
                let (mi, mj) = ((mx / c) as usize, (my / c) as usize);
                let coarse_bottom = map.datum() + map.blocked_layers(mi, mj) as f64 * c;
                assert!(
                    bottom <= coarse_bottom + 1e-9,
                    "{x}, {y}: {bottom} > {coarse_bottom}"
                );
            }
        }
        assert!(worst < 1e-9, "largest ground difference {worst} m");
        // The obstacle blocks the planning columns under it up to its top's layer.
        let (i, j) = ((420.0 - grid.offset[0]) / cf, (302.0 - grid.offset[1]) / cf);
        let top = map.obstacles()[0].top_m;
        let bottom = fine.blocked_layers(i as usize, j as usize) as f64 * cf + fine.datum();
        assert!(bottom > top && bottom <= top + cf, "{bottom} vs top {top}");
    }

    #[test]
    fn a_planning_grid_over_the_cell_limit_is_refused_naming_the_limit() {
        let map = mountains();
        let line = [[300.0, 250.0], [700.0, 330.0]];
        let Err(err) = PlanningGrid::around(&map, &line, &settings(9, 10_000)) else {
            panic!("a planning grid over the limit was built");
        };
        match err {
            Fm2Error::TooLarge {
                cells,
                limit,
                cell_m,
            } => {
                let cols = Window::around(&map, &line, 20.0);
                assert_eq!(cells, (cols.shape.nx * cols.shape.ny * 81) as u64);
                assert_eq!(limit, 10_000);
                assert!((cell_m - 10.0 / 9.0).abs() < 1e-12);
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().contains("FM² cell limit of 10000"), "{err}");
    }
}
