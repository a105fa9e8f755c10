//! Who gets in: the bearer token on every /v1 route of the document,
//! health and readiness always open, metrics open unless asked otherwise, CORS for
//! the configured origins only, and body and cell limits before the body is read.

use std::io::{Read, Write};
use std::time::Duration;

use fm2cover::config::Config;
use reqwest::header::{AUTHORIZATION, CONTENT_TYPE, ORIGIN};
use reqwest::{Method, StatusCode};
use serde_json::{json, Value};

use crate::api::{grid_request, problem, spawn_app_with, TestApp};

const TOKEN: &str = "t0ken-for-tests";

/// Every (method, path) of the committed document under /v1, with ids filled in.
fn v1_operations() -> Vec<(Method, String)> {
    let spec: Value = serde_json::from_str(&fm2cover::api::openapi::openapi_json()).unwrap();
    let mut out = Vec::new();
    for (path, item) in spec["paths"].as_object().unwrap() {
        if !path.starts_with("/v1/") {
            continue;
        }
        let concrete = path
            .replace("{id}", &uuid::Uuid::new_v4().to_string())
            .replace("{name}", "paper");
        for method in item.as_object().unwrap().keys() {
            out.push((method.to_uppercase().parse().unwrap(), concrete.clone()));
        }
    }
    out
}

async fn call(
    app: &TestApp,
    method: &Method,
    path: &str,
    token: Option<&str>,
) -> reqwest::Response {
    let mut r = app
        .client
        .request(method.clone(), app.url(path))
        .header(CONTENT_TYPE, "application/json")
        .body(grid_request().to_string());
    if let Some(t) = token {
        r = r.header(AUTHORIZATION, format!("Bearer {t}"));
    }
    r.send().await.unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_a_token_every_v1_route_of_the_document_needs_it_and_health_stays_open() {
    let app = spawn_app_with(Config {
        token: Some(TOKEN.into()),
        ..Config::default()
    })
    .await;
    let operations = v1_operations();
    assert!(operations.len() >= 7, "{operations:?}");
    for (method, path) in &operations {
        for token in [None, Some("wrong"), Some("")] {
            let r = call(&app, method, path, token).await;
            assert_eq!(
                r.status(),
                StatusCode::UNAUTHORIZED,
                "{method} {path} {token:?}"
            );
            problem(r, 401, "unauthorized").await;
        }
        let r = call(&app, method, path, Some(TOKEN)).await;
        assert_ne!(r.status(), StatusCode::UNAUTHORIZED, "{method} {path}");
        // `bearer` in any case, as RFC 6750 allows.
        let r = app
            .client
            .request(method.clone(), app.url(path))
            .header(AUTHORIZATION, format!("bearer {TOKEN}"))
            .send()
            .await
            .unwrap();
        assert_ne!(r.status(), StatusCode::UNAUTHORIZED, "{method} {path}");
    }
    // A route the document does not know is 404, token or not.
    let r = call(&app, &Method::GET, "/v1/nothing-here", None).await;
    assert_eq!(r.status(), StatusCode::NOT_FOUND);
    for open in ["/healthz", "/readyz", "/metrics", "/openapi.json"] {
        assert_eq!(app.get(open).await.status(), StatusCode::OK, "{open}");
    }
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_need_the_token_when_configured_and_health_still_does_not() {
    let app = spawn_app_with(Config {
        token: Some(TOKEN.into()),
        metrics_need_token: true,
        ..Config::default()
    })
    .await;
    problem(app.get("/metrics").await, 401, "unauthorized").await;
    let r = call(&app, &Method::GET, "/metrics", Some(TOKEN)).await;
    assert_eq!(r.status(), StatusCode::OK);
    assert!(r.text().await.unwrap().contains("fm2cover_"));
    for open in ["/healthz", "/readyz"] {
        assert_eq!(app.get(open).await.status(), StatusCode::OK, "{open}");
    }
    app.stop().await.unwrap();
}

async fn preflight(app: &TestApp, origin: &str) -> reqwest::Response {
    app.client
        .request(Method::OPTIONS, app.url("/v1/plan"))
        .header(ORIGIN, origin)
        .header("access-control-request-method", "POST")
        .header(
            "access-control-request-headers",
            "content-type, authorization",
        )
        .send()
        .await
        .unwrap()
}

const ALLOW_ORIGIN: &str = "access-control-allow-origin";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cors_answers_the_configured_origins_only() {
    let allowed = "https://console.fleet.example";
    let app = spawn_app_with(Config {
        token: Some(TOKEN.into()),
        cors_origins: vec![allowed.into(), "http://localhost:5173".into()],
        ..Config::default()
    })
    .await;
    // A preflight needs no token (browsers send none), and names the origin back.
    let r = preflight(&app, allowed).await;
    assert!(r.status().is_success(), "{}", r.status());
    assert_eq!(r.headers()[ALLOW_ORIGIN], allowed);
    let methods = r.headers()["access-control-allow-methods"]
        .to_str()
        .unwrap();
    assert!(methods.contains("POST"), "{methods}");
    // The actual request, from the allowed origin.
    let r = app
        .client
        .get(app.url("/healthz"))
        .header(ORIGIN, allowed)
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()[ALLOW_ORIGIN], allowed);
    // Any other origin gets no CORS header, on a preflight or a request.
    for other in [
        "https://evil.example",
        "https://console.fleet.example.evil",
        "null",
    ] {
        let r = preflight(&app, other).await;
        assert!(r.headers().get(ALLOW_ORIGIN).is_none(), "{other}");
        let r = app
            .client
            .get(app.url("/healthz"))
            .header(ORIGIN, other)
            .send()
            .await
            .unwrap();
        assert!(r.headers().get(ALLOW_ORIGIN).is_none(), "{other}");
    }
    app.stop().await.unwrap();
    // No origins configured: no CORS headers at all.
    let app = spawn_app_with(Config::default()).await;
    let r = preflight(&app, allowed).await;
    assert!(r.headers().get(ALLOW_ORIGIN).is_none());
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_declared_body_over_the_limit_is_refused_before_a_byte_of_it_is_sent() {
    let app = spawn_app_with(Config {
        body_limit: 1024 * 1024,
        ..Config::default()
    })
    .await;
    // Headers only: a server that waited for the 100 MB body would never answer.
    let addr = app.addr;
    let answer = tokio::task::spawn_blocking(move || {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        write!(
            s,
            "POST /v1/jobs HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: 100000000\r\n\r\n"
        )
        .unwrap();
        let mut buf = [0u8; 4096];
        let n = s.read(&mut buf).expect("an answer without the body");
        String::from_utf8_lossy(&buf[..n]).to_string()
    })
    .await
    .unwrap();
    assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");
    assert!(answer.contains("application/problem+json"), "{answer}");
    assert!(answer.contains("1048576"), "{answer}");
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_grid_over_the_cell_limit_is_refused_before_its_values_are_read() {
    let app = spawn_app_with(Config {
        max_cells: 1_000_000,
        ..Config::default()
    })
    .await;
    // Declared 1000 × 1000 × 40; its values are not even there. A job would
    // otherwise be accepted (202) and fail later: the sizes are checked first.
    let mut v = grid_request();
    v["map"]["width"] = json!(1000);
    v["map"]["height"] = json!(1000);
    v["map"]["layers"] = json!(40);
    let p = problem(app.post_json("/v1/jobs", &v).await, 422, "invalid-request").await;
    assert_eq!(p["errors"][0]["pointer"], "/map", "{p}");
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("limit"),
        "{p}"
    );
    app.stop().await.unwrap();
}
