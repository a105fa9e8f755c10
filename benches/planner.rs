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
use fm2cover::optimize::{minimize, minimize_scan, Boundary, Bounds, DeSettings, Interval};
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

/// The bench areas besides the example: four larger ones (0.9–1.2 km²) and two of the
/// example's size (118 × 87 cells of 10 m) on other terrain.
const AREAS: [&str; 6] = [
    "coastal_block",
    "field_notched",
    "quarry_u",
    "river_corridor",
    "hillside_strip",
    "vineyard_notch",
];

/// The example, then each of [`AREAS`] read from benches/fixtures/area_NAME.json.
fn bench_areas() -> Vec<(String, fm2cover::request::PlanRequest)> {
    let mut areas = vec![("paper".to_string(), examples::paper())];
    for name in AREAS {
        let path = format!(
            "{}/benches/fixtures/area_{name}.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(path).unwrap();
        areas.push((name.to_string(), serde_json::from_str(&text).unwrap()));
    }
    areas
}

/// The whole plan of each bench area but the example (`plan/paper` is in
/// [`fm2_and_plan`]), checked first: α is the angle search's, the cost is Ct there
/// recomputed independently, every path point is free, and the path covers the area.
fn plan_areas(cr: &mut Criterion) {
    let limits = Limits::default();
    let areas = bench_areas();
    print_stage_medians("paper", &areas[0].1, &limits);
    for (name, req) in areas.into_iter().skip(1) {
        let mission = req.parse(&limits).unwrap();
        let reference = plan::plan_request(&req, &limits, &Control::new()).unwrap();
        let p = &mission.params;
        let ct = coverage::cost(
            mission.area.vertices(),
            reference.alpha_deg,
            p.band_spacing_m,
        );
        assert!((reference.cost_m - ct).abs() < 1e-9 * ct, "{name}");
        assert!(reference.path.iter().all(|q| mission.map.is_free_point(*q)));
        assert!(reference.coverage.covered_fraction > 0.97, "{name}");
        print_stage_medians(&name, &req, &limits);
        cr.bench_function(&format!("plan/{name}"), |b| {
            b.iter(|| {
                let r = plan::plan_request(black_box(&req), &limits, &Control::new()).unwrap();
                assert_eq!(r.alpha_deg, reference.alpha_deg);
                r
            })
        });
    }
}

/// Each stage's median over 21 plans of `req`, for the README's account of where a
/// plan's time goes.
fn print_stage_medians(name: &str, req: &fm2cover::request::PlanRequest, limits: &Limits) {
    let runs: Vec<plan::PlanResult> = (0..21)
        .map(|_| plan::plan_request(req, limits, &Control::new()).unwrap())
        .collect();
    let median = |f: &dyn Fn(&plan::Timings) -> f64| {
        let mut v: Vec<f64> = runs.iter().map(|r| f(&r.timings_ms)).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "plan/{name}, stage medians of 21 plans, ms: validate {:.3}, DE {:.3}, optimum {:.3}, \
         velocity {:.3}, flight level {:.3}, arrival {:.3}, descent {:.3}, metrics {:.3}, \
         total {:.3}; FM² on {} cells",
        median(&|t| t.validate),
        median(&|t| t.de),
        median(&|t| t.optimum),
        median(&|t| t.velocity),
        median(&|t| t.flight_level),
        median(&|t| t.arrival),
        median(&|t| t.descent),
        median(&|t| t.metrics),
        median(&|t| t.total),
        runs[0].fm2_cells,
    );
}

/// The angle search as a plan runs it (DE, then the scan and its refinements) on the
/// example and the bench areas, each checked first against a 0.01° sweep; and the
/// scan alone on the example.
fn angle_optimum(cr: &mut Criterion) {
    let limits = Limits::default();
    for (name, req) in bench_areas() {
        let mission = req.parse(&limits).unwrap();
        let (poly, p) = (mission.area.vertices(), &mission.params);
        let d = p.band_spacing_m;
        let sweep = (0..36_000)
            .map(|k| coverage::cost(poly, k as f64 * 0.01, d))
            .fold(f64::INFINITY, f64::min);
        let run = || plan::angle::search(poly, p, &Control::new()).unwrap();
        let found = run();
        assert!(
            found.optimum.cost_m <= sweep * (1.0 + 1e-4),
            "{name}: {} vs sweep {sweep}",
            found.optimum.cost_m
        );
        cr.bench_function(&format!("optimum/{name}"), |b| b.iter(run));
        if name == "paper" {
            let interval = Interval {
                lo: 0.0,
                hi: 360.0,
                periodic: true,
            };
            let scan = || {
                let breaks = coverage::breakpoints(black_box(poly), d);
                let ct = |a: f64| coverage::cost(poly, a, d);
                minimize_scan(ct, &interval, &breaks, &plan::angle::SCAN, &Control::new()).unwrap()
            };
            assert_eq!(scan().cost, found.optimum.cost_m);
            cr.bench_function("optimum/scan_only_paper", |b| b.iter(scan));
        }
    }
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
    let held = HeldPlan::new(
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
        velocity_mps: None,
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
        old_path: None,
        cover_missed: None,
        no_fly: Vec::new(),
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
                HeldPlan::new(request, mission, result, &Control::new()).unwrap()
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
    angle_optimum,
    fmm_3d,
    fm2_and_plan,
    plan_areas,
    replan_mid_mission
);
criterion_main!(benches);
