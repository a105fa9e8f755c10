//! DE against known minima, its invariants, determinism, control and errors.

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use approx::assert_abs_diff_eq;
use proptest::prelude::*;

use super::*;
use crate::control::{Control, Stage};

fn box_1d(lo: f64, hi: f64, boundary: Boundary) -> Bounds {
    Bounds {
        lo: vec![lo],
        hi: vec![hi],
        boundary,
    }
}

fn paper() -> DeSettings {
    DeSettings::default()
}

/// A Ct(α)-like periodic cost in degrees with several local minima over [0, 360).
fn bumpy(alpha_deg: f64) -> f64 {
    let t = alpha_deg.to_radians();
    6000.0 - 400.0 * t.cos() - 250.0 * (3.0 * t + 1.0).cos() - 120.0 * (7.0 * t + 2.0).cos()
}

/// The least of `f` over [lo, hi) sampled every `step`: (argmin, min).
fn sweep(f: impl Fn(f64) -> f64, lo: f64, hi: f64, step: f64) -> (f64, f64) {
    let n = ((hi - lo) / step).round() as usize;
    (0..n)
        .map(|k| lo + k as f64 * step)
        .map(|a| (a, f(a)))
        .fold((lo, f64::INFINITY), |b, p| if p.1 < b.1 { p } else { b })
}

/// Every bit of an outcome, so that equality is bitwise (not `==` on f64).
fn bits(out: &DeOutcome) -> Vec<u64> {
    let mut v = vec![out.generations as u64];
    for e in std::iter::once(&out.best).chain(&out.evaluations) {
        v.push(e.cost.to_bits());
        v.extend(e.x.iter().map(|x| x.to_bits()));
    }
    v
}

#[test]
fn paper_defaults() {
    let s = DeSettings::default();
    assert_eq!((s.population, s.generations, s.seed), (20, 30, 1));
    assert_abs_diff_eq!(s.f, 0.8);
    assert_abs_diff_eq!(s.cr, 0.9);
}

#[test]
fn shifted_quadratic_1d_reaches_its_minimum() {
    let bounds = box_1d(-5.0, 5.0, Boundary::Midpoint);
    let settings = DeSettings {
        generations: 60,
        ..paper()
    };
    let out = minimize(
        |x| (x[0] - 1.5).powi(2),
        &bounds,
        &settings,
        &Control::new(),
    )
    .unwrap();
    assert_abs_diff_eq!(out.best.x[0], 1.5, epsilon = 1e-3);
    assert_abs_diff_eq!(out.best.cost, 0.0, epsilon = 1e-6);
}

#[test]
fn sphere_2d_reaches_its_minimum() {
    let bounds = Bounds {
        lo: vec![-5.0, -5.0],
        hi: vec![5.0, 5.0],
        boundary: Boundary::Midpoint,
    };
    let settings = DeSettings {
        generations: 100,
        ..paper()
    };
    let f = |x: &[f64]| (x[0] - 1.0).powi(2) + 3.0 * (x[1] + 2.0).powi(2);
    let out = minimize(f, &bounds, &settings, &Control::new()).unwrap();
    assert_abs_diff_eq!(out.best.x[0], 1.0, epsilon = 1e-3);
    assert_abs_diff_eq!(out.best.x[1], -2.0, epsilon = 1e-3);
    assert_abs_diff_eq!(out.best.cost, 0.0, epsilon = 1e-6);
}

#[test]
fn sphere_2d_with_crossover_zero_still_converges() {
    // CR = 0 leaves only j_rand from the donor: DE searches one axis at a time.
    let bounds = Bounds {
        lo: vec![-5.0, -5.0],
        hi: vec![5.0, 5.0],
        boundary: Boundary::Midpoint,
    };
    let settings = DeSettings {
        generations: 150,
        cr: 0.0,
        ..paper()
    };
    let f = |x: &[f64]| (x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2);
    let out = minimize(f, &bounds, &settings, &Control::new()).unwrap();
    assert_abs_diff_eq!(out.best.x[0], 1.0, epsilon = 1e-3);
    assert_abs_diff_eq!(out.best.x[1], -2.0, epsilon = 1e-3);
}

