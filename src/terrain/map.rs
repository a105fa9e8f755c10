//! The 3D grid map of DESIGN §1.1: a ground surface on cell centres, columns blocked
//! up to the surface, and obstacles extruded from polygons.

use geo::{Intersects, LineString, Polygon, Rect};

use super::GeoOrigin;

/// A polygon extruded from the ground up to the absolute height `top_m`
/// (the same vertical datum as the elevations): a building, a mast, a no-fly volume.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Obstacle {
    /// Vertices in the local frame (metres), ring without the closing duplicate.
    pub polygon: Vec<[f64; 2]>,
    /// Absolute height of the top (metres, same datum as `elevation_m`).
    pub top_m: f64,
}

/// Why a map cannot be built from the given values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    /// A size is zero or the cell size is not a positive finite number.
    #[error("the grid needs at least 2 × 2 × 2 cells of positive finite size, got {width} × {height} × {layers} cells of {cell_size_m} m")]
    BadSize {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
        /// Layers along z.
        layers: usize,
        /// Cell edge.
        cell_size_m: f64,
    },
    /// The elevation array does not hold `width × height` values.
    #[error("elevation_m holds {got} values, width × height is {expected}")]
    ElevationCount {
        /// Values given.
        got: usize,
        /// Values expected.
        expected: usize,
    },
    /// An elevation is NaN or infinite.
    #[error("elevation_m[{index}] is not a finite number")]
    NonFinite {
        /// Index in the row-major array.
        index: usize,
    },
}

/// The planning grid: `width × height` columns of `layers` cubic cells of edge
/// `cell_size_m`, layer 0 starting at `datum_m`. Cell (i, j, k) covers
/// x ∈ [i·c, (i+1)·c), y ∈ [j·c, (j+1)·c), z ∈ [datum + k·c, datum + (k+1)·c).
#[derive(Debug, Clone)]
pub struct Map {
    width: usize,
    height: usize,
    layers: usize,
    cell: f64,
    datum: f64,
    /// Ground height at each cell centre, row-major, row 0 southmost.
    elevation: Vec<f64>,
    /// Per column, the number of blocked layers from layer 0 (terrain or obstacles).
    blocked_layers: Vec<u32>,
    /// Per column, the blocked layer count from terrain alone.
    terrain_layers: Vec<u32>,
    obstacles: Vec<Obstacle>,
    origin: Option<GeoOrigin>,
    /// Where the ground came from, when from a DEM file.
    dem: Option<Box<super::dem::DemInfo>>,
}

impl Map {
    /// Build a map from a row-major elevation grid (row 0 southmost, column 0 westmost).
    pub fn new(
        width: usize,
        height: usize,
        layers: usize,
        cell_size_m: f64,
        datum_m: f64,
        elevation: Vec<f64>,
    ) -> Result<Self, MapError> {
        if width < 2
            || height < 2
            || layers < 2
            || !(cell_size_m.is_finite() && cell_size_m > 0.0)
            || !datum_m.is_finite()
        {
            return Err(MapError::BadSize {
                width,
                height,
                layers,
                cell_size_m,
            });
        }
        let expected = width.saturating_mul(height);
        if elevation.len() != expected {
            return Err(MapError::ElevationCount {
                got: elevation.len(),
                expected,
            });
        }
        if let Some(index) = elevation.iter().position(|z| !z.is_finite()) {
            return Err(MapError::NonFinite { index });
        }
        let mut map = Self {
            width,
            height,
            layers,
            cell: cell_size_m,
            datum: datum_m,
            elevation,
            blocked_layers: Vec::new(),
            terrain_layers: Vec::new(),
            obstacles: Vec::new(),
            origin: None,
            dem: None,
        };
        map.terrain_layers = map.terrain_blocking();
        map.blocked_layers = map.terrain_layers.clone();
        Ok(map)
    }

