//! Long requests stop at their deadline, on `DELETE` and when their client goes
//! away. Hostile but valid requests (a 10,000-vertex star and a 4,000-vertex comb on
//! a 2048 × 2048 map at D = 41 m, a whole flat 1400 × 1400 × 3 map) are answered
//! within the job time limit plus one second on every route, and `/readyz` says
//! when every worker is stuck past its deadline.

use std::f64::consts::PI;
use std::sync::Arc;
use std::time::{Duration, Instant};

use fm2cover::config::Config;
use fm2cover::control::Control;
use fm2cover::jobs::{JobInput, JobSettings, Jobs};
use reqwest::StatusCode;
use serde_json::{json, Value};

use crate::api::{grid_request, slow_example, spawn_app_around, spawn_app_with, TestApp};

/// The promise: a run stops within this long after its deadline.
const AFTER_DEADLINE: Duration = Duration::from_secs(1);

/// A star of `n` vertices about (1024, 1024), its radii alternating between 950
/// and 300 m: a simple ring whose bands cross ~n/2 spikes each, 74 m from the
/// map's edge (more than D/2 plus the corridor).
fn star(n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let th = 2.0 * PI * k as f64 / n as f64;
            let r = if k % 2 == 0 { 950.0 } else { 300.0 };
            [1024.0 + r * th.cos(), 1024.0 + r * th.sin()]
        })
        .collect()
}

/// A comb of about `n` vertices over x ∈ [74, 1974]: a spine along y ∈ [74, 174]
/// and n/4 teeth up to y = 1974, each the right half of its pitch.
fn comb(n: usize) -> Vec<[f64; 2]> {
    let teeth = n / 4;
    let pitch = 1900.0 / teeth as f64;
    let mut ring = vec![[74.0, 74.0], [1974.0, 74.0]];
    for k in (0..teeth).rev() {
        let x = 74.0 + k as f64 * pitch;
        ring.extend([
            [x + pitch, 1974.0],
            [x + pitch / 2.0, 1974.0],
            [x + pitch / 2.0, 174.0],
            [x, 174.0],
        ]);
    }
    ring
}

/// A request over a flat 2048 × 2048 × 3 map of 1 m cells, flown 1 m above the
/// ground, with the area `polygon` and D = 41 m.
fn on_big_map(polygon: Vec<[f64; 2]>) -> Value {
    json!({
        "map": {"width": 2048, "height": 2048, "layers": 3, "cell_size_m": 1.0,
                "elevation_m": vec![0.0; 2048 * 2048]},
        "area": {"polygon": polygon},
        "params": {"band_spacing_m": 41.0, "flight_level_m": 1.0}
    })
}

/// A whole flat 1400 × 1400 × 3 map of 10 m cells, flown at 10 m, D = 41 m.
fn whole_flat_map() -> Value {
    // 60 m from the edge: more than D/2 plus the corridor.
    let edge = 14_000.0 - 60.0;
    json!({
        "map": {"width": 1400, "height": 1400, "layers": 3, "cell_size_m": 10.0,
                "elevation_m": vec![0.0; 1400 * 1400]},
        "area": {"polygon": [[60.0, 60.0], [edge, 60.0], [edge, edge], [60.0, edge]]},
        "params": {"band_spacing_m": 41.0}
    })
}

/// The hostile requests, by name.
fn hostile() -> Vec<(&'static str, Value)> {
    vec![
        ("a 10,000-vertex star", on_big_map(star(10_000))),
        ("a 4,000-vertex comb", on_big_map(comb(4_000))),
        ("a whole flat 1400 × 1400 × 3 map", whole_flat_map()),
    ]
}

async fn app_with_limit(workers: u16, limit: Duration) -> TestApp {
    spawn_app_with(Config {
        workers: Some(workers),
        job_time_limit: limit,
        ..Config::default()
    })
    .await
}

/// A finished answer: 200, or the time limit's 422.
async fn answered_or_timed_out(r: reqwest::Response, what: &str) {
    let status = r.status();
    let body: Value = r.json().await.unwrap_or(Value::Null);
    assert!(
        status == StatusCode::OK
            || (status == StatusCode::UNPROCESSABLE_ENTITY
                && body["type"] == "urn:fm2cover:problem:time-limit"),
        "{what}: {status} {body}"
    );
}

