//! The HTTP service end to end: the real service in-process on an
//! ephemeral port, a real HTTP client.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use fm2cover::api::{AppState, Service};
use fm2cover::config::Config;
use fm2cover::jobs::Jobs;
use reqwest::header::{ACCEPT, AUTHORIZATION, CONTENT_TYPE, LOCATION, RETRY_AFTER};
use reqwest::StatusCode;
use serde_json::{json, Value};
use tokio::sync::oneshot;

/// A running service and a client for it.
pub(crate) struct TestApp {
    pub(crate) addr: SocketAddr,
    pub(crate) client: reqwest::Client,
    pub(crate) stop: Option<oneshot::Sender<()>>,
    server: tokio::task::JoinHandle<std::io::Result<()>>,
}

/// The service with default settings.
pub(crate) async fn spawn_app() -> TestApp {
    spawn_app_with(Config::default()).await
}

/// The service with `config`, bound to 127.0.0.1 on a free port.
pub(crate) async fn spawn_app_with(mut config: Config) -> TestApp {
    config.addr = SocketAddr::from(([127, 0, 0, 1], 0));
    let service = Service::bind(&config).await.expect("the service binds");
    let addr = service.local_addr();
    let (stop, stopped) = oneshot::channel::<()>();
    let server = tokio::spawn(service.run(async {
        let _ = stopped.await;
    }));
    TestApp {
        addr,
        client: reqwest::Client::builder()
            .redirect(reqwest::redirect::Policy::none())
            .build()
            .unwrap(),
        stop: Some(stop),
        server,
    }
}

/// The application with `config` around `jobs`, which the test built (on a manual
/// clock, or with a planner no request can ask for), bound to 127.0.0.1 on a free
/// port. Stopping it drains the jobs as the service does.
pub(crate) async fn spawn_app_around(config: Config, jobs: Arc<Jobs>) -> TestApp {
    let shutting_down = Arc::new(AtomicBool::new(false));
    let mut state = AppState::new(&config, Arc::clone(&jobs));
    state.shutting_down = Arc::clone(&shutting_down);
    state.replica = Arc::from("test-replica");
    let router = fm2cover::api::app(&config, state).unwrap();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = oneshot::channel::<()>();
    let grace = config.shutdown_grace;
    let server = tokio::spawn(async move {
        axum::serve(listener, router)
            .with_graceful_shutdown(async move {
                let _ = stopped.await;
                shutting_down.store(true, Ordering::SeqCst);
                jobs.shutdown(grace).await;
            })
            .await
    });
    TestApp {
        addr,
        client: reqwest::Client::new(),
        stop: Some(stop),
        server,
    }
}

impl TestApp {
    pub(crate) fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    pub(crate) async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.unwrap()
    }

    pub(crate) async fn delete(&self, path: &str) -> reqwest::Response {
        self.client.delete(self.url(path)).send().await.unwrap()
    }

    pub(crate) async fn post_json(&self, path: &str, body: &Value) -> reqwest::Response {
        self.post_text(path, &body.to_string()).await
    }

    pub(crate) async fn post_text(&self, path: &str, body: &str) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .header(CONTENT_TYPE, "application/json")
            .body(body.to_string())
            .send()
            .await
            .unwrap()
    }

    /// Submit a job; returns its id.
    pub(crate) async fn submit(&self, body: &Value) -> String {
        let r = self.post_json("/v1/jobs", body).await;
        assert_eq!(r.status(), StatusCode::ACCEPTED);
        let v: Value = r.json().await.unwrap();
        v["id"].as_str().unwrap().to_string()
    }

    pub(crate) async fn job(&self, id: &str) -> Value {
        let r = self.get(&format!("/v1/jobs/{id}")).await;
        assert_eq!(r.status(), StatusCode::OK);
        r.json().await.unwrap()
    }

    /// Poll until the job is finished; every status seen on the way.
    pub(crate) async fn wait(&self, id: &str) -> (Value, Vec<Value>) {
        let deadline = Instant::now() + Duration::from_secs(60);
        let mut seen = Vec::new();
        loop {
            let v = self.job(id).await;
            seen.push(v.clone());
            if ["succeeded", "failed", "cancelled"].contains(&v["status"].as_str().unwrap()) {
                return (v, seen);
            }
            assert!(Instant::now() < deadline, "job {id} did not finish: {v}");
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }

    /// Ask the service to shut down and wait for it to exit.
    pub(crate) async fn stop(mut self) -> std::io::Result<()> {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        self.server.await.unwrap()
    }
}

/// The built-in example as a JSON value.
pub(crate) fn example() -> Value {
    serde_json::to_value(fm2cover::examples::paper()).unwrap()
}

/// The example with more DE work, so that a run lasts long enough to watch. Its
/// area is a 200-gon, where Ct costs microseconds an evaluation (the example's
/// octagon, 0.1–0.3 µs, let 10⁶ evaluations end inside a 300 ms limit), so the
/// run's length does not hang on how fast the machine is at the moment.
pub(crate) fn slow_example(population: u64, generations: u64) -> Value {
    let mut v = example();
    let ring: Vec<[f64; 2]> = (0..200)
        .map(|i| {
            let t = std::f64::consts::TAU * f64::from(i) / 200.0;
            [575.0 + 250.0 * t.cos(), 440.0 + 250.0 * t.sin()]
        })
        .collect();
    v["area"]["polygon"] = json!(ring);
    v["params"]["de"]["population"] = json!(population);
    v["params"]["de"]["generations"] = json!(generations);
    v
}

/// A small flat grid given cell by cell, with one distinct value at index 7.
pub(crate) fn grid_request() -> Value {
    let mut elevation = vec![5.0; 20 * 15];
    elevation[7] = 7.25;
    json!({
        "map": {"width": 20, "height": 15, "layers": 10, "cell_size_m": 10.0, "elevation_m": elevation},
        "area": {"polygon": [[40, 40], [160, 40], [160, 110], [40, 110]]},
        "params": {"band_spacing_m": 50, "de": {"generations": 5}}
    })
}

