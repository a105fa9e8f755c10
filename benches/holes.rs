//! A plan on an area with 50 holes beside the same area without them (issue 18: time
//! and memory within 3×). The built-in example's area with 4 holes wider than a band
//! (the bands are cut there) and 46 smaller ones (flown over). Memory is the peak of
//! bytes held during one plan, counted by a global allocator that wraps the system's:
//! it sees every allocation of the plan (the cells, the boolean operations, FM²'s
//! fields), which a count of the plan's own cells would not.
//!
//! Run: `cargo bench --profile test --bench holes`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};

use criterion::{criterion_group, criterion_main, Criterion};
use fm2cover::control::Control;
use fm2cover::plan;
use fm2cover::request::{Limits, PlanRequest};
use serde_json::{json, Value};

/// The system allocator, counting the bytes held and their peak.
struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = HELD.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn square(x: f64, y: f64, s: f64) -> Value {
    json!([[x, y], [x + s, y], [x + s, y + s], [x, y + s]])
}

/// The example's request, with 50 holes when `holes`.
fn request(holes: bool) -> PlanRequest {
    let text = include_str!("../examples/paper_no_fly.json");
    let mut v: Value = serde_json::from_str(text).unwrap();
    v.as_object_mut().unwrap().remove("no_fly");
    if holes {
        let wide = [
            (480.0, 270.0),
            (720.0, 270.0),
            (480.0, 530.0),
            (720.0, 530.0),
        ];
        let mut rings: Vec<Value> = wide.iter().map(|&(x, y)| square(x, y, 100.0)).collect();
        // Small squares on a grid inside the area, clear of the wide ones.
        'grid: for row in 0..9 {
            for col in 0..10 {
                let (x, y) = (470.0 + 36.0 * col as f64, 262.0 + 42.0 * row as f64);
                let clear = wide.iter().all(|&(wx, wy)| {
                    x + 15.0 < wx - 1.0 || x > wx + 101.0 || y + 15.0 < wy - 1.0 || y > wy + 101.0
                });
                if clear {
                    rings.push(square(x, y, 15.0));
                }
                if rings.len() == 50 {
                    break 'grid;
                }
            }
        }
        assert_eq!(rings.len(), 50);
        v["area"]["holes"] = json!(rings);
    }
    serde_json::from_value(v).unwrap()
}

/// Peak bytes held during one plan of `req`, above what was held before it.
fn peak_bytes(req: &PlanRequest, limits: &Limits) -> usize {
    let before = HELD.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let r = plan::plan_request(req, limits, &Control::new()).unwrap();
    black_box(&r);
    PEAK.load(Ordering::Relaxed) - before
}

fn holes_against_none(cr: &mut Criterion) {
    let limits = Limits::default();
    let mut group = cr.benchmark_group("holes");
    group.sample_size(10);
    let mut peaks = Vec::new();
    for (name, req) in [("no_holes", request(false)), ("50_holes", request(true))] {
        let r = plan::plan_request(&req, &limits, &Control::new()).unwrap();
        match &r.exclusions {
            Some(e) => assert_eq!((e.holes, e.holes_overflown), (50, 46), "{name}: {e:?}"),
            None => assert_eq!(name, "no_holes"),
        }
        assert!(
            r.coverage.covered_fraction > 0.9,
            "{name}: {:?}",
            r.coverage
        );
        peaks.push((name, peak_bytes(&req, &limits)));
        group.bench_function(name, |b| {
            b.iter(|| plan::plan_request(black_box(&req), &limits, &Control::new()).unwrap())
        });
    }
    group.finish();
    for (name, bytes) in &peaks {
        println!(
            "holes/{name}: peak {:.1} MB held during one plan",
            *bytes as f64 / 1e6
        );
    }
    println!(
        "holes: peak memory ratio {:.2}",
        peaks[1].1 as f64 / peaks[0].1 as f64
    );
}

criterion_group!(benches, holes_against_none);
criterion_main!(benches);
