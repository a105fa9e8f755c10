//! Hostile and careless clients against the service: a small request that
//! declares a huge grid, error documents that would echo a huge name, slow and
//! stalled connections, and bodies read at once past their budget. Each is answered
//! (or closed) within its bound, and the process lives on.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use fm2cover::config::Config;
use fm2cover::replan::{PositionSpec, ReplanRequest};
use reqwest::header::CONTENT_TYPE;
use serde_json::{json, Value};

use crate::api::{spawn_app_with, TestApp};
use crate::shutdown::{serve, Server};

/// An ESRI grid whose header declares 999 999 × 999 999 cells (8 TB of values)
/// and whose body holds one value.
pub(crate) const TRILLION_CELLS: &str =
    "ncols 999999\nnrows 999999\nxllcorner 0\nyllcorner 0\ncellsize 1\n5";

/// A replan request (valid but for its map) with `map`.
fn replan_with(map: Value) -> Value {
    let example = fm2cover::examples::paper();
    let request = ReplanRequest {
        map: example.map,
        area: example.area,
        params: example.params,
        alpha_deg: 30.0,
        position: PositionSpec::Local([100.0, 100.0, 30.0]),
        progress_m: None,
        obstacles: vec![],
        plan_id: None,
        clearance_m: None,
        max_offset_m: None,
        old_path: None,
        cover_missed: None,
        no_fly: Vec::new(),
    };
    let mut v = serde_json::to_value(request).unwrap();
    v["map"] = map;
    v
}