    /// Attach the WGS84 position of the south-west corner (x = 0, y = 0).
    pub fn with_origin(mut self, origin: Option<GeoOrigin>) -> Self {
        self.origin = origin;
        self
    }

    /// Record the DEM file the ground was resampled from.
    pub fn with_dem(mut self, dem: Option<super::dem::DemInfo>) -> Self {
        self.dem = dem.map(Box::new);
        self
    }

    /// The DEM file the ground was resampled from, if any.
    pub fn dem(&self) -> Option<&super::dem::DemInfo> {
        self.dem.as_deref()
    }

    /// Cells along x.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Cells along y.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Layers along z.
    pub fn layers(&self) -> usize {
        self.layers
    }
    /// Cell edge in metres.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }
    /// Height of the bottom of layer 0.
    pub fn datum(&self) -> f64 {
        self.datum
    }
    /// Height of the top of the highest layer.
    pub fn ceiling(&self) -> f64 {
        self.datum + self.layers as f64 * self.cell
    }
    /// Extent in metres along x and y.
    pub fn extent(&self) -> [f64; 2] {
        [
            self.width as f64 * self.cell,
            self.height as f64 * self.cell,
        ]
    }
    /// The georeference, when the request gave one.
    pub fn origin(&self) -> Option<&GeoOrigin> {
        self.origin.as_ref()
    }
    /// The obstacles added so far.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }
    /// Ground height at the centre of column (i, j).
    pub fn elevation_at(&self, i: usize, j: usize) -> f64 {
        self.elevation[i + self.width * j]
    }
    /// The row-major elevation grid.
    pub fn elevation(&self) -> &[f64] {
        &self.elevation
    }
    /// Highest ground value.
    pub fn max_elevation(&self) -> f64 {
        self.elevation
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Ground height at (x, y): bilinear between cell centres, constant beyond the
    /// outermost centres.
    pub fn ground(&self, x: f64, y: f64) -> f64 {
        let fx = (x / self.cell - 0.5).clamp(0.0, (self.width - 1) as f64);
        let fy = (y / self.cell - 0.5).clamp(0.0, (self.height - 1) as f64);
        let i0 = (fx.floor() as usize).min(self.width - 2);
        let j0 = (fy.floor() as usize).min(self.height - 2);
        let tx = fx - i0 as f64;
        let ty = fy - j0 as f64;
        let e = |i: usize, j: usize| self.elevation[i + self.width * j];
        let south = e(i0, j0) * (1.0 - tx) + e(i0 + 1, j0) * tx;
        let north = e(i0, j0 + 1) * (1.0 - tx) + e(i0 + 1, j0 + 1) * tx;
        south * (1.0 - ty) + north * ty
    }

    /// The layer holding height `z` (may lie outside `0..layers`).
    pub fn layer_of(&self, z: f64) -> i64 {
        ((z - self.datum) / self.cell).floor() as i64
    }

    /// The cell holding the point, if it lies in the grid.
    pub fn cell_of(&self, p: [f64; 3]) -> Option<(usize, usize, usize)> {
        let i = (p[0] / self.cell).floor();
        let j = (p[1] / self.cell).floor();
        let k = self.layer_of(p[2]);
        let inside = p.iter().all(|v| v.is_finite())
            && i >= 0.0
            && j >= 0.0
            && k >= 0
            && (i as usize) < self.width
            && (j as usize) < self.height
            && (k as usize) < self.layers;
        inside.then_some((i as usize, j as usize, k as usize))
    }

    /// Number of blocked layers (from layer 0) of column (i, j): terrain and obstacles.
    pub fn blocked_layers(&self, i: usize, j: usize) -> usize {
        self.blocked_layers[i + self.width * j] as usize
    }

    /// Whether an obstacle blocks column (i, j) above its terrain.
    pub fn under_obstacle(&self, i: usize, j: usize) -> bool {
        let n = i + self.width * j;
        self.blocked_layers[n] > self.terrain_layers[n]
    }

    /// Whether cell (i, j, k) is free space.
    pub fn is_free(&self, i: usize, j: usize, k: usize) -> bool {
        k >= self.blocked_layers(i, j) && k < self.layers
    }

    /// Whether the point lies in a free cell of the grid.
    pub fn is_free_point(&self, p: [f64; 3]) -> bool {
        self.cell_of(p)
            .is_some_and(|(i, j, k)| self.is_free(i, j, k))
    }

    /// The flight layer of column (i, j) for a flight level `level_m` above the
    /// ground (DESIGN §1.4): the layer holding ground(centre) + level, or the first
    /// free layer above it when that one is blocked. `None` above the grid.
    pub fn flight_layer(&self, i: usize, j: usize, level_m: f64) -> Option<usize> {
        let wanted = self.layer_of(self.elevation_at(i, j) + level_m).max(0) as usize;
        let k = wanted.max(self.blocked_layers(i, j));
        (k < self.layers).then_some(k)
    }

    /// Block the cells of an obstacle: every column whose square meets the polygon,
    /// from the ground up to the layer holding `top_m`.
    pub fn add_obstacle(&mut self, obstacle: Obstacle) {
        let ring: Vec<(f64, f64)> = obstacle.polygon.iter().map(|p| (p[0], p[1])).collect();
        let poly = Polygon::new(LineString::from(ring), vec![]);
        let top = self.layer_of(obstacle.top_m);
        if top >= 0 {
            let layers = (top as usize + 1).min(self.layers) as u32;
            let (lo, hi) = bbox(&obstacle.polygon);
            let c = self.cell;
            let i0 = ((lo[0] / c).floor().max(0.0) as usize).min(self.width);
            let i1 = ((hi[0] / c).floor().max(-1.0) + 1.0).min(self.width as f64) as usize;
            let j0 = ((lo[1] / c).floor().max(0.0) as usize).min(self.height);
            let j1 = ((hi[1] / c).floor().max(-1.0) + 1.0).min(self.height as f64) as usize;
            for j in j0..j1 {
                for i in i0..i1 {
                    let cell = Rect::new(
                        (i as f64 * c, j as f64 * c),
                        ((i + 1) as f64 * c, (j + 1) as f64 * c),
                    );
                    if cell.intersects(&poly) {
                        let b = &mut self.blocked_layers[i + self.width * j];
                        *b = (*b).max(layers);
                    }
                }
            }
        }
        self.obstacles.push(obstacle);
    }

    /// Per column, the terrain's blocked layer count: up to and including the layer
    /// that holds the surface's highest point over the cell. The bilinear surface
    /// over a cell peaks at a vertex of its patches: the centre, the edge midpoints
    /// or the corners, all averages of the 3 × 3 neighbourhood of centres.
    fn terrain_blocking(&self) -> Vec<u32> {
        use rayon::prelude::*;
        let (w, h) = (self.width, self.height);
        let e = |i: usize, j: usize| self.elevation[i + w * j];
        let mut out = vec![0u32; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
            // Beyond the map's edge the surface is flat: clamp the neighbours.
            let (js, jn) = (j.saturating_sub(1), (j + 1).min(h - 1));
            for (i, cell) in row.iter_mut().enumerate() {
                let (iw, ie) = (i.saturating_sub(1), (i + 1).min(w - 1));
                let centre = e(i, j);
                let (west, east, south, north) = (e(iw, j), e(ie, j), e(i, js), e(i, jn));
                // The peak is the largest of the centre, the edge midpoints (averages
                // of two centres) and the corners (averages of four).
                let nearest = west.max(east).max(south).max(north);
                let corner = |a: f64, b: f64, d: f64| 0.25 * (centre + a + b + d);
                let top = centre
                    .max(0.5 * (centre + nearest))
                    .max(corner(west, south, e(iw, js)))
                    .max(corner(east, south, e(ie, js)))
                    .max(corner(west, north, e(iw, jn)))
                    .max(corner(east, north, e(ie, jn)));
                let k = self.layer_of(top);
                *cell = k.saturating_add(1).clamp(0, self.layers as i64) as u32;
            }
        });
        out
    }
}

