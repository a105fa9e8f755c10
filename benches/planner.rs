//! Criterion benchmarks of the planner's stages. Fixtures are built outside
//! the timed loops, and every benchmark checks its answer against a reference first.
//!
//! Run: `cargo bench --bench planner` (add `-- NAME` to pick one).

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use fm2cover::control::Control;
use fm2cover::coverage;
use fm2cover::fm2;
use fm2cover::fmm::{self, Shape};
use fm2cover::optimize::{minimize, Boundary, Bounds, DeSettings};
use fm2cover::request::Limits;
use fm2cover::{examples, export, plan};

/// An L-shape whose Ct at α = 0 with D = 100 is worked out by hand: strips
/// [0, 600] × 2 and [0, 250] × 3; turns take the outer values, so the bands are 600,
/// 600, 600, 250, 250 and four arcs of π·100/2.
fn l_shape() -> (Vec<[f64; 2]>, f64) {
    let poly = vec![
        [0.0, 0.0],
        [600.0, 0.0],
        [600.0, 200.0],
        [250.0, 200.0],
        [250.0, 500.0],
        [0.0, 500.0],
    ];
    (poly, 2300.0 + 200.0 * PI)
}

/// A 500 × 300 rectangle with 50 vertices on each side, rotated by 30°: at α = 30°
/// its cost is the rectangle's closed form, ceil(300/80) = 4 bands of 500 m and 3 arcs.
fn rotated_rectangle_200() -> (Vec<[f64; 2]>, f64) {
    let corners = [[0.0, 0.0], [500.0, 0.0], [500.0, 300.0], [0.0, 300.0]];
    let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
    let mut poly = Vec::new();
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        for q in 0..50 {
            let t = q as f64 / 50.0;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            poly.push([1000.0 + c * x - s * y, 1000.0 + s * x + c * y]);
        }
    }
    (poly, 4.0 * 500.0 + 3.0 * PI * 40.0)
}

fn zigzag_cost(cr: &mut Criterion) {
    for (name, (poly, want), d, alpha) in [
        ("ct/6_vertices", l_shape(), 100.0, 0.0),
        ("ct/200_vertices", rotated_rectangle_200(), 80.0, 30.0),
    ] {
        let got = coverage::cost(&poly, alpha, d);
        assert!((got - want).abs() < 1e-6 * want, "{name}: {got} vs {want}");
        cr.bench_function(name, |b| {
            b.iter(|| coverage::cost(black_box(&poly), black_box(alpha), d))
        });
    }
}

fn differential_evolution(cr: &mut Criterion) {
    let poly = examples::paper().area.polygon.unwrap();
    let bounds = Bounds {
        lo: vec![0.0],
        hi: vec![360.0],
        boundary: Boundary::Wrap,
    };
    let sweep = (0..7200)
        .map(|k| coverage::cost(&poly, k as f64 * 0.05, 80.0))
        .fold(f64::INFINITY, f64::min);
    let run = || {
        minimize(
            |x: &[f64]| coverage::cost(&poly, x[0], 80.0),
            &bounds,
            &DeSettings::default(),
            &Control::new(),
        )
        .unwrap()
    };
    let out = run();
    assert_eq!(out.evaluations.len(), 600);
    assert!(
        out.best.cost <= sweep * 1.001,
        "DE {} vs sweep {sweep}",
        out.best.cost
    );
    cr.bench_function("de/paper", |b| b.iter(run));
}

fn fmm_3d(cr: &mut Criterion) {
    let mut group = cr.benchmark_group("fmm3d");
    group.sample_size(10);
    for (name, (nx, ny, nz)) in [
        ("paper_grid", (118, 87, 40)),
        ("4x", (236, 174, 40)),
        ("16x", (472, 348, 40)),
    ] {
        let shape = Shape::new(nx, ny, nz);
        let h = 10.0;
        let speed = vec![1.0; shape.len()];
        let centre = [
            nx as f64 * h / 2.0,
            ny as f64 * h / 2.0,
            nz as f64 * h / 2.0,
        ];
        let sources = fmm::point_source(shape, h, &speed, centre);
        let times = fmm::arrival_times(shape, h, &speed, &sources);
        // Reference: Euclidean distance; beyond 10 cells within the solver's 2.3 % bound.
        let mut worst = 0.0f64;
        for n in (0..shape.len()).step_by(97) {
            let (i, j, k) = shape.coords(n);
            let p = [
                (i as f64 + 0.5) * h,
                (j as f64 + 0.5) * h,
                (k as f64 + 0.5) * h,
            ];
            let d = ((p[0] - centre[0]).powi(2)
                + (p[1] - centre[1]).powi(2)
                + (p[2] - centre[2]).powi(2))
            .sqrt();
            if d > 10.0 * h {
                worst = worst.max((times[n] - d).abs() / d);
            }
        }
        assert!(worst < 0.031, "{name}: {worst}");
        group.bench_function(name, |b| {
            b.iter(|| fmm::arrival_times(shape, h, black_box(&speed), &sources))
        });
    }
    group.finish();
}

