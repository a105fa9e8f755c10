//! The four ways to fly one angle's zigzag, for a mission that takes off from and
//! returns to a home point: band 1 entered at either end (which puts every turn on
//! one side or the other, so the band ends and Ct change), flown from band 1 to the
//! last band or back. [`mission_estimate`] is the angle search's objective with a
//! home: the flown Ct plus both transit legs as straight lines in the plane.

use std::cell::RefCell;

use super::zigzag::{from_strips, layout, walk, Frame, Zigzag};
use crate::geometry::dist2;

/// How a zigzag is flown.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FlightOrder {
    /// Band 1 entered at the other end than DESIGN §1.2's rule (the end with the
    /// larger x): every turn lies on the other side, and the bands' ends move with it.
    pub flipped: bool,
    /// Flown from the last band to band 1.
    pub reversed: bool,
}

impl FlightOrder {
    /// The four orders, DESIGN §1.2's own first: the order ties are broken in.
    pub const ALL: [Self; 4] = [
        Self {
            flipped: false,
            reversed: false,
        },
        Self {
            flipped: false,
            reversed: true,
        },
        Self {
            flipped: true,
            reversed: false,
        },
        Self {
            flipped: true,
            reversed: true,
        },
    ];
}

/// One way to fly the zigzag: its Ct and where it starts and ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The order.
    pub order: FlightOrder,
    /// Ct of the zigzag flown this way (bands plus arcs, m).
    pub cost_m: f64,
    /// The first band's entry point.
    pub start: [f64; 2],
    /// The last band's exit point.
    pub end: [f64; 2],
}

impl Candidate {
    /// Ct plus the straight legs from `home` to the start and from the end back.
    pub fn estimate(&self, home: [f64; 2]) -> f64 {
        // The legs summed first: a zigzag flown both ways then ties exactly.
        self.cost_m + (dist2(home, self.start) + dist2(self.end, home))
    }
}

/// The four candidates at `alpha_deg` in [`FlightOrder::ALL`]'s order, or `None`
/// for degenerate input (see [`super::cost`]). Allocates nothing for up to a few
/// thousand bands, like [`super::cost`].
pub fn candidates(polygon: &[[f64; 2]], alpha_deg: f64, spacing_m: f64) -> Option<[Candidate; 4]> {
    thread_local! {
        static STRIPS: RefCell<Vec<[f64; 2]>> = const { RefCell::new(Vec::new()) };
    }
    let run = |strips: &mut Vec<[f64; 2]>| {
        let frame = layout(polygon, alpha_deg, spacing_m, strips)?;
        let [a, b] = [false, true].map(|flipped| ends(&flipped_frame(&frame, flipped), strips));
        let one = |(cost_m, start, end): (f64, [f64; 2], [f64; 2]), order: FlightOrder| {
            let (start, end) = if order.reversed {
                (end, start)
            } else {
                (start, end)
            };
            Candidate {
                order,
                cost_m,
                start,
                end,
            }
        };
        let [o0, o1, o2, o3] = FlightOrder::ALL;
        Some([one(a, o0), one(a, o1), one(b, o2), one(b, o3)])
    };
    STRIPS.with(|cell| match cell.try_borrow_mut() {
        Ok(mut strips) => {
            let c = run(&mut strips);
            if strips.capacity() > 4096 {
                *strips = Vec::new();
            }
            c
        }
        Err(_) => run(&mut Vec::new()),
    })
}

/// The shortest candidate from and back to `home` by [`Candidate::estimate`]. Two
/// orders that fly the same zigzag both ways tie exactly (the same two legs, swapped):
/// the one whose first leg is the shorter is taken, so the survey starts sooner;
/// remaining ties go to the first in [`FlightOrder::ALL`].
pub fn best_candidate(
    polygon: &[[f64; 2]],
    alpha_deg: f64,
    spacing_m: f64,
    home: [f64; 2],
) -> Option<Candidate> {
    let all = candidates(polygon, alpha_deg, spacing_m)?;
    let key = |c: &Candidate| (c.estimate(home), dist2(home, c.start));
    let mut best = all[0];
    for c in &all[1..] {
        let (k, b) = (key(c), key(&best));
        if k.0 < b.0 || (k.0 == b.0 && k.1 < b.1) {
            best = *c;
        }
    }
    Some(best)
}

/// The angle search's objective with a home: the least [`Candidate::estimate`] at
/// `alpha_deg`; `f64::INFINITY` for degenerate input, like [`super::cost`].
pub fn mission_estimate(
    polygon: &[[f64; 2]],
    alpha_deg: f64,
    spacing_m: f64,
    home: [f64; 2],
) -> f64 {
    candidates(polygon, alpha_deg, spacing_m).map_or(f64::INFINITY, |all| {
        all.iter()
            .map(|c| c.estimate(home))
            .fold(f64::INFINITY, f64::min)
    })
}

/// The zigzag at `alpha_deg` flown in `order`: bands in flight order, Ct of that
/// order. DESIGN §1.2's [`super::zigzag`] is the default order.
pub fn zigzag_in_order(
    polygon: &[[f64; 2]],
    alpha_deg: f64,
    spacing_m: f64,
    order: FlightOrder,
) -> Zigzag {
    let mut strips = Vec::new();
    let Some(frame) = layout(polygon, alpha_deg, spacing_m, &mut strips) else {
        return super::zigzag(polygon, alpha_deg, spacing_m);
    };
    let mut zz = from_strips(&flipped_frame(&frame, order.flipped), &strips, alpha_deg);
    if order.reversed {
        reverse(&mut zz);
    }
    zz
}

