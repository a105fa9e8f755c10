//! Tests of the zigzag geometry and the coverage metrics against closed forms worked
//! out by hand, structural invariants, and random polygons.

use std::f64::consts::{FRAC_1_SQRT_2, PI, SQRT_2};

use approx::assert_relative_eq;
use geo::{ConvexHull, Coord, MultiPoint, Point};
use proptest::prelude::*;

use super::zigzag::{axes, dot};
use super::*;
use crate::control::Control;
use crate::geometry::{dist2, length2};

/// [`super::footprint_coverage`] never cancelled.
fn footprint_coverage(polygon: &[[f64; 2]], path: &[[f64; 2]], half_width: f64) -> (f64, f64) {
    super::footprint_coverage(polygon, path, half_width, &Control::new()).unwrap()
}

/// [`super::outside_length`] never cancelled.
fn outside_length(polygon: &[[f64; 2]], path: &[[f64; 2]]) -> (f64, f64) {
    super::outside_length(polygon, path, &Control::new()).unwrap()
}

fn rect(w: f64, h: f64) -> Vec<[f64; 2]> {
    vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]
}

fn reversed(p: &[[f64; 2]]) -> Vec<[f64; 2]> {
    p.iter().rev().copied().collect()
}

/// nb bands of length `len` joined by nb − 1 semicircles of diameter D.
fn uniform(nb: usize, len: f64, d: f64) -> f64 {
    nb as f64 * len + (nb - 1) as f64 * PI * d / 2.0
}

fn assert_point(p: [f64; 2], q: [f64; 2], tol: f64) {
    assert!(
        (p[0] - q[0]).abs() <= tol && (p[1] - q[1]).abs() <= tol,
        "{p:?} != {q:?}"
    );
}

#[test]
fn rectangle_cost_matches_closed_form_at_the_four_axis_angles() {
    let (w, h, d) = (500.0, 300.0, 80.0);
    let r = rect(w, h);
    // Bands along x: ceil(300/80) = 4 bands of 500 m; along y: ceil(500/80) = 7 of 300 m.
    let along_x = uniform(4, w, d);
    let along_y = uniform(7, h, d);
    for poly in [r.clone(), reversed(&r)] {
        for (alpha, expected) in [
            (0.0, along_x),
            (90.0, along_y),
            (180.0, along_x),
            (270.0, along_y),
        ] {
            assert_relative_eq!(cost(&poly, alpha, d), expected, max_relative = 1e-6);
            assert_relative_eq!(
                zigzag(&poly, alpha, d).cost_m,
                expected,
                max_relative = 1e-6
            );
        }
    }
    // 4·500 + 3·π·40 = 2376.99111843…
    assert_relative_eq!(along_x, 2_376.991_118_430_775, max_relative = 1e-12);
}

#[test]
fn rotated_square_cost_matches_closed_form_along_its_sides() {
    // A square of side 200 rotated by 45°: at α = 45° the bands run along two of its
    // sides, ceil(200/60) = 4 bands of 200 m, as for the axis-aligned square at 0°.
    let a = 200.0;
    let c = [1000.0, -300.0];
    let sq: Vec<[f64; 2]> = [[0.0, 0.0], [a, 0.0], [a, a], [0.0, a]]
        .iter()
        .map(|p| {
            [
                c[0] + (p[0] - p[1]) * FRAC_1_SQRT_2,
                c[1] + (p[0] + p[1]) * FRAC_1_SQRT_2,
            ]
        })
        .collect();
    let expected = uniform(4, a, 60.0);
    for poly in [sq.clone(), reversed(&sq)] {
        for alpha in [45.0, 135.0, 225.0, 315.0] {
            assert_relative_eq!(cost(&poly, alpha, 60.0), expected, max_relative = 1e-6);
        }
    }
}

#[test]
fn width_not_a_multiple_of_spacing_gets_an_extra_band() {
    // 400 × 250, D = 80, α = 0: 3·80 = 240 < 250, so a 4th band (the paper's b_{n+1})
    // at y = 280 covers the last 10 m. Every strip spans x ∈ [0, 400]:
    // Ct = 4·400 + 3·π·80/2 = 1600 + 120π = 1976.99111843…
    let z = zigzag(&rect(400.0, 250.0), 0.0, 80.0);
    assert_eq!(z.bands.len(), 4);
    assert_relative_eq!(z.cost_m, 1600.0 + 120.0 * PI, max_relative = 1e-12);
    assert_relative_eq!(z.bands[3].start[1], 280.0, max_relative = 1e-12);
    // An exact multiple gets no extra band: 400 × 240 has 3 bands, 1200 + 80π.
    let z = zigzag(&rect(400.0, 240.0), 0.0, 80.0);
    assert_eq!(z.bands.len(), 3);
    assert_relative_eq!(z.cost_m, 1200.0 + 80.0 * PI, max_relative = 1e-12);
    // Narrower than one strip: still one band, no arc.
    let z = zigzag(&rect(400.0, 30.0), 0.0, 80.0);
    assert_eq!(z.bands.len(), 1);
    assert_relative_eq!(z.cost_m, 400.0, max_relative = 1e-12);
}

#[test]
fn band_spans_its_whole_strip_not_just_its_centre_line() {
    // Right triangle (0,0), (100,0), (0,100), D = 50, α = 0 (the paper's bv-line
    // adjustment). Strip 1 is y ∈ [0, 50]: the hypotenuse x = 100 − y reaches x = 100
    // at y = 0, so band 1 spans x ∈ [0, 100], not [0, 75] as on its centre line
    // y = 25. Strip 2, y ∈ [50, 100], spans x ∈ [0, 50]. Band 1 starts at its larger
    // x, (100, 25), flies west to (0, 25); the turn is on the s_min side where both
    // extents are 0; band 2 flies east from (0, 75) to its own s_max, (50, 75).
    // Ct = 100 + 50 + π·50/2 = 150 + 25π = 228.5398163…
    let tri = [[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]];
    for poly in [tri.to_vec(), reversed(&tri)] {
        let z = zigzag(&poly, 0.0, 50.0);
        assert_relative_eq!(z.cost_m, 150.0 + 25.0 * PI, max_relative = 1e-12);
        assert_eq!(z.bands.len(), 2);
        assert_point(z.bands[0].start, [100.0, 25.0], 1e-9);
        assert_point(z.bands[0].end, [0.0, 25.0], 1e-9);
        assert_point(z.bands[1].start, [0.0, 75.0], 1e-9);
        assert_point(z.bands[1].end, [50.0, 75.0], 1e-9);
        assert_relative_eq!(z.arc_length_m, 25.0 * PI, max_relative = 1e-12);
    }
}