#[test]
fn multimodal_periodic_function_global_minimum_matches_a_dense_sweep() {
    // Five local minima; the global one is 5248.76 at 343.65°. The sweep's own
    // error is ≤ ½·f''·(0.025°)² ≈ 1e-3 at this curvature; DE with the paper's 600
    // evaluations must land within 5e-3 of it (seeds 1..=1000 all came within 6e-4).
    let (arg, min) = sweep(bumpy, 0.0, 360.0, 0.05);
    let bounds = box_1d(0.0, 360.0, Boundary::Wrap);
    for seed in 1..=20 {
        let settings = DeSettings { seed, ..paper() };
        let out = minimize(|x| bumpy(x[0]), &bounds, &settings, &Control::new()).unwrap();
        assert!(
            (out.best.cost - min).abs() < 5e-3,
            "seed {seed}: DE {} at {}°, sweep {min} at {arg}°",
            out.best.cost,
            out.best.x[0]
        );
        let gap = (out.best.x[0] - arg).rem_euclid(360.0);
        assert!(
            gap.min(360.0 - gap) < 0.2,
            "seed {seed}: {}°",
            out.best.x[0]
        );
    }
}

#[test]
fn multimodal_function_on_the_papers_range_matches_a_dense_sweep() {
    let (arg, min) = sweep(bumpy, 1.0, 89.0 + 0.05, 0.05);
    let bounds = box_1d(1.0, 89.0, Boundary::Midpoint);
    let out = minimize(|x| bumpy(x[0]), &bounds, &paper(), &Control::new()).unwrap();
    assert_abs_diff_eq!(out.best.cost, min, epsilon = 0.02);
    assert_abs_diff_eq!(out.best.x[0], arg, epsilon = 0.2);
}

#[test]
fn papers_range_with_midpoint_stays_inside_and_finds_a_minimum_on_the_bound() {
    // The least cost is at the lower bound: trials overshoot it all the time.
    let bounds = box_1d(1.0, 89.0, Boundary::Midpoint);
    let out = minimize(|x| x[0], &bounds, &paper(), &Control::new()).unwrap();
    assert!(out
        .evaluations
        .iter()
        .all(|e| (1.0..=89.0).contains(&e.x[0])));
    assert_abs_diff_eq!(out.best.x[0], 1.0, epsilon = 1e-3);
}

#[test]
fn wrap_carries_the_search_across_the_seam() {
    // Minimum at 359.9° ≡ −0.1°: reachable from either side only by wrapping.
    let bounds = box_1d(0.0, 360.0, Boundary::Wrap);
    let f = |x: &[f64]| 1.0 - (x[0] - 359.9).to_radians().cos();
    let out = minimize(f, &bounds, &paper(), &Control::new()).unwrap();
    assert!(out
        .evaluations
        .iter()
        .all(|e| (0.0..360.0).contains(&e.x[0])));
    assert_abs_diff_eq!(out.best.x[0], 359.9, epsilon = 0.05);
}

#[test]
fn paper_settings_evaluate_exactly_600_times_and_statistics_are_ordered() {
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let f = |x: &[f64]| {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        bumpy(x[0])
    };
    let bounds = box_1d(0.0, 360.0, Boundary::Wrap);
    let out = minimize(f, &bounds, &paper(), &Control::new()).unwrap();
    assert_eq!(out.evaluations.len(), 600);
    assert_eq!(calls.into_inner(), 600);
    assert_eq!(out.generations, 30);

    let st = out.statistics();
    assert_eq!(st.best, out.best);
    assert!(st.best.cost <= st.median.cost && st.median.cost <= st.worst.cost);
    let costs: Vec<f64> = out.evaluations.iter().map(|e| e.cost).collect();
    let mean = costs.iter().sum::<f64>() / 600.0;
    assert_abs_diff_eq!(st.mean.cost, mean, epsilon = 1e-9);
    let mean_x = out.evaluations.iter().map(|e| e.x[0]).sum::<f64>() / 600.0;
    assert_abs_diff_eq!(st.mean.x[0], mean_x, epsilon = 1e-9);
    let max = costs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let min = costs.iter().cloned().fold(f64::INFINITY, f64::min);
    assert_eq!(st.worst.cost, max);
    assert_eq!(st.best.cost, min);
    // The median is an actual individual, at the lower-middle rank.
    assert!(out.evaluations.contains(&st.median));
    let below = costs.iter().filter(|&&c| c < st.median.cost).count();
    let at_or_below = costs.iter().filter(|&&c| c <= st.median.cost).count();
    assert!(below <= 299 && at_or_below >= 300);
}

