//! The part of the map FM² works on, so its cost grows with the corridor, not the map.

use crate::fmm::Shape;
use crate::terrain::Map;

/// Layers kept above the highest flight layer of the corridor. The flight layer is
/// the fast one (w^p1 against w^p2), so the path has no reason to climb higher unless
/// something blocks it, and an obstacle's column already has its flight layer above
/// the obstacle's top: the window grows to take it in.
pub const HEADROOM_LAYERS: usize = 4;

/// A box of the map's cells: columns [i0, i0 + nx) × [j0, j0 + ny), layers
/// [k0, k0 + nz). Window indices are local: cell (i, j, k) of the window is cell
/// (i0 + i, j0 + j, k0 + k) of the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First column along x.
    pub i0: usize,
    /// First column along y.
    pub j0: usize,
    /// First layer.
    pub k0: usize,
    /// Cell counts of the window.
    pub shape: Shape,
}

impl Window {
    /// The columns within `reach` metres of the polyline's bounding box, all layers.
    pub fn around(map: &Map, polyline: &[[f64; 2]], reach: f64) -> Self {
        let c = map.cell_size();
        let (lo, hi) = crate::terrain::map::bbox(polyline);
        let span = |lo: f64, hi: f64, n: usize| {
            let a = ((lo - reach) / c).floor().clamp(0.0, n as f64) as usize;
            let b = ((hi + reach) / c).ceil().clamp(0.0, n as f64) as usize;
            (a, b.max(a))
        };
        let (i0, i1) = span(lo[0], hi[0], map.width());
        let (j0, j1) = span(lo[1], hi[1], map.height());
        Self {
            i0,
            j0,
            k0: 0,
            shape: Shape::new(i1 - i0, j1 - j0, map.layers()),
        }
    }

    /// Narrow the layers to those the path can use over the columns of `mask`
    /// (row-major over this window's columns): from the lowest free layer to
    /// [`HEADROOM_LAYERS`] above the highest flight layer.
    pub fn with_layers_for(self, map: &Map, mask: &[bool], level_m: f64) -> Self {
        let (mut lo, mut hi) = (map.layers(), 0);
        for (n, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
            let (i, j) = (self.i0 + n % self.shape.nx, self.j0 + n / self.shape.nx);
            lo = lo.min(map.blocked_layers(i, j));
            if let Some(k) = map.flight_layer(i, j, level_m) {
                hi = hi.max(k);
            }
        }
        if lo >= map.layers() {
            return Self {
                shape: Shape::new(self.shape.nx, self.shape.ny, 1),
                ..self
            };
        }
        let top = (hi + 1 + HEADROOM_LAYERS).min(map.layers()).max(lo + 1);
        Self {
            k0: lo,
            shape: Shape::new(self.shape.nx, self.shape.ny, top - lo),
            ..self
        }
    }

    /// The fewest cells the window [`with_layers_for`](Self::with_layers_for) can
    /// leave over these columns for a corridor around `polyline`, without building
    /// the corridor: every vertex's column on the map lies in the corridor (its centre is
    /// within a cell's half diagonal of the vertex, and the radius is at least a
    /// cell), so the layers those columns need are a lower bound of the layers kept.
    /// Linear in the vertices; FM²'s own check after the corridor is never lower.
    pub fn cells_at_least(&self, map: &Map, polyline: &[[f64; 2]], level_m: f64) -> u64 {
        let c = map.cell_size();
        let [ex, ey] = map.extent();
        let (mut lo, mut hi) = (map.layers(), 0);
        let inside = polyline
            .iter()
            .filter(|p| (0.0..ex).contains(&p[0]) && (0.0..ey).contains(&p[1]));
        for p in inside {
            let column = |v: f64, n: usize| ((v / c) as usize).min(n - 1);
            let (i, j) = (column(p[0], map.width()), column(p[1], map.height()));
            lo = lo.min(map.blocked_layers(i, j));
            if let Some(k) = map.flight_layer(i, j, level_m) {
                hi = hi.max(k);
            }
        }
        let top = (hi + 1 + HEADROOM_LAYERS).min(map.layers());
        let layers = top.saturating_sub(lo).max(1);
        (self.shape.nx as u64) * (self.shape.ny as u64) * layers as u64
    }

