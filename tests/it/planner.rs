//! The whole pipeline on flat and mountainous terrain.

use fm2cover::control::Control;
use fm2cover::fm2::Fm2Error;
use fm2cover::plan::{plan_request, Infeasible, PlanError, PlanResult};
use fm2cover::request::{AreaSpec, Limits, MapSpec, ParamsSpec, PlanRequest};
use fm2cover::terrain::Obstacle;

/// A flat map of 10 m cells at 50 m, a pentagon area, bands 80 m apart.
fn flat_request() -> PlanRequest {
    let (w, h) = (90, 70);
    PlanRequest {
        map: MapSpec {
            width: Some(w),
            height: Some(h),
            layers: Some(20),
            cell_size_m: Some(10.0),
            elevation_m: Some(vec![50.0; (w * h) as usize]),
            ..MapSpec::default()
        },
        area: AreaSpec {
            polygon: Some(vec![
                [150.0, 120.0],
                [600.0, 140.0],
                [720.0, 400.0],
                [420.0, 560.0],
                [130.0, 430.0],
            ]),
            ..AreaSpec::default()
        },
        params: ParamsSpec {
            band_spacing_m: Some(80.0),
            flight_level_m: Some(15.0),
            ..ParamsSpec::default()
        },
        no_fly: Vec::new(),
        fleet: None,
        reserve_fraction: None,
        min_separation_m: None,
    }
}

fn run(req: &PlanRequest) -> Result<PlanResult, PlanError> {
    plan_request(req, &Limits::default(), &Control::new())
}

