//! Band spacings the DEM's cells cannot hold (FM² on a finer planning grid) and
//! terrain following: adherence, clearance and the climb bound (issue 15, items 2, 4).

use fm2cover::control::Control;
use fm2cover::geometry::distance_to_polyline;
use fm2cover::plan::{plan_request, PlanResult};
use fm2cover::request::{Limits, PlanRequest};
use fm2cover::terrain::{Map, SyntheticTerrain};

fn run(req: &PlanRequest) -> PlanResult {
    plan_request(req, &Limits::default(), &Control::new()).expect("plans")
}

/// The built-in example on another terrain seed, cell size and area, with `d` m bands.
fn area(seed: u64, cell_m: f64, layers: usize, polygon: &[[f64; 2]], d: f64) -> PlanRequest {
    let mut req = fm2cover::examples::paper();
    let extent = [1180.0, 870.0];
    req.map.synthetic = Some(SyntheticTerrain {
        seed,
        width: (extent[0] / cell_m) as usize,
        height: (extent[1] / cell_m) as usize,
        layers,
        cell_size_m: cell_m,
    });
    req.area.polygon = Some(polygon.to_vec());
    req.params.band_spacing_m = Some(d);
    req
}

/// The example's own area; and two areas of the same size on other terrain.
const EXAMPLE: &[[f64; 2]] = &[
    [250.0, 180.0],
    [610.0, 140.0],
    [880.0, 250.0],
    [930.0, 520.0],
    [800.0, 700.0],
    [520.0, 730.0],
    [380.0, 520.0],
    [220.0, 420.0],
];
const PENTAGON: &[[f64; 2]] = &[
    [200.0, 150.0],
    [700.0, 120.0],
    [950.0, 400.0],
    [850.0, 700.0],
    [300.0, 650.0],
];
const QUAD: &[[f64; 2]] = &[
    [300.0, 200.0],
    [800.0, 220.0],
    [760.0, 650.0],
    [350.0, 600.0],
];

fn map_of(req: &PlanRequest) -> Map {
    req.parse(&Limits::default()).unwrap().map
}

/// A valid plan at spacing `d`: in the corridor (within its radius of the zigzag,
/// give or take a planning cell's half diagonal, the corridor's rasterisation), at
/// least L_w/2 above the ground (measured here on the DEM), and covering the area.
fn assert_valid(req: &PlanRequest, r: &PlanResult, radius: f64) {
    let map = map_of(req);
    let level = r.flight_level.target_m;
    let cell = r.grid.planning_cell_size_m;
    let slack = cell * std::f64::consts::FRAC_1_SQRT_2 + 1e-9;
    let zigzag: Vec<[f64; 3]> = r.zigzag.iter().map(|q| [q[0], q[1], 0.0]).collect();
    let (mut worst_off, mut lowest) = (0.0f64, f64::INFINITY);
    for p in &r.path {
        worst_off = worst_off.max(distance_to_polyline([p[0], p[1], 0.0], &zigzag));
        lowest = lowest.min(p[2] - map.ground(p[0], p[1]));
    }
    assert!(worst_off <= radius + slack, "{worst_off} m off the zigzag");
    assert!(lowest >= level / 2.0, "{lowest} m above the ground");
    assert!((lowest - r.flight_level.min_clearance_m).abs() < 1e-9);
    assert!(r.coverage.covered_fraction > 0.97, "{:?}", r.coverage);
}

/// D = 40 m on the example's 10 m cells, refused before ("must exceed 4 cells"):
/// FM² plans on 10/3 m cells over the corridor's box only.
#[test]
fn a_40_m_spacing_on_10_m_cells_plans_on_finer_cells_over_the_corridor() {
    let req = area(7, 10.0, 40, EXAMPLE, 40.0);
    let r = run(&req);
    assert!(
        (r.grid.planning_cell_size_m - 10.0 / 3.0).abs() < 1e-12,
        "{:?}",
        r.grid
    );
    assert_eq!(r.grid.cell_size_m, 10.0);
    assert_valid(&req, &r, 10.0);
    // The window is the corridor's box (at most the map's extent) times the layers
    // the path uses: far below a refined copy of the whole map.
    let whole = (118 * 3) * (87 * 3) * (40 * 3);
    assert!(r.fm2_cells < whole / 4, "{} cells", r.fm2_cells);
    eprintln!(
        "D = 40 m on 10 m cells: {} cells, {:?}",
        r.fm2_cells, r.timings_ms
    );
}

/// D = 30 m on a 30 m DEM (SRTM, GLO-30): 9 planning cells per DEM cell.
#[test]
fn a_30_m_spacing_on_a_30_m_dem_plans() {
    let req = area(5, 30.0, 14, EXAMPLE, 30.0);
    let r = run(&req);
    assert!(
        (r.grid.planning_cell_size_m - 30.0 / 9.0).abs() < 1e-12,
        "{:?}",
        r.grid
    );
    assert_valid(&req, &r, 7.5);
    eprintln!(
        "D = 30 m on a 30 m DEM: {} cells, {:?}",
        r.fm2_cells, r.timings_ms
    );
    // 60 m on the same DEM: 5 planning cells per DEM cell (30/5 = 6 m ≤ 60/8).
    let req = area(5, 30.0, 14, EXAMPLE, 60.0);
    let r = run(&req);
    assert!(
        (r.grid.planning_cell_size_m - 6.0).abs() < 1e-12,
        "{:?}",
        r.grid
    );
    assert_valid(&req, &r, 15.0);
}

