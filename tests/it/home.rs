//! Missions from a home point (`params.home`): home → zigzag → home, the transit legs
//! planned in 3D through the map, the zigzag flown in the order of the shortest
//! mission, and every export beginning with a take-off and ending with a landing at
//! home. The candidates are recomputed here from the polygon clipped by `geo`.

use std::f64::consts::PI;
use std::sync::OnceLock;

use geo::{BooleanOps, Coord, LineString, Polygon};
use serde_json::{json, Value};

use fm2cover::control::Control;
use fm2cover::examples;
use fm2cover::export::kml::kml;
use fm2cover::export::mission::{AltitudeFrame, MissionOptions};
use fm2cover::export::plan_geojson;
use fm2cover::export::qgc::qgc_plan;
use fm2cover::export::wpl::wpl;
use fm2cover::plan::{plan_request, zigzag_request, Infeasible, PlanError, PlanResult};
use fm2cover::request::{Limits, PlanRequest};
use fm2cover::terrain::Map;

/// The built-in example with `params` merged in.
fn example_with(params: Value) -> PlanRequest {
    let mut v = serde_json::to_value(examples::paper()).unwrap();
    for (k, x) in params.as_object().unwrap() {
        v["params"][k] = x.clone();
    }
    serde_json::from_value(v).unwrap()
}

fn plan(req: &PlanRequest) -> PlanResult {
    plan_request(req, &Limits::default(), &Control::new()).expect("plans")
}

fn map_of(req: &PlanRequest) -> Map {
    req.parse(&Limits::default()).unwrap().map
}

/// Home south-west of the example's area, its transit at 15 m over a 10 m survey.
fn home_mission() -> &'static (PlanRequest, PlanResult, Map) {
    static ONE: OnceLock<(PlanRequest, PlanResult, Map)> = OnceLock::new();
    ONE.get_or_init(|| {
        let req = example_with(json!({"home": [100, 100], "transit_agl_m": 15}));
        let r = plan(&req);
        let map = map_of(&req);
        (req, r, map)
    })
}

fn close3(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
}

#[test]
fn a_mission_with_home_starts_and_ends_at_home() {
    let (_, r, map) = home_mission();
    let t = r.transit.as_ref().expect("a transit report");
    let over_home = [100.0, 100.0, map.ground(100.0, 100.0) + 15.0];
    assert!(close3(
        t.home,
        [100.0, 100.0, map.ground(100.0, 100.0)],
        1e-9
    ));
    assert!(close3(t.out[0], over_home, 1e-6), "{:?}", t.out[0]);
    assert!(close3(*t.back.last().unwrap(), over_home, 1e-6));
    // The legs join the survey path at its ends.
    assert_eq!(*t.out.last().unwrap(), r.path[0]);
    assert_eq!(t.back[0], *r.path.last().unwrap());
    // The lengths add up, and each leg is no shorter than its straight line.
    let length = |p: &[[f64; 3]]| p.windows(2).map(|w| dist3(w[0], w[1])).sum::<f64>();
    assert!((t.out_m - length(&t.out)).abs() < 1e-6);
    assert!((t.back_m - length(&t.back)).abs() < 1e-6);
    let mission = r.mission_length_m.unwrap();
    assert!((mission - (t.out_m + r.path_length_m + t.back_m)).abs() < 1e-6);
    assert!(t.out_m >= dist3(t.out[0], r.path[0]) - 1e-9);
    assert!(t.back_m >= dist3(r.path[r.path.len() - 1], over_home) - 1e-9);
    // Ct stays the flown zigzag's.
    assert!((r.cost_m - r.optimum.unwrap().cost_m).abs() < 1e-9);
}

fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn transit_legs_fly_at_their_height_above_the_ground() {
    let (_, r, map) = home_mission();
    let t = r.transit.as_ref().unwrap();
    let mut n = 0;
    let mut sum = 0.0;
    for p in t.out.iter().chain(&t.back) {
        let above = p[2] - map.ground(p[0], p[1]);
        assert!(
            above >= 15.0 / 2.0,
            "{p:?} only {above:.2} m above the ground"
        );
        assert!(map.is_free_point(*p), "{p:?} not in free space");
        sum += above;
        n += 1;
    }
    let mean = sum / n as f64;
    // The ends ramp to and from the 10 m flight level over a few metres.
    assert!(
        (mean - 15.0).abs() < 1.0,
        "mean height above ground {mean:.2} m"
    );
    assert!(t.flight_level.min_clearance_m >= 7.5);
}