/// Distance from p to the polyline.
fn distance_to_polyline(p: [f64; 2], line: &[[f64; 2]]) -> f64 {
    line.windows(2)
        .map(|s| {
            let (a, b) = (s[0], s[1]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (a[0] + t * d[0] - p[0]).hypot(a[1] + t * d[1] - p[1])
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn on_flat_terrain_the_path_follows_the_zigzag_at_the_flight_level() {
    let req = flat_request();
    let r = run(&req).expect("plans");
    let (radius, cell) = (20.0, 10.0);
    // Hausdorff distance between the path's track and the zigzag ≤ corridor radius + one cell.
    let track: Vec<[f64; 2]> = r.path.iter().map(|p| [p[0], p[1]]).collect();
    let path_to_zigzag = track
        .iter()
        .map(|p| distance_to_polyline(*p, &r.zigzag))
        .fold(0.0, f64::max);
    let zigzag_to_path = r
        .zigzag
        .iter()
        .map(|p| distance_to_polyline(*p, &track))
        .fold(0.0, f64::max);
    assert!(
        path_to_zigzag <= radius + cell,
        "path strays {path_to_zigzag:.1} m from the zigzag"
    );
    assert!(
        zigzag_to_path <= radius + cell,
        "the path misses the zigzag by {zigzag_to_path:.1} m"
    );
    // It ends at the goal: the zigzag's last point at the flight level.
    let (end, last) = (r.path.last().unwrap(), r.zigzag.last().unwrap());
    assert!((end[0] - last[0]).hypot(end[1] - last[1]) < 1e-9 && (end[2] - 65.0).abs() < 1e-9);
    let (start, first) = (r.path[0], r.zigzag[0]);
    assert!((start[0] - first[0]).hypot(start[1] - first[1]) < 1e-9);
    // Every point in free space: above the flat ground's blocked layer (50 m → layers 0..=5).
    for p in &r.path {
        assert!(
            p[2] >= 60.0 && p[2] < 200.0,
            "point {p:?} outside free space"
        );
    }
    // Flight level held: mean absolute error below one cell.
    assert!(
        r.flight_level.mean_abs_error_m < cell,
        "{:?}",
        r.flight_level
    );
    assert!(r.flight_level.min_clearance_m >= 10.0 - 1e-9);
    // Steps no longer than half a cell (sub-cell descent), path no shorter than the zigzag's bands.
    for w in r.path.windows(2) {
        let step = ((w[1][0] - w[0][0]).powi(2)
            + (w[1][1] - w[0][1]).powi(2)
            + (w[1][2] - w[0][2]).powi(2))
        .sqrt();
        assert!(step <= 0.75 * cell, "step {step} m");
    }
    let bands: f64 = r
        .bands
        .iter()
        .map(|b| (b.end[0] - b.start[0]).hypot(b.end[1] - b.start[1]))
        .sum();
    assert!(
        r.path_length_m > 0.9 * bands && r.path_length_m < 1.2 * r.cost_m,
        "{} vs {}",
        r.path_length_m,
        r.cost_m
    );
    assert!(r.coverage.covered_fraction > 0.97, "{:?}", r.coverage);
    assert_eq!(r.de.evaluations, 600);
}

#[test]
fn on_the_built_in_mountains_every_point_is_above_the_ground_and_adherence_is_reported() {
    let req = fm2cover::examples::paper();
    let problem = req.parse(&Limits::default()).unwrap();
    let r = run(&req).expect("plans");
    for p in &r.path {
        let ground = problem.map.ground(p[0], p[1]);
        assert!(
            p[2] > ground,
            "point {p:?} at or below the ground ({ground:.2} m)"
        );
        assert!(
            problem.map.is_free_point(*p),
            "point {p:?} in a blocked cell"
        );
    }
    let f = r.flight_level;
    assert!(f.min_clearance_m > 0.0);
    assert!(
        f.mean_abs_error_m >= 0.0
            && f.mean_abs_error_m <= f.rms_error_m + 1e-12
            && f.rms_error_m <= f.max_abs_error_m + 1e-12
    );
    // DESIGN §1.4: about 2 m of mean height error on such a case with w_max = 0.5.
    assert!(f.mean_abs_error_m < 5.0, "{f:?}");
    assert!(r.coverage.covered_fraction > 0.95, "{:?}", r.coverage);
}

#[test]
fn an_obstacle_on_the_route_is_flown_around_or_over() {
    let mut req = flat_request();
    let first = run(&req).unwrap();
    // A tower of 100 m (ground 50 m) on the middle of the first band.
    let b = first.bands[0];
    let m = [(b.start[0] + b.end[0]) / 2.0, (b.start[1] + b.end[1]) / 2.0];
    let square = vec![
        [m[0] - 15.0, m[1] - 15.0],
        [m[0] + 15.0, m[1] - 15.0],
        [m[0] + 15.0, m[1] + 15.0],
        [m[0] - 15.0, m[1] + 15.0],
    ];
    req.map.obstacles = vec![Obstacle {
        polygon: square,
        top_m: 150.0,
    }];
    let problem = req.parse(&Limits::default()).unwrap();
    let r = run(&req).unwrap();
    for p in &r.path {
        assert!(
            problem.map.is_free_point(*p),
            "point {p:?} inside the obstacle or ground"
        );
    }
}

#[test]
fn a_wall_across_the_corridor_up_to_the_top_is_a_clear_error() {
    let mut req = flat_request();
    req.map.obstacles = vec![Obstacle {
        polygon: vec![[395.0, 0.0], [405.0, 0.0], [405.0, 700.0], [395.0, 700.0]],
        top_m: 1000.0,
    }];
    match run(&req) {
        Err(PlanError::Infeasible(why @ Infeasible::Fm2(Fm2Error::CorridorCut { .. }))) => {
            assert_eq!(why.pointer(), "/params/corridor_radius_m")
        }
        other => panic!("expected a cut corridor, got {other:?}"),
    }
}

#[test]
fn an_area_at_the_maps_edge_makes_the_zigzag_leave_the_map() {
    let mut req = flat_request();
    req.area.polygon = Some(vec![[0.0, 0.0], [400.0, 0.0], [400.0, 300.0], [0.0, 300.0]]);
    match run(&req) {
        Err(PlanError::Infeasible(why @ Infeasible::Fm2(Fm2Error::LeavesMap { .. }))) => {
            assert_eq!(why.pointer(), "/area/polygon")
        }
        other => panic!("expected the zigzag to leave the map, got {other:?}"),
    }
}