/// Item 4 on the example and two other areas, on 10 m cells: mean |z − (ground +
/// L_w)| at most 1 m, no point below ground + L_w/2, and the steepest step reported
/// as measured here.
#[test]
fn terrain_following_keeps_within_a_metre_of_the_flight_level_on_three_areas() {
    for (seed, polygon) in [(7, EXAMPLE), (3, PENTAGON), (11, QUAD)] {
        let req = area(seed, 10.0, 40, polygon, 80.0);
        let r = run(&req);
        let map = map_of(&req);
        let level = r.flight_level.target_m;
        let n = r.path.len() as f64;
        let mean = r
            .path
            .iter()
            .map(|p| (p[2] - map.ground(p[0], p[1]) - level).abs())
            .sum::<f64>()
            / n;
        let f = r.flight_level;
        assert!((mean - f.mean_abs_error_m).abs() < 1e-9, "{mean} vs {f:?}");
        assert!(mean <= 1.0, "seed {seed}: mean error {mean} m");
        assert!(f.min_clearance_m >= level / 2.0, "seed {seed}: {f:?}");
        let steepest = r
            .path
            .windows(2)
            .map(|w| {
                let run = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                (w[1][2] - w[0][2]).abs().atan2(run).to_degrees()
            })
            .fold(0.0, f64::max);
        assert!(
            (steepest - f.max_climb_deg).abs() < 1e-9,
            "{steepest} vs {f:?}"
        );
        eprintln!("seed {seed}: {f:?}");
    }
}

/// `params.max_climb_deg` bounds every step of the path; the path is only raised to
/// meet it, so the clearance holds and the adherence pays for it.
#[test]
fn a_climb_bound_holds_on_every_step_and_only_raises_the_path() {
    let free = run(&area(11, 10.0, 40, QUAD, 80.0));
    let mut req = area(11, 10.0, 40, QUAD, 80.0);
    req.params.max_climb_deg = Some(12.0);
    let r = run(&req);
    assert!(
        free.flight_level.max_climb_deg > 12.0,
        "{:?}",
        free.flight_level
    );
    assert!(
        r.flight_level.max_climb_deg <= 12.0 + 1e-9,
        "{:?}",
        r.flight_level
    );
    for w in r.path.windows(2) {
        let run = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        assert!((w[1][2] - w[0][2]).abs() <= run * 12f64.to_radians().tan() + 1e-9);
    }
    assert!(r.flight_level.min_clearance_m >= r.flight_level.target_m - 1e-9);
    assert!(r.flight_level.mean_abs_error_m >= free.flight_level.mean_abs_error_m);
    // The same horizontal track: the bound changes heights only.
    assert_eq!(r.path.len(), free.path.len());
    for (a, b) in r.path.iter().zip(&free.path) {
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        assert!(a[2] >= b[2] - 1e-9);
    }
}

/// A plan made on a planning grid replans on one too: around a new tower on its
/// path, back onto the old path, at least L_w/2 above the ground.
#[test]
fn a_plan_on_a_planning_grid_replans_around_a_new_tower() {
    use fm2cover::replan::{replan, NewObstacle, PositionSpec, ReplanRequest};
    let ex = area(7, 10.0, 40, EXAMPLE, 40.0);
    let old = run(&ex);
    let at = |f: f64| old.path[(f * old.path.len() as f64) as usize];
    let (uav, centre) = (at(0.4), at(0.5));
    let half = 6.0;
    let tower = NewObstacle {
        polygon: vec![
            [centre[0] - half, centre[1] - half],
            [centre[0] + half, centre[1] - half],
            [centre[0] + half, centre[1] + half],
            [centre[0] - half, centre[1] + half],
        ],
        top_m: centre[2] + 60.0,
        expires_at: None,
        velocity_mps: None,
    };
    let req = ReplanRequest {
        map: ex.map.clone(),
        area: ex.area.clone(),
        params: ex.params.clone(),
        alpha_deg: old.alpha_deg,
        position: PositionSpec::Local(uav),
        progress_m: None,
        obstacles: vec![tower],
        plan_id: None,
        clearance_m: None,
        max_offset_m: None,
        old_path: None,
        cover_missed: None,
        no_fly: Vec::new(),
    };
    let r = replan(&req, &Limits::default(), &Control::new(), Some(&old)).expect("replans");
    let path = &r.plan.path;
    assert_eq!(path[0], uav, "starts at the UAV");
    assert_eq!(path.last(), old.path.last(), "ends at the goal");
    assert_eq!(
        r.plan.grid.planning_cell_size_m,
        old.grid.planning_cell_size_m
    );
    let c = &r.changes;
    assert!(c.obstacles_used == 1 && c.local_fm2_cells > 0, "{c:?}");
    assert!(c.added_length_m > 0.0, "{c:?}");
    eprintln!("replan on the planning grid: {c:?}");
    let map = map_of(&ex);
    let inside = |p: &[f64; 3]| {
        (p[0] - centre[0]).abs() <= half
            && (p[1] - centre[1]).abs() <= half
            && p[2] <= centre[2] + 60.0
    };
    assert!(!path.iter().any(inside), "a point inside the tower");
    let lowest = path
        .iter()
        .map(|p| p[2] - map.ground(p[0], p[1]))
        .fold(f64::INFINITY, f64::min);
    assert!(lowest >= 5.0, "{lowest} m above the ground");
}
