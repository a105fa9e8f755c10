//! The cell counts of a grid and its linear indexing.

/// Cell counts of a 2D (nz == 1) or 3D grid, x fastest: index = i + nx*(j + ny*k).
///
/// ```
/// use fm2cover::fmm::Shape;
/// let s = Shape::new(4, 3, 2);
/// assert_eq!(s.index(1, 2, 1), 1 + 4 * (2 + 3 * 1));
/// assert_eq!(s.coords(s.index(1, 2, 1)), (1, 2, 1));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    /// Cells along x (the fastest-varying index).
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cells along z; 1 for a 2D grid.
    pub nz: usize,
}

impl Shape {
    /// A grid of `nx × ny × nz` cells; pass `nz = 1` for 2D.
    pub fn new(nx: usize, ny: usize, nz: usize) -> Self {
        Self { nx, ny, nz }
    }

    /// Number of cells, saturating instead of overflowing on absurd sizes.
    pub fn len(&self) -> usize {
        self.nx.saturating_mul(self.ny).saturating_mul(self.nz)
    }

    /// Whether the grid has no cell at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Linear index of cell (i, j, k); the caller keeps the coordinates in range.
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.nx * (j + self.ny * k)
    }

    /// Cell coordinates (i, j, k) of a linear index (the inverse of [`Shape::index`]).
    ///
    /// An empty shape maps every index to (0, 0, 0) rather than dividing by zero.
    #[inline]
    pub fn coords(&self, idx: usize) -> (usize, usize, usize) {
        if self.nx == 0 || self.ny == 0 {
            return (0, 0, 0);
        }
        let i = idx % self.nx;
        let rest = idx / self.nx;
        (i, rest % self.ny, rest / self.ny)
    }

    /// Whether the grid is two-dimensional (a single layer).
    pub fn is_2d(&self) -> bool {
        self.nz == 1
    }

    /// The cell holding a position in cell units (cell i spans [i, i + 1)), if inside.
    ///
    /// In 2D the z coordinate is ignored.
    pub(crate) fn cell_of(&self, p: [f64; 3]) -> Option<(usize, usize, usize)> {
        let axis = |x: f64, n: usize| -> Option<usize> {
            // Written positively so that NaN is rejected.
            let inside = x >= 0.0 && x < n as f64;
            if !inside {
                return None;
            }
            Some((x as usize).min(n - 1))
        };
        let i = axis(p[0], self.nx)?;
        let j = axis(p[1], self.ny)?;
        let k = if self.is_2d() {
            0
        } else {
            axis(p[2], self.nz)?
        };
        Some((i, j, k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_coords_round_trip() {
        let s = Shape::new(5, 4, 3);
        assert_eq!(s.len(), 60);
        assert!(!s.is_empty());
        assert!(!s.is_2d());
        for idx in 0..s.len() {
            let (i, j, k) = s.coords(idx);
            assert_eq!(s.index(i, j, k), idx);
        }
        assert!(Shape::new(3, 3, 1).is_2d());
        assert!(Shape::new(0, 3, 1).is_empty());
        assert_eq!(Shape::new(0, 0, 0).coords(7), (0, 0, 0));
    }

    #[test]
    fn cell_of_rejects_outside_and_nan() {
        let s = Shape::new(4, 3, 2);
        assert_eq!(s.cell_of([0.0, 2.99, 1.5]), Some((0, 2, 1)));
        assert_eq!(s.cell_of([4.0, 0.0, 0.0]), None);
        assert_eq!(s.cell_of([-0.01, 0.0, 0.0]), None);
        assert_eq!(s.cell_of([f64::NAN, 0.0, 0.0]), None);
        // z does not matter on a 2D grid.
        assert_eq!(
            Shape::new(4, 3, 1).cell_of([1.0, 1.0, 17.0]),
            Some((1, 1, 0))
        );
    }
}
