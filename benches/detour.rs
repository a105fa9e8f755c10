//! Detour replans of the example: a 50 m no-fly column across the middle of band 2,
//! the UAV a tenth of the way along it, replanned against a held job and statelessly
//! from the old path (`old_path`). Target: ≤ 5 ms median each.
//!
//!   cargo bench --bench detour

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use fm2cover::control::Control;
use fm2cover::examples;
use fm2cover::plan;
use fm2cover::replan::{replan, replan_held, HeldPlan, NewObstacle, PositionSpec, ReplanRequest};
use fm2cover::request::Limits;

fn detour_replan(cr: &mut Criterion) {
    let req = examples::paper();
    let limits = Limits::default();
    let parsed = req.parse(&limits).unwrap();
    let old = plan::plan(&parsed, &limits, &Control::new()).unwrap();
    let held = HeldPlan::new(req.clone(), parsed, Arc::new(old.clone()), &Control::new()).unwrap();
    let band = &old.bands[2];
    let at = |t: f64| {
        let p = [
            band.start[0] + t * (band.end[0] - band.start[0]),
            band.start[1] + t * (band.end[1] - band.start[1]),
        ];
        let d = |q: &[f64; 3]| (q[0] - p[0]).hypot(q[1] - p[1]);
        *old.path
            .iter()
            .min_by(|a, b| d(a).total_cmp(&d(b)))
            .unwrap()
    };
    let (uav, mid) = (at(0.1), at(0.5));
    let h = 25.0;
    let column = NewObstacle {
        polygon: vec![
            [mid[0] - h, mid[1] - h],
            [mid[0] + h, mid[1] - h],
            [mid[0] + h, mid[1] + h],
            [mid[0] - h, mid[1] + h],
        ],
        top_m: 100_000.0,
        expires_at: None,
        velocity_mps: None,
    };
    let rq = ReplanRequest {
        map: req.map.clone(),
        area: req.area.clone(),
        params: req.params.clone(),
        alpha_deg: old.alpha_deg,
        position: PositionSpec::Local(uav),
        progress_m: None,
        obstacles: vec![column],
        plan_id: None,
        clearance_m: None,
        max_offset_m: None,
        old_path: None,
        cover_missed: None,
        no_fly: Vec::new(),
    };
    let stateless = ReplanRequest {
        old_path: Some(old.path.clone()),
        ..rq.clone()
    };
    let with_job = replan_held(&rq, &limits, &Control::new(), &held).unwrap();
    let from_path = replan(&stateless, &limits, &Control::new(), None).unwrap();
    assert_eq!(with_job.plan.path, from_path.plan.path);
    for (name, r) in [("held job", &with_job), ("old_path", &from_path)] {
        let d = r.detour.as_ref().expect("a detour");
        let windows: Vec<String> = d
            .stretches
            .iter()
            .filter_map(|s| s.window)
            .map(|w| format!("{} × {} = {} cells", w.columns[0], w.columns[1], w.cells))
            .collect();
        println!(
            "detour replan ({name}), one call: total {:.3} ms, validate {:.3} ms, old path {:.3} ms, \
             FM² {:.3} ms, metrics {:.3} ms, window {}, added {:.1} m, uncovered {:.0} m²",
            r.plan.timings_ms.total,
            r.plan.timings_ms.validate,
            r.changes.old_path_ms,
            r.plan.timings_ms.fm2,
            r.plan.timings_ms.metrics,
            windows.join(", "),
            d.added_length_m,
            d.uncovered_m2
        );
    }
    let mut group = cr.benchmark_group("detour");
    group.bench_function("held_job", |b| {
        b.iter(|| replan_held(black_box(&rq), &limits, &Control::new(), &held).unwrap())
    });
    group.bench_function("old_path", |b| {
        b.iter(|| replan(black_box(&stateless), &limits, &Control::new(), None).unwrap())
    });
    group.finish();
}

criterion_group!(benches, detour_replan);
criterion_main!(benches);
