//! The corridor W0: the zigzag rasterised on the x–y grid and enlarged.

/// Cells (row-major, `width × height`) whose centre lies within `radius` of the
/// polyline: the zigzag's bands and arcs enlarged by the corridor radius.
pub fn corridor_mask(
    width: usize,
    height: usize,
    cell: f64,
    polyline: &[[f64; 2]],
    radius: f64,
) -> Vec<bool> {
    let mut mask = vec![false; width * height];
    let r2 = radius * radius;
    let index_range = |lo: f64, hi: f64, n: usize| {
        let a = ((lo - radius) / cell - 0.5).ceil().max(0.0) as usize;
        let b = (((hi + radius) / cell - 0.5).floor() + 1.0).clamp(0.0, n as f64) as usize;
        a.min(n)..b
    };
    for seg in polyline.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        for j in index_range(a[1].min(b[1]), a[1].max(b[1]), height) {
            let y = (j as f64 + 0.5) * cell;
            for i in index_range(a[0].min(b[0]), a[0].max(b[0]), width) {
                let x = (i as f64 + 0.5) * cell;
                let t = if len2 > 0.0 {
                    (((x - a[0]) * d[0] + (y - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (px, py) = (a[0] + t * d[0] - x, a[1] + t * d[1] - y);
                if px * px + py * py <= r2 {
                    mask[i + width * j] = true;
                }
            }
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_horizontal_segment_gives_a_band_of_cells_within_the_radius() {
        // Segment y = 55 from x = 20 to 80, radius 12, cells of 10 m.
        let m = corridor_mask(10, 10, 10.0, &[[20.0, 55.0], [80.0, 55.0]], 12.0);
        for j in 0..10 {
            for i in 0..10 {
                let (x, y) = (i as f64 * 10.0 + 5.0, j as f64 * 10.0 + 5.0);
                let dx = (20.0 - x).max(0.0).max(x - 80.0);
                let want = dx.hypot(y - 55.0) <= 12.0;
                assert_eq!(m[i + 10 * j], want, "cell {i},{j}");
            }
        }
        assert_eq!(m.iter().filter(|v| **v).count(), 3 * 8);
    }
}