#[test]
fn statistics_pick_first_on_ties_and_lower_middle_median() {
    let e = |x: f64, cost: f64| Evaluation { x: vec![x], cost };
    let out = DeOutcome {
        best: e(1.0, 1.0),
        evaluations: vec![
            e(0.0, 3.0),
            e(1.0, 1.0),
            e(2.0, 1.0),
            e(3.0, 5.0),
            e(4.0, 5.0),
            e(5.0, 2.0),
        ],
        generations: 1,
    };
    let st = out.statistics();
    assert_eq!(st.best, e(1.0, 1.0));
    assert_eq!(st.worst, e(3.0, 5.0));
    // Sorted costs 1 1 2 3 5 5: index ⌊5/2⌋ = 2 is the cost 2.
    assert_eq!(st.median, e(5.0, 2.0));
    assert_abs_diff_eq!(st.mean.cost, 17.0 / 6.0, epsilon = 1e-12);
    assert_abs_diff_eq!(st.mean.x[0], 2.5, epsilon = 1e-12);
}

#[test]
fn statistics_of_an_empty_outcome_do_not_panic() {
    let best = Evaluation {
        x: vec![0.5],
        cost: 2.0,
    };
    let out = DeOutcome {
        best: best.clone(),
        evaluations: vec![],
        generations: 0,
    };
    let st = out.statistics();
    assert_eq!(
        (st.best, st.worst, st.median, st.mean),
        (best.clone(), best.clone(), best.clone(), best)
    );
}

#[test]
fn same_seed_is_bitwise_identical_on_1_and_4_threads_and_serially() {
    let bounds = Bounds {
        lo: vec![0.0, -3.0],
        hi: vec![360.0, 3.0],
        boundary: Boundary::Wrap,
    };
    let f = |x: &[f64]| bumpy(x[0]) + x[1] * x[1];
    let run_on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| minimize(f, &bounds, &paper(), &Control::new()).unwrap())
    };
    let one = run_on(1);
    let four = run_on(4);
    let serial = minimize_serial(f, &bounds, &paper(), &Control::new()).unwrap();
    assert_eq!(bits(&one), bits(&four));
    assert_eq!(bits(&one), bits(&serial));

    let other = minimize(
        f,
        &bounds,
        &DeSettings { seed: 2, ..paper() },
        &Control::new(),
    )
    .unwrap();
    assert_ne!(one.evaluations, other.evaluations);
}

#[test]
fn different_seeds_give_different_initial_populations() {
    let bounds = box_1d(0.0, 1.0, Boundary::Midpoint);
    let firsts: Vec<f64> = (0..10)
        .map(|seed| {
            let s = DeSettings {
                seed,
                generations: 1,
                ..paper()
            };
            minimize(|x| x[0], &bounds, &s, &Control::new())
                .unwrap()
                .evaluations[0]
                .x[0]
        })
        .collect();
    for (i, a) in firsts.iter().enumerate() {
        for b in &firsts[i + 1..] {
            assert_ne!(a, b);
        }
    }
}

#[test]
fn a_cancelled_control_stops_before_the_first_generation() {
    let control = Control::new();
    control.cancel();
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let f = |x: &[f64]| {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        x[0]
    };
    let r = minimize(f, &box_1d(0.0, 1.0, Boundary::Midpoint), &paper(), &control);
    assert_eq!(r, Err(DeError::Cancelled));
    assert_eq!(calls.into_inner(), 0);
}

