//! The split of one angle's bands among the vehicles: contiguous groups, one per
//! vehicle, that minimise the longest vehicle's mission time (transit out, its bands,
//! transit back, straight legs in the plane) — an exact min–max partition by dynamic
//! programming over the vehicles taken in the order of their homes across the bands.

use std::f64::consts::PI;

use crate::coverage::{zigzags_both_entries, Band, FlightOrder, Zigzag};
use crate::geometry::dist2;
use crate::request::fleet::Vehicle;

/// One angle's bands in both entries of band 1 (the turns on one side or the other),
/// with prefix sums of the band lengths for O(1) group lengths.
pub struct Layout {
    /// DESIGN §1.2's zigzag (`flipped` false) and the flipped one, band i in strip i.
    pub zigzags: [Zigzag; 2],
    prefix: [Vec<f64>; 2],
    /// The band frame's offset direction n(α): band i lies at the i-th least offset.
    normal: [f64; 2],
}

impl Layout {
    /// The layout at `alpha_deg`, `None` for degenerate input.
    pub fn new(polygon: &[[f64; 2]], alpha_deg: f64, spacing_m: f64) -> Option<Self> {
        let zigzags = zigzags_both_entries(polygon, alpha_deg, spacing_m)?;
        if zigzags[0].is_empty() || zigzags[0].bands.len() != zigzags[1].bands.len() {
            return None;
        }
        let prefix = [0, 1].map(|f| {
            let mut acc = Vec::with_capacity(zigzags[f].bands.len() + 1);
            acc.push(0.0);
            for b in &zigzags[f].bands {
                acc.push(acc.last().copied().unwrap_or(0.0) + b.length());
            }
            acc
        });
        let a = alpha_deg.to_radians();
        Some(Self {
            zigzags,
            prefix,
            normal: [-a.sin(), a.cos()],
        })
    }

    /// Bands at this angle.
    pub fn bands(&self) -> usize {
        self.zigzags[0].bands.len()
    }

    pub(super) fn arc_m(&self) -> f64 {
        PI * 0.5 * self.zigzags[0].spacing_m
    }

    /// Bands `first..=last` flown in the best of their four orders from and back to
    /// `home`: (length of bands, turns and both straight legs, the order).
    pub fn group(&self, first: usize, last: usize, home: [f64; 2]) -> (f64, FlightOrder) {
        self.group_by(first, last, |f, i, end| {
            let b = &self.zigzags[f].bands[i];
            dist2(home, if end { b.end } else { b.start })
        })
    }

    /// [`Self::group`] with the distances from home looked up in `legs`.
    fn group_legs(&self, first: usize, last: usize, legs: &Legs) -> (f64, FlightOrder) {
        self.group_by(first, last, |f, i, end| legs.0[f][2 * i + usize::from(end)])
    }

    /// [`Self::group`] with `home_to(f, i, end)` the distance from home to band `i`'s
    /// end (else start) in zigzag `f`.
    fn group_by(
        &self,
        first: usize,
        last: usize,
        home_to: impl Fn(usize, usize, bool) -> f64,
    ) -> (f64, FlightOrder) {
        // Ties (an order and its reverse) go to the shorter first leg, so the first
        // sortie starts sooner.
        let mut best = (f64::INFINITY, f64::INFINITY, FlightOrder::default());
        for order in FlightOrder::ALL {
            let f = usize::from(order.flipped);
            let work = self.prefix[f][last + 1] - self.prefix[f][first]
                + (last - first) as f64 * self.arc_m();
            // Out to band `first`'s start and back from band `last`'s end, or the
            // other way round.
            let (out, back) = if order.reversed {
                (home_to(f, last, true), home_to(f, first, false))
            } else {
                (home_to(f, first, false), home_to(f, last, true))
            };
            let total = work + (out + back);
            if total < best.0 || (total == best.0 && out < best.1) {
                best = (total, out, order);
            }
        }
        (best.0, best.2)
    }

