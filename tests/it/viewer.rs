//! The viewer page at `/` and the terrain it draws (`POST /v1/terrain`). The page's
//! behaviour in a browser is tested by `tests/browser/viewer.test.mjs` (in `.ci/run`).

use fm2cover::config::Config;
use fm2cover::request::{Limits, PlanRequest};
use reqwest::header::{HeaderMap, CONTENT_TYPE};
use reqwest::StatusCode;
use serde_json::{json, Value};

use crate::api::{example, problem, spawn_app, spawn_app_with};

fn header<'a>(headers: &'a HeaderMap, name: &str) -> &'a str {
    headers
        .get(name)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_viewer_and_its_assets_come_from_the_binary_and_load_nothing_from_elsewhere() {
    let app = spawn_app().await;
    let r = app.get("/").await;
    assert_eq!(r.status(), StatusCode::OK);
    assert!(header(r.headers(), "content-type").starts_with("text/html"));
    // The page may load from its own origin only.
    let csp = header(r.headers(), "content-security-policy").to_string();
    assert!(csp.contains("default-src 'none'"), "{csp}");
    assert!(csp.contains("connect-src 'self'"), "{csp}");
    let html = r.text().await.unwrap();
    assert_eq!(html, fm2cover::api::viewer::INDEX_HTML);
    for (path, media, body) in [
        (
            "/viewer/viewer.js",
            "text/javascript",
            fm2cover::api::viewer::VIEWER_JS,
        ),
        (
            "/viewer/zones.js",
            "text/javascript",
            fm2cover::api::viewer::ZONES_JS,
        ),
        (
            "/viewer/fleet.js",
            "text/javascript",
            fm2cover::api::viewer::FLEET_JS,
        ),
        (
            "/viewer/viewer.css",
            "text/css",
            fm2cover::api::viewer::VIEWER_CSS,
        ),
    ] {
        assert!(
            html.contains(&format!("\"{path}\"")),
            "the page links {path}"
        );
        let r = app.get(path).await;
        assert_eq!(r.status(), StatusCode::OK, "{path}");
        assert!(
            header(r.headers(), "content-type").starts_with(media),
            "{path}"
        );
        assert_eq!(r.text().await.unwrap(), body, "{path}");
    }
    // No CDN, no web fonts, no absolute address of any kind.
    for (name, text) in [
        ("index.html", fm2cover::api::viewer::INDEX_HTML),
        ("viewer.js", fm2cover::api::viewer::VIEWER_JS),
        ("zones.js", fm2cover::api::viewer::ZONES_JS),
        ("fleet.js", fm2cover::api::viewer::FLEET_JS),
        ("viewer.css", fm2cover::api::viewer::VIEWER_CSS),
    ] {
        for needle in ["http://", "https://", "//cdn", "@import", "url("] {
            assert!(!text.contains(needle), "{name} contains {needle:?}");
        }
    }
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_viewer_stays_open_when_a_token_guards_the_api() {
    let app = spawn_app_with(Config {
        token: Some("s3cret-token".into()),
        ..Config::default()
    })
    .await;
    for open in [
        "/",
        "/viewer/viewer.js",
        "/viewer/zones.js",
        "/viewer/fleet.js",
        "/viewer/viewer.css",
    ] {
        assert_eq!(app.get(open).await.status(), StatusCode::OK, "{open}");
    }
    let r = app
        .post_json("/v1/terrain", &json!({"map": example()["map"]}))
        .await;
    problem(r, 401, "unauthorized").await;
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_openapi_document_has_the_terrain_route_and_not_the_page() {
    let spec: Value = serde_json::from_str(&fm2cover::api::openapi::openapi_json()).unwrap();
    let paths = spec["paths"].as_object().unwrap();
    assert!(paths.contains_key("/v1/terrain"));
    assert!(!paths.contains_key("/"));
    assert!(!paths.keys().any(|p| p.starts_with("/viewer")));
    let ok = &spec["paths"]["/v1/terrain"]["post"]["responses"]["200"];
    assert!(ok["content"]["application/json"].is_object(), "{ok}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_terrain_of_the_example_is_the_planners_grid() {
    let app = spawn_app().await;
    let request = example();
    let r = app
        .post_json("/v1/terrain", &json!({"map": request["map"]}))
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    let t: Value = r.json().await.unwrap();
    let problem = serde_json::from_value::<PlanRequest>(request)
        .unwrap()
        .parse(&Limits::default())
        .unwrap();
    let map = &problem.map;
    assert_eq!(
        (
            t["width"].as_u64(),
            t["height"].as_u64(),
            t["layers"].as_u64()
        ),
        (
            Some(map.width() as u64),
            Some(map.height() as u64),
            Some(map.layers() as u64)
        )
    );
    assert_eq!(t["cell_size_m"].as_f64(), Some(map.cell_size()));
    assert_eq!(t["datum_m"].as_f64(), Some(map.datum()));
    // serde_json reads decimals back to within an ulp or so, not always exactly.
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    let elevation: Vec<f64> = serde_json::from_value(t["elevation_m"].clone()).unwrap();
    assert_eq!(elevation.len(), map.width() * map.height());
    let worst = elevation
        .iter()
        .zip(map.elevation())
        .position(|(a, b)| !close(*a, *b));
    assert_eq!(worst, None, "the served grid differs from the planner's");
    let lo = map
        .elevation()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(close(t["min_m"].as_f64().unwrap(), lo));
    assert!(close(t["max_m"].as_f64().unwrap(), map.max_elevation()));
    assert_eq!(t["ground_m"], json!([]));
    assert_eq!(t["origin"]["lat"], json!(40.3325));
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_ground_under_the_path_reproduces_the_plans_flight_level_report() {
    let app = spawn_app().await;
    let request = example();
    let r = app.post_json("/v1/plan", &request).await;
    assert_eq!(r.status(), StatusCode::OK);
    let plan: Value = r.json().await.unwrap();
    let path: Vec<[f64; 3]> = serde_json::from_value(plan["path"].clone()).unwrap();
    let points: Vec<[f64; 2]> = path.iter().map(|p| [p[0], p[1]]).collect();
    let r = app
        .post_json(
            "/v1/terrain",
            &json!({"map": request["map"], "points": points}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    let t: Value = r.json().await.unwrap();
    let ground: Vec<f64> = serde_json::from_value(t["ground_m"].clone()).unwrap();
    assert_eq!(ground.len(), path.len());
    // What the viewer's profile shows: z, ground, and z − ground − L_w.
    let level = plan["flight_level"]["target_m"].as_f64().unwrap();
    let errors: Vec<f64> = path
        .iter()
        .zip(&ground)
        .map(|(p, g)| p[2] - g - level)
        .collect();
    let n = errors.len() as f64;
    let mean = errors.iter().map(|e| e.abs()).sum::<f64>() / n;
    let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let clearance = path
        .iter()
        .zip(&ground)
        .map(|(p, g)| p[2] - g)
        .fold(f64::INFINITY, f64::min);
    let report = &plan["flight_level"];
    approx::assert_relative_eq!(
        mean,
        report["mean_abs_error_m"].as_f64().unwrap(),
        max_relative = 1e-9
    );
    approx::assert_relative_eq!(
        max,
        report["max_abs_error_m"].as_f64().unwrap(),
        max_relative = 1e-9
    );
    approx::assert_relative_eq!(
        clearance,
        report["min_clearance_m"].as_f64().unwrap(),
        max_relative = 1e-9
    );
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_terrain_request_is_422_with_the_pointer_of_the_field() {
    let app = spawn_app().await;
    let cases = [
        (
            json!({"map": {"width": 3, "height": 3, "layers": 4, "cell_size_m": 10.0, "elevation_m": [1.0, 2.0]}}),
            "/map/elevation_m",
        ),
        (
            json!({"map": {"synthetic": {"width": 1}}}),
            "/map/synthetic/width",
        ),
        (json!({"map": {}}), "/map"),
        (
            json!({"map": {"synthetic": {}}, "area": {"polygon": []}}),
            "/area",
        ),
        (
            json!({"map": {"synthetic": {}}, "points": [["east", 2.0]]}),
            "/points/0/0",
        ),
    ];
    for (body, pointer) in cases {
        let p = problem(
            app.post_json("/v1/terrain", &body).await,
            422,
            "invalid-request",
        )
        .await;
        let got = p["errors"][0]["pointer"].as_str().unwrap_or("");
        assert!(got.starts_with(pointer), "{body}: {p}");
    }
    let r = app
        .client
        .post(app.url("/v1/terrain"))
        .header(CONTENT_TYPE, "text/plain")
        .body("{}")
        .send()
        .await
        .unwrap();
    problem(r, 415, "unsupported-media-type").await;
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn more_terrain_points_than_the_limit_are_422() {
    let app = spawn_app().await;
    let n = fm2cover::api::terrain::MAX_POINTS + 1;
    let body = format!(
        "{{\"map\": {{\"synthetic\": {{}}}}, \"points\": [{}[0, 0]]}}",
        "[0, 0],".repeat(n - 1)
    );
    let p = problem(
        app.post_text("/v1/terrain", &body).await,
        422,
        "invalid-request",
    )
    .await;
    assert_eq!(p["errors"][0]["pointer"], "/points", "{p}");
    app.stop().await.unwrap();
}
