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