    /// The bands `first..=last` in flight order for `order`, with band 1's heading.
    pub fn flown(&self, first: usize, last: usize, order: FlightOrder) -> (Vec<Band>, [f64; 2]) {
        let zz = &self.zigzags[usize::from(order.flipped)];
        let mut bands = zz.bands[first..=last].to_vec();
        // Band i flies along (−1)^i · heading (0-based).
        let sign = if first % 2 == 0 { 1.0 } else { -1.0 };
        let mut heading = [sign * zz.heading[0], sign * zz.heading[1]];
        if order.reversed {
            bands.reverse();
            for b in &mut bands {
                std::mem::swap(&mut b.start, &mut b.end);
            }
            let n = last - first + 1;
            // The last band of the group flown backwards.
            let s = if n % 2 == 1 { -1.0 } else { 1.0 };
            heading = [s * heading[0], s * heading[1]];
        }
        (bands, heading)
    }
}

/// The distances from one home to every band's start and end in both zigzags
/// (`[f][2 i]` the start, `[f][2 i + 1]` the end): the split's lookups.
struct Legs([Vec<f64>; 2]);

impl Legs {
    fn new(layout: &Layout, home: [f64; 2]) -> Self {
        Self(layout.zigzags.each_ref().map(|z| {
            z.bands
                .iter()
                .flat_map(|b| [dist2(home, b.start), dist2(home, b.end)])
                .collect()
        }))
    }
}

/// One vehicle's share: its bands and how it flies them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Share {
    /// The vehicle's index in the fleet.
    pub vehicle: usize,
    /// Its first band (0-based, in the band frame's order).
    pub first: usize,
    /// Its last band.
    pub last: usize,
    /// The order it flies them in.
    pub order: FlightOrder,
    /// The mission's length with straight legs (m).
    pub estimate_m: f64,
    /// `estimate_m` at the vehicle's speed (s).
    pub estimate_s: f64,
}

/// The split at one angle.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// The shares, in band order.
    pub shares: Vec<Share>,
    /// The longest share's `estimate_s`: what the split minimises.
    pub longest_s: f64,
    /// A bound no split at this angle beats (s): every band, the turns within
    /// groups and each vehicle's round trip to its nearest band end, over the sum
    /// of the speeds; or, when longer, the least time any vehicle needs to fly out to
    /// the band farthest from every home, along it and back.
    pub lower_bound_s: f64,
    /// A bound no split of whole bands into contiguous groups beats, whichever
    /// vehicle flies which group (s): [`super::bound::whole_band_bound_s`].
    pub whole_band_bound_s: f64,
}

/// The vehicles in the order of their homes' offsets across the bands (ties by
/// index): the order the contiguous groups are handed out in.
fn vehicle_order(layout: &Layout, vehicles: &[Vehicle]) -> Vec<usize> {
    let n = layout.normal;
    let t = |v: &Vehicle| v.home[0] * n[0] + v.home[1] * n[1];
    let mut order: Vec<usize> = (0..vehicles.len()).collect();
    order.sort_by(|&a, &b| t(&vehicles[a]).total_cmp(&t(&vehicles[b])).then(a.cmp(&b)));
    order
}

/// The min–max split of `layout`'s bands among `vehicles`; `None` with fewer bands
/// than vehicles. O(K·n²) for K vehicles and n bands.
pub fn split(layout: &Layout, vehicles: &[Vehicle]) -> Option<Split> {
    let solved = solve(layout, vehicles)?;
    let (n, k) = (layout.bands(), vehicles.len());
    let mut shares = Vec::with_capacity(k);
    let mut j = n;
    for r in (1..=k).rev() {
        let i = solved.cut[r * (n + 1) + j];
        let v = solved.order[r - 1];
        let (m, o) = layout.group_legs(i, j - 1, &solved.legs[v]);
        shares.push(Share {
            vehicle: v,
            first: i,
            last: j - 1,
            order: o,
            estimate_m: m,
            estimate_s: m / vehicles[v].speed_mps,
        });
        j = i;
    }
    shares.reverse();
    Some(Split {
        longest_s: solved.longest_s,
        lower_bound_s: lower_bound_s(layout, vehicles),
        whole_band_bound_s: super::bound::whole_band_bound_s(layout, vehicles),
        shares,
    })
}

