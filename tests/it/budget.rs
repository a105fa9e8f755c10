//! The memory budget end to end: work that would not fit is refused at once (429
//! with Retry-After, or 422 when it never could), nothing accepted is lost; invalid
//! values on `/v1/jobs` are 422 at once; a job's held plan stays within its budget,
//! measured on the spawned server's peak RSS.

use std::time::{Duration, Instant};

use fm2cover::config::Config;
use fm2cover::jobs::budget;
use fm2cover::request::{Limits, PlanRequest};
use reqwest::header::RETRY_AFTER;
use serde_json::{json, Value};

use crate::api::{example, problem, spawn_app_with};
use crate::shutdown::serve;

/// The bytes a job of `body` counts against the memory budget, as the service
/// estimates them.
fn job_bytes(body: &Value) -> u64 {
    let request: PlanRequest = serde_json::from_value(body.clone()).unwrap();
    let mission = request.parse(&Limits::default()).unwrap();
    budget::run_bytes(&request.map, &mission, &Limits::default()) as u64
}

const HELD_MIB: usize = 1;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_with_a_corridor_wider_than_its_bands_is_422_at_once_with_every_pointer() {
    let app = spawn_app_with(Config::default()).await;
    let mut v = example();
    // A value only the parse into a mission can refuse: the radius against D/2.
    v["params"]["corridor_radius_m"] = json!(40);
    v["area"]["polygon"] = json!([[250, 180], [610, 140]]);
    let t = Instant::now();
    let p = problem(app.post_json("/v1/jobs", &v).await, 422, "invalid-request").await;
    assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
    let mut pointers: Vec<&str> = p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["pointer"].as_str().unwrap())
        .collect();
    pointers.sort_unstable();
    assert_eq!(
        pointers,
        ["/area/polygon", "/params/corridor_radius_m"],
        "{p}"
    );
    // The same request answered when done says the same.
    let direct = problem(app.post_json("/v1/plan", &v).await, 422, "invalid-request").await;
    assert_eq!(direct["errors"], p["errors"]);
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn work_past_the_memory_budget_gets_429_and_every_accepted_job_finishes() {
    // A long path: each run lasts most of a second or more, past the submits below.
    let slow = flat_whole_map(300);
    let one = job_bytes(&slow);
    // Room for two such jobs (one running, one queued), not three.
    let app = spawn_app_with(Config {
        workers: Some(1),
        held_plans_mib: HELD_MIB,
        memory_budget: ((HELD_MIB as u64) << 20) + 2 * one + one / 2,
        ..Config::default()
    })
    .await;
    let running = app.submit(&slow).await;
    let queued = app.submit(&slow).await;
    // The answered-when-done plan counts the same; a zigzag, without FM², would fit.
    for path in ["/v1/jobs", "/v1/plan"] {
        let r = app.post_json(path, &slow).await;
        assert!(
            r.headers().contains_key(RETRY_AFTER),
            "{path}: {}",
            r.status()
        );
        let p = problem(r, 429, "over-memory-budget").await;
        let detail = p["detail"].as_str().unwrap();
        assert!(detail.contains("memory budget"), "{path}: {detail}");
    }
    for id in [&running, &queued] {
        let (done, _) = app.wait(id).await;
        assert_eq!(done["status"], "succeeded", "{done}");
    }
    // Finished, the jobs hold their results only: room for new work again.
    let again = app.submit(&example()).await;
    assert_eq!(app.wait(&again).await.0["status"], "succeeded");
    for id in [&running, &queued] {
        let r = app.get(&format!("/v1/jobs/{id}/result")).await;
        assert_eq!(r.status(), 200, "{id} kept its result");
    }
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plan_larger_than_the_whole_memory_budget_is_422_on_the_map() {
    let one = job_bytes(&example());
    let app = spawn_app_with(Config {
        held_plans_mib: HELD_MIB,
        memory_budget: ((HELD_MIB as u64) << 20) + one / 2,
        ..Config::default()
    })
    .await;
    for path in ["/v1/jobs", "/v1/plan"] {
        let p = problem(
            app.post_json(path, &example()).await,
            422,
            "invalid-request",
        )
        .await;
        assert_eq!(p["errors"][0]["pointer"], "/map", "{path}: {p}");
        let message = p["errors"][0]["message"].as_str().unwrap();
        assert!(message.contains("memory budget"), "{message}");
    }
    app.stop().await.unwrap();
}

/// A flat `n` × `n` × 4 map of 10 m cells, its whole inside covered at D = 41 m:
/// a long path (43,000 points at n = 300) whose held plan is large (before issue
/// 14, quadratic in the path: 103 MB of peak RSS at n = 400, README "Sizing").
fn flat_whole_map(n: u64) -> Value {
    let edge = 10.0 * n as f64 - 200.0;
    json!({
        "map": {"synthetic": {"seed": 3, "width": n, "height": n, "layers": 4, "cell_size_m": 10}},
        "area": {"polygon": [[200, 200], [edge, 200], [edge, edge], [200, edge]]},
        "params": {"band_spacing_m": 41, "flight_level_m": 10,
                   "de": {"population": 8, "generations": 4}}
    })
}

/// Peak resident memory of process `pid` (kB), from /proc.
fn vm_hwm_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM in /proc/PID/status")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_whose_held_plan_would_not_fit_peaks_within_16_mib_of_its_counted_run() {
    let body = flat_whole_map(400);
    let run = job_bytes(&body) / 1024;
    let server = serve(&["--held-plans-mib", "2"]).await;
    let r = server.post("/v1/jobs", &body).await.unwrap();
    assert_eq!(r.status(), 202);
    let id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let mut seen = Vec::new();
    let t = Instant::now();
    let done = loop {
        let v: Value = server
            .get(&format!("/v1/jobs/{id}"))
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let stage = (v["status"].clone(), v["progress"]["stage"].clone());
        if !seen.contains(&stage) {
            seen.push(stage);
        }
        if !["queued", "running"].contains(&v["status"].as_str().unwrap()) {
            break v;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "{v}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert_eq!(done["status"], "succeeded", "{done}");
    let peak = vm_hwm_kb(server.child.id());
    println!("peak RSS {peak} kB, the run estimated at {run} kB; seen {seen:?}");
    // Never done while running; the held plan is estimated at more than 2 MiB and
    // not built, so the peak is the plan's own: what its run counts, and the binary
    // and runtime (36 MB measured against 29.5 MB counted; 103 MB before).
    assert!(
        !seen.contains(&(json!("running"), json!("done"))),
        "{seen:?}"
    );
    assert!(
        server
            .log()
            .contains("the held plan would not fit its budget"),
        "{}",
        server.log()
    );
    assert!(
        peak < run + 16 * 1024,
        "peak {peak} kB for a run of {run} kB"
    );
}
