//! Saturation and isolation end to end: a full queue answers 429 and loses
//! nothing it took; a job over the time limit fails clearly and frees its worker; a
//! job that panics leaves the others intact; the job store stays at its bound.

use std::sync::Arc;
use std::time::{Duration, Instant};

use fm2cover::config::Config;
use fm2cover::control::Control;
use fm2cover::jobs::{JobInput, JobSettings, Jobs, ManualClock};
use reqwest::header::RETRY_AFTER;
use reqwest::StatusCode;
use serde_json::{json, Value};

use crate::api::{
    cut_request, grid_request, problem, slow_example, spawn_app_around, spawn_app_with, TestApp,
};

/// Poll `/readyz` until `ok` holds for it (at most 20 s).
async fn until_ready(app: &TestApp, ok: impl Fn(&Value) -> bool) -> Value {
    let t = Instant::now();
    loop {
        let v: Value = app.get("/readyz").await.json().await.unwrap();
        if ok(&v) {
            return v;
        }
        assert!(t.elapsed() < Duration::from_secs(20), "readyz: {v}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_the_queue_full_new_plans_get_429_and_every_accepted_job_finishes() {
    let app = spawn_app_with(Config {
        workers: Some(1),
        queue_size: 2,
        ..Config::default()
    })
    .await;
    // One running (long enough to fill the queue behind it), two waiting.
    let running = app.submit(&slow_example(100, 3000)).await;
    until_ready(&app, |v| v["running"] == 1).await;
    let queued = [
        app.submit(&grid_request()).await,
        app.submit(&grid_request()).await,
    ];
    let ready = until_ready(&app, |v| v["queue_depth"] == 2).await;
    assert_eq!(ready["queue_capacity"], 2, "{ready}");
    // Full: jobs and answered-when-done plans alike are refused, with Retry-After.
    for path in ["/v1/jobs", "/v1/plan", "/v1/zigzag"] {
        let r = app.post_json(path, &grid_request()).await;
        let retry: u64 = r.headers()[RETRY_AFTER].to_str().unwrap().parse().unwrap();
        assert!(retry >= 1, "{path}");
        problem(r, 429, "queue-full").await;
    }
    // Nothing accepted is lost.
    for id in std::iter::once(&running).chain(&queued) {
        let (done, _) = app.wait(id).await;
        assert_eq!(done["status"], "succeeded", "{done}");
    }
    until_ready(&app, |v| v["running"] == 0 && v["queue_depth"] == 0).await;
    let r = app.post_json("/v1/jobs", &grid_request()).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_over_the_time_limit_fails_with_a_clear_error_and_frees_its_worker() {
    let limit = Duration::from_millis(300);
    let app = spawn_app_with(Config {
        workers: Some(1),
        job_time_limit: limit,
        ..Config::default()
    })
    .await;
    // 10⁶ DE evaluations: seconds of work, far past the limit.
    let t = Instant::now();
    let id = app.submit(&slow_example(100, 10_000)).await;
    let (done, _) = app.wait(&id).await;
    let took = t.elapsed();
    assert_eq!(done["status"], "failed", "{done}");
    let error = &done["error"];
    assert_eq!(error["type"], "urn:fm2cover:problem:time-limit", "{done}");
    assert_eq!(error["status"], 422, "{done}");
    assert!(
        error["detail"].as_str().unwrap().contains("time limit"),
        "{done}"
    );
    // Stopped at the next checkpoint after the limit, not at the end of the work.
    assert!(took < limit + Duration::from_secs(2), "{took:?}");
    // The answered-when-done route says the same, with its status.
    let p = problem(
        app.post_json("/v1/zigzag", &slow_example(100, 10_000))
            .await,
        422,
        "time-limit",
    )
    .await;
    assert!(p["detail"].as_str().unwrap().contains("time limit"), "{p}");
    // The only worker is free again: a small plan runs at once.
    until_ready(&app, |v| v["running"] == 0).await;
    let next = app.submit(&grid_request()).await;
    let (done, _) = app.wait(&next).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    app.stop().await.unwrap();
}

/// The DE seed that makes the planner of [`with_a_planner_bug`] panic.
const BUG_SEED: u64 = 0xB06;

/// The service's jobs, except that a request with DE seed [`BUG_SEED`] makes the
/// planner panic: a bug no real request can reach on purpose.
fn with_a_planner_bug(config: &Config) -> Arc<Jobs> {
    let real = fm2cover::api::jobs::planner(config.limits());
    let planner = move |input: JobInput, control: &Control| {
        if input.request.params.de.as_ref().and_then(|de| de.seed) == Some(BUG_SEED) {
            panic!("injected planner bug: secret detail");
        }
        real(input, control)
    };
    Jobs::new(JobSettings::from_config(config), planner).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_that_panics_fails_alone_and_the_others_finish() {
    let config = Config {
        workers: Some(1),
        ..Config::default()
    };
    let app = spawn_app_around(config.clone(), with_a_planner_bug(&config)).await;
    // Before, the bug, after: all on the one worker, in this order.
    let before = app.submit(&slow_example(50, 2000)).await;
    let mut bug = grid_request();
    bug["params"]["de"]["seed"] = json!(BUG_SEED);
    let bug = app.submit(&bug).await;
    let after = app.submit(&grid_request()).await;
    let (v, _) = app.wait(&bug).await;
    assert_eq!(v["status"], "failed", "{v}");
    assert_eq!(v["error"]["type"], "urn:fm2cover:problem:internal", "{v}");
    assert!(
        !v.to_string().contains("secret"),
        "details stay in the log: {v}"
    );
    for id in [before, after] {
        let (v, _) = app.wait(&id).await;
        assert_eq!(v["status"], "succeeded", "{v}");
    }
    // The worker comes free (a job shows succeeded a moment before its worker's
    // count drops, so wait for it, within until_ready's bound).
    let ready = until_ready(&app, |v| v["running"] == 0 && v["queue_depth"] == 0).await;
    assert_eq!(ready["status"], "ready", "{ready}");
    let r = app.post_json("/v1/zigzag", &grid_request()).await;
    assert_eq!(r.status(), StatusCode::OK);
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_job_store_keeps_at_most_its_bound_and_drops_finished_jobs_after_the_ttl() {
    let ttl = Duration::from_millis(1500);
    let config = Config {
        workers: Some(1),
        max_finished_jobs: 5,
        job_ttl: ttl,
        ..Config::default()
    };
    let clock = Arc::new(ManualClock::new());
    let jobs = Jobs::with_clock(
        JobSettings::from_config(&config),
        fm2cover::api::jobs::planner(config.limits()),
        clock.clone(),
    )
    .unwrap();
    let app = spawn_app_around(config, jobs).await;
    // 40 jobs that fail soon (a wall cuts the corridor), on one worker: FIFO, so
    // the last submitted is the last to finish.
    let bad = cut_request();
    let mut ids = Vec::new();
    for _ in 0..40 {
        ids.push(app.submit(&bad).await);
    }
    let (last, _) = app.wait(ids.last().unwrap()).await;
    assert_eq!(last["status"], "failed", "{last}");
    let app_ref = &app;
    let known = |ids: Vec<String>| async move {
        let mut n = Vec::new();
        for id in ids {
            if app_ref.get(&format!("/v1/jobs/{id}")).await.status() == StatusCode::OK {
                n.push(id);
            }
        }
        n
    };
    // Exactly the newest 5 are kept; the older 35 are gone (404).
    let kept = known(ids.clone()).await;
    assert_eq!(kept, ids[35..].to_vec());
    let r = app.get(&format!("/v1/jobs/{}", ids[0])).await;
    problem(r, 404, "job-not-found").await;
    // Up to the time to live they stay; after it, none is left.
    clock.advance(ttl - Duration::from_millis(1));
    assert_eq!(known(ids.clone()).await, ids[35..].to_vec());
    clock.advance(Duration::from_millis(1));
    assert!(known(ids.clone()).await.is_empty());
    app.stop().await.unwrap();
}