/// [`grid_request`] with a wall across its corridor up to the top: valid, so a job
/// of it is accepted, and it fails when planned (422 `infeasible`).
pub(crate) fn cut_request() -> Value {
    let mut v = grid_request();
    v["map"]["obstacles"] = json!([{
        "polygon": [[95, 0], [105, 0], [105, 150], [95, 150]], "top_m": 1000
    }]);
    v
}

/// Check a problem document and return it.
pub(crate) async fn problem(r: reqwest::Response, status: u16, kind: &str) -> Value {
    assert_eq!(r.status().as_u16(), status);
    assert_eq!(
        r.headers()[CONTENT_TYPE].to_str().unwrap(),
        "application/problem+json"
    );
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["type"], format!("urn:fm2cover:problem:{kind}"), "{v}");
    assert_eq!(v["status"], status, "{v}");
    assert!(!v["title"].as_str().unwrap().is_empty(), "{v}");
    assert!(!v["detail"].as_str().unwrap().is_empty(), "{v}");
    v
}

/// The first field error's pointer and message.
pub(crate) fn first_error(p: &Value) -> (&str, &str) {
    let e = &p["errors"][0];
    (
        e["pointer"].as_str().expect("errors[0].pointer"),
        e["message"].as_str().expect("errors[0].message"),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_goes_from_queued_through_running_to_succeeded_with_progress_rising() {
    let app = spawn_app_with(Config {
        workers: Some(1),
        ..Config::default()
    })
    .await;
    // The first job holds the only worker, so the second is seen queued.
    let first = app.submit(&slow_example(100, 2000)).await;
    let r = app.post_json("/v1/jobs", &slow_example(100, 2000)).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let location = r.headers()[LOCATION].to_str().unwrap().to_string();
    let v: Value = r.json().await.unwrap();
    let id = v["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/jobs/{id}"));
    assert_eq!(v["status"], "queued");

    let queued = app.job(&id).await;
    assert_eq!(queued["status"], "queued", "{queued}");
    assert!(queued["created_at"].as_str().unwrap().ends_with('Z'));
    // Not ready yet: 409.
    let p = problem(
        app.get(&format!("/v1/jobs/{id}/result")).await,
        409,
        "not-ready",
    )
    .await;
    assert!(p["detail"].as_str().unwrap().contains("queued"), "{p}");

    let (done, seen) = app.wait(&id).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    let statuses: Vec<&str> = seen.iter().map(|v| v["status"].as_str().unwrap()).collect();
    let first_running = statuses
        .iter()
        .position(|s| *s == "running")
        .expect("seen running");
    assert!(statuses[..first_running].iter().all(|s| *s == "queued"));
    // Progress never goes back, and rises through DE while running.
    let overall: Vec<f64> = seen
        .iter()
        .map(|v| v["progress"]["overall"].as_f64().unwrap())
        .collect();
    assert!(overall.windows(2).all(|w| w[0] <= w[1]), "{overall:?}");
    let de_fractions: Vec<f64> = seen
        .iter()
        .filter(|v| v["status"] == "running" && v["progress"]["stage"] == "de")
        .map(|v| v["progress"]["fraction"].as_f64().unwrap())
        .collect();
    let distinct = de_fractions.windows(2).filter(|w| w[1] > w[0]).count();
    assert!(distinct >= 3, "DE progress seen: {de_fractions:?}");
    assert_eq!(done["progress"]["stage"], "done");
    assert_eq!(done["progress"]["overall"], 1.0);
    assert!(done["started_at"].as_str().unwrap() >= done["created_at"].as_str().unwrap());
    assert!(done["finished_at"].as_str().unwrap() >= done["started_at"].as_str().unwrap());
    assert_eq!(done["result"], format!("/v1/jobs/{id}/result"));

    let r = app.get(&format!("/v1/jobs/{id}/result")).await;
    assert_eq!(r.status(), StatusCode::OK);
    assert!(r.headers()[CONTENT_TYPE]
        .to_str()
        .unwrap()
        .starts_with("application/json"));
    let result: Value = r.json().await.unwrap();
    assert_eq!(result["de"]["evaluations"], 100 * 2000);
    assert!(result["path"].as_array().unwrap().len() > 100);
    assert_eq!(app.wait(&first).await.0["status"], "succeeded");
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancelled_running_job_ends_cancelled() {
    let app = spawn_app().await;
    // 10⁶ evaluations: seconds of work, unless cancelled.
    let id = app.submit(&slow_example(100, 10_000)).await;
    let t = Instant::now();
    while app.job(&id).await["status"] != "running" {
        assert!(t.elapsed() < Duration::from_secs(10), "never started");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let r = app
        .client
        .delete(app.url(&format!("/v1/jobs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["cancel_requested"], true);
    let cancelled_at = Instant::now();
    let (done, _) = app.wait(&id).await;
    assert_eq!(done["status"], "cancelled", "{done}");
    // The next DE generation is a checkpoint: far sooner than the whole run.
    assert!(cancelled_at.elapsed() < Duration::from_secs(1));
    assert!(done.get("error").is_none());
    let p = problem(
        app.get(&format!("/v1/jobs/{id}/result")).await,
        409,
        "not-ready",
    )
    .await;
    assert!(p["detail"].as_str().unwrap().contains("cancelled"), "{p}");
    // Deleting it again, now that it has finished, removes it: its last state, then 404.
    let r = app.delete(&format!("/v1/jobs/{id}")).await;
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.json::<Value>().await.unwrap()["status"], "cancelled");
    problem(
        app.get(&format!("/v1/jobs/{id}")).await,
        404,
        "job-not-found",
    )
    .await;
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deleting_a_finished_job_removes_it_and_then_every_route_of_it_is_404() {
    let app = spawn_app().await;
    for body in [grid_request(), cut_request()] {
        let id = app.submit(&body).await;
        let (done, _) = app.wait(&id).await;
        assert!(["succeeded", "failed"].contains(&done["status"].as_str().unwrap()));
        let r = app.delete(&format!("/v1/jobs/{id}")).await;
        assert_eq!(r.status(), StatusCode::OK);
        let last: Value = r.json().await.unwrap();
        assert_eq!(last, done, "the answer is its last state");
        for path in [format!("/v1/jobs/{id}"), format!("/v1/jobs/{id}/result")] {
            problem(app.get(&path).await, 404, "job-not-found").await;
        }
        // Deleting twice: the second finds nothing.
        problem(
            app.delete(&format!("/v1/jobs/{id}")).await,
            404,
            "job-not-found",
        )
        .await;
    }
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deleting_a_queued_or_running_job_cancels_it_and_keeps_it_until_deleted_again() {
    let app = spawn_app_with(Config {
        workers: Some(1),
        ..Config::default()
    })
    .await;
    // 10⁶ evaluations hold the only worker, so the second job waits.
    let running = app.submit(&slow_example(100, 10_000)).await;
    let queued = app.submit(&grid_request()).await;
    let t = Instant::now();
    while app.job(&running).await["status"] != "running" {
        assert!(t.elapsed() < Duration::from_secs(10), "never started");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    // Queued: cancelled at once (200), and kept.
    let r = app.delete(&format!("/v1/jobs/{queued}")).await;
    assert_eq!(r.status(), StatusCode::OK);
    let v: Value = r.json().await.unwrap();
    assert_eq!(
        (v["status"].as_str(), v["cancel_requested"].as_bool()),
        (Some("cancelled"), Some(true))
    );
    assert_eq!(app.job(&queued).await["status"], "cancelled");
    // Running: asked to stop (202); it ends cancelled, and is kept.
    let r = app.delete(&format!("/v1/jobs/{running}")).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["cancel_requested"], true, "{v}");
    let (done, _) = app.wait(&running).await;
    assert_eq!(done["status"], "cancelled", "{done}");
    // Both have finished now: deleting removes them.
    for id in [&queued, &running] {
        assert_eq!(
            app.delete(&format!("/v1/jobs/{id}")).await.status(),
            StatusCode::OK
        );
        problem(
            app.get(&format!("/v1/jobs/{id}")).await,
            404,
            "job-not-found",
        )
        .await;
    }
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_job_is_404_for_status_result_and_cancel() {
    let app = spawn_app().await;
    let id = uuid::Uuid::new_v4();
    problem(
        app.get(&format!("/v1/jobs/{id}")).await,
        404,
        "job-not-found",
    )
    .await;
    problem(
        app.get(&format!("/v1/jobs/{id}/result")).await,
        404,
        "job-not-found",
    )
    .await;
    let r = app
        .client
        .delete(app.url(&format!("/v1/jobs/{id}")))
        .send()
        .await
        .unwrap();
    problem(r, 404, "job-not-found").await;
    problem(app.get("/v1/jobs/not-a-uuid").await, 404, "job-not-found").await;
    problem(app.get("/v1/nothing-here").await, 404, "not-found").await;
    app.stop().await.unwrap();
}

fn without_timings(mut v: Value) -> Value {
    v.as_object_mut().unwrap().remove("timings_ms");
    v
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn post_plan_on_the_example_equals_the_command_line_plan() {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let app = spawn_app().await;
    let r = app.get("/v1/examples/paper").await;
    assert_eq!(r.status(), StatusCode::OK);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body, example());
    let r = app.post_json("/v1/plan", &body).await;
    assert_eq!(r.status(), StatusCode::OK);
    let served: Value = r.json().await.unwrap();

    let mut child = Command::new(env!("CARGO_BIN_EXE_fm2cover"))
        .args(["plan", "--request", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(body.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let offline: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(served["timings_ms"]["total"].as_f64().unwrap() > 0.0);
    assert_eq!(without_timings(served), without_timings(offline));
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn zigzag_answers_the_angle_and_cost_without_a_path() {
    let app = spawn_app().await;
    let r = app.post_json("/v1/zigzag", &example()).await;
    assert_eq!(r.status(), StatusCode::OK);
    let v: Value = r.json().await.unwrap();
    assert!(v.get("path").is_none());
    assert_eq!(v["de"]["evaluations"], 600);
    let alpha = v["alpha_deg"].as_f64().unwrap();
    let poly = fm2cover::examples::paper().area.polygon.unwrap();
    let cost = fm2cover::coverage::cost(&poly, alpha, 80.0);
    assert!((v["cost_m"].as_f64().unwrap() - cost).abs() < 1e-6 * cost);
    // The reported α is the optimum's; DE's best is never below it.
    assert_eq!(v["optimum"]["cost_m"], v["cost_m"]);
    assert_eq!(v["optimum"]["alpha_deg"], v["alpha_deg"]);
    assert!(v["de"]["best"]["cost_m"].as_f64().unwrap() >= cost);
    assert!(["scan", "de"].contains(&v["optimum"]["found_by"].as_str().unwrap()));
    app.stop().await.unwrap();
}

/// Submit `n` jobs at once; the status and Retry-After of each answer, and the
/// ids accepted.
async fn burst(app: &TestApp, n: usize, body: &Value) -> Vec<(u16, Option<String>, Value)> {
    let mut tasks = Vec::new();
    for _ in 0..n {
        let (client, url, body) = (app.client.clone(), app.url("/v1/jobs"), body.to_string());
        tasks.push(tokio::spawn(async move {
            let r = client
                .post(url)
                .header(CONTENT_TYPE, "application/json")
                .body(body)
                .send()
                .await
                .unwrap();
            let status = r.status().as_u16();
            let retry = r
                .headers()
                .get(RETRY_AFTER)
                .map(|v| v.to_str().unwrap().to_string());
            (status, retry, r.json::<Value>().await.unwrap())
        }));
    }
    let mut out = Vec::new();
    for t in tasks {
        out.push(t.await.unwrap());
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixteen_jobs_submitted_at_once_all_succeed() {
    let app = spawn_app().await;
    let answers = burst(&app, 16, &example()).await;
    assert!(answers.iter().all(|(s, _, _)| *s == 202), "{answers:?}");
    let mut alphas = Vec::new();
    for (_, _, v) in &answers {
        let (done, _) = app.wait(v["id"].as_str().unwrap()).await;
        assert_eq!(done["status"], "succeeded", "{done}");
        let r = app.get(done["result"].as_str().unwrap()).await;
        alphas.push(r.json::<Value>().await.unwrap()["alpha_deg"].clone());
    }
    // The same request gives the same plan, whatever ran beside it.
    assert!(alphas.windows(2).all(|w| w[0] == w[1]), "{alphas:?}");
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_queue_smaller_than_the_burst_answers_429_for_the_overflow_only() {
    let app = spawn_app_with(Config {
        workers: Some(1),
        queue_size: 4,
        ..Config::default()
    })
    .await;
    // Each plan takes long enough (≈ 0.2 s) that the burst lands while the first runs.
    let answers = burst(&app, 16, &slow_example(20, 3000)).await;
    let accepted: Vec<&Value> = answers
        .iter()
        .filter(|(s, _, _)| *s == 202)
        .map(|(_, _, v)| v)
        .collect();
    let refused: Vec<_> = answers.iter().filter(|(s, _, _)| *s == 429).collect();
    assert_eq!(accepted.len() + refused.len(), 16, "{answers:?}");
    // One running and four waiting are always taken.
    assert!(accepted.len() >= 5, "{answers:?}");
    assert!(!refused.is_empty(), "{answers:?}");
    for (_, retry, p) in &refused {
        let secs: u64 = retry.as_deref().expect("Retry-After").parse().unwrap();
        assert!(secs >= 1);
        assert_eq!(p["type"], "urn:fm2cover:problem:queue-full");
        assert_eq!(p["status"], 429);
    }
    for v in accepted {
        let (done, _) = app.wait(v["id"].as_str().unwrap()).await;
        assert_eq!(done["status"], "succeeded", "{done}");
    }
    // The queue has drained: a new plan is taken again.
    let r = app.post_json("/v1/zigzag", &example()).await;
    assert_eq!(r.status(), StatusCode::OK);
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nan_or_infinity_in_the_grid_is_422_with_its_pointer() {
    let app = spawn_app().await;
    let text = grid_request().to_string();
    assert!(text.contains("7.25"));
    for token in ["NaN", "Infinity", "-Infinity", "1e999"] {
        let body = text.replacen("7.25", token, 1);
        let p = problem(
            app.post_text("/v1/plan", &body).await,
            422,
            "invalid-request",
        )
        .await;
        let (pointer, message) = first_error(&p);
        assert_eq!(pointer, "/map/elevation_m/7", "{token}: {p}");
        assert!(message.contains("not a finite number"), "{message}");
    }
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_values_are_422_with_the_pointer_of_each_field() {
    let app = spawn_app().await;
    // A grid of the wrong size.
    let mut v = grid_request();
    v["map"]["elevation_m"] = json!(vec![5.0; 299]);
    let p = problem(app.post_json("/v1/plan", &v).await, 422, "invalid-request").await;
    let (pointer, message) = first_error(&p);
    assert_eq!(pointer, "/map/elevation_m");
    assert!(message.contains("299"), "{message}");
    // A self-intersecting polygon (a bow tie).
    let mut v = grid_request();
    v["area"]["polygon"] = json!([[40, 40], [160, 110], [160, 40], [40, 110]]);
    let p = problem(app.post_json("/v1/plan", &v).await, 422, "invalid-request").await;
    let (pointer, message) = first_error(&p);
    assert_eq!(pointer, "/area/polygon");
    assert!(message.contains("intersects itself"), "{message}");
    // An area outside the map (200 × 150 m).
    let mut v = grid_request();
    v["area"]["polygon"][2] = json!([260, 110]);
    let p = problem(app.post_json("/v1/plan", &v).await, 422, "invalid-request").await;
    let (pointer, message) = first_error(&p);
    assert_eq!(pointer, "/area/polygon/2");
    assert!(message.contains("outside the map"), "{message}");
    // An unknown field and a wrong type.
    let mut v = grid_request();
    v["params"]["band_spacing"] = json!(50);
    let p = problem(app.post_json("/v1/plan", &v).await, 422, "invalid-request").await;
    assert_eq!(first_error(&p).0, "/params/band_spacing");
    let mut v = grid_request();
    v["map"]["width"] = json!("wide");
    let p = problem(
        app.post_json("/v1/zigzag", &v).await,
        422,
        "invalid-request",
    )
    .await;
    assert_eq!(first_error(&p).0, "/map/width");
    // Several errors at once, each with its own pointer.
    let mut v = grid_request();
    v["params"]["p1"] = json!(-1);
    v["params"]["p2"] = json!(0);
    let p = problem(app.post_json("/v1/plan", &v).await, 422, "invalid-request").await;
    let pointers: Vec<&str> = p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["pointer"].as_str().unwrap())
        .collect();
    assert_eq!(pointers, ["/params/p1", "/params/p2"]);
    // Through a job: the same problem at once, and no job.
    let mut v = grid_request();
    v["params"]["flight_level_m"] = json!(500);
    let p = problem(app.post_json("/v1/jobs", &v).await, 422, "invalid-request").await;
    assert_eq!(p["errors"][0]["pointer"], "/params/flight_level_m");
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bodies_that_are_not_json_are_400_415_or_413() {
    let app = spawn_app_with(Config {
        body_limit: 64 * 1024,
        ..Config::default()
    })
    .await;
    let p = problem(
        app.post_text("/v1/plan", "{\"map\": ").await,
        400,
        "malformed-json",
    )
    .await;
    assert!(p.get("errors").is_none());
    problem(
        app.post_text("/v1/jobs", "not json").await,
        400,
        "malformed-json",
    )
    .await;
    // Wrong or missing content type.
    let r = app
        .client
        .post(app.url("/v1/plan"))
        .header(CONTENT_TYPE, "text/plain")
        .body(example().to_string())
        .send()
        .await
        .unwrap();
    let p = problem(r, 415, "unsupported-media-type").await;
    assert!(p["detail"].as_str().unwrap().contains("text/plain"));
    let r = app
        .client
        .post(app.url("/v1/jobs"))
        .body(example().to_string())
        .send()
        .await
        .unwrap();
    problem(r, 415, "unsupported-media-type").await;
    // Over the limit: 100 kB of grid.
    let mut v = grid_request();
    v["map"]["elevation_m"] = json!(vec![1.5; 25_000]);
    let text = v.to_string();
    assert!(text.len() > 64 * 1024);
    let p = problem(
        app.post_text("/v1/plan", &text).await,
        413,
        "payload-too-large",
    )
    .await;
    assert!(p["detail"].as_str().unwrap().contains("65536"), "{p}");
    // Wrong method.
    problem(app.get("/v1/plan").await, 405, "method-not-allowed").await;
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_missing_or_wrong_token_is_401_when_a_token_is_set() {
    let app = spawn_app_with(Config {
        token: Some("s3cret-token".into()),
        ..Config::default()
    })
    .await;
    let r = app.get("/v1/examples/paper").await;
    let www = r.headers()["www-authenticate"]
        .to_str()
        .unwrap()
        .to_string();
    assert!(www.starts_with("Bearer"), "{www}");
    problem(r, 401, "unauthorized").await;
    let r = app
        .client
        .post(app.url("/v1/jobs"))
        .header(AUTHORIZATION, "Bearer s3cret-tokeN")
        .header(CONTENT_TYPE, "application/json")
        .body(example().to_string())
        .send()
        .await
        .unwrap();
    assert!(r.headers()["www-authenticate"]
        .to_str()
        .unwrap()
        .contains("invalid_token"));
    let p = problem(r, 401, "unauthorized").await;
    assert!(p["detail"].as_str().unwrap().contains("wrong"));
    let r = app
        .client
        .get(app.url("/v1/examples/paper"))
        .header(AUTHORIZATION, "Bearer s3cret-token")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    // Unauthenticated: every /v1 route, even unknown ids; open: the rest.
    let r = app.get(&format!("/v1/jobs/{}", uuid::Uuid::new_v4())).await;
    assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
    for open in ["/healthz", "/readyz", "/metrics", "/openapi.json", "/docs/"] {
        assert_eq!(app.get(open).await.status(), StatusCode::OK, "{open}");
    }
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_example_is_404() {
    let app = spawn_app().await;
    let p = problem(app.get("/v1/examples/everest").await, 404, "not-found").await;
    assert!(p["detail"].as_str().unwrap().contains("paper"), "{p}");
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_formats_are_400_and_geojson_without_an_origin_is_422() {
    let app = spawn_app().await;
    let p = problem(
        app.post_json("/v1/plan?format=shp", &example()).await,
        400,
        "invalid-parameter",
    )
    .await;
    assert!(p["detail"].as_str().unwrap().starts_with("format:"), "{p}");
    let mut v = grid_request();
    v["params"]["de"]["generations"] = json!(2);
    let id = app.submit(&v).await;
    assert_eq!(app.wait(&id).await.0["status"], "succeeded");
    let p = problem(
        app.get(&format!("/v1/jobs/{id}/result?format=geojson"))
            .await,
        422,
        "needs-origin",
    )
    .await;
    assert_eq!(first_error(&p).0, "/map/origin");
    for format in ["qgc", "wpl", "kml"] {
        let p = problem(
            app.get(&format!("/v1/jobs/{id}/result?format={format}"))
                .await,
            422,
            "needs-origin",
        )
        .await;
        assert_eq!(first_error(&p).0, "/map/origin");
    }
    problem(
        app.get(&format!(
            "/v1/jobs/{id}/result?format=qgc&altitude_frame=sideways"
        ))
        .await,
        400,
        "invalid-parameter",
    )
    .await;
    // A zigzag-only answer has no path to fly.
    problem(
        app.post_json("/v1/zigzag?format=qgc", &example()).await,
        422,
        "no-path",
    )
    .await;
    app.stop().await.unwrap();
}

#[tokio::test]
async fn mission_files_come_with_their_media_types_and_waypoints() {
    let app = spawn_app().await;
    let plan: Value = app
        .post_json("/v1/plan", &example())
        .await
        .json()
        .await
        .unwrap();
    let count = plan["waypoints"]["points"].as_array().unwrap().len();
    assert!(count >= 2 && count < plan["path"].as_array().unwrap().len());
    let r = app
        .post_json(
            "/v1/plan?format=qgc&altitude_frame=relative&firmware=ardupilot",
            &example(),
        )
        .await;
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()[CONTENT_TYPE], "application/json");
    assert!(r.headers()["content-disposition"]
        .to_str()
        .unwrap()
        .contains(".plan"));
    let qgc: Value = r.json().await.unwrap();
    assert_eq!(qgc["fileType"], "Plan");
    assert_eq!(qgc["mission"]["firmwareType"], 3);
    let items = qgc["mission"]["items"].as_array().unwrap();
    assert_eq!(items.len(), count);
    assert!(items.iter().all(|i| i["frame"] == 3));
    let r = app.post_json("/v1/plan?format=wpl", &example()).await;
    assert_eq!(r.headers()[CONTENT_TYPE], "text/plain; charset=utf-8");
    let text = r.text().await.unwrap();
    assert!(text.starts_with("QGC WPL 110\n"));
    assert_eq!(
        text.lines().count(),
        1 + 1 + count,
        "header, home, waypoints"
    );
    let r = app.post_json("/v1/plan?format=kml", &example()).await;
    assert_eq!(
        r.headers()[CONTENT_TYPE],
        "application/vnd.google-earth.kml+xml"
    );
    assert!(r
        .text()
        .await
        .unwrap()
        .contains("<altitudeMode>absolute</altitudeMode>"));
    app.stop().await.unwrap();
}

/// An independent conversion: WGS84 → ECEF → local east/north tangent plane at the
/// origin. Against the azimuthal equidistant projection the service uses, its
/// error is centimetres within 2 km.
fn enu(origin: (f64, f64), lon: f64, lat: f64) -> [f64; 2] {
    let (a, f) = (6_378_137.0, 1.0 / 298.257_223_563);
    let e2 = f * (2.0 - f);
    let ecef = |lon: f64, lat: f64| {
        let (p, l) = (lat.to_radians(), lon.to_radians());
        let n = a / (1.0 - e2 * p.sin().powi(2)).sqrt();
        [
            n * p.cos() * l.cos(),
            n * p.cos() * l.sin(),
            n * (1.0 - e2) * p.sin(),
        ]
    };
    let (olon, olat) = origin;
    let (o, q) = (ecef(olon, olat), ecef(lon, lat));
    let d = [q[0] - o[0], q[1] - o[1], q[2] - o[2]];
    let (p, l) = (olat.to_radians(), olon.to_radians());
    let east = -l.sin() * d[0] + l.cos() * d[1];
    let north = -p.sin() * l.cos() * d[0] - p.sin() * l.sin() * d[1] + p.cos() * d[2];
    [east, north]
}

fn positions(geometry: &Value) -> Vec<Vec<f64>> {
    geometry
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            p.as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_geojson_result_is_rfc_7946_and_within_half_a_metre_of_an_independent_conversion() {
    let app = spawn_app().await;
    let id = app.submit(&example()).await;
    assert_eq!(app.wait(&id).await.0["status"], "succeeded");
    let json_result: Value = app
        .get(&format!("/v1/jobs/{id}/result"))
        .await
        .json()
        .await
        .unwrap();
    // By Accept header and by query: the same document, as application/geo+json.
    let r = app
        .client
        .get(app.url(&format!("/v1/jobs/{id}/result")))
        .header(ACCEPT, "application/geo+json")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.headers()[CONTENT_TYPE], "application/geo+json");
    let g: Value = r.json().await.unwrap();
    let by_query: Value = app
        .get(&format!("/v1/jobs/{id}/result?format=geojson"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(g, by_query);

    assert_eq!(g["type"], "FeatureCollection");
    let features = g["features"].as_array().unwrap();
    let role = |r: &str| {
        features
            .iter()
            .find(|f| f["properties"]["role"] == r)
            .unwrap_or_else(|| panic!("no {r} feature"))
    };
    let origin = (-3.7654, 40.3325);
    // The area: a closed, counter-clockwise exterior ring of [lon, lat].
    let area = role("area");
    assert_eq!(area["type"], "Feature");
    assert_eq!(area["geometry"]["type"], "Polygon");
    let ring = positions(&area["geometry"]["coordinates"][0]);
    assert!(ring.len() >= 4);
    assert_eq!(ring.first(), ring.last(), "closed");
    let signed: f64 = ring
        .windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum();
    assert!(signed > 0.0, "counter-clockwise");
    // The path: [lon, lat, altitude] (lon first: near −3.77, lat near 40.33).
    let path = role("path");
    assert_eq!(path["geometry"]["type"], "LineString");
    let line = positions(&path["geometry"]["coordinates"]);
    let xyz = json_result["path"].as_array().unwrap();
    assert_eq!(line.len(), xyz.len());
    let mut worst: f64 = 0.0;
    for (p, q) in line.iter().zip(xyz) {
        assert_eq!(p.len(), 3);
        assert!((-180.0..=180.0).contains(&p[0]) && (-90.0..=90.0).contains(&p[1]));
        assert!(
            (p[0] - origin.0).abs() < 0.05 && (p[1] - origin.1).abs() < 0.05,
            "{p:?}"
        );
        let (x, y, z) = (
            q[0].as_f64().unwrap(),
            q[1].as_f64().unwrap(),
            q[2].as_f64().unwrap(),
        );
        let [e, n] = enu(origin, p[0], p[1]);
        worst = worst.max((e - x).hypot(n - y));
        assert_eq!(p[2], z, "altitude in metres");
    }
    assert!(worst < 0.5, "lon/lat off by {worst} m from the local x/y");
    let zigzag = role("zigzag");
    assert_eq!(zigzag["geometry"]["type"], "LineString");
    assert_eq!(g["properties"]["alpha_deg"], json_result["alpha_deg"]);
    // The answered-when-done route exports the same way.
    let r = app.post_json("/v1/zigzag?format=geojson", &example()).await;
    assert_eq!(r.headers()[CONTENT_TYPE], "application/geo+json");
    let z: Value = r.json().await.unwrap();
    assert_eq!(z["features"].as_array().unwrap().len(), 2);
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_committed_openapi_equals_the_generated_and_the_served_one() {
    let committed =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json"))
            .unwrap_or_default();
    let generated = fm2cover::api::openapi::openapi_json();
    assert!(
        committed == generated,
        "openapi/openapi.json is stale: regenerate it with `cargo run -- openapi > openapi/openapi.json` (never edit it by hand)"
    );
    let printed = std::process::Command::new(env!("CARGO_BIN_EXE_fm2cover"))
        .arg("openapi")
        .output()
        .unwrap();
    assert!(printed.status.success());
    assert!(
        printed.stdout == committed.as_bytes(),
        "`fm2cover openapi` prints the committed document"
    );
    let app = spawn_app().await;
    let served: Value = app.get("/openapi.json").await.json().await.unwrap();
    let generated: Value = serde_json::from_str(&generated).unwrap();
    assert_eq!(served, generated);
    assert!(served["openapi"].as_str().unwrap().starts_with("3.1"));
    for path in [
        "/v1/jobs",
        "/v1/jobs/{id}",
        "/v1/jobs/{id}/result",
        "/v1/plan",
        "/v1/zigzag",
        "/v1/examples/{name}",
        "/healthz",
        "/readyz",
        "/metrics",
    ] {
        assert!(served["paths"].get(path).is_some(), "{path} missing");
    }
    assert!(served["components"]["schemas"].get("PlanRequest").is_some());
    assert!(served["components"]["schemas"].get("Problem").is_some());
    app.stop().await.unwrap();
}

#[test]
fn a_queued_job_links_to_its_status_result_and_delete_by_operation_id() {
    let spec: Value = serde_json::from_str(&fm2cover::api::openapi::openapi_json()).unwrap();
    let operation_ids: Vec<&str> = spec["paths"]
        .as_object()
        .unwrap()
        .values()
        .flat_map(|item| item.as_object().unwrap().values())
        .filter_map(|op| op["operationId"].as_str())
        .collect();
    let links = spec["paths"]["/v1/jobs"]["post"]["responses"]["202"]["links"]
        .as_object()
        .expect("links on 202");
    let mut targets: Vec<&str> = links
        .values()
        .map(|l| {
            assert_eq!(l["parameters"], json!({"id": "$response.body#/id"}), "{l}");
            assert!(
                l.get("operation_id").is_none(),
                "OpenAPI's field names: {l}"
            );
            l["operationId"].as_str().expect("operationId")
        })
        .collect();
    targets.sort_unstable();
    assert_eq!(targets, ["cancel_job", "job_result", "job_status"]);
    assert!(targets.iter().all(|t| operation_ids.contains(t)));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn docs_redirect_then_answer_html_with_vendored_assets() {
    let app = spawn_app().await;
    let r = app.get("/docs").await;
    assert_eq!(r.status(), StatusCode::SEE_OTHER);
    let to = r.headers()[LOCATION].to_str().unwrap().to_string();
    assert_eq!(to, "/docs/");
    let r = app.get(&to).await;
    assert_eq!(r.status(), StatusCode::OK);
    assert!(r.headers()[CONTENT_TYPE]
        .to_str()
        .unwrap()
        .starts_with("text/html"));
    let html = r.text().await.unwrap();
    assert!(html.contains("swagger-ui"), "{html}");
    // The UI's scripts come from the service itself, not a CDN.
    assert!(!html.contains("https://"), "{html}");
    let r = app.get("/docs/swagger-ui-bundle.js").await;
    assert_eq!(r.status(), StatusCode::OK);
    assert!(r.text().await.unwrap().len() > 100_000);
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_show_the_request_counter_and_stage_histogram_after_a_plan() {
    let app = spawn_app().await;
    assert_eq!(
        app.post_json("/v1/plan", &example()).await.status(),
        StatusCode::OK
    );
    let r = app.get("/metrics").await;
    assert_eq!(r.status(), StatusCode::OK);
    assert!(r.headers()[CONTENT_TYPE]
        .to_str()
        .unwrap()
        .starts_with("text/plain"));
    let text = r.text().await.unwrap();
    let value = |prefix: &str| -> f64 {
        text.lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix} in\n{text}"))
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    // The recorder is process-wide: other tests' plans count too, so at least one.
    assert!(value(r#"http_requests_total{method="POST",route="/v1/plan",status="200"}"#) >= 1.0);
    assert!(value(r#"fm2cover_plan_stage_seconds_count{kind="plan",stage="total"}"#) >= 1.0);
    assert!(
        value(r#"fm2cover_plan_stage_seconds_bucket{kind="plan",stage="arrival",le="+Inf"}"#)
            >= 1.0
    );
    assert!(text.contains("fm2cover_queue_depth"));
    assert!(text.contains(r#"fm2cover_jobs{status="succeeded"}"#));
    assert!(text.contains("fm2cover_memory_used_bytes"));
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_request_id_is_propagated_or_made() {
    let app = spawn_app().await;
    let r = app
        .client
        .get(app.url("/healthz"))
        .header("x-request-id", "trace-me-42")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], "trace-me-42");
    let r = app.get("/v1/examples/none").await;
    let id = r.headers()["x-request-id"].to_str().unwrap();
    assert!(uuid::Uuid::parse_str(id).is_ok(), "{id}");
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_turns_readiness_off_refuses_new_plans_and_lets_running_ones_finish() {
    let mut app = spawn_app_with(Config {
        workers: Some(1),
        shutdown_grace: Duration::from_secs(30),
        ..Config::default()
    })
    .await;
    let ready: Value = app.get("/readyz").await.json().await.unwrap();
    assert_eq!(ready["status"], "ready");
    assert_eq!(ready["workers"], 1);
    assert_eq!(ready["queue_capacity"], 64);
    // A plan in progress when the signal comes.
    let (client, url) = (app.client.clone(), app.url("/v1/plan"));
    let in_flight = tokio::spawn(async move {
        let r = client
            .post(url)
            .header(CONTENT_TYPE, "application/json")
            .body(slow_example(100, 2000).to_string())
            .send()
            .await
            .unwrap();
        (r.status(), r.json::<Value>().await.unwrap())
    });
    let t = Instant::now();
    loop {
        let ready: Value = app.get("/readyz").await.json().await.unwrap();
        if ready["running"] == 1 {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(10), "{ready}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let _ = app.stop.take().unwrap().send(());
    // The signal is taken up by the server's task: readiness stays 200 `ready` until
    // then and is 503 `shutting_down` from then on, while the plan still runs.
    let t = Instant::now();
    loop {
        let r = app.get("/readyz").await;
        let status = r.status();
        let ready: Value = r.json().await.unwrap();
        if status == StatusCode::SERVICE_UNAVAILABLE {
            assert_eq!(ready["status"], "shutting_down");
            break;
        }
        assert_eq!(
            (status, &ready["status"]),
            (StatusCode::OK, &json!("ready"))
        );
        assert!(t.elapsed() < Duration::from_secs(10), "still {ready}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let r = app.post_json("/v1/jobs", &example()).await;
    assert!(r.headers().contains_key(RETRY_AFTER));
    problem(r, 503, "shutting-down").await;
    // The running plan finishes and is answered.
    let (status, result) = in_flight.await.unwrap();
    assert_eq!(status, StatusCode::OK);
    assert_eq!(result["de"]["evaluations"], 100 * 2000);
    tokio::time::timeout(Duration::from_secs(10), app.stop())
        .await
        .expect("the server stops")
        .unwrap();
}

#[tokio::test]
async fn replan_reuses_a_held_plan_and_names_an_obstacle_that_closes_the_corridor() {
    let app = spawn_app().await;
    let id = app.submit(&example()).await;
    let (status, _) = app.wait(&id).await;
    assert_eq!(status["status"], "succeeded");
    let plan: Value = app
        .get(&format!("/v1/jobs/{id}/result"))
        .await
        .json()
        .await
        .unwrap();
    let path = plan["path"].as_array().unwrap();
    let at = |f: f64| path[(f * path.len() as f64) as usize].clone();
    let (pos, mid) = (at(0.4), at(0.5));
    let (x, y, z) = (
        mid[0].as_f64().unwrap(),
        mid[1].as_f64().unwrap(),
        mid[2].as_f64().unwrap(),
    );
    let mut body = example();
    body["alpha_deg"] = plan["alpha_deg"].clone();
    body["position"] = pos.clone();
    body["plan_id"] = json!(id);
    body["obstacles"] = json!([{"polygon": [[x - 15.0, y - 15.0], [x + 15.0, y - 15.0], [x + 15.0, y + 15.0], [x - 15.0, y + 15.0]], "top_m": z + 60.0}]);
    let r = app.post_json("/v1/replan", &body).await;
    let status = r.status();
    let v: Value = r.json().await.unwrap();
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["changes"]["reused_plan"], true);
    // Built before the job showed as succeeded: the parsed map is reused too.
    assert_eq!(v["changes"]["reused_map"], true);
    assert!(v["changes"]["added_length_m"].as_f64().unwrap() > 0.0);
    // Another angle than the held plan's is refused, naming the field.
    let mut other = body.clone();
    other["alpha_deg"] = json!(plan["alpha_deg"].as_f64().unwrap() + 5.0);
    let p = problem(
        app.post_json("/v1/replan", &other).await,
        422,
        "invalid-request",
    )
    .await;
    assert_eq!(first_error(&p).0, "/alpha_deg", "{p}");
    assert_eq!(v["path"][0], pos);
    assert_eq!(v["path"].as_array().unwrap().last(), path.last());
    // The same replan as GeoJSON.
    let r = app.post_json("/v1/replan?format=geojson", &body).await;
    assert_eq!(r.status(), 200);
    // A wall across the whole map up to the sky: no way round it, 422 naming obstacle 1.
    body["obstacles"] = json!([
        {"polygon": [[20, 800], [60, 800], [60, 840]], "top_m": 500},
        {"polygon": [[x - 5.0, -10.0], [x + 5.0, -10.0], [x + 5.0, 2000.0], [x - 5.0, 2000.0]], "top_m": 10000}
    ]);
    let p = problem(app.post_json("/v1/replan", &body).await, 422, "infeasible").await;
    let (pointer, message) = first_error(&p);
    assert_eq!(pointer, "/obstacles/1", "{p}");
    assert!(message.contains("closes the corridor"), "{message}");
    // A plan id the service does not hold.
    body["plan_id"] = json!("00000000-0000-4000-8000-000000000000");
    problem(
        app.post_json("/v1/replan", &body).await,
        404,
        "job-not-found",
    )
    .await;
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_response_and_every_job_names_the_replica_that_holds_it() {
    let app = spawn_app_with(Config {
        replica_id: Some("fm2cover-a".into()),
        ..Config::default()
    })
    .await;
    let replica = |r: &reqwest::Response| {
        r.headers()
            .get("x-fm2cover-replica")
            .map(|v| v.to_str().unwrap().to_string())
    };
    let r = app.post_json("/v1/jobs", &example()).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    assert_eq!(replica(&r).as_deref(), Some("fm2cover-a"));
    let accepted: Value = r.json().await.unwrap();
    assert_eq!(accepted["replica"], "fm2cover-a");
    let id = accepted["id"].as_str().unwrap();
    let (done, seen) = app.wait(id).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    assert!(
        seen.iter().all(|v| v["replica"] == "fm2cover-a"),
        "{seen:?}"
    );
    // A job another replica took is unknown here, and the answer says who answered.
    let r = app.get(&format!("/v1/jobs/{}", uuid::Uuid::new_v4())).await;
    assert_eq!(replica(&r).as_deref(), Some("fm2cover-a"));
    problem(r, 404, "job-not-found").await;
    for path in ["/healthz", "/readyz", &format!("/v1/jobs/{id}/result")] {
        let r = app.get(path).await;
        assert_eq!(r.status(), StatusCode::OK, "{path}");
        assert_eq!(replica(&r).as_deref(), Some("fm2cover-a"), "{path}");
    }
    app.stop().await.unwrap();
}