#[test]
fn a_transit_leg_goes_round_an_obstacle_on_its_straight_line() {
    let (req, r, _) = home_mission();
    let t = r.transit.as_ref().unwrap();
    let (a, b) = ([100.0, 100.0], [r.path[0][0], r.path[0][1]]);
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    // A 40 m block up past the top of the grid: nothing flies over it.
    let h = 20.0;
    let block = json!([
        [mid[0] - h, mid[1] - h],
        [mid[0] + h, mid[1] - h],
        [mid[0] + h, mid[1] + h],
        [mid[0] - h, mid[1] + h]
    ]);
    let mut v = serde_json::to_value(req).unwrap();
    v["map"]["obstacles"] = json!([{"polygon": block, "top_m": 10_000}]);
    let blocked: PlanRequest = serde_json::from_value(v).unwrap();
    let r2 = plan(&blocked);
    let t2 = r2.transit.as_ref().unwrap();
    // The same zigzag (the search ignores obstacles), so the same leg's ends.
    assert_eq!(r2.path[0], r.path[0]);
    let map = map_of(&blocked);
    let c = map.cell_size();
    for p in &t2.out {
        assert!(map.is_free_point(*p), "{p:?}");
        // Outside the block's cells (columns that meet it are blocked).
        let inside = (p[0] - mid[0]).abs() < h + c && (p[1] - mid[1]).abs() < h + c;
        let column = ((p[0] / c) as usize, (p[1] / c) as usize);
        assert!(
            !inside || map.blocked_layers(column.0, column.1) < map.layers(),
            "{p:?}"
        );
    }
    // It went round: some point is farther from the straight line than the block's half width.
    let off = t2
        .out
        .iter()
        .map(|p| offset(a, b, [p[0], p[1]]))
        .fold(0.0, f64::max);
    assert!(off > h, "{off:.1} m off the straight line");
    assert!(t2.out_m > t.out_m, "{} vs {}", t2.out_m, t.out_m);
    for p in t2.out.iter().chain(&t2.back) {
        assert!(p[2] - map.ground(p[0], p[1]) >= 7.5, "{p:?}");
    }
}

/// Distance of `p` from the line through `a` and `b`.
fn offset(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / dx.hypot(dy)
}

/// The strips' [s_min, s_max] at `alpha_deg`, each from the polygon clipped to the
/// strip by geo's boolean operations.
fn strips(
    polygon: &[[f64; 2]],
    alpha_deg: f64,
    d: f64,
) -> (Vec<[f64; 2]>, [f64; 2], [f64; 2], f64) {
    let (sn, cs) = alpha_deg.to_radians().sin_cos();
    let (u, n) = ([cs, sn], [-sn, cs]);
    let dot = |p: [f64; 2], v: [f64; 2]| p[0] * v[0] + p[1] * v[1];
    let ts: Vec<f64> = polygon.iter().map(|p| dot(*p, n)).collect();
    let (t0, t1) = ts
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), t| (a.min(*t), b.max(*t)));
    let nb = (((t1 - t0) / d) * (1.0 - 1e-9)).ceil().max(1.0) as usize;
    let area = Polygon::new(
        LineString::from(polygon.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
        vec![],
    );
    // The strip just longer than the polygon along u: long edges would cost the
    // clipping digits.
    let ss: Vec<f64> = polygon.iter().map(|p| dot(*p, u)).collect();
    let (s0, s1) = ss
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), s| (a.min(*s), b.max(*s)));
    let at = |s: f64, t: f64| Coord {
        x: s * u[0] + t * n[0],
        y: s * u[1] + t * n[1],
    };
    let out = (0..nb)
        .map(|i| {
            let (lo, hi) = (t0 + i as f64 * d, t0 + (i + 1) as f64 * d);
            let hi = if i + 1 == nb { hi.max(t1) + 1.0 } else { hi };
            let strip = Polygon::new(
                LineString::from(vec![
                    at(s0 - 1.0, lo),
                    at(s1 + 1.0, lo),
                    at(s1 + 1.0, hi),
                    at(s0 - 1.0, hi),
                ]),
                vec![],
            );
            let cut = area.intersection(&strip);
            let s: Vec<f64> = cut
                .iter()
                .flat_map(|p| {
                    p.exterior()
                        .coords()
                        .map(|c| dot([c.x, c.y], u))
                        .collect::<Vec<_>>()
                })
                .collect();
            [
                s.iter().copied().fold(f64::MAX, f64::min),
                s.iter().copied().fold(f64::MIN, f64::max),
            ]
        })
        .collect();
    (out, u, n, t0)
}