#[test]
fn turns_take_the_outer_value_of_two_different_extents() {
    // Trapezoid (0,0), (300,0), (200,150), (50,150), D = 50, α = 0: 3 bands.
    // Left side x = y/3, right side x = 300 − 2y/3, so the strip extents are
    //   strip 1, y ∈ [0, 50]:    [0,      300    ]
    //   strip 2, y ∈ [50, 100]:  [50/3,   800/3  ]
    //   strip 3, y ∈ [100, 150]: [100/3,  700/3  ]
    // Band 1 starts at x = 300 and flies west; turn 1 (west side) takes
    // min(0, 50/3) = 0, so band 2 is extended from 50/3 to 0; turn 2 (east side)
    // takes max(800/3, 700/3) = 800/3, so band 3 is extended from 700/3 to 800/3;
    // band 3 ends at its own s_min, 100/3.
    // Ct = 300 + 800/3 + (800/3 − 100/3) + 2·π·25 = 800 + 50π.
    let trap = [[0.0, 0.0], [300.0, 0.0], [200.0, 150.0], [50.0, 150.0]];
    let z = zigzag(&trap, 0.0, 50.0);
    assert_relative_eq!(z.cost_m, 800.0 + 50.0 * PI, max_relative = 1e-12);
    let expected = [
        ([300.0, 25.0], [0.0, 25.0]),
        ([0.0, 75.0], [800.0 / 3.0, 75.0]),
        ([800.0 / 3.0, 125.0], [100.0 / 3.0, 125.0]),
    ];
    assert_eq!(z.bands.len(), 3);
    for (b, (s, e)) in z.bands.iter().zip(expected) {
        assert_point(b.start, s, 1e-9);
        assert_point(b.end, e, 1e-9);
    }
    // α = 180°: the strips start from the top (n = (0, −1)), band 1 is y = 125 and
    // starts at its larger x, 700/3, flying west; turn 1 (west end) takes the
    // westmost x of strips 1 and 2, min(100/3, 50/3) = 50/3; turn 2 (east end) the
    // eastmost, max(800/3, 300) = 300; band 3 ends at its own westmost x, 0.
    // Ct = (700/3 − 50/3) + (300 − 50/3) + 300 + 50π = 800 + 50π as well.
    let z = zigzag(&trap, 180.0, 50.0);
    let expected = [
        ([700.0 / 3.0, 125.0], [50.0 / 3.0, 125.0]),
        ([50.0 / 3.0, 75.0], [300.0, 75.0]),
        ([300.0, 25.0], [0.0, 25.0]),
    ];
    for (b, (s, e)) in z.bands.iter().zip(expected) {
        assert_point(b.start, s, 1e-9);
        assert_point(b.end, e, 1e-9);
    }
    assert_relative_eq!(z.cost_m, 800.0 + 50.0 * PI, max_relative = 1e-12);
}

/// An irregular convex-ish hexagon used by the structural tests.
fn hexagon() -> Vec<[f64; 2]> {
    vec![
        [300.0, 200.0],
        [800.0, 220.0],
        [900.0, 400.0],
        [760.0, 650.0],
        [350.0, 600.0],
        [250.0, 420.0],
    ]
}

/// Checks the structure DESIGN §1.2 asks of every zigzag over `poly`.
fn check_structure(poly: &[[f64; 2]], alpha: f64, d: f64) {
    let z = zigzag(poly, alpha, d);
    assert!(!z.is_empty());
    let (u, n) = axes(alpha);
    let t0 = poly
        .iter()
        .map(|&p| dot(p, n))
        .fold(f64::INFINITY, f64::min);
    let scale = poly
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(1.0, f64::max);
    let tol = 1e-9 * scale;
    // The start is band 1's end with the larger x (tie: larger y).
    let b1 = z.bands[0];
    if u[0].abs() >= 1e-12 {
        assert!(b1.start[0] >= b1.end[0] - tol, "α={alpha}: {b1:?}");
    } else {
        assert!(b1.start[1] >= b1.end[1] - tol, "α={alpha}: {b1:?}");
    }
    assert_eq!(z.start(), b1.start);
    assert_eq!(z.end(), z.bands.last().unwrap().end);
    for (i, b) in z.bands.iter().enumerate() {
        // Parallel to u(α), at offset t0 + (i + ½)·D.
        let t = t0 + (i as f64 + 0.5) * d;
        assert!((dot(b.start, n) - t).abs() <= tol, "α={alpha} band {i}");
        assert!((dot(b.end, n) - t).abs() <= tol, "α={alpha} band {i}");
        // Flight direction alternates: band i flies along (−1)^i · heading.
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        let ds = dot(b.end, z.heading) - dot(b.start, z.heading);
        assert!(sign * ds >= -tol, "α={alpha} band {i} flies the wrong way");
    }
    for w in z.bands.windows(2) {
        // A common perpendicular: same s, offsets D apart.
        assert!((dot(w[0].end, u) - dot(w[1].start, u)).abs() <= tol);
        assert_relative_eq!(
            dot(w[1].start, n) - dot(w[0].end, n),
            d,
            max_relative = 1e-9
        );
    }
    let sum: f64 = z.bands.iter().map(Band::length).sum();
    assert_relative_eq!(sum, z.band_length_m, max_relative = 1e-9);
    assert_relative_eq!(
        z.arc_length_m,
        (z.bands.len() - 1) as f64 * PI * d / 2.0,
        max_relative = 1e-12
    );
    assert_eq!(z.cost_m, z.band_length_m + z.arc_length_m);
    assert_eq!(z.cost_m, cost(poly, alpha, d));
}