/// Bounding box of a point list.
pub(crate) fn bbox(points: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn ramp() -> Map {
        // z = x / 2 at the centres of a 6 × 4 grid of 10 m cells.
        let (w, h) = (6, 4);
        let elevation = (0..w * h)
            .map(|n| ((n % w) as f64 + 0.5) * 10.0 / 2.0)
            .collect();
        Map::new(w, h, 10, 10.0, 0.0, elevation).unwrap()
    }

    #[test]
    fn ground_is_bilinear_between_centres_and_flat_beyond() {
        let m = ramp();
        assert_relative_eq!(m.ground(25.0, 17.0), 12.5, epsilon = 1e-12);
        assert_relative_eq!(m.ground(31.0, 3.0), 15.5, epsilon = 1e-12);
        // Beyond the westmost centre (x = 5) the surface stays at its value.
        assert_relative_eq!(m.ground(1.0, 20.0), 2.5, epsilon = 1e-12);
    }

    #[test]
    fn columns_are_blocked_up_to_the_surface_peak_over_the_cell() {
        let m = ramp();
        // Column 2: centre 12.5, east edge midpoint (12.5 + 17.5) / 2 = 15 → layer 1.
        assert_eq!(m.blocked_layers(2, 1), 2);
        assert!(!m.is_free(2, 1, 1));
        assert!(m.is_free(2, 1, 2));
        // Every free cell is above the ground everywhere over it.
        for j in 0..m.height() {
            for i in 0..m.width() {
                let bottom = m.datum() + m.blocked_layers(i, j) as f64 * m.cell_size();
                for s in 0..=10 {
                    for t in 0..=10 {
                        let x = (i as f64 + s as f64 / 10.0) * 10.0;
                        let y = (j as f64 + t as f64 / 10.0) * 10.0;
                        assert!(m.ground(x, y) <= bottom + 1e-9);
                    }
                }
            }
        }
    }

    #[test]
    fn flight_layer_holds_ground_plus_level() {
        let m = ramp();
        // Column 0: ground 2.5 + 10 = 12.5 → layer 1, free (blocked layers: 1).
        assert_eq!(m.flight_layer(0, 0, 10.0), Some(1));
        // Column 5: ground 27.5, level 1 m → layer 2 is blocked (peak 27.5 → layer 2), so 3.
        assert_eq!(m.flight_layer(5, 0, 1.0), Some(3));
        assert_eq!(m.flight_layer(5, 0, 1000.0), None);
    }

    #[test]
    fn obstacles_block_the_columns_they_touch_up_to_their_top() {
        let mut m = ramp();
        m.add_obstacle(Obstacle {
            polygon: vec![[12.0, 12.0], [28.0, 12.0], [28.0, 18.0], [12.0, 18.0]],
            top_m: 55.0,
        });
        for i in 1..=2 {
            assert_eq!(m.blocked_layers(i, 1), 6, "column {i}");
        }
        assert_eq!(
            m.blocked_layers(3, 1),
            3,
            "the column east of it: terrain only"
        );
        assert_eq!(
            m.blocked_layers(1, 2),
            2,
            "the column north of it: terrain only"
        );
    }

    #[test]
    fn bad_grids_are_errors() {
        assert!(matches!(
            Map::new(3, 3, 4, 10.0, 0.0, vec![0.0; 8]),
            Err(MapError::ElevationCount {
                got: 8,
                expected: 9
            })
        ));
        let mut e = vec![0.0; 9];
        e[4] = f64::NAN;
        assert_eq!(
            Map::new(3, 3, 4, 10.0, 0.0, e).unwrap_err(),
            MapError::NonFinite { index: 4 }
        );
        assert!(Map::new(3, 3, 4, 0.0, 0.0, vec![0.0; 9]).is_err());
    }
}
