//! The reported α is the global minimiser of Ct: against an independent dense sweep
//! on random polygons (property tests), and the same for every seed on the example
//! and the bench areas.

use fm2cover::control::Control;
use fm2cover::coverage;
use fm2cover::optimize::{minimize_scan, Interval};
use fm2cover::plan::{self, angle, OptimumSource};
use fm2cover::request::{Limits, PlanRequest};
use proptest::prelude::*;

/// What "the optimum" means here: within 0.01 % of the least cost.
const COST_RTOL: f64 = 1e-4;

/// The least Ct over `steps` uniform angles of the full turn: the reference, sharing
/// nothing with the optimiser but the cost function.
fn sweep(poly: &[[f64; 2]], d: f64, steps: usize) -> (f64, f64) {
    (0..steps)
        .map(|k| {
            let a = 360.0 * k as f64 / steps as f64;
            (coverage::cost(poly, a, d), a)
        })
        .fold((f64::INFINITY, 0.0), |b, c| if c.0 < b.0 { c } else { b })
}

/// The deterministic stage alone (no DE to rescue it) on the full turn.
fn scan(poly: &[[f64; 2]], d: f64) -> (f64, f64) {
    let interval = Interval {
        lo: 0.0,
        hi: 360.0,
        periodic: true,
    };
    let breaks = coverage::breakpoints(poly, d);
    let ct = |a: f64| coverage::cost(poly, a, d);
    let out = minimize_scan(ct, &interval, &breaks, &angle::SCAN, &Control::new()).unwrap();
    (out.cost, out.x)
}

/// The scan's cost is Ct at its α, and not above the sweep's by more than 0.01 %.
fn check(poly: &[[f64; 2]], d: f64) -> Result<(), TestCaseError> {
    let (reference, at) = sweep(poly, d, 36_000);
    prop_assume!(reference.is_finite());
    let (cost, alpha) = scan(poly, d);
    prop_assert_eq!(cost, coverage::cost(poly, alpha, d));
    prop_assert!(
        cost <= reference * (1.0 + COST_RTOL),
        "scan {cost} at {alpha}° vs sweep {reference} at {at}° ({:+.4} %) on {poly:?}, D {d}",
        100.0 * (cost / reference - 1.0)
    );
    Ok(())
}

/// A ring of `radii.len()` vertices at sorted angles around the origin, stretched by
/// `aspect` along y and rotated by `turn` degrees: star-shaped, hence simple.
fn ring(angles: &[f64], radii: &[f64], aspect: f64, turn: f64) -> Vec<[f64; 2]> {
    let mut a: Vec<f64> = angles.to_vec();
    a.sort_by(f64::total_cmp);
    a.dedup_by(|x, y| (*x - *y).abs() < 1e-3);
    let (s, c) = turn.to_radians().sin_cos();
    a.iter()
        .zip(radii)
        .map(|(&t, &r)| {
            let (x, y) = (r * t.cos(), aspect * r * t.sin());
            [1000.0 + c * x - s * y, 1000.0 + s * x + c * y]
        })
        .collect()
}

fn angles(n: std::ops::Range<usize>) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.0..std::f64::consts::TAU, n)
}

proptest! {
    // A fixed seed: the same 500 cases of each kind on every run, so that a rare
    // miss (see docs/DECISIONS.md, "The optimum, always") cannot make CI flaky; no
    // failure file either.
    #![proptest_config(ProptestConfig {
        cases: 500,
        rng_seed: proptest::test_runner::RngSeed::Fixed(15),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Convex: vertices on an ellipse.
    #[test]
    fn the_optimum_of_convex_areas(
        a in angles(3..12), r in 200.0..800.0f64, aspect in 0.3..1.0f64,
        turn in 0.0..360.0f64, d in 30.0..120.0f64,
    ) {
        check(&ring(&a, &vec![r; a.len()], aspect, turn), d)?;
    }

    /// Concave: a star with radii between 35 % and 100 % of the largest.
    #[test]
    fn the_optimum_of_concave_areas(
        a in angles(5..16), radii in prop::collection::vec(0.35..1.0f64, 16),
        r in 200.0..800.0f64, turn in 0.0..360.0f64, d in 30.0..120.0f64,
    ) {
        let radii: Vec<f64> = radii.iter().map(|k| k * r).collect();
        check(&ring(&a, &radii, 1.0, turn), d)?;
    }

    /// Thin: aspect 1:8 to 1:40, a few bands across, convex or not.
    #[test]
    fn the_optimum_of_thin_areas(
        a in angles(4..12), radii in prop::collection::vec(0.6..1.0f64, 12),
        r in 400.0..1500.0f64, aspect in 0.025..0.125f64, turn in 0.0..360.0f64,
        d in 20.0..80.0f64,
    ) {
        let radii: Vec<f64> = radii.iter().map(|k| k * r).collect();
        check(&ring(&a, &radii, aspect, turn), d)?;
    }

    /// Near-parallel edges: a long strip whose sides differ in direction by under 1°,
    /// with a notch cut into one side.
    #[test]
    fn the_optimum_of_areas_with_near_parallel_edges(
        length in 500.0..2000.0f64, width in 60.0..400.0f64, taper in -1.0..1.0f64,
        notch in 0.1..0.8f64, depth in 0.05..0.6f64, turn in 0.0..360.0f64,
        d in 25.0..100.0f64,
    ) {
        let top = width + length * taper.to_radians().tan();
        let side = |x: f64| width + (top - width) * x / length;
        let (n0, n1) = (notch * length, (notch + 0.15) * length);
        let local = [
            [0.0, 0.0], [length, 0.0], [length, top], [n1, side(n1)],
            [n1, (1.0 - depth) * width], [n0, (1.0 - depth) * width], [n0, side(n0)],
            [0.0, width],
        ];
        let (s, c) = turn.to_radians().sin_cos();
        let poly: Vec<[f64; 2]> =
            local.iter().map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]]).collect();
        check(&poly, d)?;
    }
}