#[test]
fn start_turns_and_band_geometry_hold_in_every_quadrant() {
    let hex = hexagon();
    for alpha in [
        0.0, 10.0, 37.1, 80.0, 90.0, 100.0, 170.0, 180.0, 190.0, 260.0, 270.0, 280.0, 350.0, -30.0,
        400.0,
    ] {
        check_structure(&hex, alpha, 80.0);
        check_structure(&reversed(&hex), alpha, 80.0);
        check_structure(&u_shape(), alpha, 50.0);
    }
    // α = 90°: a tie in x, the start is the larger y (the north end).
    let z = zigzag(&rect(500.0, 300.0), 90.0, 80.0);
    assert_point(z.start(), [500.0 - 40.0, 300.0], 1e-9);
    // α = 270°: also the north end, now band 1 lies on the x = 40 side.
    let z = zigzag(&rect(500.0, 300.0), 270.0, 80.0);
    assert_point(z.start(), [40.0, 300.0], 1e-9);
    // α = 0° and 180°: the east end.
    assert_point(
        zigzag(&rect(500.0, 300.0), 0.0, 80.0).start(),
        [500.0, 40.0],
        1e-9,
    );
    assert_point(
        zigzag(&rect(500.0, 300.0), 180.0, 80.0).start(),
        [500.0, 260.0],
        1e-9,
    );
}

#[test]
fn arcs_are_outward_semicircles_between_band_ends() {
    let z = zigzag(&hexagon(), 37.0, 80.0);
    let arcs = z.arcs();
    assert_eq!(arcs.len(), z.bands.len() - 1);
    for (i, a) in arcs.iter().enumerate() {
        assert_eq!(a.from, z.bands[i].end);
        assert_eq!(a.to, z.bands[i + 1].start);
        assert_relative_eq!(a.radius, 40.0, max_relative = 1e-12);
        // Bulges along the flight direction of the band that ends there.
        let b = z.bands[i];
        let dir = [b.end[0] - b.start[0], b.end[1] - b.start[1]];
        assert!(dot(dir, a.bulge) > 0.0);
        let pts = a.points(5.0);
        assert_eq!(pts.first(), Some(&a.from));
        assert_eq!(pts.last(), Some(&a.to));
        assert!(pts.len() > (PI * 40.0 / 5.0).ceil() as usize);
        for w in pts.windows(2) {
            assert!(length2(w) <= 5.0 + 1e-9);
        }
        for p in &pts {
            let r = (p[0] - a.centre[0]).hypot(p[1] - a.centre[1]);
            assert_relative_eq!(r, 40.0, max_relative = 1e-9);
            assert!(dot([p[0] - a.centre[0], p[1] - a.centre[1]], a.bulge) >= -1e-9);
        }
        // At least 8 segments even for a coarse step.
        assert_eq!(a.points(1e6).len(), MIN_ARC_SEGMENTS + 1);
    }
    // The polyline: band ends and arc samples in flight order.
    let pl = z.polyline(5.0);
    assert_eq!(pl[0], z.start());
    assert_eq!(pl[1], z.bands[0].end);
    assert_eq!(*pl.last().unwrap(), z.end());
    let per_arc = arcs[0].points(5.0).len() - 2;
    assert_eq!(pl.len(), 2 * z.bands.len() + arcs.len() * per_arc);
    // Chords are shorter than the arcs, by less than 0.1 % at this step.
    let len = length2(&pl);
    assert!(len <= z.cost_m + 1e-9 && len >= z.cost_m * 0.999);
}

fn u_shape() -> Vec<[f64; 2]> {
    vec![
        [0.0, 0.0],
        [300.0, 0.0],
        [300.0, 200.0],
        [200.0, 200.0],
        [200.0, 100.0],
        [100.0, 100.0],
        [100.0, 200.0],
        [0.0, 200.0],
    ]
}

fn l_shape() -> Vec<[f64; 2]> {
    vec![
        [0.0, 0.0],
        [200.0, 0.0],
        [200.0, 100.0],
        [100.0, 100.0],
        [100.0, 200.0],
        [0.0, 200.0],
    ]
}

#[test]
fn u_shape_bands_fly_across_the_notch() {
    // D = 50, α = 0: 4 bands at y = 25, 75, 125, 175, all over x ∈ [0, 300] (every
    // strip reaches both outer sides; y = 100 only touches the notch's floor). Bands
    // 3 and 4 cross the notch x ∈ (100, 200): 200 m flown outside. The arcs lie
    // wholly outside too (beyond x = 300 or x = 0).
    let u = u_shape();
    let z = zigzag(&u, 0.0, 50.0);
    assert_eq!(z.bands.len(), 4);
    assert_relative_eq!(z.cost_m, uniform(4, 300.0, 50.0), max_relative = 1e-12);
    assert_relative_eq!(notch_length(&u, &z), 200.0, max_relative = 1e-12);
    let pl = z.polyline(2.0);
    let arcs_flown = length2(&pl) - z.band_length_m;
    let (outside, total) = outside_length(&u, &pl);
    assert_relative_eq!(total, length2(&pl), max_relative = 1e-12);
    assert_relative_eq!(outside, 200.0 + arcs_flown, max_relative = 1e-6);
}

