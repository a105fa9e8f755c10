//! The fleet plan of issue 21 beside the single plan of the same area: the README's
//! fleet example (three vehicles from one home, 1.5 km batteries) against one vehicle
//! from the same home without a battery, and without a home. Each request is checked
//! against its own answer first.
//!
//! Run: `cargo bench --bench fleet -- --measurement-time 10`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use fm2cover::control::Control;
use fm2cover::plan;
use fm2cover::request::{Limits, PlanRequest};

/// The README's fleet request (examples/paper_fleet.json).
fn fleet_request() -> PlanRequest {
    let text = include_str!("../examples/paper_fleet.json");
    serde_json::from_str(text).expect("examples/paper_fleet.json is a plan request")
}

/// The same request for one vehicle from the fleet's home, without a battery.
fn single_request(with_home: bool) -> PlanRequest {
    let mut value: serde_json::Value =
        serde_json::from_str(include_str!("../examples/paper_fleet.json")).unwrap();
    let home = value["fleet"]["home"].clone();
    let obj = value.as_object_mut().unwrap();
    for key in ["fleet", "reserve_fraction", "min_separation_m"] {
        obj.remove(key);
    }
    if with_home {
        obj.get_mut("params").unwrap()["home"] = home;
    }
    serde_json::from_value(value).unwrap()
}

fn fleet_against_single(cr: &mut Criterion) {
    let limits = Limits::default();
    let mut group = cr.benchmark_group("fleet");
    group.sample_size(10);
    for (name, req) in [
        ("single_no_home", single_request(false)),
        ("single_same_home", single_request(true)),
        ("k3_battery_1500m", fleet_request()),
    ] {
        let r = plan::plan_request(&req, &limits, &Control::new()).unwrap();
        assert!(
            r.coverage.covered_fraction > 0.9,
            "{name}: {:?}",
            r.coverage
        );
        match (&r.fleet, name.starts_with("k3")) {
            (Some(f), true) => assert_eq!(f.vehicles.len(), 3, "{name}"),
            (None, false) => {}
            (f, _) => panic!("{name}: fleet report {}", f.is_some()),
        }
        group.bench_function(name, |b| {
            b.iter(|| plan::plan_request(black_box(&req), &limits, &Control::new()).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, fleet_against_single);
criterion_main!(benches);
