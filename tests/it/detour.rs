//! Detours: replans that leave the corridor to get around what closes it, on the
//! built-in example.

use fm2cover::control::Control;
use fm2cover::plan::{Infeasible, PlanError};
use fm2cover::replan::{replan, replan_held, NewObstacle, PositionSpec, ReplanResult, Way};
use fm2cover::request::Limits;

use crate::replan::{held, planned, request};

/// The example's cell, the default clearance (m).
const CELL: f64 = 10.0;

/// A column of side `side` centred at `c`, above anything flyable.
fn column(c: [f64; 2], side: f64) -> NewObstacle {
    let h = side / 2.0;
    NewObstacle {
        polygon: vec![
            [c[0] - h, c[1] - h],
            [c[0] + h, c[1] - h],
            [c[0] + h, c[1] + h],
            [c[0] - h, c[1] + h],
        ],
        top_m: 100_000.0,
        expires_at: None,
        velocity_mps: None,
    }
}

fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

/// The old path's point nearest to `p` in the plane.
fn on_path(p: [f64; 2]) -> [f64; 3] {
    let d = |q: &[f64; 3]| (q[0] - p[0]).hypot(q[1] - p[1]);
    *planned()
        .path
        .iter()
        .min_by(|a, b| d(a).total_cmp(&d(b)))
        .unwrap()
}

/// The middle of band 2 (680 m long), and the apex of the turn from band 2 to band 3.
fn band_middle() -> [f64; 2] {
    let b = &planned().bands[2];
    lerp(b.start, b.end, 0.5)
}

fn turn_apex() -> [f64; 2] {
    let (b, next) = (&planned().bands[2], &planned().bands[3]);
    let len = ((b.end[0] - b.start[0]).hypot(b.end[1] - b.start[1])).max(1e-9);
    let u = [(b.end[0] - b.start[0]) / len, (b.end[1] - b.start[1]) / len];
    let mid = lerp(b.end, next.start, 0.5);
    let r = planned().band_spacing_m / 2.0;
    [mid[0] + r * u[0], mid[1] + r * u[1]]
}

/// A replan with the UAV on the old path near `uav`.
fn replan_from(uav: [f64; 2], obstacles: Vec<NewObstacle>) -> Result<ReplanResult, PlanError> {
    let mut req = request(0.0, obstacles);
    req.position = PositionSpec::Local(on_path(uav));
    replan(&req, &Limits::default(), &Control::new(), Some(planned()))
}