#[test]
fn l_shape_bands_cut_the_inner_corner_at_135_degrees() {
    // α = 135°: bands on the lines x + y = c, n = (−1, −1)/√2, t0 = −300/√2 (the
    // vertices (200,100) and (100,200)), band i on c_i = 300 − √2·(i − ½)·D.
    // For c ∈ (200, 300) the line runs through the notch square (100,200)² from
    // (c − 100, 100) to (100, c − 100): √2·(c − 200) outside, between the two arms.
    // D = 30: c_1 = 278.79, c_2 = 236.36, c_3 = 193.9 (below 200, no crossing).
    let l = l_shape();
    let d = 30.0;
    let z = zigzag(&l, 135.0, d);
    let expected: f64 = (1..=z.bands.len())
        .map(|i| 300.0 - SQRT_2 * (i as f64 - 0.5) * d)
        .filter(|&c| c > 200.0)
        .map(|c| SQRT_2 * (c - 200.0))
        .sum();
    assert_relative_eq!(
        expected,
        SQRT_2 * (78.786_796_564 + 36.360_389_693),
        max_relative = 1e-9
    );
    assert_relative_eq!(notch_length(&l, &z), expected, max_relative = 1e-9);
    let (outside, _) = outside_length(&l, &z.polyline(2.0));
    assert!(outside > expected);
    // At α = 0 no band crosses the notch (the upper strips only span the left arm),
    // yet band 3 is extended over the notch to meet band 2's turn at x = 200: that is
    // outside the area but is a turn extension, not a notch crossing.
    let z = zigzag(&l, 0.0, 50.0);
    assert_eq!(notch_length(&l, &z), 0.0);
    let (outside, _) = outside_length(&l, &z.polyline(2.0));
    assert!(outside > 100.0 - 1e-6);
}

#[test]
fn convex_areas_have_no_notch_crossings() {
    for poly in [
        hexagon(),
        rect(500.0, 300.0),
        vec![[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]],
    ] {
        for alpha in [0.0, 23.0, 45.0, 90.0, 133.0, 200.0, 301.0] {
            let z = zigzag(&poly, alpha, 40.0);
            assert!(notch_length(&poly, &z).abs() <= 1e-9, "α = {alpha}");
        }
    }
    // A rectangle at α = 0 is flown inside except for its arcs.
    let r = rect(500.0, 300.0);
    let z = zigzag(&r, 0.0, 80.0);
    let pl = z.polyline(1.0);
    let (outside, total) = outside_length(&r, &pl);
    assert_relative_eq!(outside, total - z.band_length_m, max_relative = 1e-6);
    // A path strictly inside a convex area is not outside at all.
    let (outside, total) = outside_length(&r, &[[10.0, 10.0], [490.0, 10.0], [250.0, 290.0]]);
    assert!(outside.abs() <= 1e-9);
    assert_relative_eq!(total, 480.0 + 240.0_f64.hypot(280.0), max_relative = 1e-12);
}

#[test]
fn footprint_of_one_segment_matches_the_analytic_fraction() {
    let r = rect(100.0, 50.0);
    // A segment across the whole rectangle at y = 25, half width 10: the band
    // y ∈ [15, 35] over x ∈ [0, 100], 2000 of 5000 m²; the round caps lie outside.
    let (area, f) = footprint_coverage(&r, &[[-20.0, 25.0], [120.0, 25.0]], 10.0);
    assert_relative_eq!(area, 5000.0, max_relative = 1e-12);
    assert_relative_eq!(f, 0.4, max_relative = 1e-9);
    // A segment from x = 20 to 80 inside: 60·20 plus two half discs of radius 10,
    // (1200 + 100π)/5000 = 0.302832; the buffer's polygonal discs are a little smaller.
    let (_, f) = footprint_coverage(&r, &[[20.0, 25.0], [80.0, 25.0]], 10.0);
    assert_relative_eq!(f, (1200.0 + 100.0 * PI) / 5000.0, max_relative = 2e-3);
    // Half width beyond the rectangle: everything covered.
    let (_, f) = footprint_coverage(&r, &[[-20.0, 25.0], [120.0, 25.0]], 40.0);
    assert_relative_eq!(f, 1.0, max_relative = 1e-9);
}

#[test]
fn degenerate_input_gives_infinite_cost_and_no_panic() {
    let r = rect(100.0, 50.0);
    let bad: Vec<(Vec<[f64; 2]>, f64, f64)> = vec![
        (vec![], 0.0, 10.0),
        (vec![[0.0, 0.0], [1.0, 1.0]], 0.0, 10.0),
        (vec![[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]], 0.0, 10.0),
        (vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], 0.0, 10.0),
        (
            vec![[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]],
            0.0,
            10.0,
        ),
        (vec![[0.0, 0.0], [f64::NAN, 0.0], [0.0, 1.0]], 0.0, 10.0),
        (
            vec![[0.0, 0.0], [f64::INFINITY, 0.0], [0.0, 1.0]],
            0.0,
            10.0,
        ),
        (r.clone(), f64::NAN, 10.0),
        (r.clone(), f64::INFINITY, 10.0),
        (r.clone(), 0.0, 0.0),
        (r.clone(), 0.0, -5.0),
        (r.clone(), 0.0, f64::NAN),
        (r.clone(), 0.0, f64::INFINITY),
        (r.clone(), 0.0, 1e-6), // 5·10⁷ bands: more than MAX_BANDS
    ];
    for (poly, alpha, d) in bad {
        assert_eq!(cost(&poly, alpha, d), f64::INFINITY, "{poly:?} {alpha} {d}");
        let z = zigzag(&poly, alpha, d);
        assert!(z.is_empty() && z.arcs().is_empty() && z.polyline(1.0).is_empty());
        assert_eq!(z.cost_m, f64::INFINITY);
        assert!(z.start()[0].is_nan() && z.end()[1].is_nan());
        // With no bands, nothing is covered by strips and no band crosses a notch.
        assert_eq!(strip_coverage(&poly, &z), 0.0, "{poly:?} {alpha} {d}");
        assert_eq!(notch_length(&poly, &z), 0.0, "{poly:?} {alpha} {d}");
        // A 1 m segment on the rectangle's south edge, photographed d to each side.
        let (area, f) = footprint_coverage(&poly, &[[0.0, 0.0], [1.0, 0.0]], d);
        if poly != r {
            // A degenerate polygon has no area to cover.
            assert_eq!((area, f), (0.0, 0.0), "{poly:?} {d}");
        } else if !(d > 0.0 && d.is_finite()) {
            assert_eq!((area, f), (5000.0, 0.0), "{d}");
        } else {
            // Inside the rectangle: the 1 × d strip and the east cap's quarter disc.
            assert_eq!(area, 5000.0);
            let inside = d + PI * d * d / 4.0;
            if d >= 1.0 {
                assert_relative_eq!(f, inside / 5000.0, max_relative = 1e-2);
            } else {
                // A 1 µm half width: a sliver, within the buffer's rounding at that scale.
                assert!(f > 0.0 && f < 2.0 * inside / 5000.0, "{f}");
            }
        }
        // The NaN splits the path into two single points: nothing is flown.
        assert_eq!(
            outside_length(&poly, &[[0.0, 0.0], [f64::NAN, 0.0], [1.0, 0.0]]),
            (0.0, 0.0),
            "{poly:?}"
        );
        if poly != r {
            // A degenerate polygon counts the whole path as outside.
            assert_eq!(
                outside_length(&poly, &[[0.0, 0.0], [3.0, 4.0]]),
                (5.0, 5.0),
                "{poly:?}"
            );
        }
    }
    // A closing duplicate is ignored.
    let mut closed = r.clone();
    closed.push(r[0]);
    assert_eq!(cost(&closed, 30.0, 20.0), cost(&r, 30.0, 20.0));
    // Metrics on odd paths.
    assert_eq!(footprint_coverage(&r, &[], 5.0), (5000.0, 0.0));
    assert_eq!(footprint_coverage(&r, &[[50.0, 25.0]], -1.0), (5000.0, 0.0));
    // A single point photographs a disc; geo's polygonal disc is 0.6 % smaller.
    let (_, f) = footprint_coverage(&r, &[[50.0, 25.0]], 10.0);
    assert_relative_eq!(f, 100.0 * PI / 5000.0, max_relative = 1e-2);
    assert_eq!(outside_length(&r, &[]), (0.0, 0.0));
}