/// Ct, start and end of the zigzag with band 1 flown towards −s or +s.
fn walk(
    polygon: &[[f64; 2]],
    alpha_deg: f64,
    d: f64,
    minus_first: bool,
) -> (f64, [f64; 2], [f64; 2]) {
    let (st, u, n, t0) = strips(polygon, alpha_deg, d);
    let point = |s: f64, i: usize| {
        let t = t0 + (i as f64 + 0.5) * d;
        [s * u[0] + t * n[0], s * u[1] + t * n[1]]
    };
    let mut minus = minus_first;
    let mut s = if minus { st[0][1] } else { st[0][0] };
    let start = point(s, 0);
    let mut total = 0.0;
    let mut end = start;
    for i in 0..st.len() {
        let e = match st.get(i + 1) {
            Some(next) if minus => st[i][0].min(next[0]),
            Some(next) => st[i][1].max(next[1]),
            None if minus => st[i][0],
            None => st[i][1],
        };
        total += (e - s).abs();
        end = point(e, i);
        s = e;
        minus = !minus;
    }
    (total + (st.len() - 1) as f64 * PI * d / 2.0, start, end)
}

/// The four candidates' (Ct, start, end, estimate): both first-band directions, both ways.
fn candidates(
    polygon: &[[f64; 2]],
    alpha: f64,
    d: f64,
    home: [f64; 2],
) -> Vec<(f64, [f64; 2], [f64; 2], f64)> {
    let d2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    [true, false]
        .into_iter()
        .flat_map(|minus| {
            let (ct, s, e) = walk(polygon, alpha, d, minus);
            [(ct, s, e), (ct, e, s)]
        })
        .map(|(ct, s, e)| (ct, s, e, ct + d2(home, s) + d2(e, home)))
        .collect()
}

#[test]
fn the_flown_order_is_the_shortest_of_the_four_and_the_angle_the_shortest_mission() {
    let (req, r, _) = home_mission();
    let polygon = req
        .parse(&Limits::default())
        .unwrap()
        .area
        .vertices()
        .to_vec();
    let (home, d) = ([100.0, 100.0], r.band_spacing_m);
    let all = candidates(&polygon, r.alpha_deg, d, home);
    let least = all.iter().map(|c| c.3).fold(f64::MAX, f64::min);
    let start = r.zigzag[0];
    let end = *r.zigzag.last().unwrap();
    let chosen = all
        .iter()
        .find(|c| {
            (c.1[0] - start[0]).hypot(c.1[1] - start[1]) < 1e-3
                && (c.2[0] - end[0]).hypot(c.2[1] - end[1]) < 1e-3
        })
        .unwrap_or_else(|| {
            panic!("the flown zigzag {start:?}…{end:?} is one of the four: {all:?}")
        });
    assert!(
        (chosen.0 - r.cost_m).abs() < 1e-3,
        "Ct {} vs {}",
        chosen.0,
        r.cost_m
    );
    // geo's clipping and the planner's strips agree to well under a millimetre.
    assert!(
        chosen.3 <= least + 1e-3,
        "{} vs the least {least}",
        chosen.3
    );
    let estimate = r.transit.as_ref().unwrap().estimate_m;
    assert!(
        (estimate - chosen.3).abs() < 1e-3,
        "{estimate} vs {}",
        chosen.3
    );
    // The orders differ here by more than a metre: picking the wrong one would show.
    assert!(all.iter().any(|c| c.3 > least + 1.0), "{all:?}");
    // A dense sweep of the angle: no angle gives a shorter mission (0.01 %).
    let sweep = (0..3600)
        .map(|k| k as f64 * 0.1)
        .map(|a| {
            candidates(&polygon, a, d, home)
                .iter()
                .map(|c| c.3)
                .fold(f64::MAX, f64::min)
        })
        .fold(f64::MAX, f64::min);
    assert!(
        estimate <= sweep * (1.0 + 1e-4),
        "{estimate} vs the sweep's {sweep}"
    );
}

