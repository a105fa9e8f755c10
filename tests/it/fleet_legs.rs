//! A fleet vehicle's transit legs come from one FM² arrival field from its home
//! (descents on it, not one solve per leg): each leg still keeps its height above the
//! ground, stays in free space, joins home and its sortie, and goes round an obstacle
//! on its straight line.

use serde_json::{json, Value};

use fm2cover::control::Control;
use fm2cover::plan::{plan_request, PlanResult, TransitReport};
use fm2cover::request::{Limits, PlanRequest};
use fm2cover::terrain::Map;

fn example() -> Value {
    let text = include_str!("../../examples/paper_fleet.json");
    serde_json::from_str(text).unwrap()
}

fn plan(v: &Value) -> (PlanResult, Map) {
    let req: PlanRequest = serde_json::from_value(v.clone()).unwrap();
    let map = req.parse(&Limits::default()).unwrap().map;
    let r = plan_request(&req, &Limits::default(), &Control::new()).unwrap();
    (r, map)
}

fn legs(r: &PlanResult) -> Vec<&TransitReport> {
    let f = r.fleet.as_ref().unwrap();
    f.vehicles
        .iter()
        .flat_map(|v| v.sorties.iter().map(|s| &s.transit))
        .collect()
}

/// Distance of `p` from the line through `a` and `b` (m).
fn offset(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / dx.hypot(dy)
}

/// Distance of `p` from the segment `a`–`b` (m).
fn segment_distance(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[test]
fn every_legs_height_ends_and_free_space_hold() {
    let (r, map) = plan(&example());
    let f = r.fleet.as_ref().unwrap();
    // The default transit height (m) and its half as the floor the ends ramp from.
    let agl = legs(&r)[0].agl_m;
    for (v, vehicle) in f.vehicles.iter().enumerate() {
        for (k, s) in vehicle.sorties.iter().enumerate() {
            let t = &s.transit;
            let over_home = [t.home[0], t.home[1], t.home[2] + agl];
            let near = |a: [f64; 3], b: [f64; 3]| {
                (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-9 && (a[2] - b[2]).abs() < map.cell_size()
            };
            assert!(near(t.out[0], over_home), "{v}/{k}: {:?}", t.out[0]);
            assert!(near(*t.back.last().unwrap(), over_home), "{v}/{k}");
            assert_eq!(t.out.last(), s.path.first(), "{v}/{k}");
            assert_eq!(t.back.first(), s.path.last(), "{v}/{k}");
            for p in t.out.iter().chain(&t.back) {
                assert!(map.is_free_point(*p), "{v}/{k}: {p:?}");
                let above = p[2] - map.ground(p[0], p[1]);
                assert!(above >= agl / 2.0, "{v}/{k}: {p:?} {above:.2} m");
            }
            // No shorter than the straight line, and no long detour on open ground.
            let straight = |a: [f64; 3], b: [f64; 3]| {
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
            };
            let (a, b) = (t.out[0], *t.out.last().unwrap());
            assert!(t.out_m >= straight(a, b) - 1e-9, "{v}/{k}");
            assert!(
                t.out_m <= 1.2 * straight(a, b) + 30.0,
                "{v}/{k}: {}",
                t.out_m
            );
        }
    }
}

#[test]
fn a_leg_goes_round_an_obstacle_on_its_straight_line() {
    let (r, _) = plan(&example());
    let first = &r.fleet.as_ref().unwrap().vehicles[0].sorties[0].transit;
    let (a, end) = ([first.home[0], first.home[1]], *first.out.last().unwrap());
    let b = [end[0], end[1]];
    // Home lies inside the area: the block goes on the leg's line where it is
    // farthest from every band, so that the survey's corridors stay open.
    let to_bands = |p: [f64; 2]| {
        r.bands
            .iter()
            .map(|band| segment_distance(band.start, band.end, p))
            .fold(f64::INFINITY, f64::min)
    };
    let mid = (4..=16)
        .map(|k| {
            let t = k as f64 / 20.0;
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
        })
        .max_by(|p, q| to_bands(*p).total_cmp(&to_bands(*q)))
        .unwrap();
    // A 30 m block up past the top of the grid: nothing flies over it.
    let h = 15.0;
    assert!(to_bands(mid) > 2.0 * h, "{mid:?}");
    let mut v = example();
    v["map"]["obstacles"] = json!([{"polygon": [
        [mid[0] - h, mid[1] - h],
        [mid[0] + h, mid[1] - h],
        [mid[0] + h, mid[1] + h],
        [mid[0] - h, mid[1] + h]
    ], "top_m": 10_000}]);
    let (r2, map) = plan(&v);
    let c = map.cell_size();
    for t in legs(&r2) {
        for p in t.out.iter().chain(&t.back) {
            assert!(map.is_free_point(*p), "{p:?}");
            let inside = (p[0] - mid[0]).abs() < h + c && (p[1] - mid[1]).abs() < h + c;
            let column = ((p[0] / c) as usize, (p[1] / c) as usize);
            assert!(
                !inside || map.blocked_layers(column.0, column.1) < map.layers(),
                "{p:?}"
            );
            assert!(p[2] - map.ground(p[0], p[1]) >= t.agl_m / 2.0, "{p:?}");
        }
    }
    // The same split (the search ignores obstacles): the first leg has the same ends
    // and went round the block.
    let t2 = &r2.fleet.as_ref().unwrap().vehicles[0].sorties[0].transit;
    assert_eq!(t2.out.last(), first.out.last());
    let off = t2
        .out
        .iter()
        .map(|p| offset(a, b, [p[0], p[1]]))
        .fold(0.0, f64::max);
    assert!(off > h, "{off:.1} m off the straight line");
    assert!(t2.out_m > first.out_m, "{} vs {}", t2.out_m, first.out_m);
}