/// The dynamic programme's answer: the vehicles' order, each one's [`Legs`], where
/// each vehicle's group begins (`cut[r·(n + 1) + j]`: the r-th vehicle's, when the
/// first r take bands `0..j`) and the least longest time.
struct Solved {
    order: Vec<usize>,
    legs: Vec<std::rc::Rc<Legs>>,
    cut: Vec<usize>,
    longest_s: f64,
}

/// Each vehicle's [`Legs`], computed once for vehicles from one home.
fn legs_by_home(layout: &Layout, vehicles: &[Vehicle]) -> Vec<std::rc::Rc<Legs>> {
    let mut out: Vec<std::rc::Rc<Legs>> = Vec::with_capacity(vehicles.len());
    for (k, v) in vehicles.iter().enumerate() {
        let same = vehicles[..k].iter().position(|u| u.home == v.home);
        out.push(match same {
            Some(j) => out[j].clone(),
            None => std::rc::Rc::new(Legs::new(layout, v.home)),
        });
    }
    out
}

fn solve(layout: &Layout, vehicles: &[Vehicle]) -> Option<Solved> {
    let (n, k) = (layout.bands(), vehicles.len());
    if k == 0 || n < k {
        return None;
    }
    let order = vehicle_order(layout, vehicles);
    let legs = legs_by_home(layout, vehicles);
    let time = |v: usize, i: usize, j: usize| {
        let (m, _) = layout.group_legs(i, j, &legs[v]);
        m / vehicles[v].speed_mps
    };
    // best[r][j]: the least longest time of the first r vehicles over bands 0..j;
    // cut[r][j]: where the r-th vehicle's group begins. Row-major, n + 1 a row.
    let w = n + 1;
    let mut best = vec![f64::INFINITY; (k + 1) * w];
    let mut cut = vec![0usize; (k + 1) * w];
    best[0] = 0.0;
    for r in 1..=k {
        let v = order[r - 1];
        // The remaining k − r vehicles need a band each.
        for j in r..=n - (k - r) {
            for i in (r - 1)..j {
                let before = best[(r - 1) * w + i];
                // max(before, ·) cannot beat the best so far: skip the group's time.
                if before >= best[r * w + j] {
                    continue;
                }
                let c = before.max(time(v, i, j - 1));
                if c < best[r * w + j] {
                    best[r * w + j] = c;
                    cut[r * w + j] = i;
                }
            }
        }
    }
    Some(Solved {
        longest_s: best[k * w + n],
        order,
        legs,
        cut,
    })
}

/// The bound of [`Split::lower_bound_s`].
fn lower_bound_s(layout: &Layout, vehicles: &[Vehicle]) -> f64 {
    let [a, b] = &layout.zigzags;
    let bands: f64 = a
        .bands
        .iter()
        .zip(&b.bands)
        .map(|(x, y)| x.length().min(y.length()))
        .sum();
    let turns = (layout.bands() - vehicles.len()) as f64 * layout.arc_m();
    let ends: Vec<[f64; 2]> = a
        .bands
        .iter()
        .chain(&b.bands)
        .flat_map(|b| [b.start, b.end])
        .collect();
    let trips: f64 = vehicles
        .iter()
        .map(|v| {
            2.0 * ends
                .iter()
                .map(|e| dist2(v.home, *e))
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    let speeds: f64 = vehicles.iter().map(|v| v.speed_mps).sum();
    // Some vehicle flies each band: at least out to one of its ends, along it and back.
    let farthest = a
        .bands
        .iter()
        .zip(&b.bands)
        .map(|(x, y)| {
            vehicles
                .iter()
                .map(|v| {
                    let trip = |b: &Band| {
                        b.length() + 2.0 * dist2(v.home, b.start).min(dist2(v.home, b.end))
                    };
                    trip(x).min(trip(y)) / v.speed_mps
                })
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    ((bands + turns + trips) / speeds).max(farthest)
}

/// The fleet's objective at `alpha_deg`: the split's longest time (s), infinite
/// where the angle has fewer bands than vehicles.
pub fn longest_s(polygon: &[[f64; 2]], alpha_deg: f64, d: f64, vehicles: &[Vehicle]) -> f64 {
    Layout::new(polygon, alpha_deg, d)
        .and_then(|l| solve(&l, vehicles))
        .map_or(f64::INFINITY, |s| s.longest_s)
}

#[cfg(test)]
pub(crate) mod tests;