/// How long sending and checking `body` takes: the same request with a negative
/// spacing, refused once the map is built and every field checked. The bodies
/// hold millions of heights, and on a shared machine reading them is a good part
/// of a second, before the run and its time limit start.
async fn checked_in(app: &TestApp, body: &Value) -> Duration {
    let mut bad = body.clone();
    bad["params"]["band_spacing_m"] = json!(-1.0);
    let t = Instant::now();
    let r = app.post_json("/v1/zigzag", &bad).await;
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    t.elapsed()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_areas_are_answered_within_the_time_limit_plus_a_second_on_every_route() {
    let limit = Duration::from_millis(1500);
    let app = app_with_limit(2, limit).await;
    for (name, body) in hostile() {
        let bound = checked_in(&app, &body).await + limit + AFTER_DEADLINE;
        for path in ["/v1/zigzag", "/v1/plan"] {
            let t = Instant::now();
            let r = app.post_json(path, &body).await;
            let took = t.elapsed();
            println!(
                "{name} on {path}: {took:?} (bound {bound:?}), {}",
                r.status()
            );
            answered_or_timed_out(r, &format!("{name} on {path}")).await;
            assert!(took < bound, "{name} on {path}: {took:?}");
        }
        let t = Instant::now();
        let id = app.submit(&body).await;
        let (done, _) = app.wait(&id).await;
        let took = t.elapsed();
        println!("{name} as a job: {took:?}, {}", done["status"]);
        assert!(
            done["status"] == "succeeded"
                || done["error"]["type"] == "urn:fm2cover:problem:time-limit",
            "{name} as a job: {done}"
        );
        assert!(took < bound, "{name} as a job: {took:?}: {done}");
    }
    app.stop().await.unwrap();
}

/// Poll `/readyz` until `ok`; the document and the status it came with.
async fn readiness(app: &TestApp, ok: impl Fn(&Value) -> bool) -> (Value, StatusCode) {
    let t = Instant::now();
    loop {
        let r = app.get("/readyz").await;
        let status = r.status();
        let v: Value = r.json().await.unwrap();
        if ok(&v) {
            return (v, status);
        }
        assert!(t.elapsed() < Duration::from_secs(20), "readyz: {v}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn delete_stops_a_running_star_job_within_a_second_and_frees_its_worker() {
    let app = app_with_limit(1, Duration::from_secs(60)).await;
    // 10⁶ DE evaluations on 10,000 vertices: far more than a minute of work.
    let mut body = on_big_map(star(10_000));
    body["params"]["de"] = json!({"population": 100, "generations": 10_000});
    let id = app.submit(&body).await;
    let t = Instant::now();
    while app.job(&id).await["status"] != "running" {
        assert!(t.elapsed() < Duration::from_secs(20));
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    let t = Instant::now();
    let r = app.delete(&format!("/v1/jobs/{id}")).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let (done, _) = app.wait(&id).await;
    assert_eq!(done["status"], "cancelled", "{done}");
    readiness(&app, |v| v["running"] == 0).await;
    let took = t.elapsed();
    assert!(took < AFTER_DEADLINE, "stopped {took:?} after DELETE");
    // The only worker is free: a small job runs.
    let next = app.submit(&grid_request()).await;
    let (done, _) = app.wait(&next).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_dropped_connection_frees_the_worker_of_its_plan_within_a_second() {
    let app = app_with_limit(1, Duration::from_secs(60)).await;
    // The example with 10⁶ DE evaluations: seconds of work.
    let impatient = reqwest::Client::builder()
        .timeout(Duration::from_millis(400))
        .build()
        .unwrap();
    let sent = impatient
        .post(app.url("/v1/plan"))
        .header("content-type", "application/json")
        .body(slow_example(100, 10_000).to_string())
        .send()
        .await;
    assert!(sent.is_err_and(|e| e.is_timeout()), "the client gave up");
    let dropped = Instant::now();
    readiness(&app, |v| v["running"] == 0).await;
    let took = dropped.elapsed();
    assert!(
        took < AFTER_DEADLINE,
        "worker freed {took:?} after the drop"
    );
    let r = app.post_json("/v1/plan", &grid_request()).await;
    assert_eq!(r.status(), StatusCode::OK);
    app.stop().await.unwrap();
}

/// The DE seed that makes the planner of [`with_a_planner_that_ignores_cancels`]
/// sleep through its deadline.
const STUCK_SEED: u64 = 0x57CC;

/// How long such a plan sleeps.
const STUCK_FOR: Duration = Duration::from_millis(2500);

/// The service's jobs, except that a request with DE seed [`STUCK_SEED`] sleeps
/// for [`STUCK_FOR`] without a checkpoint: a stage that would ignore its deadline.
fn with_a_planner_that_ignores_cancels(config: &Config) -> Arc<Jobs> {
    let real = fm2cover::api::jobs::planner(config.limits());
    let planner = move |input: JobInput, control: &Control| {
        if input.request.params.de.as_ref().and_then(|de| de.seed) == Some(STUCK_SEED) {
            std::thread::sleep(STUCK_FOR);
        }
        real(input, control)
    };
    Jobs::new(JobSettings::from_config(config), planner).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn readyz_is_503_workers_stuck_while_every_worker_is_past_its_deadline() {
    let limit = Duration::from_millis(300);
    let config = Config {
        workers: Some(1),
        job_time_limit: limit,
        ..Config::default()
    };
    let app = spawn_app_around(config.clone(), with_a_planner_that_ignores_cancels(&config)).await;
    let (v, status) = readiness(&app, |_| true).await;
    assert_eq!((status, &v["status"]), (StatusCode::OK, &json!("ready")));
    let mut stuck = grid_request();
    stuck["params"]["de"]["seed"] = json!(STUCK_SEED);
    let t = Instant::now();
    let id = app.submit(&stuck).await;
    // Running but within its limit plus a second: still ready.
    let (v, status) = readiness(&app, |v| v["running"] == 1).await;
    if t.elapsed() < limit + AFTER_DEADLINE {
        assert_eq!(
            (status, &v["status"], &v["stuck"]),
            (StatusCode::OK, &json!("ready"), &json!(0))
        );
    }
    let (v, status) = readiness(&app, |v| v["status"] != "ready").await;
    let since = t.elapsed();
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE, "{v}");
    assert_eq!(
        (&v["status"], &v["stuck"]),
        (&json!("workers_stuck"), &json!(1)),
        "{v}"
    );
    assert!(since >= limit + AFTER_DEADLINE, "stuck after {since:?}");
    // Once the plan ends, the worker is free and the service ready again.
    let (done, _) = app.wait(&id).await;
    assert_eq!(
        done["error"]["type"], "urn:fm2cover:problem:time-limit",
        "{done}"
    );
    let (v, status) = readiness(&app, |v| v["running"] == 0).await;
    assert_eq!(
        (status, &v["status"]),
        (StatusCode::OK, &json!("ready")),
        "{v}"
    );
    app.stop().await.unwrap();
}