fn fm2_and_plan(cr: &mut Criterion) {
    let req = examples::paper();
    let limits = Limits::default();
    let mission = req.parse(&limits).unwrap();
    let reference = plan::plan(&mission, &limits, &Control::new()).unwrap();
    let p = &mission.params;
    let settings = plan::fm2_settings(p, &limits);
    let path = fm2::plan_path(&mission.map, &reference.zigzag, &settings, &Control::new()).unwrap();
    assert_eq!(
        path.points, reference.path,
        "FM² alone gives the plan's path"
    );
    assert!(path.points.iter().all(|q| mission.map.is_free_point(*q)));
    cr.bench_function("fm2/paper", |b| {
        b.iter(|| {
            fm2::plan_path(
                &mission.map,
                black_box(&reference.zigzag),
                &settings,
                &Control::new(),
            )
            .unwrap()
        })
    });

    // The whole plan: the cost is Ct at its α, recomputed independently.
    let ct = coverage::cost(
        &req.area.polygon.clone().unwrap(),
        reference.alpha_deg,
        80.0,
    );
    assert!((reference.cost_m - ct).abs() < 1e-9 * ct);
    cr.bench_function("plan/paper", |b| {
        b.iter(|| {
            let r = plan::plan_request(black_box(&req), &limits, &Control::new()).unwrap();
            assert_eq!(r.alpha_deg, reference.alpha_deg);
            r
        })
    });

    let gj = serde_json::to_string(&export::plan_geojson(&reference).unwrap()).unwrap();
    let back: serde_json::Value = serde_json::from_str(&gj).unwrap();
    assert_eq!(
        back["features"][2]["geometry"]["coordinates"]
            .as_array()
            .unwrap()
            .len(),
        reference.path.len()
    );
    cr.bench_function("geojson/paper", |b| {
        b.iter(|| {
            serde_json::to_string(&export::plan_geojson(black_box(&reference)).unwrap()).unwrap()
        })
    });
}

/// Replan from mid-mission with one new tower on the path ahead, beside a full FM²
/// of the same request (the target: the replan at most a quarter of it).
fn replan_mid_mission(cr: &mut Criterion) {
    use fm2cover::replan::{
        replan, replan_held, HeldPlan, NewObstacle, PositionSpec, ReplanRequest,
    };
    let req = examples::paper();
    let limits = Limits::default();
    let parsed = req.parse(&limits).unwrap();
    let old = plan::plan(&parsed, &limits, &Control::new()).unwrap();
    let mission_for_held = parsed.clone();
    // What a job keeps: built once when it ends, outside the timed loop.
    let held = HeldPlan::build(
        req.clone(),
        parsed,
        std::sync::Arc::new(old.clone()),
        &Control::new(),
    )
    .unwrap();
    let at = |f: f64| old.path[(f * old.path.len() as f64) as usize];
    let (pos, mid) = (at(0.4), at(0.5));
    let tower = NewObstacle {
        polygon: vec![
            [mid[0] - 15.0, mid[1] - 15.0],
            [mid[0] + 15.0, mid[1] - 15.0],
            [mid[0] + 15.0, mid[1] + 15.0],
            [mid[0] - 15.0, mid[1] + 15.0],
        ],
        top_m: mid[2] + 60.0,
        expires_at: None,
    };
    let rq = ReplanRequest {
        map: req.map.clone(),
        area: req.area.clone(),
        params: req.params.clone(),
        alpha_deg: old.alpha_deg,
        position: PositionSpec::Local(pos),
        progress_m: None,
        obstacles: vec![tower],
        plan_id: None,
        clearance_m: None,
        max_offset_m: None,
    };
    let check = replan(&rq, &limits, &Control::new(), Some(&old)).unwrap();
    assert!(check.changes.added_length_m > 0.0 && check.changes.reused_plan);
    assert_eq!(check.plan.path.last(), old.path.last());
    let check_held = replan_held(&rq, &limits, &Control::new(), &held).unwrap();
    assert!(check_held.changes.reused_map);
    assert_eq!(check_held.plan.path, check.plan.path);
    let cover = |r: &fm2cover::replan::ReplanResult| r.plan.coverage.covered_fraction;
    assert!((cover(&check_held) - cover(&check)).abs() < 1e-3);
    // One call's stages, for the README's account of where a replan's time goes.
    for (name, r) in [("held job", &check_held), ("result only", &check)] {
        let t = &r.plan.timings_ms;
        println!(
            "replan ({name}), one call, ms: validate {:.3}, old path {:.3}, FM² {:.3} \
             (velocity {:.3}, flight level {:.3}, arrival {:.3}, descent {:.3}) on {} cells, \
             metrics {:.3}, total {:.3}",
            t.validate,
            r.changes.old_path_ms,
            t.fm2,
            t.velocity,
            t.flight_level,
            t.arrival,
            t.descent,
            r.changes.local_fm2_cells,
            t.metrics,
            t.total
        );
    }

    let mission = req.parse(&limits).unwrap();
    let p = &mission.params;
    let settings = plan::fm2_settings(p, &limits);
    let mut group = cr.benchmark_group("replan");
    group.bench_function("full_fm2", |b| {
        b.iter(|| {
            fm2::plan_path(
                &mission.map,
                black_box(&old.zigzag),
                &settings,
                &Control::new(),
            )
            .unwrap()
        })
    });
    // What a job pays when it ends, to be replanned fast later.
    group.bench_function("held_plan_build", |b| {
        b.iter_batched(
            || {
                let result = std::sync::Arc::new(old.clone());
                (req.clone(), mission_for_held.clone(), result)
            },
            |(request, mission, result)| {
                HeldPlan::build(request, mission, result, &Control::new()).unwrap()
            },
            criterion::BatchSize::SmallInput,
        )
    });
    group.bench_function("mid_mission_held_job", |b| {
        b.iter(|| replan_held(black_box(&rq), &limits, &Control::new(), &held).unwrap())
    });
    group.bench_function("mid_mission_held_plan", |b| {
        b.iter(|| replan(black_box(&rq), &limits, &Control::new(), Some(&old)).unwrap())
    });
    group.finish();
}

criterion_group!(
    benches,
    zigzag_cost,
    differential_evolution,
    fmm_3d,
    fm2_and_plan,
    replan_mid_mission
);
criterion_main!(benches);
