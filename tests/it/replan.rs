//! Replanning in flight, on the built-in example.

use std::sync::OnceLock;

use fm2cover::control::Control;
use fm2cover::export::waypoints::{first_blocked, simplify_path};
use fm2cover::geometry::{dist3, distance_to_segment};
use fm2cover::plan::{plan_request, PlanError, PlanResult};
use fm2cover::replan::{replan, replan_held, HeldPlan, NewObstacle, PositionSpec, ReplanRequest};
use fm2cover::request::Limits;

pub(crate) fn planned() -> &'static PlanResult {
    static PLAN: OnceLock<PlanResult> = OnceLock::new();
    PLAN.get_or_init(|| {
        plan_request(
            &fm2cover::examples::paper(),
            &Limits::default(),
            &Control::new(),
        )
        .unwrap()
    })
}

/// A replan of the example from the old path's point at `at` (a fraction of it).
pub(crate) fn request(at: f64, obstacles: Vec<NewObstacle>) -> ReplanRequest {
    let r = planned();
    let ex = fm2cover::examples::paper();
    let p = r.path[(at * r.path.len() as f64) as usize];
    ReplanRequest {
        map: ex.map,
        area: ex.area,
        params: ex.params,
        alpha_deg: r.alpha_deg,
        position: PositionSpec::Local(p),
        progress_m: None,
        obstacles,
        plan_id: None,
        clearance_m: None,
        max_offset_m: None,
        old_path: None,
        cover_missed: None,
        no_fly: Vec::new(),
    }
}

/// A square tower of half-width `half` centred on the old path's point at `at`,
/// `height` metres above the ground there.
fn tower(at: f64, half: f64, height: f64) -> NewObstacle {
    let r = planned();
    let p = r.path[(at * r.path.len() as f64) as usize];
    NewObstacle {
        polygon: vec![
            [p[0] - half, p[1] - half],
            [p[0] + half, p[1] - half],
            [p[0] + half, p[1] + half],
            [p[0] - half, p[1] + half],
        ],
        top_m: p[2] + height,
        expires_at: None,
        velocity_mps: None,
    }
}