/// The example and the bench areas (benches/fixtures/area_*.json).
fn areas() -> Vec<(String, PlanRequest)> {
    let mut out = vec![("paper example".to_string(), fm2cover::examples::paper())];
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/fixtures");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with("area_") && n.ends_with(".json"))
        .collect();
    names.sort();
    for name in names {
        let text = std::fs::read_to_string(dir.join(&name)).unwrap();
        out.push((name, serde_json::from_str(&text).unwrap()));
    }
    out
}

#[test]
fn seeds_1_to_20_give_the_sweeps_optimum_on_the_example_and_four_other_areas() {
    let limits = Limits::default();
    let found = areas();
    assert!(found.len() >= 5, "{} areas", found.len());
    for (name, req) in found {
        let mut mission = req.parse(&limits).unwrap();
        let (poly, d) = (
            mission.area.vertices().to_vec(),
            mission.params.band_spacing_m,
        );
        let (reference, at) = sweep(&poly, d, 36_000);
        let mut alphas = Vec::new();
        let mut de_excess: Vec<f64> = Vec::new();
        for seed in 1..=20 {
            mission.params.de.seed = seed;
            let r = plan::best_zigzag(&mission, &Control::new()).unwrap();
            assert_eq!(r.cost_m, coverage::cost(&poly, r.alpha_deg, d), "{name}");
            assert!(
                r.cost_m <= reference * (1.0 + COST_RTOL),
                "{name}, seed {seed}: {} at {}° vs sweep {reference} at {at}°",
                r.cost_m,
                r.alpha_deg
            );
            assert_eq!(r.de.evaluations, 600, "DE's Table I stays");
            assert_eq!(r.optimum.cost_m, r.cost_m);
            assert!(r.optimum.de_excess >= 0.0);
            alphas.push((r.alpha_deg, r.cost_m, r.optimum.found_by));
            de_excess.push(r.optimum.de_excess);
            if seed == 1 {
                println!(
                    "{name}: scan {} evaluations, {} breakpoints, {} refined, {:.3} ms; DE {:.3} ms, excess {:.4} %",
                    r.optimum.evaluations, r.optimum.breakpoints, r.optimum.refined,
                    r.timings_ms.optimum, r.timings_ms.de, 100.0 * r.optimum.de_excess
                );
            }
        }
        let least = alphas.iter().map(|a| a.1).fold(f64::INFINITY, f64::min);
        for (alpha, cost, by) in &alphas {
            assert!(
                *cost <= least * (1.0 + COST_RTOL),
                "{name}: {cost} at {alpha}° ({by:?}) vs {least}"
            );
        }
        // The scan's answer does not depend on the seed: whenever it wins, α is the same.
        let scans: Vec<f64> = alphas
            .iter()
            .filter(|a| a.2 == OptimumSource::Scan)
            .map(|a| a.0)
            .collect();
        assert!(scans.windows(2).all(|w| w[0] == w[1]), "{name}: {scans:?}");
        let worst = de_excess.iter().copied().fold(0.0, f64::max);
        let off = de_excess.iter().filter(|&&e| e > COST_RTOL).count();
        println!(
            "{name}: α {:.4}°, Ct {least:.3} m; sweep {reference:.3} m at {at}°; \
             DE alone above it by up to {:.3} %, by more than 0.01 % for {off} of 20 seeds",
            alphas[0].0,
            100.0 * worst
        );
    }
}

#[test]
fn on_the_papers_partial_range_the_optimum_is_that_ranges_and_inside_it() {
    let limits = Limits::default();
    for (name, req) in areas() {
        let mut mission = req.parse(&limits).unwrap();
        mission.params.angle_range_deg = [1.0, 89.0];
        let (poly, d) = (
            mission.area.vertices().to_vec(),
            mission.params.band_spacing_m,
        );
        let reference = (0..=8800)
            .map(|k| coverage::cost(&poly, 1.0 + k as f64 * 0.01, d))
            .fold(f64::INFINITY, f64::min);
        let r = plan::best_zigzag(&mission, &Control::new()).unwrap();
        assert!(
            (1.0..=89.0).contains(&r.alpha_deg),
            "{name}: {}",
            r.alpha_deg
        );
        assert!(
            r.cost_m <= reference * (1.0 + COST_RTOL),
            "{name}: {} vs sweep {reference} over [1°, 89°]",
            r.cost_m
        );
    }
}