#[test]
fn without_a_home_the_result_has_no_transit() {
    let r = plan(&examples::paper());
    assert!(r.transit.is_none() && r.mission_length_m.is_none());
    let v = serde_json::to_value(&r).unwrap();
    for key in [
        "transit",
        "mission_length_m",
        "flight_order",
        "mission_estimate_m",
    ] {
        assert!(v.get(key).is_none(), "{key}");
    }
}

#[test]
fn every_export_takes_off_first_and_lands_at_home_last() {
    let (_, r, map) = home_mission();
    let origin = *map.origin().unwrap();
    let [lon, lat] = origin.to_lon_lat(100.0, 100.0);
    let ground = map.ground(100.0, 100.0);
    let near = |a: f64, b: f64| (a - b).abs() < 1e-7;
    for frame in [AltitudeFrame::Absolute, AltitudeFrame::Relative] {
        let options = MissionOptions {
            altitude_frame: frame,
            ..MissionOptions::default()
        };
        let reference = if frame == AltitudeFrame::Absolute {
            0.0
        } else {
            ground
        };
        let plan: Value =
            serde_json::to_value(qgc_plan(r, &r.waypoints, &options).unwrap()).unwrap();
        let m = &plan["mission"];
        let home = m["plannedHomePosition"].as_array().unwrap();
        assert!(near(home[0].as_f64().unwrap(), lat) && near(home[1].as_f64().unwrap(), lon));
        assert!((home[2].as_f64().unwrap() - ground).abs() < 1e-6);
        let items = m["items"].as_array().unwrap();
        let (first, last) = (&items[0], items.last().unwrap());
        assert_eq!(
            (first["command"].as_u64(), last["command"].as_u64()),
            (Some(22), Some(21))
        );
        for item in [first, last] {
            let p = item["params"].as_array().unwrap();
            assert!(near(p[4].as_f64().unwrap(), lat) && near(p[5].as_f64().unwrap(), lon));
            assert_eq!(item["frame"].as_u64(), Some(frame.mav_frame() as u64));
        }
        let alt = |i: &Value| i["params"][6].as_f64().unwrap();
        assert!((alt(first) - (ground + 15.0 - reference)).abs() < 1e-6);
        assert!((alt(last) - (ground - reference)).abs() < 1e-6);
        // Transit waypoints on both sides of the survey's.
        let t = r.transit.as_ref().unwrap();
        let expected = 1
            + (t.out_waypoints.len() - 2)
            + r.waypoints.points.len()
            + (t.back_waypoints.len() - 1)
            + 1;
        assert_eq!(items.len(), expected);
        assert!(items[1..items.len() - 1]
            .iter()
            .all(|i| i["command"].as_u64() == Some(16)));
        let jumps: Vec<u64> = items
            .iter()
            .map(|i| i["doJumpId"].as_u64().unwrap())
            .collect();
        assert_eq!(jumps, (1..=items.len() as u64).collect::<Vec<_>>());

        let text = wpl(r, &r.waypoints, &options, &Control::new()).unwrap();
        let rows: Vec<Vec<&str>> = text
            .lines()
            .skip(1)
            .map(|l| l.split('\t').collect())
            .collect();
        assert_eq!(rows.len(), items.len() + 1);
        assert_eq!(
            (rows[0][3], rows[1][3], rows[rows.len() - 1][3]),
            ("16", "22", "21")
        );
        for row in [&rows[0], &rows[1], &rows[rows.len() - 1]] {
            let (la, lo): (f64, f64) = (row[8].parse().unwrap(), row[9].parse().unwrap());
            assert!(near(la, lat) && near(lo, lon), "{row:?}");
        }
        assert!((rows[0][10].parse::<f64>().unwrap() - ground).abs() < 1e-5);
    }

    let g = serde_json::to_value(plan_geojson(r).unwrap()).unwrap();
    let roles: Vec<(String, String)> = g["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let p = &f["properties"];
            (
                p["role"].as_str().unwrap().into(),
                p["leg"].as_str().unwrap_or("").into(),
            )
        })
        .collect();
    for want in [
        ("home", ""),
        ("transit", "out"),
        ("transit", "back"),
        ("path", ""),
    ] {
        assert!(
            roles.iter().any(|(r, l)| r == want.0 && l == want.1),
            "{want:?} in {roles:?}"
        );
    }
    let doc = kml(r, &Control::new()).unwrap();
    let xml = roxmltree::Document::parse(&doc).unwrap();
    let roles: Vec<&str> = xml
        .descendants()
        .filter(|n| n.has_tag_name("Data"))
        .filter_map(|n| {
            n.descendants()
                .find(|c| c.has_tag_name("value"))
                .and_then(|v| v.text())
        })
        .collect();
    assert_eq!(roles, ["home", "transit_out", "transit_back"]);
}