/// The zigzags at `alpha_deg` entered at either end of band 1 (`flipped` false, then
/// true), from one layout of the strips: what [`zigzag_in_order`] gives for those two
/// orders, or `None` for degenerate input.
pub fn zigzags_both_entries(
    polygon: &[[f64; 2]],
    alpha_deg: f64,
    spacing_m: f64,
) -> Option<[Zigzag; 2]> {
    thread_local! {
        static STRIPS: RefCell<Vec<[f64; 2]>> = const { RefCell::new(Vec::new()) };
    }
    let run = |strips: &mut Vec<[f64; 2]>| {
        let frame = layout(polygon, alpha_deg, spacing_m, strips)?;
        Some([false, true].map(|f| from_strips(&flipped_frame(&frame, f), strips, alpha_deg)))
    };
    STRIPS.with(|cell| match cell.try_borrow_mut() {
        Ok(mut strips) => {
            let z = run(&mut strips);
            if strips.capacity() > 4096 {
                *strips = Vec::new();
            }
            z
        }
        Err(_) => run(&mut Vec::new()),
    })
}

/// The zigzag flown the other way round: the last band first, each band from its
/// end to its start. The heading is the last band's direction turned round.
fn reverse(zz: &mut Zigzag) {
    let n = zz.bands.len();
    if n == 0 {
        return;
    }
    zz.bands.reverse();
    for b in &mut zz.bands {
        std::mem::swap(&mut b.start, &mut b.end);
    }
    // Band i flies along (−1)^(i−1)·heading, so the last one along (−1)^(n−1)·heading;
    // flown backwards, (−1)^n·heading.
    if n % 2 == 1 {
        zz.heading = [-zz.heading[0], -zz.heading[1]];
    }
}

fn flipped_frame(frame: &Frame, flipped: bool) -> Frame {
    Frame {
        first_towards_minus_s: frame.first_towards_minus_s != flipped,
        ..*frame
    }
}

/// Ct, band 1's entry and the last band's exit of the walk in `frame`.
fn ends(frame: &Frame, strips: &[[f64; 2]]) -> (f64, [f64; 2], [f64; 2]) {
    let last = strips.len().saturating_sub(1);
    let t = |i: usize| frame.t0 + (i as f64 + 0.5) * frame.spacing;
    let (mut start, mut end) = ([f64::NAN; 2], [f64::NAN; 2]);
    let (bands, arcs) = walk(frame, strips, |i, s0, s1| {
        if i == 0 {
            start = frame.point(s0, t(0));
        }
        if i == last {
            end = frame.point(s1, t(last));
        }
    });
    (bands + arcs, start, end)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coverage::{cost, zigzag};

    const CONCAVE: [[f64; 2]; 6] = [
        [300.0, 200.0],
        [800.0, 220.0],
        [760.0, 650.0],
        [560.0, 420.0],
        [420.0, 640.0],
        [350.0, 600.0],
    ];

    #[test]
    fn the_default_order_is_designs_zigzag_and_every_order_matches_its_own_zigzag() {
        for alpha in [0.0, 17.3, 90.0, 133.0, 250.5] {
            let all = candidates(&CONCAVE, alpha, 80.0).unwrap();
            let zz = zigzag(&CONCAVE, alpha, 80.0);
            assert_eq!(all[0].cost_m, cost(&CONCAVE, alpha, 80.0));
            assert_eq!((all[0].start, all[0].end), (zz.start(), zz.end()));
            for c in all {
                let z = zigzag_in_order(&CONCAVE, alpha, 80.0, c.order);
                assert!((z.cost_m - c.cost_m).abs() < 1e-9, "{alpha} {c:?}");
                assert_eq!((z.start(), z.end()), (c.start, c.end), "{alpha} {c:?}");
                // The bands join: each band's end and the next one's start lie D apart.
                for w in z.bands.windows(2) {
                    assert!((dist2(w[0].end, w[1].start) - 80.0).abs() < 1e-6);
                }
                // The arcs bulge the way the band before them flies.
                for (arc, b) in z.arcs().iter().zip(&z.bands) {
                    let l = b.length();
                    if l > 1e-9 {
                        let u = [(b.end[0] - b.start[0]) / l, (b.end[1] - b.start[1]) / l];
                        assert!((u[0] * arc.bulge[0] + u[1] * arc.bulge[1] - 1.0).abs() < 1e-9);
                    }
                }
            }
            let both = zigzags_both_entries(&CONCAVE, alpha, 80.0).unwrap();
            for (z, flipped) in both.iter().zip([false, true]) {
                let order = FlightOrder {
                    flipped,
                    reversed: false,
                };
                assert_eq!(*z, zigzag_in_order(&CONCAVE, alpha, 80.0, order));
            }
            // Reversed orders fly the same zigzag: the same Ct, the ends swapped.
            assert_eq!(all[1].cost_m, all[0].cost_m);
            assert_eq!((all[1].start, all[1].end), (all[0].end, all[0].start));
        }
    }

    #[test]
    fn the_best_candidate_is_the_least_estimate_and_the_objective_is_its_value() {
        for home in [[100.0, 100.0], [900.0, 700.0], [560.0, 500.0]] {
            for alpha in [3.0, 45.0, 101.0, 300.0] {
                let best = best_candidate(&CONCAVE, alpha, 80.0, home).unwrap();
                let all = candidates(&CONCAVE, alpha, 80.0).unwrap();
                let least = all
                    .iter()
                    .map(|c| c.estimate(home))
                    .fold(f64::INFINITY, f64::min);
                assert_eq!(best.estimate(home), least);
                assert_eq!(mission_estimate(&CONCAVE, alpha, 80.0, home), least);
                assert!(dist2(home, best.start) <= dist2(home, best.end));
            }
        }
    }
}
