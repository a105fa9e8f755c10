//! A seeded generator of rough mountainous terrain, the built-in stand-in for the
//! paper's 118 × 87 × 40 map of 10 m cells.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Parameters of a synthetic terrain; the default is the paper's grid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticTerrain {
    /// Seed of the generator: equal seeds give equal terrain.
    pub seed: u64,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Layers along z.
    pub layers: usize,
    /// Cell edge in metres.
    pub cell_size_m: f64,
}

impl Default for SyntheticTerrain {
    fn default() -> Self {
        Self {
            seed: 7,
            width: 118,
            height: 87,
            layers: 40,
            cell_size_m: 10.0,
        }
    }
}

/// Elevations (row-major, row 0 southmost) of a mountainous terrain: Gaussian peaks
/// and valleys over a base level, with two octaves of value noise for roughness.
/// Heights stay within [5 %, 45 %] of the grid's height, so the ground lies well
/// below the top layer and leaves room for a flight level.
pub fn synthetic_elevation(t: &SyntheticTerrain) -> Vec<f64> {
    let (w, h, c) = (t.width, t.height, t.cell_size_m);
    let top = t.layers as f64 * c;
    let mut rng = ChaCha8Rng::seed_from_u64(t.seed);
    let (ex, ey) = (w as f64 * c, h as f64 * c);

    // Features sized relative to the map, so a larger map gets more of them. A
    // Gaussian is separable, exp(−(dx² + dy²)/2σ²) = exp(−dx²/2σ²)·exp(−dy²/2σ²), so
    // each feature keeps its x profile and rows are filled in parallel.
    let scale = (ex * ey).sqrt();
    let count = (6.0 * ex * ey / (1180.0 * 870.0)).clamp(6.0, 4000.0) as usize;
    let features: Vec<Feature> = (0..count)
        .map(|n| {
            let valley = n % 3 == 2;
            let amplitude = if valley { -0.12 } else { 0.25 } * top * rng.random_range(0.5..1.0);
            let sigma = (scale / 9.0).min(200.0) * rng.random_range(0.6..1.6);
            let (cx, cy) = (rng.random_range(0.0..ex), rng.random_range(0.0..ey));
            Feature::new(amplitude, sigma, cx, cy, c, w, h)
        })
        .collect();
    let noises: Vec<(ValueNoise, f64)> = [(120.0, 0.04), (40.0, 0.015)]
        .into_iter()
        .map(|(spacing, amplitude)| (ValueNoise::new(&mut rng, ex, ey, spacing), amplitude * top))
        .collect();

    let mut z = vec![0.0f64; w * h];
    z.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let y = (j as f64 + 0.5) * c;
        for f in features.iter().filter(|f| (f.j0..f.j1).contains(&j)) {
            let dy = y - f.cy;
            let gy = f.amplitude * (-dy * dy / (2.0 * f.sigma * f.sigma)).exp();
            for (v, gx) in row[f.i0..f.i1].iter_mut().zip(&f.profile) {
                *v += gy * gx;
            }
        }
        for (noise, amplitude) in &noises {
            for (i, v) in row.iter_mut().enumerate() {
                *v += amplitude * noise.at((i as f64 + 0.5) * c, y);
            }
        }
    });
    let (lo, hi) = z
        .par_iter()
        .fold(
            || (f64::INFINITY, f64::NEG_INFINITY),
            |(a, b), &v| (a.min(v), b.max(v)),
        )
        .reduce(
            || (f64::INFINITY, f64::NEG_INFINITY),
            |(a, b), (c, d)| (a.min(c), b.max(d)),
        );
    let span = (hi - lo).max(1e-9);
    z.par_iter_mut()
        .for_each(|v| *v = top * (0.05 + 0.40 * (*v - lo) / span));
    z
}

/// One Gaussian peak or valley, with its x profile over the columns it reaches
/// (3 σ either side).
struct Feature {
    amplitude: f64,
    sigma: f64,
    cy: f64,
    i0: usize,
    i1: usize,
    j0: usize,
    j1: usize,
    profile: Vec<f64>,
}