#[test]
fn a_cancel_midway_stops_at_the_next_generation() {
    let flag = Arc::new(AtomicBool::new(false));
    let seen = Arc::new(Mutex::new(Vec::new()));
    let (flag_cb, seen_cb) = (flag.clone(), seen.clone());
    let control = Control::new()
        .with_cancel_flag(flag)
        .with_progress(move |_, fraction| {
            seen_cb.lock().unwrap().push(fraction);
            if fraction >= 0.5 {
                flag_cb.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        });
    let r = minimize(
        |x| x[0],
        &box_1d(0.0, 1.0, Boundary::Midpoint),
        &paper(),
        &control,
    );
    assert_eq!(r, Err(DeError::Cancelled));
    // Generation 15 of 30 reports 0.5 and asks to cancel; 16 never starts.
    assert_eq!(seen.lock().unwrap().len(), 15);
}

#[test]
fn progress_is_reported_once_per_generation_rising_to_one() {
    let seen = Arc::new(Mutex::new(Vec::new()));
    let seen_cb = seen.clone();
    let control = Control::new().with_progress(move |stage, fraction| {
        seen_cb.lock().unwrap().push((stage, fraction));
    });
    minimize(
        |x| x[0],
        &box_1d(0.0, 1.0, Boundary::Midpoint),
        &paper(),
        &control,
    )
    .unwrap();
    let seen = seen.lock().unwrap();
    assert_eq!(seen.len(), 30);
    assert!(seen.iter().all(|(stage, _)| *stage == Stage::De));
    assert!(seen.windows(2).all(|w| w[0].1 < w[1].1));
    assert_abs_diff_eq!(seen[0].1, 1.0 / 30.0, epsilon = 1e-12);
    assert_eq!(seen[29].1, 1.0);
}

#[test]
fn invalid_settings_and_bounds_each_give_their_error() {
    let ok = box_1d(0.0, 1.0, Boundary::Midpoint);
    let run = |s: DeSettings, b: &Bounds| minimize(|x| x[0], b, &s, &Control::new());
    let with = |f: fn(&mut DeSettings)| {
        let mut s = paper();
        f(&mut s);
        s
    };
    assert_eq!(
        run(with(|s| s.population = 3), &ok),
        Err(DeError::PopulationTooSmall { population: 3 })
    );
    assert_eq!(
        run(with(|s| s.generations = 0), &ok),
        Err(DeError::NoGenerations)
    );
    for f in [0.0, -0.5, 2.0001, f64::NAN, f64::INFINITY] {
        let r = run(DeSettings { f, ..paper() }, &ok);
        assert!(
            matches!(r, Err(DeError::MutationFactor { .. })),
            "F = {f}: {r:?}"
        );
    }
    for cr in [-0.1, 1.1, f64::NAN] {
        let r = run(DeSettings { cr, ..paper() }, &ok);
        assert!(
            matches!(r, Err(DeError::CrossoverRate { .. })),
            "CR = {cr}: {r:?}"
        );
    }
    // The edges of the ranges are valid.
    assert!(run(
        DeSettings {
            f: 2.0,
            cr: 0.0,
            ..paper()
        },
        &ok
    )
    .is_ok());
    assert!(run(
        DeSettings {
            population: 4,
            generations: 1,
            cr: 1.0,
            ..paper()
        },
        &ok
    )
    .is_ok());

    let b = |lo: Vec<f64>, hi: Vec<f64>| Bounds {
        lo,
        hi,
        boundary: Boundary::Wrap,
    };
    assert_eq!(
        run(paper(), &b(vec![0.0, 0.0], vec![1.0])),
        Err(DeError::BoundsLength { lo: 2, hi: 1 })
    );
    assert_eq!(run(paper(), &b(vec![], vec![])), Err(DeError::EmptyBounds));
    assert!(matches!(
        run(paper(), &b(vec![0.0, f64::NAN], vec![1.0, 1.0])),
        Err(DeError::NonFiniteBound { dim: 1, .. })
    ));
    assert!(matches!(
        run(paper(), &b(vec![0.0], vec![f64::INFINITY])),
        Err(DeError::NonFiniteBound { dim: 0, .. })
    ));
    assert!(matches!(
        run(paper(), &b(vec![1.0], vec![1.0])),
        Err(DeError::EmptyRange { dim: 0, .. })
    ));
    assert!(matches!(
        run(paper(), &b(vec![2.0], vec![1.0])),
        Err(DeError::EmptyRange { dim: 0, .. })
    ));
    assert!(matches!(
        run(paper(), &b(vec![-f64::MAX], vec![f64::MAX])),
        Err(DeError::RangeTooWide { dim: 0, .. })
    ));
}

#[test]
fn nan_costs_do_not_panic_and_are_never_the_best() {
    let bounds = box_1d(-1.0, 1.0, Boundary::Midpoint);
    let f = |x: &[f64]| if x[0] < 0.0 { f64::NAN } else { x[0] };
    let out = minimize(f, &bounds, &paper(), &Control::new()).unwrap();
    assert!(out.best.cost.is_finite());
    assert!(out.best.x[0] >= 0.0);
    assert!(out.evaluations.iter().all(|e| !e.cost.is_nan()));
    let st = out.statistics();
    assert!(st.worst.cost.is_finite() && st.mean.cost.is_finite());
    assert!(st.best.cost <= st.median.cost && st.median.cost <= st.worst.cost);

    // Nothing but NaN: still an outcome, its best +∞, its statistics defined.
    let out = minimize(|_| f64::NAN, &bounds, &paper(), &Control::new()).unwrap();
    assert_eq!(out.best.cost, f64::INFINITY);
    assert_eq!(out.evaluations.len(), 600);
    assert_eq!(out.statistics().worst.cost, f64::INFINITY);
}

#[test]
fn huge_boxes_do_not_overflow_into_non_finite_points() {
    // The width is finite but F·(x_r2 − x_r3) can reach 2·width.
    for boundary in [Boundary::Wrap, Boundary::Midpoint] {
        let bounds = box_1d(-f64::MAX / 2.0, f64::MAX / 2.0, boundary);
        let s = DeSettings { f: 2.0, ..paper() };
        let out = minimize(|x| -x[0].abs(), &bounds, &s, &Control::new()).unwrap();
        assert!(out
            .evaluations
            .iter()
            .all(|e| e.x[0].is_finite() && e.x[0] >= bounds.lo[0] && e.x[0] <= bounds.hi[0]));
    }
}

/// Not a check of speed (that depends on the machine) but a record of it:
/// `cargo test --release --lib optimize::tests::timing -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing_of_a_trivial_1d_run() {
    use std::time::Instant;
    let bounds = box_1d(0.0, 360.0, Boundary::Wrap);
    let f = |x: &[f64]| (x[0] - 37.0).abs();
    let control = Control::new();
    let reps = 2000;
    let median_us = |run: &dyn Fn() -> DeOutcome| {
        let mut t: Vec<f64> = (0..reps)
            .map(|_| {
                let start = Instant::now();
                let out = run();
                let dt = start.elapsed().as_secs_f64() * 1e6;
                assert_eq!(out.evaluations.len(), 600);
                dt
            })
            .collect();
        t.sort_by(f64::total_cmp);
        (t[reps / 2], t[reps / 10], t[reps * 9 / 10])
    };
    let par = median_us(&|| minimize(f, &bounds, &paper(), &control).unwrap());
    let ser = median_us(&|| minimize_serial(f, &bounds, &paper(), &control).unwrap());
    // Planning jobs run on a rayon pool: there, par_iter needs no hand-off from an
    // outside thread to the pool.
    let inside = rayon::ThreadPoolBuilder::new()
        .build()
        .unwrap()
        .install(|| median_us(&|| minimize(f, &bounds, &paper(), &control).unwrap()));
    println!(
        "600 evaluations, {} rayon threads, median (p10, p90) µs: parallel from outside \
         the pool {:.0} ({:.0}, {:.0}); parallel from a pool thread {:.0} ({:.0}, {:.0}); \
         serial {:.0} ({:.0}, {:.0})",
        rayon::current_num_threads(),
        par.0,
        par.1,
        par.2,
        inside.0,
        inside.1,
        inside.2,
        ser.0,
        ser.1,
        ser.2
    );
    assert_eq!(
        bits(&minimize(f, &bounds, &paper(), &control).unwrap()),
        bits(&minimize_serial(f, &bounds, &paper(), &control).unwrap())
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn every_evaluation_stays_inside_the_box(
        seed in any::<u64>(),
        dims in 1usize..=3,
        lo in -1000.0f64..1000.0,
        width in 1e-3f64..1000.0,
        wrap in any::<bool>(),
        population in 4usize..12,
        generations in 1usize..12,
        f in 0.01f64..=2.0,
        cr in 0.0f64..=1.0,
    ) {
        let boundary = if wrap { Boundary::Wrap } else { Boundary::Midpoint };
        let hi = lo + width;
        let bounds = Bounds { lo: vec![lo; dims], hi: vec![hi; dims], boundary };
        let settings = DeSettings { population, generations, f, cr, seed };
        // A cost that pulls towards and past the bounds.
        let obj = |x: &[f64]| x.iter().map(|v| (v * 0.37).sin() * v).sum::<f64>();
        let out = minimize(obj, &bounds, &settings, &Control::new()).unwrap();
        prop_assert_eq!(out.evaluations.len(), population * generations);
        for e in &out.evaluations {
            for &v in &e.x {
                let inside = if wrap { v >= lo && v < hi } else { v >= lo && v <= hi };
                prop_assert!(inside, "{} outside [{}, {}] ({:?})", v, lo, hi, boundary);
            }
        }
    }

    #[test]
    fn papers_range_with_midpoint_keeps_every_angle_in_1_to_89(seed in any::<u64>()) {
        let bounds = box_1d(1.0, 89.0, Boundary::Midpoint);
        let settings = DeSettings { seed, ..DeSettings::default() };
        let out = minimize(|x| bumpy(x[0]), &bounds, &settings, &Control::new()).unwrap();
        prop_assert!(out.evaluations.iter().all(|e| (1.0..=89.0).contains(&e.x[0])));
        let st = out.statistics();
        prop_assert!(st.best.cost <= st.median.cost && st.median.cost <= st.worst.cost);
    }
}