/// Poll a job until it ends; its final view.
async fn job_outcome(server: &Server, id: &str) -> Value {
    let t = Instant::now();
    loop {
        let v: Value = server
            .get(&format!("/v1/jobs/{id}"))
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        if !["queued", "running"].contains(&v["status"].as_str().unwrap_or("")) {
            return v;
        }
        assert!(t.elapsed() < Duration::from_secs(20), "{v}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_grid_declaring_a_trillion_cells_is_422_on_every_route_and_the_process_lives() {
    let mut server = serve(&[]).await;
    let map = json!({"esri_ascii": TRILLION_CELLS});
    let plan = json!({"map": map, "area": {"polygon": [[1, 1], [5, 1], [5, 5]]},
                      "params": {"band_spacing_m": 2}});
    let routes = [
        ("/v1/terrain", json!({ "map": map })),
        ("/v1/plan", plan.clone()),
        ("/v1/zigzag", plan.clone()),
        ("/v1/replan", replan_with(map.clone())),
        ("/v1/jobs", plan),
    ];
    for (path, body) in routes {
        let r = server.post(path, &body).await.unwrap_or_else(|e| {
            panic!("{path}: {e}\n{}", server.log());
        });
        let status = r.status().as_u16();
        let problem: Value = if status == 202 {
            let id = r.json::<Value>().await.unwrap()["id"]
                .as_str()
                .unwrap()
                .to_string();
            let done = job_outcome(&server, &id).await;
            assert_eq!(done["status"], "failed", "{done}");
            done["error"].clone()
        } else {
            assert_eq!(
                r.headers()[CONTENT_TYPE],
                "application/problem+json",
                "{path}"
            );
            r.json().await.unwrap()
        };
        assert_eq!(problem["status"], 422, "{path}: {problem}");
        assert_eq!(problem["errors"][0]["pointer"], "/map/esri_ascii", "{path}");
        let message = problem["errors"][0]["message"].as_str().unwrap();
        assert!(message.contains("size limit"), "{path}: {message}");
    }
    assert!(
        server.child.try_wait().unwrap().is_none(),
        "{}",
        server.log()
    );
    assert_eq!(server.get("/healthz").await.unwrap().status(), 200);
    server.sigterm();
    assert!(server.exit(Duration::from_secs(10)).await.success());
}

#[test]
fn the_command_line_refuses_a_grid_declaring_a_trillion_cells() {
    let body = json!({"map": {"esri_ascii": TRILLION_CELLS},
                      "area": {"polygon": [[1, 1], [5, 1], [5, 5]]}});
    let mut child = Command::new(env!("CARGO_BIN_EXE_fm2cover"))
        .args(["plan", "--request", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(body.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Exit 2 (an invalid request), not a signal.
    assert_eq!(out.status.code(), Some(2), "{:?}: {stderr}", out.status);
    assert!(stderr.contains("size limit"), "{stderr}");
}

/// The service with a small body limit and budget, and the given timeouts.
async fn small_app(concurrent: usize, body_timeout: Duration) -> TestApp {
    spawn_app_with(Config {
        workers: Some(1),
        body_limit: 8 * 1024 * 1024,
        max_concurrent_bodies: concurrent,
        body_timeout,
        ..Config::default()
    })
    .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_five_megabyte_unknown_field_name_gets_a_problem_of_a_few_kilobytes() {
    let app = small_app(4, Duration::from_secs(60)).await;
    let name = "k".repeat(5_000_000);
    for path in [
        "/v1/plan",
        "/v1/zigzag",
        "/v1/jobs",
        "/v1/terrain",
        "/v1/replan",
    ] {
        let r = app.post_text(path, &format!(r#"{{"{name}": 1}}"#)).await;
        assert_eq!(r.status(), 422, "{path}");
        let text = r.text().await.unwrap();
        assert!(text.len() < 4096, "{path}: {} bytes", text.len());
        let p: Value = serde_json::from_str(&text).unwrap();
        let pointer = p["errors"][0]["pointer"].as_str().unwrap();
        assert!(
            pointer.starts_with("/kkkk") && pointer.ends_with('…'),
            "{p}"
        );
    }
    app.stop().await.unwrap();
}

/// Write a request head (and `body`) on a raw connection.
fn raw(addr: SocketAddr, head: &str, body: &[u8]) -> TcpStream {
    let mut s = TcpStream::connect(addr).unwrap();
    s.write_all(head.as_bytes()).unwrap();
    s.write_all(body).unwrap();
    s
}

/// Read until the peer closes (or `limit` passes); what was read and when it closed.
fn read_until_closed(s: &mut TcpStream, limit: Duration) -> (String, Duration) {
    let t = Instant::now();
    s.set_read_timeout(Some(limit)).unwrap();
    let mut got = Vec::new();
    let mut buf = [0; 4096];
    loop {
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => break,
            Err(e) => panic!("not closed after {:?}: {e}", t.elapsed()),
        }
    }
    (String::from_utf8_lossy(&got).to_string(), t.elapsed())
}

/// POST `body` as JSON on a raw connection, writing on one thread while the answer
/// is read on another (a refusal may come before the body is all sent); the
/// answer's head and body.
async fn post_raw(addr: SocketAddr, path: &str, body: String) -> (String, String) {
    let head = format!(
        "POST {path} HTTP/1.1\r\nHost: fm2cover\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let answer = tokio::task::spawn_blocking(move || {
        let mut s = TcpStream::connect(addr).unwrap();
        let mut w = s.try_clone().unwrap();
        let writer = std::thread::spawn(move || {
            let _ = w
                .write_all(head.as_bytes())
                .and_then(|()| w.write_all(body.as_bytes()));
        });
        let (text, _) = read_until_closed(&mut s, Duration::from_secs(20));
        let _ = writer.join();
        text
    })
    .await
    .unwrap();
    match answer.split_once("\r\n\r\n") {
        Some((head, body)) => (head.to_string(), body.to_string()),
        None => (answer, String::new()),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bodies_past_the_budget_are_503_with_retry_after_and_the_budget_comes_back() {
    // A budget of one 8 MiB body.
    let app = small_app(1, Duration::from_secs(60)).await;
    let addr = app.addr;
    // 6 MB of a body that is never finished: it holds its share meanwhile.
    let head = "POST /v1/plan HTTP/1.1\r\nHost: fm2cover\r\nContent-Type: application/json\r\nContent-Length: 8000000\r\n\r\n";
    let stalled = tokio::task::spawn_blocking(move || raw(addr, head, &vec![b' '; 6_000_000]))
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let padded = format!("{}{}", " ".repeat(4_000_000), json!({"map": {}}));
    let (head, body) = post_raw(addr, "/v1/plan", padded.clone()).await;
    assert!(head.starts_with("HTTP/1.1 503"), "{head}");
    assert!(
        head.to_ascii_lowercase().contains("retry-after: 1"),
        "{head}"
    );
    let p: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(p["type"], "urn:fm2cover:problem:bodies-busy", "{p}");
    // Small bodies still pass beside it.
    let r = app.post_text("/v1/plan", r#"{"map": {}}"#).await;
    assert_eq!(r.status(), 422);
    // Once the stalled body's connection is gone, the large one is read.
    drop(stalled);
    let t = Instant::now();
    loop {
        let (head, _) = post_raw(addr, "/v1/plan", padded.clone()).await;
        if head.starts_with("HTTP/1.1 422") {
            break;
        }
        assert!(head.starts_with("HTTP/1.1 503"), "{head}");
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "the budget stayed taken"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    app.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_body_at_one_byte_a_second_gets_408_within_the_body_timeout() {
    let server = serve(&["--body-timeout", "1500ms"]).await;
    let addr = server.addr;
    let t = Instant::now();
    let answer = tokio::task::spawn_blocking(move || {
        let head = "POST /v1/plan HTTP/1.1\r\nHost: fm2cover\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n";
        let mut s = raw(addr, head, b"{");
        let mut w = s.try_clone().unwrap();
        let drip = std::thread::spawn(move || {
            for _ in 0..10 {
                std::thread::sleep(Duration::from_secs(1));
                if w.write_all(b" ").is_err() {
                    break;
                }
            }
        });
        let got = read_until_closed(&mut s, Duration::from_secs(10));
        drop(drip);
        got
    })
    .await
    .unwrap();
    let took = t.elapsed();
    let (text, _) = answer;
    assert!(text.starts_with("HTTP/1.1 408"), "{text}");
    assert!(text.contains("application/problem+json"), "{text}");
    assert!(text.contains("urn:fm2cover:problem:body-timeout"), "{text}");
    assert!(took < Duration::from_millis(2500), "{took:?}");
    assert!(took >= Duration::from_millis(1400), "{took:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn half_a_header_is_closed_after_the_header_timeout() {
    let server = serve(&["--header-timeout", "700ms", "--idle-timeout", "30s"]).await;
    let addr = server.addr;
    let (text, took) = tokio::task::spawn_blocking(move || {
        let mut s = raw(addr, "GET /healthz HTTP/1.1\r\nHost: fm2cover\r\n", b"");
        read_until_closed(&mut s, Duration::from_secs(10))
    })
    .await
    .unwrap();
    assert!(!text.contains("200 OK"), "{text}");
    assert!(took >= Duration::from_millis(600), "{took:?}");
    assert!(took < Duration::from_millis(1700), "{took:?}");
    // A connection that sends nothing at all is closed the same way.
    let (_, took) = tokio::task::spawn_blocking(move || {
        let mut s = TcpStream::connect(addr).unwrap();
        read_until_closed(&mut s, Duration::from_secs(10))
    })
    .await
    .unwrap();
    assert!(took < Duration::from_millis(1700), "{took:?}");
    assert_eq!(server.get("/healthz").await.unwrap().status(), 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idle_keep_alive_connection_is_closed_after_the_idle_timeout_not_the_header_one() {
    let server = serve(&["--header-timeout", "300ms", "--idle-timeout", "1500ms"]).await;
    let addr = server.addr;
    let (text, took) = tokio::task::spawn_blocking(move || {
        let mut s = raw(addr, "GET /healthz HTTP/1.1\r\nHost: fm2cover\r\n\r\n", b"");
        // The answer comes at once; the connection stays open, idle.
        let mut buf = [0; 4096];
        let n = s.read(&mut buf).unwrap();
        let first = String::from_utf8_lossy(&buf[..n]).to_string();
        assert!(first.starts_with("HTTP/1.1 200"), "{first}");
        read_until_closed(&mut s, Duration::from_secs(10))
    })
    .await
    .unwrap();
    assert_eq!(text, "", "nothing more is sent");
    assert!(took >= Duration::from_millis(1300), "{took:?}");
    assert!(took < Duration::from_millis(2500), "{took:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_hundred_slowloris_and_eight_hundred_idle_connections_are_all_closed() {
    let server = serve(&["--header-timeout", "1s", "--idle-timeout", "1s"]).await;
    let addr = server.addr;
    let t = Instant::now();
    let mut open: Vec<TcpStream> = (0..200)
        .map(|i| {
            raw(
                addr,
                &format!("GET /healthz?{i} HTTP/1.1\r\nHost: x\r\n"),
                b"",
            )
        })
        .collect();
    // (Fewer than the listen backlog of 1024, so that none waits to be accepted.)
    open.extend((0..800).map(|_| TcpStream::connect(addr).unwrap()));
    // Meanwhile the service answers.
    assert_eq!(server.get("/healthz").await.unwrap().status(), 200);
    let closed: Vec<Duration> = tokio::task::spawn_blocking(move || {
        open.iter_mut()
            .map(|s| {
                read_until_closed(s, Duration::from_secs(10));
                t.elapsed()
            })
            .collect()
    })
    .await
    .unwrap();
    // None before its timeout; all closed (within generous slack for a machine
    // busy with other tests: without the timeouts they stay open for good).
    let first = closed.iter().min().unwrap();
    let last = closed.iter().max().unwrap();
    assert!(*first >= Duration::from_millis(900), "{first:?}");
    assert!(*last < Duration::from_secs(10), "{first:?} to {last:?}");
}