/// Distance from a point to an axis-aligned box [lo, hi].
fn to_box(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> f64 {
    (0..3)
        .map(|d| (lo[d] - p[d]).max(0.0).max(p[d] - hi[d]).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn an_obstacle_on_the_path_is_avoided_with_a_cell_of_clearance_and_the_old_path_rejoined() {
    let old = planned();
    let o = tower(0.5, 15.0, 60.0);
    let req = request(0.4, vec![o.clone()]);
    let r = replan(&req, &Limits::default(), &Control::new(), Some(old)).expect("replans");
    let start = match req.position {
        PositionSpec::Local(p) => p,
        _ => unreachable!(),
    };
    assert_eq!(r.plan.path[0], start, "starts at the UAV");
    assert_eq!(r.plan.path.last(), old.path.last(), "ends at the goal");
    // Clearance ≥ one cell (10 m) from the tower, whose base is the ground.
    let (lo, hi) = (o.polygon[0], o.polygon[2]);
    let lo3 = [lo[0], lo[1], -1e9];
    let hi3 = [hi[0], hi[1], o.top_m];
    let clearance = r
        .plan
        .path
        .iter()
        .map(|p| to_box(*p, lo3, hi3))
        .fold(f64::INFINITY, f64::min);
    assert!(clearance >= 10.0 - 1e-6, "clearance {clearance:.2} m");
    // The old path went through it.
    let old_clearance = old
        .path
        .iter()
        .map(|p| to_box(*p, lo3, hi3))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(old_clearance, 0.0);
    // The new path leaves the old one before the tower and rejoins it after: its tail is the old tail.
    let c = &r.changes;
    let (leave, rejoin) = (
        c.leaves_old_at.expect("leaves"),
        c.rejoins_old_at.expect("rejoins"),
    );
    assert!(c.rejoin_progress_m > c.progress_m);
    let tail = 200;
    assert_eq!(
        r.plan.path[r.plan.path.len() - tail..],
        old.path[old.path.len() - tail..]
    );
    let index_of = |q: [f64; 3]| {
        old.path
            .iter()
            .map(|p| dist3(*p, q))
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap()
            .0
    };
    let centre = (0.5 * old.path.len() as f64) as usize;
    assert!(
        index_of(leave) < centre && index_of(rejoin) > centre,
        "leaves {leave:?}, rejoins {rejoin:?}"
    );
    assert!(c.added_length_m > 0.0, "{c:?}");
    assert!(c.reused_plan && c.local_fm2_cells > 0);
    // From the UAV the old path is kept up to a margin before the tower (a corridor
    // radius plus a band spacing along the zigzag, 100 m): FM² starts there.
    let kept = r.plan.path[1..]
        .iter()
        .take_while(|q| old.path.contains(q))
        .count();
    let last_kept = r.plan.path[kept];
    let ground_distance =
        |q: [f64; 3]| to_box([q[0], q[1], 0.0], [lo[0], lo[1], -1.0], [hi[0], hi[1], 1.0]);
    let gap = ground_distance(last_kept);
    assert!(
        kept > 20 && (60.0..=160.0).contains(&gap),
        "kept {kept} points, {gap:.1} m from the tower"
    );
    let problem = fm2cover::examples::paper()
        .parse(&Limits::default())
        .unwrap();
    assert!(r.plan.path.iter().all(|p| problem.map.is_free_point(*p)));
}

#[test]
fn without_the_held_plan_the_old_path_is_recomputed_with_the_same_outcome() {
    let old = planned();
    let req = request(0.4, vec![tower(0.5, 15.0, 60.0)]);
    let held = replan(&req, &Limits::default(), &Control::new(), Some(old)).unwrap();
    let fresh = replan(&req, &Limits::default(), &Control::new(), None).unwrap();
    assert!(!fresh.changes.reused_plan);
    let end = |r: &fm2cover::replan::ReplanResult| *r.plan.path.last().unwrap();
    assert!(dist3(end(&held), end(&fresh)) < 1e-9);
    assert!(
        (held.plan.path_length_m - fresh.plan.path_length_m).abs() < 0.05 * held.plan.path_length_m
    );
}

#[test]
fn an_obstacle_off_the_path_leaves_the_path_unchanged_within_a_cell() {
    let old = planned();
    // Far from every band: the map's north-west corner.
    let o = NewObstacle {
        polygon: vec![[20.0, 800.0], [60.0, 800.0], [60.0, 840.0], [20.0, 840.0]],
        top_m: 500.0,
        expires_at: None,
        velocity_mps: None,
    };
    let req = request(0.3, vec![o]);
    let r = replan(&req, &Limits::default(), &Control::new(), Some(old)).unwrap();
    assert_eq!(r.changes.rejoin_progress_m, r.changes.progress_m);
    assert!(r.changes.leaves_old_at.is_none(), "{:?}", r.changes);
    for p in &r.plan.path {
        let d = old
            .path
            .iter()
            .map(|q| dist3(*p, *q))
            .fold(f64::INFINITY, f64::min);
        assert!(d <= 10.0, "{p:?} is {d:.2} m from the old path");
    }
    assert_eq!(r.plan.path.last(), old.path.last());
}

#[test]
fn a_wall_across_the_corridor_is_flown_around_outside_it() {
    let old = planned();
    let r = old;
    let p = r.path[(0.6 * r.path.len() as f64) as usize];
    let wall = NewObstacle {
        polygon: vec![
            [p[0] - 5.0, p[1] - 60.0],
            [p[0] + 5.0, p[1] - 60.0],
            [p[0] + 5.0, p[1] + 60.0],
            [p[0] - 5.0, p[1] + 60.0],
        ],
        top_m: 10_000.0,
        expires_at: None,
        velocity_mps: None,
    };
    let harmless = NewObstacle {
        polygon: vec![[20.0, 800.0], [60.0, 800.0], [60.0, 840.0]],
        top_m: 500.0,
        expires_at: None,
        velocity_mps: None,
    };
    let req = request(0.4, vec![harmless, wall.clone()]);
    // The corridor's FM² finds no way (it used to be a 422 naming the wall); the
    // detour goes round its end, a cell clear of it.
    let r = replan(&req, &Limits::default(), &Control::new(), Some(old)).expect("a detour");
    let d = r.detour.expect("a detour report");
    // It also reaches the corridors of the bands beside: each band passes it.
    assert!(
        d.stretches.iter().all(|s| s.obstacles == [1]),
        "{:?}",
        d.stretches
    );
    let (lo, hi) = (wall.polygon[0], wall.polygon[2]);
    let clearance = r
        .plan
        .path
        .iter()
        .map(|q| to_box(*q, [lo[0], lo[1], -1e9], [hi[0], hi[1], 1e9]))
        .fold(f64::INFINITY, f64::min);
    assert!(clearance >= 10.0 - 1e-6, "{clearance:.2} m");
    assert_eq!(r.plan.path.last(), old.path.last());
}

#[test]
fn bad_positions_and_expired_obstacles() {
    let old = planned();
    // Inside the ground.
    let mut req = request(0.4, vec![]);
    if let PositionSpec::Local(ref mut p) = req.position {
        p[2] -= 30.0;
    }
    match replan(&req, &Limits::default(), &Control::new(), Some(old)) {
        Err(PlanError::Invalid(e)) => assert_eq!(e.0[0].pointer, "/position"),
        other => panic!("{other:?}"),
    }
    // Off the corridor: 60 m sideways.
    let mut req = request(0.4, vec![]);
    req.max_offset_m = Some(5.0);
    req.progress_m = Some(100.0);
    match replan(&req, &Limits::default(), &Control::new(), Some(old)) {
        Err(PlanError::Invalid(e)) => assert_eq!(e.0[0].pointer, "/position"),
        other => panic!("{other:?}"),
    }
    // An expired tower changes nothing.
    let mut o = tower(0.5, 15.0, 60.0);
    o.expires_at = Some("2001-01-01T00:00:00Z".into());
    let r = replan(
        &request(0.4, vec![o]),
        &Limits::default(),
        &Control::new(),
        Some(old),
    )
    .unwrap();
    assert_eq!(r.changes.obstacles_used, 0);
    assert!(r.changes.leaves_old_at.is_none());
}

/// The example held as a job holds it: parsed map, zigzag, arc lengths, footprints.
pub(crate) fn held() -> &'static HeldPlan {
    static HELD: OnceLock<HeldPlan> = OnceLock::new();
    HELD.get_or_init(|| {
        let ex = fm2cover::examples::paper();
        let problem = ex.parse(&Limits::default()).unwrap();
        let control = fm2cover::control::Control::new();
        HeldPlan::new(
            ex,
            problem,
            std::sync::Arc::new(planned().clone()),
            &control,
        )
        .unwrap()
    })
}

#[test]
fn a_held_job_replans_to_the_same_path_without_parsing_the_map_again() {
    let limits = Limits::default();
    for (at, obstacles) in [
        (0.4, vec![tower(0.5, 15.0, 60.0)]),
        (0.2, vec![tower(0.3, 10.0, 40.0), tower(0.7, 15.0, 60.0)]),
        (0.6, vec![]),
    ] {
        let req = request(at, obstacles.clone());
        let with_result = replan(&req, &limits, &Control::new(), Some(planned())).unwrap();
        let with_job = replan_held(&req, &limits, &Control::new(), held()).unwrap();
        assert!(with_job.changes.reused_map && !with_result.changes.reused_map);
        assert_eq!(with_job.plan.path, with_result.plan.path, "at {at}");
        let mut expected = with_result.changes;
        expected.reused_map = true;
        expected.old_path_ms = with_job.changes.old_path_ms;
        assert_eq!(with_job.changes, expected, "at {at}");

        // Coverage from the held suffix footprints against the whole footprint of the
        // new path: the two differ only by where each simplifies (0.2 % of D/2).
        let (cj, cr) = (
            with_job.plan.coverage.covered_fraction,
            with_result.plan.coverage.covered_fraction,
        );
        assert!((cj - cr).abs() < 1e-3, "at {at}: {cj} against {cr}");

        // The spliced waypoints keep simplify_path's guarantees on the new map.
        let base = fm2cover::request::PlanRequest {
            map: req.map.clone(),
            area: req.area.clone(),
            params: req.params.clone(),
            no_fly: Vec::new(),
            fleet: None,
            reserve_fraction: None,
            min_separation_m: None,
        };
        let mut map = base.parse(&limits).unwrap().map;
        for o in &obstacles {
            map.add_obstacle(fm2cover::terrain::Obstacle {
                polygon: o.polygon.clone(),
                top_m: o.top_m,
            });
        }
        let (path, w) = (&with_job.plan.path, &with_job.plan.waypoints);
        assert_eq!(w.dense_points, path.len());
        assert_eq!(w.path_indices.first(), Some(&0));
        assert_eq!(w.path_indices.last(), Some(&(path.len() - 1)));
        let tolerance = w.tolerance_m;
        let mut worst = 0.0f64;
        for (pair, seg) in w.path_indices.windows(2).zip(w.points.windows(2)) {
            let (i, j) = (pair[0], pair[1]);
            assert!(i < j);
            assert_eq!((seg[0], seg[1]), (path[i], path[j]));
            if j > i + 1 {
                assert!(
                    first_blocked(&map, seg[0], seg[1]).is_none(),
                    "at {at}: {i}–{j}"
                );
            }
            for q in &path[i + 1..j] {
                worst = worst.max(distance_to_segment(*q, seg[0], seg[1]));
            }
        }
        assert!(worst <= tolerance + 1e-9, "at {at}: {worst}");
        assert!((worst - w.max_deviation_m).abs() < 1e-9, "at {at}");
        // As many waypoints as simplifying the whole new path, within a few.
        let full = simplify_path(&map, path, 10.0, tolerance);
        let (a, b) = (w.points.len() as f64, full.points.len() as f64);
        assert!((a - b).abs() <= 0.05 * b + 3.0, "at {at}: {a} against {b}");
    }
}

#[test]
fn a_held_job_refuses_a_request_for_another_map_area_parameters_or_angle() {
    let limits = Limits::default();
    let base = request(0.4, vec![tower(0.5, 15.0, 60.0)]);
    let pointer = |req: &ReplanRequest| match replan_held(req, &limits, &Control::new(), held()) {
        Err(PlanError::Invalid(e)) => e.0[0].pointer.clone(),
        other => panic!("expected a 422, got {other:?}"),
    };
    let mut r = base.clone();
    r.alpha_deg += 1.0;
    assert_eq!(pointer(&r), "/alpha_deg");
    let mut r = base.clone();
    r.map.synthetic.as_mut().unwrap().seed += 1;
    assert_eq!(pointer(&r), "/map");
    let mut r = base.clone();
    r.area.polygon.as_mut().unwrap()[0][0] += 1.0;
    assert_eq!(pointer(&r), "/area");
    let mut r = base.clone();
    r.params.band_spacing_m = Some(70.0);
    assert_eq!(pointer(&r), "/params");
    // The same request is fine.
    assert!(replan_held(&base, &limits, &Control::new(), held()).is_ok());
}

#[test]
fn every_invalid_field_of_a_replan_is_reported_at_once() {
    let mut req = request(0.4, vec![tower(0.5, 15.0, 60.0)]);
    req.alpha_deg = f64::NAN;
    req.params.w_max = Some(-0.5);
    req.position = PositionSpec::Local([f64::NAN, 100.0, 100.0]);
    req.progress_m = Some(-1.0);
    let mut late = tower(0.6, 10.0, 40.0);
    late.top_m = f64::INFINITY;
    late.expires_at = Some("soon".into());
    let mut flat = tower(0.7, 10.0, 40.0);
    flat.polygon.truncate(2);
    req.obstacles.extend([late, flat]);
    req.clearance_m = Some(-1.0);
    req.max_offset_m = Some(f64::INFINITY);
    // A held result without a path, which a replan cannot splice onto.
    let mut pathless = planned().clone();
    pathless.path.clear();
    let errors = match replan(&req, &Limits::default(), &Control::new(), Some(&pathless)) {
        Err(PlanError::Invalid(e)) => e.0,
        other => panic!("expected a 422, got {other:?}"),
    };
    let pointers: Vec<&str> = errors.iter().map(|e| e.pointer.as_str()).collect();
    assert_eq!(
        pointers,
        [
            "/alpha_deg",
            "/plan_id",
            "/params/w_max",
            "/position",
            "/progress_m",
            "/obstacles/1/expires_at",
            "/obstacles/1/top_m",
            "/obstacles/2/polygon",
            "/clearance_m",
            "/max_offset_m",
        ],
        "{errors:?}"
    );

    // Once the fields are each valid, the checks that combine them run: a position
    // inside the new tower and a progress past the zigzag's end, both reported.
    let mut req = request(0.4, vec![tower(0.5, 15.0, 60.0)]);
    let inside = tower(0.5, 15.0, 60.0).top_m - 30.0;
    let centre = planned().path[(0.5 * planned().path.len() as f64) as usize];
    req.position = PositionSpec::Local([centre[0], centre[1], inside]);
    req.progress_m = Some(1e6);
    match replan(&req, &Limits::default(), &Control::new(), Some(planned())) {
        Err(PlanError::Invalid(e)) => {
            let pointers: Vec<&str> = e.0.iter().map(|e| e.pointer.as_str()).collect();
            assert_eq!(pointers, ["/position", "/progress_m"], "{e:?}");
        }
        other => panic!("expected a 422, got {other:?}"),
    }
}

#[tokio::test]
async fn over_http_a_plan_id_that_is_no_job_id_is_reported_with_every_other_invalid_field() {
    use serde_json::json;
    let app = crate::api::spawn_app().await;
    let mut body = crate::api::example();
    body["alpha_deg"] = json!(planned().alpha_deg);
    body["position"] = json!(planned().path[100]);
    body["plan_id"] = json!("not-a-job");
    body["progress_m"] = json!(-1.0);
    body["clearance_m"] = json!(-1.0);
    let p = crate::api::problem(
        app.post_json("/v1/replan", &body).await,
        422,
        "invalid-request",
    )
    .await;
    let pointers: Vec<&str> = p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["pointer"].as_str().unwrap())
        .collect();
    assert_eq!(pointers, ["/progress_m", "/clearance_m", "/plan_id"], "{p}");
    app.stop().await.unwrap();
}

#[test]
fn a_replan_reports_the_flown_plans_de_and_says_so_when_no_de_ran() {
    let req = request(0.4, vec![tower(0.5, 15.0, 60.0)]);
    let limits = Limits::default();
    let with_job = replan_held(&req, &limits, &Control::new(), held()).unwrap();
    let with_result = replan(&req, &limits, &Control::new(), Some(planned())).unwrap();
    assert_eq!(with_job.plan.de, planned().de);
    assert_eq!(with_result.plan.de, planned().de);
    for r in [&with_job, &with_result] {
        // The zigzag is the plan's, so is the length of it outside the area.
        assert_eq!(
            r.plan.coverage.zigzag_outside_m,
            planned().coverage.zigzag_outside_m
        );
        assert!(r.plan.corridor_columns > 0 && r.plan.fm2_cells > 0);
        assert_eq!(r.plan.timings_ms.de, 0.0);
    }
    // Without the plan: no DE report to give, and none made up.
    let fresh = replan(&req, &limits, &Control::new(), None).unwrap();
    let de = &fresh.plan.de;
    assert_eq!((de.evaluations, de.population, de.generations), (0, 0, 0));
    for row in [de.best, de.worst, de.median, de.mean] {
        assert_eq!(row.alpha_deg, req.alpha_deg);
        assert_eq!(row.cost_m, fresh.plan.cost_m);
    }
    assert_eq!(
        fresh.plan.coverage.zigzag_outside_m,
        planned().coverage.zigzag_outside_m
    );
}

#[test]
fn a_held_plans_estimate_bounds_what_it_holds_before_it_is_built() {
    let ex = fm2cover::examples::paper();
    let problem = ex.parse(&Limits::default()).unwrap();
    let result = std::sync::Arc::new(planned().clone());
    let estimate = HeldPlan::prepare(ex, problem, result).estimate();
    let bytes = held().bytes();
    println!("held plan: {bytes} bytes, estimated {estimate} before building");
    // Never below what is built, and within 3 times of it (the footprints' bound
    // per path point is loose on purpose).
    assert!(
        estimate >= bytes && estimate <= 3 * bytes,
        "{estimate} for {bytes}"
    );
}
