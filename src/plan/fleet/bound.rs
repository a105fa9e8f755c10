//! A lower bound on the longest mission of any split of one angle's bands into
//! contiguous groups of whole bands, one group a vehicle, whichever vehicle flies
//! which group: the bound the fleet's split is measured against.
//!
//! A group of bands `i..=j` is flown as a zigzag that enters at an end of band `i` or
//! `j` and leaves at an end of the other, so its vehicle flies at least the bands
//! (each no shorter than the shorter of its two entries), the turns between them, and
//! the legs from home to the nearest end of band `i` and of band `j`. The least over
//! the vehicles of that time bounds the group; the least over every split into K
//! groups of the longest group's bound is the bound, by dynamic programming.
//!
//! It differs from the split's own objective only where the bound relaxes it (the
//! entries' lengths and the legs taken independently, any vehicle for any group), so
//! it shows what whole bands allow. `lower_bound_s` (every band's time over the sum
//! of the speeds) is also a bound for splits that cut bands, but no split of whole
//! bands reaches it when a band is a sizeable part of a share.

use crate::geometry::dist2;
use crate::request::fleet::Vehicle;

use super::split::Layout;

/// The bound of the module's doc (s); infinite with fewer bands than vehicles.
pub fn whole_band_bound_s(layout: &Layout, vehicles: &[Vehicle]) -> f64 {
    let (n, k) = (layout.bands(), vehicles.len());
    if k == 0 || n < k {
        return f64::INFINITY;
    }
    let [a, b] = &layout.zigzags;
    // Prefix sums of each band's shorter entry.
    let mut work = vec![0.0];
    for (x, y) in a.bands.iter().zip(&b.bands) {
        work.push(work[work.len() - 1] + x.length().min(y.length()));
    }
    // near[v][i]: from vehicle v's home to the nearest of band i's four ends.
    let near: Vec<Vec<f64>> = vehicles
        .iter()
        .map(|v| {
            a.bands
                .iter()
                .zip(&b.bands)
                .map(|(x, y)| {
                    [x.start, x.end, y.start, y.end]
                        .iter()
                        .map(|e| dist2(v.home, *e))
                        .fold(f64::INFINITY, f64::min)
                })
                .collect()
        })
        .collect();
    let arc = layout.arc_m();
    let group = |i: usize, j: usize| {
        let flown = work[j + 1] - work[i] + (j - i) as f64 * arc;
        vehicles
            .iter()
            .zip(&near)
            .map(|(v, d)| (flown + d[i] + d[j]) / v.speed_mps)
            .fold(f64::INFINITY, f64::min)
    };
    // best[r][j]: the least longest group bound of r groups over bands 0..j.
    let mut best = vec![vec![f64::INFINITY; n + 1]; k + 1];
    best[0][0] = 0.0;
    for r in 1..=k {
        for j in r..=n - (k - r) {
            for i in (r - 1)..j {
                let c = best[r - 1][i].max(group(i, j - 1));
                best[r][j] = best[r][j].min(c);
            }
        }
    }
    best[k][n]
}