    /// The map's cell (i, j, k) as a window index, if inside.
    pub fn index(&self, cell: (usize, usize, usize)) -> Option<usize> {
        let (i, j, k) = cell;
        let s = self.shape;
        let inside = (self.i0..self.i0 + s.nx).contains(&i)
            && (self.j0..self.j0 + s.ny).contains(&j)
            && (self.k0..self.k0 + s.nz).contains(&k);
        inside.then(|| s.index(i - self.i0, j - self.j0, k - self.k0))
    }

    /// A point in metres as window grid units (cell (i, j, k) spans [i, i + 1) …).
    pub fn to_grid(&self, map: &Map, p: [f64; 3]) -> [f64; 3] {
        let c = map.cell_size();
        [
            p[0] / c - self.i0 as f64,
            p[1] / c - self.j0 as f64,
            (p[2] - map.datum()) / c - self.k0 as f64,
        ]
    }

    /// Window grid units back to metres.
    pub fn to_metres(&self, map: &Map, g: [f64; 3]) -> [f64; 3] {
        let c = map.cell_size();
        [
            (g[0] + self.i0 as f64) * c,
            (g[1] + self.j0 as f64) * c,
            (g[2] + self.k0 as f64) * c + map.datum(),
        ]
    }

    /// The polyline in the window's frame (metres from its south-west corner).
    pub fn local_polyline(&self, map: &Map, polyline: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let (dx, dy) = (
            self.i0 as f64 * map.cell_size(),
            self.j0 as f64 * map.cell_size(),
        );
        polyline.iter().map(|p| [p[0] - dx, p[1] - dy]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{synthetic_elevation, SyntheticTerrain};

    #[test]
    fn the_window_holds_every_free_cell_the_path_can_use_over_the_corridor() {
        let t = SyntheticTerrain::default();
        let map = Map::new(
            t.width,
            t.height,
            t.layers,
            t.cell_size_m,
            0.0,
            synthetic_elevation(&t),
        )
        .unwrap();
        let line = [
            [300.0, 200.0],
            [800.0, 260.0],
            [820.0, 340.0],
            [310.0, 290.0],
        ];
        let radius = 20.0;
        let cols = Window::around(&map, &line, radius + 10.0);
        let (w, h) = (cols.shape.nx, cols.shape.ny);
        let mask = crate::fm2::corridor_mask(w, h, 10.0, &cols.local_polyline(&map, &line), radius);
        let win = cols.with_layers_for(&map, &mask, 10.0);
        assert!(win.shape.len() < map.width() * map.height() * map.layers() / 4);
        let global = crate::fm2::corridor_mask(map.width(), map.height(), 10.0, &line, radius);
        for j in 0..map.height() {
            for i in 0..map.width() {
                if !global[i + map.width() * j] {
                    continue;
                }
                // Every corridor column: from its first free layer to HEADROOM above its
                // flight layer, all inside the window.
                let top = map.flight_layer(i, j, 10.0).unwrap() + HEADROOM_LAYERS;
                for k in map.blocked_layers(i, j)..=top.min(map.layers() - 1) {
                    assert!(
                        win.index((i, j, k)).is_some(),
                        "cell {i},{j},{k} outside {win:?}"
                    );
                }
                assert!(mask[(i - win.i0) + w * (j - win.j0)]);
            }
        }
        // The cheap lower bound never exceeds the window built from the corridor.
        let least = cols.cells_at_least(&map, &line, 10.0);
        assert!(
            least <= win.shape.len() as u64 && least > 0,
            "{least} {win:?}"
        );
        assert!(
            least >= (w * h) as u64,
            "at least one layer over the columns"
        );
        // Metres round-trip through window grid units.
        let p = [512.5, 301.25, 120.0];
        let back = win.to_metres(&map, win.to_grid(&map, p));
        assert!(p.iter().zip(back).all(|(a, b)| (a - b).abs() < 1e-9));
    }
}