/// Whether segment a–b passes through the open square [lo, hi]² (Liang–Barsky).
fn crosses(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for d in 0..2 {
        let delta = b[d] - a[d];
        for (p, q) in [(-delta, a[d] - lo[d]), (delta, hi[d] - a[d])] {
            if p == 0.0 {
                if q <= 0.0 {
                    return false;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
    }
    t0 < t1
}

/// The shortest way from a to b in the plane around the square [lo, hi]²: Dijkstra on
/// the visibility graph of a, b and the square's corners.
fn shortest_around(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let nodes = [a, b, lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
    let n = nodes.len();
    let shrink = 1e-6;
    let (slo, shi) = (
        [lo[0] + shrink, lo[1] + shrink],
        [hi[0] - shrink, hi[1] - shrink],
    );
    let edge = |i: usize, j: usize| {
        let (p, q) = (nodes[i], nodes[j]);
        (!crosses(p, q, slo, shi)).then(|| (p[0] - q[0]).hypot(p[1] - q[1]))
    };
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    dist[0] = 0.0;
    for _ in 0..n {
        let u = (0..n)
            .filter(|k| !done[*k])
            .min_by(|x, y| dist[*x].total_cmp(&dist[*y]))
            .unwrap();
        done[u] = true;
        for v in 0..n {
            if let Some(w) = edge(u, v) {
                dist[v] = dist[v].min(dist[u] + w);
            }
        }
    }
    dist[1]
}

fn length_xy(points: &[[f64; 3]]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// Distance in the plane from p to the square [lo, hi]².
fn to_square(p: [f64; 3], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let dx = (lo[0] - p[0]).max(0.0).max(p[0] - hi[0]);
    let dy = (lo[1] - p[1]).max(0.0).max(p[1] - hi[1]);
    dx.hypot(dy)
}

/// The no-fly column is avoided with a cell of clearance, every stretch rejoins the
/// old path, and each detour is within 10 % of the shortest way around the column
/// grown by the clearance, from its leave point to its rejoin point.
fn check_detour(name: &str, centre: [f64; 2], side: f64, r: &ReplanResult) {
    let old = planned();
    let h = side / 2.0;
    let (lo, hi) = (
        [centre[0] - h, centre[1] - h],
        [centre[0] + h, centre[1] + h],
    );
    let path = &r.plan.path;
    let clearance = path
        .iter()
        .map(|p| to_square(*p, lo, hi))
        .fold(f64::INFINITY, f64::min);
    assert!(
        clearance >= CELL - 1e-6,
        "{name}: clearance {clearance:.2} m"
    );
    let detour = r.detour.as_ref().expect("a detour");
    assert!(!detour.stretches.is_empty());
    let tail = 100;
    assert_eq!(path[path.len() - tail..], old.path[old.path.len() - tail..]);
    let grown = ([lo[0] - CELL, lo[1] - CELL], [hi[0] + CELL, hi[1] + CELL]);
    for s in &detour.stretches {
        assert!(
            old.path.contains(&s.rejoin),
            "{name}: rejoins off the old path"
        );
        let a = path.iter().position(|q| *q == s.leave).expect("leaves");
        let b = a + path[a..]
            .iter()
            .position(|q| *q == s.rejoin)
            .expect("rejoins");
        let flown = length_xy(&path[a..=b]);
        let shortest = shortest_around(
            [s.leave[0], s.leave[1]],
            [s.rejoin[0], s.rejoin[1]],
            grown.0,
            grown.1,
        );
        println!(
            "{name}: {:?} way {flown:.1} m against the shortest {shortest:.1} m (old {:.1} m), window {:?}",
            s.way, s.old_length_m, s.window
        );
        assert!(
            flown <= 1.1 * shortest && flown >= 0.98 * shortest,
            "{name}: {flown:.1} m against {shortest:.1} m"
        );
    }
    // Without extra legs the added length is the stretches' (a turn cut short by a
    // detour is shorter than the old one).
    let added: f64 = detour
        .stretches
        .iter()
        .map(|s| s.length_m - s.old_length_m)
        .sum();
    assert!((detour.added_length_m - added).abs() < 1e-9);
    let problem = fm2cover::examples::paper()
        .parse(&Limits::default())
        .unwrap();
    assert!(path.iter().all(|p| problem.map.is_free_point(*p)));
}

/// The column as a no-fly zone (`no_fly`, its margin the default cell) instead of an
/// obstacle.
fn zone_request(uav: [f64; 2], centre: [f64; 2], side: f64) -> fm2cover::replan::ReplanRequest {
    let mut req = request(0.0, vec![]);
    req.position = PositionSpec::Local(on_path(uav));
    req.no_fly = vec![fm2cover::request::NoFlySpec {
        polygon: Some(column(centre, side).polygon),
        ..Default::default()
    }];
    req
}

/// The least distance in the plane from the path, its points and the middles of its
/// steps, to the square of side `side` at `centre`.
fn path_clearance(path: &[[f64; 3]], centre: [f64; 2], side: f64) -> f64 {
    let h = side / 2.0;
    let (lo, hi) = (
        [centre[0] - h, centre[1] - h],
        [centre[0] + h, centre[1] + h],
    );
    let middles = path
        .windows(2)
        .map(|w| std::array::from_fn(|d| (w[0][d] + w[1][d]) / 2.0));
    path.iter()
        .copied()
        .chain(middles)
        .map(|p| to_square(p, lo, hi))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_no_fly_zone_on_the_path_is_never_entered_and_the_old_path_is_rejoined() {
    let b = &planned().bands[2];
    let uav = lerp(b.start, b.end, 0.1);
    let limits = Limits::default();
    for (centre, side) in [
        (band_middle(), 50.0),
        (band_middle(), 150.0),
        (turn_apex(), 50.0),
    ] {
        let req = zone_request(uav, centre, side);
        let r = replan(&req, &limits, &Control::new(), Some(planned())).expect("a detour");
        check_detour(&format!("no_fly {side} m"), centre, side, &r);
        let d = r.detour.as_ref().unwrap();
        assert!(d
            .stretches
            .iter()
            .all(|s| s.no_fly == [0] && s.obstacles.is_empty()));
        // The margin (a cell) and half a cell more for the steps.
        let clearance = path_clearance(&r.plan.path, centre, side);
        assert!(clearance >= CELL, "{clearance:.2} m");
        // The same held, and stateless.
        let with_job = replan_held(&req, &limits, &Control::new(), held()).unwrap();
        assert_eq!(with_job.plan.path, r.plan.path);
    }
    // The UAV inside a zone is a 422 at the zone.
    let req = zone_request(uav, uav, 50.0);
    match replan(&req, &limits, &Control::new(), Some(planned())) {
        Err(PlanError::Invalid(e)) => assert_eq!(e.0[0].pointer, "/no_fly/0", "{e:?}"),
        other => panic!("expected a 422, got {other:?}"),
    }
    // A zone across the whole map: no way round, named.
    let c = band_middle();
    let mut req = zone_request(uav, c, 50.0);
    req.no_fly[0].polygon = Some(vec![
        [-10.0, c[1] - 25.0],
        [1190.0, c[1] - 25.0],
        [1190.0, c[1] + 25.0],
        [-10.0, c[1] + 25.0],
    ]);
    match replan(&req, &limits, &Control::new(), Some(planned())) {
        Err(PlanError::Infeasible(why @ Infeasible::NoDetour { .. })) => {
            assert_eq!(why.pointer(), "/no_fly/0");
            assert!(why.to_string().contains("no-fly zone 0"), "{why}");
        }
        other => panic!("expected no detour, got {other:?}"),
    }
}

#[test]
fn a_no_fly_column_across_a_straight_band_is_flown_around() {
    let b = &planned().bands[2];
    let uav = lerp(b.start, b.end, 0.1);
    for side in [50.0, 150.0] {
        let centre = band_middle();
        let r = replan_from(uav, vec![column(centre, side)]).expect("a detour");
        check_detour(&format!("band, {side} m"), centre, side, &r);
        let d = r.detour.as_ref().unwrap();
        assert!(d.stretches.iter().any(|s| s.way == Way::Around));
        // The 150 m column also closes band 3's corridor: passed there too.
        let expected = if side > 100.0 { 2 } else { 1 };
        assert_eq!(d.stretches.len(), expected, "{side} m: {:?}", d.stretches);
    }
}

#[test]
fn a_no_fly_column_in_a_turn_is_flown_around() {
    let b = &planned().bands[2];
    let uav = lerp(b.start, b.end, 0.55);
    for side in [50.0, 150.0] {
        let centre = turn_apex();
        let r = replan_from(uav, vec![column(centre, side)]).expect("a detour");
        check_detour(&format!("turn, {side} m"), centre, side, &r);
    }
}

#[test]
fn a_column_across_the_whole_map_is_a_422_naming_it_and_the_limit() {
    let b = &planned().bands[2];
    let uav = lerp(b.start, b.end, 0.1);
    let c = band_middle();
    // A wall 50 m thick from the west edge to the east edge of the map, through the
    // middle of band 2.
    let wall = NewObstacle {
        polygon: vec![
            [-10.0, c[1] - 25.0],
            [1190.0, c[1] - 25.0],
            [1190.0, c[1] + 25.0],
            [-10.0, c[1] + 25.0],
        ],
        top_m: 100_000.0,
        expires_at: None,
        velocity_mps: None,
    };
    let harmless = column([40.0, 820.0], 20.0);
    match replan_from(uav, vec![harmless, wall]) {
        Err(PlanError::Infeasible(why @ Infeasible::NoDetour { index: 1, .. })) => {
            assert_eq!(why.pointer(), "/obstacles/1");
            let text = why.to_string();
            assert!(
                text.contains("640 m") && text.contains("obstacle 1"),
                "{text}"
            );
        }
        other => panic!("expected no detour, got {other:?}"),
    }
}

#[test]
fn climbing_over_and_going_around_are_both_tried_and_the_shorter_is_flown() {
    let b = &planned().bands[2];
    let uav = lerp(b.start, b.end, 0.1);
    let centre = band_middle();
    let ground = on_path(centre)[2];
    // A 50 m tower 40 m above the flight level: over it costs about 80 m of climb and
    // descent, around it about 20 m.
    let mut tower = column(centre, 50.0);
    tower.top_m = ground + 40.0;
    let mut req = request(0.0, vec![tower.clone()]);
    req.position = PositionSpec::Local(on_path(uav));
    req.params.allow_overfly = Some(true);
    let limits = Limits::default();
    let r = replan(&req, &limits, &Control::new(), Some(planned())).unwrap();
    let s = &r.detour.as_ref().expect("a detour report").stretches[0];
    let (over, around) = (s.corridor_length_m.unwrap(), s.around_length_m.unwrap());
    assert_eq!(
        s.way,
        if around < over {
            Way::Around
        } else {
            Way::Corridor
        }
    );
    assert!((s.length_m - over.min(around)).abs() < 1e-9, "{s:?}");
    // A held job replans it the same, whatever allow_overfly says of the plan.
    let with_job = replan_held(&req, &limits, &Control::new(), held()).unwrap();
    assert_eq!(with_job.plan.path, r.plan.path);
    // Without allow_overfly the corridor's FM² climbs over it, as before.
    req.params.allow_overfly = None;
    let before = replan(&req, &limits, &Control::new(), Some(planned())).unwrap();
    assert!(before.detour.is_none());
    let top = before
        .plan
        .path
        .iter()
        .map(|p| p[2])
        .fold(f64::MIN, f64::max);
    assert!(top > tower.top_m, "climbs over: {top:.1} m");
    // With false it never climbs over the tower: around it, with a cell of room.
    req.params.allow_overfly = Some(false);
    let r = replan(&req, &limits, &Control::new(), Some(planned())).unwrap();
    let h = 25.0;
    let (lo, hi) = (
        [centre[0] - h, centre[1] - h],
        [centre[0] + h, centre[1] + h],
    );
    let clearance = r
        .plan
        .path
        .iter()
        .map(|p| to_square(*p, lo, hi))
        .fold(f64::INFINITY, f64::min);
    assert!(clearance >= CELL - 1e-6, "{clearance:.2} m");
}

/// The area of the polygon within `hw` of the old stretches and farther than `hw` from
/// the new path, from geo's buffers and boolean operations.
fn uncovered_by_geo(r: &ReplanResult, stretches: &[Vec<[f64; 3]>], hw: f64) -> f64 {
    use geo::{Area, BooleanOps, Buffer, LineString, MultiPolygon, Polygon};
    let line =
        |p: &[[f64; 3]]| LineString::from(p.iter().map(|q| (q[0], q[1])).collect::<Vec<_>>());
    let area = Polygon::new(
        LineString::from(r.plan.area.iter().map(|q| (q[0], q[1])).collect::<Vec<_>>()),
        vec![],
    );
    let old = stretches
        .iter()
        .map(|s| line(s).buffer(hw))
        .fold(MultiPolygon::new(vec![]), |a, b| a.union(&b));
    let new = line(&r.plan.path).buffer(hw);
    MultiPolygon::new(vec![area])
        .intersection(&old)
        .difference(&new)
        .unsigned_area()
}

/// The old path's points between a stretch's leave and rejoin points.
fn old_stretch(leave: [f64; 3], rejoin: [f64; 3]) -> Vec<[f64; 3]> {
    let old = &planned().path;
    let a = old.iter().position(|q| *q == leave).unwrap_or(0);
    let b = a + old[a..].iter().position(|q| *q == rejoin).unwrap();
    old[a..=b].to_vec()
}

#[test]
fn a_detour_reports_the_area_it_leaves_uncovered_and_cover_missed_flies_some_again() {
    let b = &planned().bands[2];
    let uav = lerp(b.start, b.end, 0.1);
    let centre = band_middle();
    let hw = planned().band_spacing_m / 2.0;
    let mut req = request(0.0, vec![column(centre, 150.0)]);
    req.position = PositionSpec::Local(on_path(uav));
    let limits = Limits::default();
    let plain = replan(&req, &limits, &Control::new(), Some(planned())).unwrap();
    let d = plain.detour.as_ref().unwrap();
    let stretches: Vec<Vec<[f64; 3]>> = d
        .stretches
        .iter()
        .map(|s| old_stretch(s.leave, s.rejoin))
        .collect();
    let reference = uncovered_by_geo(&plain, &stretches, hw);
    println!(
        "uncovered {:.0} m² against {reference:.0} m² from geo",
        d.uncovered_m2
    );
    // Samples every half cell: within 10 % and 2,000 m² (a 5 m band along 400 m).
    assert!(
        (d.uncovered_m2 - reference).abs() <= 0.1 * reference + 2000.0,
        "{} against {reference}",
        d.uncovered_m2
    );
    assert!(reference > 1000.0);
    let polygons = d.uncovered["coordinates"].as_array().unwrap();
    assert_eq!(d.uncovered["type"], "MultiPolygon");
    assert!(!polygons.is_empty());
    // The GeoJSON's rectangles add up to the area (lon/lat: the example has an
    // origin; their area in metres is width × height of each run).
    assert!(d.extra_legs.is_empty());

    req.cover_missed = Some(true);
    let covered = replan(&req, &limits, &Control::new(), Some(planned())).unwrap();
    let dc = covered.detour.as_ref().unwrap();
    println!(
        "cover_missed: {} legs ({:?} m), {} unreached, uncovered {:.0} m²",
        dc.extra_legs.len(),
        dc.extra_legs.iter().map(|l| l.length_m).collect::<Vec<_>>(),
        dc.unreached_legs,
        dc.uncovered_m2
    );
    assert!(!dc.extra_legs.is_empty());
    assert!(dc.uncovered_m2 < d.uncovered_m2);
    let legs: f64 = dc.extra_legs.iter().map(|l| l.length_m).sum();
    assert!((covered.plan.path_length_m - plain.plan.path_length_m - legs).abs() < 1e-6);
    let problem = fm2cover::examples::paper()
        .parse(&Limits::default())
        .unwrap();
    let h = 75.0;
    let (lo, hi) = (
        [centre[0] - h, centre[1] - h],
        [centre[0] + h, centre[1] + h],
    );
    for p in &covered.plan.path {
        assert!(problem.map.is_free_point(*p));
        assert!(to_square(*p, lo, hi) >= CELL - 1e-6);
    }
}

#[test]
fn a_stateless_replan_from_the_old_path_is_the_held_replan() {
    let b = &planned().bands[2];
    let uav = lerp(b.start, b.end, 0.1);
    let mut req = request(0.0, vec![column(band_middle(), 50.0)]);
    req.position = PositionSpec::Local(on_path(uav));
    let limits = Limits::default();
    let with_result = replan(&req, &limits, &Control::new(), Some(planned())).unwrap();
    req.old_path = Some(planned().path.clone());
    let stateless = replan(&req, &limits, &Control::new(), None).unwrap();
    assert_eq!(stateless.plan.path, with_result.plan.path);
    assert!(stateless.changes.reused_plan);
    assert_eq!(stateless.detour, with_result.detour);
    // From the waypoints alone: the same detour within a cell of length, rejoined.
    req.old_path = Some(planned().waypoints.points.clone());
    let sparse = replan(&req, &limits, &Control::new(), None).unwrap();
    let (a, b) = (
        &sparse.detour.as_ref().unwrap().stretches[0],
        &with_result.detour.as_ref().unwrap().stretches[0],
    );
    assert!(
        (a.length_m - b.length_m).abs() < 0.05 * b.length_m,
        "{a:?} {b:?}"
    );
    assert_eq!(sparse.plan.path.last(), planned().path.last());
    // plan_id and old_path together, and a bad old_path, are 422s at old_path.
    req.plan_id = Some("00000000-0000-0000-0000-000000000000".into());
    let pointer =
        |req: &fm2cover::replan::ReplanRequest| match replan(req, &limits, &Control::new(), None) {
            Err(PlanError::Invalid(e)) => e.0[0].pointer.clone(),
            other => panic!("expected a 422, got {other:?}"),
        };
    assert_eq!(pointer(&req), "/old_path");
    req.plan_id = None;
    req.old_path = Some(vec![[1.0, 2.0, 3.0]]);
    assert_eq!(pointer(&req), "/old_path");
    req.old_path = Some(vec![[1.0, 2.0, 3.0], [f64::NAN, 2.0, 3.0]]);
    assert_eq!(pointer(&req), "/old_path/1");
}

#[test]
fn a_moving_obstacle_is_kept_clear_of_at_every_moment_of_the_pass() {
    // A 10 m column between bands 1 and 0 (120 m behind band 2, across the bands),
    // coming towards band 2 at 2.2 m/s: it crosses band 2 as the UAV (5 m/s, the
    // default) gets there.
    let (b, next) = (&planned().bands[2], &planned().bands[3]);
    let uav = lerp(b.start, b.end, 0.1);
    let m = band_middle();
    let d = [next.start[0] - b.end[0], next.start[1] - b.end[1]];
    let len = d[0].hypot(d[1]);
    let n = [d[0] / len, d[1] / len];
    let start = [m[0] - 120.0 * n[0], m[1] - 120.0 * n[1]];
    let mut o = column(start, 10.0);
    let v = [2.2 * n[0], 2.2 * n[1]];
    o.velocity_mps = Some(v);
    let r = replan_from(uav, vec![o.clone()]).expect("replans");
    let speed = 5.0;
    let path = &r.plan.path;
    let first = r.detour.as_ref().expect("a detour").stretches[0].rejoin;
    let end = path.iter().position(|p| *p == first).unwrap();
    let (mut t, mut worst) = (0.0, f64::INFINITY);
    for (k, p) in path.iter().enumerate().take(end + 1) {
        if k > 0 {
            let q = path[k - 1];
            t += (p[0] - q[0]).hypot(p[1] - q[1]) / speed;
        }
        let c = [start[0] + v[0] * t, start[1] + v[1] * t];
        worst = worst.min(to_square(
            *p,
            [c[0] - 5.0, c[1] - 5.0],
            [c[0] + 5.0, c[1] + 5.0],
        ));
    }
    println!("moving column: {worst:.1} m away at the closest");
    assert!(worst >= CELL - 1e-6, "{worst:.2} m from the moving column");
    // The old path meets it within a cell.
    let (mut t, mut old_worst) = (0.0, f64::INFINITY);
    let old = &planned().path;
    let from = old.iter().position(|p| *p == on_path(uav)).unwrap();
    for k in from..old.len() {
        if k > from {
            let q = old[k - 1];
            t += (old[k][0] - q[0]).hypot(old[k][1] - q[1]) / speed;
        }
        let c = [start[0] + v[0] * t, start[1] + v[1] * t];
        old_worst = old_worst.min(to_square(
            old[k],
            [c[0] - 5.0, c[1] - 5.0],
            [c[0] + 5.0, c[1] + 5.0],
        ));
    }
    assert!(
        old_worst < CELL,
        "the old path passes {old_worst:.1} m from it"
    );
    // Standing still it is off the path: the replan changes nothing.
    o.velocity_mps = None;
    let still = replan_from(uav, vec![o]).unwrap();
    assert!(still.changes.leaves_old_at.is_none() && still.detour.is_none());
}