#[test]
fn a_transit_leg_over_the_fm2_cell_limit_is_refused_naming_the_limit() {
    // A small area in one corner, home in the other: the legs' windows are the large ones.
    let mut v = serde_json::to_value(example_with(json!({"home": [1100, 800]}))).unwrap();
    v["area"] = json!({"polygon": [[150, 150], [330, 150], [330, 300], [150, 300]]});
    let req: PlanRequest = serde_json::from_value(v).unwrap();
    let r = plan(&req);
    let (survey, legs) = (
        r.fm2_cells as u64,
        r.transit.as_ref().unwrap().fm2_cells as u64,
    );
    assert!(legs > 2 * survey, "{legs} vs {survey}");
    let limits = Limits {
        max_fm2_cells: survey + 1,
        ..Limits::default()
    };
    let Err(e) = plan_request(&req, &limits, &Control::new()) else {
        panic!("planned over the limit");
    };
    let PlanError::Infeasible(why @ Infeasible::Transit { .. }) = &e else {
        panic!("{e}");
    };
    let f = why.field_error();
    assert_eq!(f.pointer, "/params/home");
    assert!(
        f.message
            .contains(&format!("FM² cell limit of {}", survey + 1)),
        "{}",
        f.message
    );
}

#[test]
fn the_zigzag_answer_with_a_home_flies_the_plans_angle_and_order() {
    let (req, r, _) = home_mission();
    let z = zigzag_request(req, &Limits::default(), &Control::new()).unwrap();
    let t = r.transit.as_ref().unwrap();
    assert_eq!((z.alpha_deg, z.cost_m), (r.alpha_deg, r.cost_m));
    assert_eq!(z.flight_order, Some(t.order));
    assert_eq!(z.mission_estimate_m, Some(t.estimate_m));
    assert_eq!(z.zigzag, r.zigzag);
}

#[test]
fn a_replan_of_a_home_mission_follows_the_zigzag_it_flies() {
    use fm2cover::replan::{replan, PositionSpec, ReplanRequest};
    let (req, r, _) = home_mission();
    let p = r.path[r.path.len() / 3];
    let replan_request = ReplanRequest {
        map: req.map.clone(),
        area: req.area.clone(),
        params: req.params.clone(),
        alpha_deg: r.alpha_deg,
        position: PositionSpec::Local(p),
        progress_m: None,
        obstacles: Vec::new(),
        plan_id: None,
        clearance_m: None,
        max_offset_m: None,
        old_path: None,
        cover_missed: None,
        no_fly: Vec::new(),
    };
    // Without the old plan (rebuilt from α) and with it (held): the zigzag flown.
    for old in [None, Some(r)] {
        let again = replan(&replan_request, &Limits::default(), &Control::new(), old)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(again.plan.zigzag, r.zigzag);
        // Over the flown goal (a replan without the old path ends at its flight point).
        let (a, b) = (again.plan.path.last().unwrap(), r.path.last().unwrap());
        assert_eq!((a[0], a[1]), (b[0], b[1]), "ends over the flown goal");
    }
}