#[test]
fn large_polygon_cost_is_linear_in_vertices() {
    // A 200-vertex star: many edges span several strips; `cost` still equals the
    // zigzag's and every structural invariant holds.
    let poly = star(200, 1000.0, 0.6);
    for alpha in [0.0, 17.0, 89.0, 145.0, 233.0] {
        check_structure(&poly, alpha, 25.0);
    }
}

/// A deterministic star-shaped polygon of `n` vertices with radii in
/// [r·(1 − depth), r].
fn star(n: usize, r: f64, depth: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let th = 2.0 * PI * k as f64 / n as f64;
            // A fixed pseudo-random radius pattern (no RNG needed for determinism).
            let f = ((k * 7919) % 101) as f64 / 100.0;
            let rr = r * (1.0 - depth * f);
            [rr * th.cos() + 5000.0, rr * th.sin() - 2000.0]
        })
        .collect()
}

fn star_strategy() -> impl Strategy<Value = Vec<[f64; 2]>> {
    (3usize..=40).prop_flat_map(|n| {
        (
            prop::collection::vec(1.0f64..1.9, n),
            prop::collection::vec(0.2f64..1.0, n),
            0.0f64..(2.0 * PI),
            -1000.0f64..1000.0,
            -1000.0f64..1000.0,
        )
            .prop_map(|(gaps, radii, phase, cx, cy)| {
                // Gaps below π (the largest gap is at most 1.9/(1.9 + 2) of the
                // circle), so the ring is simple and star-shaped about (cx, cy).
                let total: f64 = gaps.iter().sum();
                let mut th = phase;
                gaps.iter()
                    .zip(&radii)
                    .map(|(g, r)| {
                        th += 2.0 * PI * g / total;
                        [cx + 300.0 * r * th.cos(), cy + 300.0 * r * th.sin()]
                    })
                    .collect()
            })
    })
}

fn convex_strategy() -> impl Strategy<Value = Vec<[f64; 2]>> {
    prop::collection::vec((-400.0f64..400.0, -300.0f64..300.0), 3..30).prop_filter_map(
        "hull with area",
        |pts| {
            let mp = MultiPoint::new(pts.into_iter().map(|(x, y)| Point::new(x, y)).collect());
            let hull = mp.convex_hull();
            let ring: Vec<[f64; 2]> = hull
                .exterior()
                .coords()
                .map(|c: &Coord| [c.x, c.y])
                .collect();
            let ring = ring[..ring.len().saturating_sub(1)].to_vec();
            (ring.len() >= 3 && geo::Area::unsigned_area(&hull) > 100.0).then_some(ring)
        },
    )
}