impl Feature {
    fn new(amplitude: f64, sigma: f64, cx: f64, cy: f64, c: f64, w: usize, h: usize) -> Self {
        let reach = 3.0 * sigma;
        let i0 = ((cx - reach) / c).floor().max(0.0) as usize;
        let i1 = (((cx + reach) / c).ceil().max(0.0) as usize).min(w);
        let j0 = ((cy - reach) / c).floor().max(0.0) as usize;
        let j1 = (((cy + reach) / c).ceil().max(0.0) as usize).min(h);
        let profile = (i0..i1.max(i0))
            .map(|i| {
                let dx = (i as f64 + 0.5) * c - cx;
                (-dx * dx / (2.0 * sigma * sigma)).exp()
            })
            .collect();
        Self {
            amplitude,
            sigma,
            cy,
            i0,
            i1: i1.max(i0),
            j0,
            j1,
            profile,
        }
    }
}

/// Random values on a lattice, interpolated smoothly between lattice points.
struct ValueNoise {
    nx: usize,
    spacing: f64,
    values: Vec<f64>,
}

impl ValueNoise {
    fn new(rng: &mut ChaCha8Rng, ex: f64, ey: f64, spacing: f64) -> Self {
        let nx = (ex / spacing).ceil() as usize + 2;
        let ny = (ey / spacing).ceil() as usize + 2;
        let values = (0..nx * ny).map(|_| rng.random_range(-1.0..1.0)).collect();
        Self {
            nx,
            spacing,
            values,
        }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        let (fx, fy) = (x / self.spacing, y / self.spacing);
        let (i, j) = (fx.floor() as usize, fy.floor() as usize);
        let smooth = |t: f64| t * t * (3.0 - 2.0 * t);
        let (tx, ty) = (smooth(fx - i as f64), smooth(fy - j as f64));
        let v = |a: usize, b: usize| self.values[a + self.nx * b];
        let south = v(i, j) * (1.0 - tx) + v(i + 1, j) * tx;
        let north = v(i, j + 1) * (1.0 - tx) + v(i + 1, j + 1) * tx;
        south * (1.0 - ty) + north * ty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_is_rough_with_peaks_and_valleys_well_below_the_top() {
        let t = SyntheticTerrain::default();
        let z = synthetic_elevation(&t);
        assert_eq!(z.len(), 118 * 87);
        let top = 400.0;
        let (lo, hi) = z
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        assert!((lo - 0.05 * top).abs() < 1e-9 && (hi - 0.45 * top).abs() < 1e-9);
        // Several local maxima (peaks) and minima (valleys) on a 5 × 5 window.
        let (w, h) = (t.width, t.height);
        let mut peaks = 0;
        let mut pits = 0;
        for j in 2..h - 2 {
            for i in 2..w - 2 {
                let v = z[i + w * j];
                let nb = (-2..=2)
                    .flat_map(|dj| (-2..=2).map(move |di| (di, dj)))
                    .filter(|&d| d != (0, 0))
                    .map(|(di, dj)| z[(i as i64 + di) as usize + w * (j as i64 + dj) as usize]);
                let (mut above, mut below) = (true, true);
                for u in nb {
                    above &= v > u;
                    below &= v < u;
                }
                peaks += above as usize;
                pits += below as usize;
            }
        }
        assert!(peaks >= 3 && pits >= 3, "peaks {peaks}, valleys {pits}");
        // Rough: neighbouring cells differ by metres, not millimetres.
        let mean_step = (0..w * h - 1)
            .filter(|n| n % w != w - 1)
            .map(|n| (z[n + 1] - z[n]).abs())
            .sum::<f64>()
            / ((w - 1) * h) as f64;
        assert!(mean_step > 1.0, "mean step {mean_step} m");
    }

    #[test]
    fn equal_seeds_give_equal_terrain_and_others_differ() {
        let t = SyntheticTerrain::default();
        assert_eq!(synthetic_elevation(&t), synthetic_elevation(&t));
        let u = SyntheticTerrain { seed: 8, ..t };
        assert_ne!(synthetic_elevation(&t), synthetic_elevation(&u));
    }
}