fn size(poly: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in poly {
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    (hi[0] - lo[0]).max(hi[1] - lo[1])
}

fn check_random(
    poly: &[[f64; 2]],
    alpha: f64,
    d_frac: f64,
    convex: bool,
) -> Result<(), TestCaseError> {
    let d = d_frac * size(poly);
    let c = cost(poly, alpha, d);
    prop_assert!(c.is_finite() && c > 0.0);
    let z = zigzag(poly, alpha, d);
    prop_assert_eq!(c, z.cost_m);
    prop_assert_eq!(c, cost(poly, alpha, d));
    // The other orientation visits the edges in another order: equal up to rounding.
    let c_rev = cost(&reversed(poly), alpha, d);
    prop_assert!((c - c_rev).abs() <= 1e-9 * c, "{} vs reversed {}", c, c_rev);
    // Every strip is photographed by its band: the band rectangles cover the area.
    let sc = strip_coverage(poly, &z);
    prop_assert!(sc >= 0.999, "strip coverage {}", sc);
    if convex {
        prop_assert!(notch_length(poly, &z).abs() <= 1e-9 * size(poly));
    }
    Ok(())
}

/// Checks the exact strip extents against geo's clipping of the polygon by each
/// strip (a wide rectangle): [s_min, s_max] of the clipped area's vertices.
fn check_extents_against_geo(poly: &[[f64; 2]], alpha: f64, d: f64) -> Result<(), TestCaseError> {
    use geo::{Area, BooleanOps, LineString, Polygon};
    let mut strips = Vec::new();
    let frame = super::zigzag::layout(poly, alpha, d, &mut strips).expect("valid polygon");
    let (u, _) = axes(alpha);
    let to_geo = |pts: &[[f64; 2]]| {
        Polygon::new(
            LineString::new(pts.iter().map(|p| Coord { x: p[0], y: p[1] }).collect()),
            vec![],
        )
    };
    let area = to_geo(poly);
    // Wide enough to hold the polygon (its s and t spans are at most √2 · size), and
    // no wider: geo's clipping snaps to a grid about 5e-8 of the inputs' extent, so a
    // 10 · size rectangle put its error at the tolerance (a case where it was 5.4e-4
    // off, the exact value 9e-12 from ours, is kept in proptest-regressions/).
    let big = 1.5 * size(poly);
    let s_mid = dot(poly[0], u);
    let nb = strips.len();
    for (i, e) in strips.iter().enumerate() {
        let lo = frame.t0 + i as f64 * d;
        // The last strip takes everything above it.
        let hi = if i + 1 == nb { lo + big } else { lo + d };
        let rect = to_geo(&[
            frame.point(s_mid - big, lo),
            frame.point(s_mid + big, lo),
            frame.point(s_mid + big, hi),
            frame.point(s_mid - big, hi),
        ]);
        let clipped = area.intersection(&rect);
        if clipped.unsigned_area() < 1e-6 * d * d {
            continue; // a sliver geo may drop; nothing to compare
        }
        let (mut smin, mut smax) = (f64::INFINITY, f64::NEG_INFINITY);
        for c in clipped.0.iter().flat_map(|p| p.exterior().coords()) {
            let s = c.x * u[0] + c.y * u[1];
            smin = smin.min(s);
            smax = smax.max(s);
        }
        let tol = 1e-6 * size(poly);
        prop_assert!(
            (smin - e[0]).abs() <= tol,
            "strip {} s_min {} vs geo {}",
            i,
            e[0],
            smin
        );
        prop_assert!(
            (smax - e[1]).abs() <= tol,
            "strip {} s_max {} vs geo {}",
            i,
            e[1],
            smax
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn strip_extents_match_geo_clipping(
        poly in star_strategy(), alpha in 0.0f64..360.0, d_frac in 0.03f64..0.7,
    ) {
        check_extents_against_geo(&poly, alpha, d_frac * size(&poly))?;
    }

    #[test]
    fn random_star_polygons_give_consistent_finite_costs(
        poly in star_strategy(), alpha in 0.0f64..360.0, d_frac in 0.03f64..0.7,
    ) {
        check_random(&poly, alpha, d_frac, false)?;
        check_structure(&poly, alpha, d_frac * size(&poly));
    }

    #[test]
    fn random_convex_polygons_are_fully_covered(
        poly in convex_strategy(), alpha in 0.0f64..360.0, d_frac in 0.03f64..0.7,
    ) {
        check_random(&poly, alpha, d_frac, true)?;
    }
}

#[test]
fn suffix_footprints_give_the_coverage_of_a_new_head_on_an_old_tail() {
    let poly = rect(400.0, 300.0);
    // The zigzag resampled every 2 m, as dense as a flown path.
    let line = zigzag(&poly, 20.0, 60.0).polyline(2.0);
    let mut old = vec![line[0]];
    for w in line.windows(2) {
        let steps = (dist2(w[0], w[1]) / 2.0).ceil().max(1.0);
        for k in 1..=steps as usize {
            let t = k as f64 / steps;
            old.push([
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ]);
        }
    }
    let chunk = SuffixFootprints::CHUNK;
    assert!(old.len() > 4 * chunk, "{} points", old.len());
    let held = SuffixFootprints::new(&poly, &old, 30.0, &Control::new()).unwrap();
    for cut in [
        0,
        1,
        chunk - 1,
        chunk,
        chunk + 1,
        old.len() / 2,
        old.len() - 2,
        old.len() - 1,
    ] {
        // A detour from outside the area, then the old path from `cut` on.
        let mut path = vec![[-10.0, -10.0], [50.0, 150.0]];
        path.extend_from_slice(&old[cut..]);
        let (area, f) = held
            .coverage(&path, old.len() - cut, &Control::new())
            .unwrap();
        let (whole_area, whole) = footprint_coverage(&poly, &path, 30.0);
        assert_eq!(area, whole_area);
        // Only where the chunks are simplified differs (0.2 % of the half width).
        assert!((f - whole).abs() < 1e-3, "cut {cut}: {f} against {whole}");
    }
    // Nothing shared, or the whole held path: the same as the whole footprint.
    let path = vec![[0.0, 0.0], [400.0, 300.0]];
    assert_eq!(
        held.coverage(&path, 0, &Control::new()).unwrap(),
        footprint_coverage(&poly, &path, 30.0)
    );
    let (_, f) = held.coverage(&old, old.len(), &Control::new()).unwrap();
    assert!((f - footprint_coverage(&poly, &old, 30.0).1).abs() < 1e-3);
    // A degenerate half width covers nothing, as footprint_coverage.
    let none = SuffixFootprints::new(&poly, &old, 0.0, &Control::new()).unwrap();
    assert_eq!(
        none.coverage(&old, old.len(), &Control::new()).unwrap(),
        (120_000.0, 0.0)
    );
    // A degenerate area: nothing, as footprint_coverage.
    let flat =
        SuffixFootprints::new(&[[0.0, 0.0], [1.0, 1.0]], &old, 30.0, &Control::new()).unwrap();
    assert_eq!(
        flat.coverage(&old, old.len(), &Control::new()).unwrap(),
        (0.0, 0.0)
    );
}

/// A dense zigzag over a `w` × 300 m rectangle, a point every 2 m.
fn dense_zigzag(w: f64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let poly = rect(w, 300.0);
    let line = zigzag(&poly, 0.0, 30.0).polyline(2.0);
    let mut path = vec![line[0]];
    for s in line.windows(2) {
        let steps = (dist2(s[0], s[1]) / 2.0).ceil().max(1.0) as usize;
        for k in 1..=steps {
            let t = k as f64 / steps as f64;
            path.push([
                s[0][0] + t * (s[1][0] - s[0][0]),
                s[0][1] + t * (s[1][1] - s[0][1]),
            ]);
        }
    }
    (poly, path)
}

#[test]
fn suffix_footprints_hold_vertices_linear_in_the_path() {
    // Twice the area, twice the path: the held vertices double (within 25 %), where
    // a footprint per suffix start would hold four times as many.
    let (small_poly, small) = dense_zigzag(400.0);
    let (big_poly, big) = dense_zigzag(800.0);
    let c = Control::new();
    let a = SuffixFootprints::new(&small_poly, &small, 15.0, &c)
        .unwrap()
        .vertices();
    let b = SuffixFootprints::new(&big_poly, &big, 15.0, &c)
        .unwrap()
        .vertices();
    let points = big.len() as f64 / small.len() as f64;
    assert!((1.9..2.1).contains(&points), "{points}");
    let ratio = b as f64 / a as f64;
    assert!(
        ratio < points * 1.25,
        "{a} → {b} vertices for {points}× the points"
    );
    // The estimate made before building bounds what is built, and not loosely.
    for (poly, path) in [(&small_poly, &small), (&big_poly, &big)] {
        let held = SuffixFootprints::new(poly, path, 15.0, &c)
            .unwrap()
            .vertices();
        let estimate = SuffixFootprints::estimate(poly, path, 15.0);
        assert!(
            (held..=3 * held).contains(&estimate),
            "estimate {estimate} for {held}"
        );
    }
    // A cancelled control stops the build at its first chunk.
    let cancelled = Control::new();
    cancelled.cancel();
    assert!(SuffixFootprints::new(&big_poly, &big, 15.0, &cancelled).is_err());
}

proptest! {
    // The geo buffer is slower: fewer cases.
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn footprint_of_the_flown_path_covers_convex_polygons(
        poly in convex_strategy(), alpha in 0.0f64..360.0, d_frac in 0.05f64..0.5,
    ) {
        let d = d_frac * size(&poly);
        let z = zigzag(&poly, alpha, d);
        let (_, f) = footprint_coverage(&poly, &z.polyline(d / 10.0), d / 2.0);
        prop_assert!(f >= 0.999, "footprint coverage {}", f);
    }

    #[test]
    fn footprint_of_the_flown_path_covers_star_polygons(
        poly in star_strategy(), alpha in 0.0f64..360.0, d_frac in 0.05f64..0.5,
    ) {
        let d = d_frac * size(&poly);
        let z = zigzag(&poly, alpha, d);
        let (_, f) = footprint_coverage(&poly, &z.polyline(d / 10.0), d / 2.0);
        prop_assert!(f >= 0.999, "footprint coverage {}", f);
    }
}

/// Rough timings (run with `cargo test --release --lib coverage -- --ignored --nocapture`).
#[test]
#[ignore]
fn timing_report() {
    use std::hint::black_box;
    use std::time::Instant;
    let hex = hexagon();
    let big = star(200, 1000.0, 0.6);
    let round = star(200, 1000.0, 0.02);
    for (name, poly, d) in [
        ("6-vertex", &hex, 80.0),
        ("200-vertex jagged star", &big, 80.0),
        ("200-vertex near-circle", &round, 80.0),
    ] {
        let reps = 200_000;
        let t = Instant::now();
        let mut acc = 0.0;
        for k in 0..reps {
            acc += cost(black_box(poly), black_box((k % 360) as f64), d);
        }
        let per = t.elapsed().as_secs_f64() / reps as f64;
        println!("cost {name}: {:.3} µs/call (checksum {acc:.1})", per * 1e6);
    }
    // A dense path: ~5000 points, ~5 m apart (a 2 km × 1 km rectangle, D = 80).
    let r = rect(2000.0, 1000.0);
    let z = zigzag(&r, 10.0, 80.0);
    let mut pl = Vec::new();
    let raw = z.polyline(5.0);
    for w in raw.windows(2) {
        let len = length2(w);
        let k = (len / 5.0).ceil().max(1.0) as usize;
        for j in 0..k {
            let f = j as f64 / k as f64;
            pl.push([
                w[0][0] + f * (w[1][0] - w[0][0]),
                w[0][1] + f * (w[1][1] - w[0][1]),
            ]);
        }
    }
    pl.push(*raw.last().unwrap());
    // The machine may be shared: report the fastest of a few runs.
    let mut best = f64::INFINITY;
    let mut f = 0.0;
    for _ in 0..10 {
        let t = Instant::now();
        f = footprint_coverage(&r, black_box(&pl), 40.0).1;
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "footprint_coverage {} points: {:.1} ms (fastest of 10; fraction {f:.6})",
        pl.len(),
        best * 1e3
    );
    let t = Instant::now();
    let (o, tot) = outside_length(&r, &pl);
    println!(
        "outside_length: {:.1} ms ({o:.1} of {tot:.1})",
        t.elapsed().as_secs_f64() * 1e3
    );
    // The hostile areas of issue 14 at D = 41 m: a 10,000-vertex star (radii 1000
    // and 300 m alternating) and a 4,002-vertex comb over 2 km.
    let spiky: Vec<[f64; 2]> = (0..10_000)
        .map(|k| {
            let th = 2.0 * PI * k as f64 / 10_000.0;
            let r = if k % 2 == 0 { 1000.0 } else { 300.0 };
            [1024.0 + r * th.cos(), 1024.0 + r * th.sin()]
        })
        .collect();
    let mut comb = vec![[24.0, 24.0], [2024.0, 24.0]];
    for k in (0..1000).rev() {
        let x = 24.0 + k as f64 * 2.0;
        comb.extend([
            [x + 2.0, 2024.0],
            [x + 1.0, 2024.0],
            [x + 1.0, 124.0],
            [x, 124.0],
        ]);
    }
    for (name, poly) in [("10,000-vertex star", &spiky), ("4,002-vertex comb", &comb)] {
        let z = zigzag(poly, 10.0, 41.0);
        let line = z.polyline(2.0);
        let t = Instant::now();
        let (o, tot) = outside_length(poly, &line);
        let outside_ms = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let (_, f) = footprint_coverage(poly, &z.polyline(f64::INFINITY), 20.5);
        let footprint_ms = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let held = SuffixFootprints::new(poly, &line, 20.5, &Control::new()).unwrap();
        let held_ms = t.elapsed().as_secs_f64() * 1e3;
        println!(
            "{name}: outside_length {outside_ms:.1} ms ({o:.0} of {tot:.0} m), \
             footprint_coverage {footprint_ms:.1} ms (fraction {f:.6}), \
             suffix footprints {held_ms:.1} ms ({} × 16 B)",
            held.vertices()
        );
    }
}

/// geo's boolean clip, what `outside_length` was before: the oracle of the
/// crossing count.
fn geo_outside_length(polygon: &[[f64; 2]], path: &[[f64; 2]]) -> f64 {
    use geo::{BooleanOps, Euclidean, Length, LineString, MultiLineString, Polygon};
    let ring = LineString::new(polygon.iter().map(|p| Coord { x: p[0], y: p[1] }).collect());
    let line = LineString::new(path.iter().map(|p| Coord { x: p[0], y: p[1] }).collect());
    Polygon::new(ring, vec![])
        .clip(&MultiLineString::new(vec![line]), true)
        .iter()
        .map(|l| Euclidean.length(l))
        .sum()
}

/// geo's buffer and union, what `footprint_coverage` was before (without its
/// simplification): the oracle of the scanline rows.
fn geo_footprint_fraction(polygon: &[[f64; 2]], path: &[[f64; 2]], r: f64) -> f64 {
    use geo::{Area, BooleanOps, Buffer, LineString, MultiLineString, Polygon};
    let ring = LineString::new(polygon.iter().map(|p| Coord { x: p[0], y: p[1] }).collect());
    let area = Polygon::new(ring, vec![]);
    let line = LineString::new(path.iter().map(|p| Coord { x: p[0], y: p[1] }).collect());
    let footprint = MultiLineString::new(vec![line]).buffer(r);
    area.intersection(&footprint).unsigned_area() / area.unsigned_area()
}

fn path_strategy() -> impl Strategy<Value = Vec<[f64; 2]>> {
    prop::collection::vec((-1400.0f64..1400.0, -1400.0f64..1400.0), 2..12)
        .prop_map(|pts| pts.into_iter().map(|(x, y)| [x, y]).collect())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn outside_length_matches_geo_clipping_on_random_stars_and_paths(
        poly in star_strategy(), path in path_strategy(),
    ) {
        // The stars are centred within ±1000 m with radii up to 300 m; the paths
        // wander over ±1400 m, in and out of them.
        let (ours, total) = outside_length(&poly, &path);
        let geo = geo_outside_length(&poly, &path);
        prop_assert!((ours - geo).abs() <= 1e-6 * total, "{} vs geo {}", ours, geo);
    }

    #[test]
    fn zigzag_outside_length_matches_geo_clipping(
        poly in star_strategy(), alpha in 0.0f64..360.0, d_frac in 0.05f64..0.5,
    ) {
        let line = zigzag(&poly, alpha, d_frac * size(&poly)).polyline(2.0);
        let (ours, total) = outside_length(&poly, &line);
        let geo = geo_outside_length(&poly, &line);
        prop_assert!((ours - geo).abs() <= 1e-6 * total, "{} vs geo {}", ours, geo);
    }
}

proptest! {
    // geo's buffer is slow: fewer cases.
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// The rows' true circles are a little larger than geo's polygonal ones, and
    /// the rows are within 0.17 % on a lone disc: 0.5 % of the area between the two.
    #[test]
    fn footprint_rows_match_geo_buffering_on_random_stars_and_paths(
        poly in star_strategy(), path in path_strategy(), r in 10.0f64..120.0,
    ) {
        let (_, ours) = footprint_coverage(&poly, &path, r);
        let geo = geo_footprint_fraction(&poly, &path, r);
        prop_assert!((ours - geo).abs() <= 5e-3, "{} vs geo {}", ours, geo);
    }
}

#[test]
fn the_suffix_footprints_of_a_wholly_shared_path_are_its_footprint() {
    let poly = star(300, 500.0, 0.5);
    let line = zigzag(&poly, 33.0, 40.0).polyline(2.0);
    let held = SuffixFootprints::new(&poly, &line, 20.0, &Control::new()).unwrap();
    let (area, f) = footprint_coverage(&poly, &line, 20.0);
    let (h_area, h) = held.coverage(&line, line.len(), &Control::new()).unwrap();
    assert_eq!(area, h_area);
    // The same rows; the chunks are simplified apart, the whole path at once.
    assert!((f - h).abs() < 1e-3, "{f} against {h}");
    assert!(f > 0.999, "{f}");
}

#[test]
fn a_cancelled_control_stops_every_metric() {
    let poly = star(10_000, 1000.0, 0.7);
    let line = zigzag(&poly, 10.0, 41.0).polyline(2.0);
    let stop = Control::new();
    stop.cancel();
    assert!(super::outside_length(&poly, &line, &stop).is_err());
    assert!(super::footprint_coverage(&poly, &line, 20.5, &stop).is_err());
    assert!(SuffixFootprints::new(&poly, &line, 20.5, &stop).is_err());
    let held = SuffixFootprints::new(&poly, &line, 20.5, &Control::new()).unwrap();
    assert!(held.coverage(&line, line.len() / 2, &stop).is_err());
}

#[test]
fn a_star_of_ten_thousand_vertices_is_measured_like_a_simple_area() {
    // Band lines cross ~hundreds of spikes each; the metrics still agree with what
    // the bands say: every band is inside between its notch crossings.
    let poly = star(10_000, 1000.0, 0.7);
    let z = zigzag(&poly, 10.0, 41.0);
    let line = z.polyline(2.0);
    let (outside, total) = outside_length(&poly, &line);
    assert_relative_eq!(total, length2(&line), max_relative = 1e-12);
    // Outside: the notch crossings and at least the arcs.
    let arcs = total - z.band_length_m;
    assert!(outside >= notch_length(&poly, &z) + 0.5 * arcs, "{outside}");
    assert!(outside <= total, "{outside} of {total}");
    let (_, f) = footprint_coverage(&poly, &z.polyline(f64::INFINITY), 20.5);
    assert!(f > 0.99, "{f}");
}
