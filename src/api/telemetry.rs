//! Prometheus metrics: the process-wide recorder, per-request counters and the
//! plan-stage histograms.

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use axum::extract::{MatchedPath, Request};
use axum::middleware::Next;
use axum::response::Response;
use metrics_exporter_prometheus::{Matcher, PrometheusBuilder, PrometheusHandle};

use crate::plan::Timings;

/// Histogram buckets in seconds: from a millisecond (a zigzag) to ten minutes (a
/// large FM² grid).
const BUCKETS_S: &[f64] = &[
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0,
    120.0, 300.0, 600.0,
];

/// Buckets of one Redis command's time (`fm2cover_redis_seconds`): loopback
/// answers in tens of microseconds, a 5 MB result in tens of milliseconds.
const REDIS_BUCKETS_S: &[f64] = &[
    0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1.0,
];

/// The process-wide Prometheus recorder: installed on first use, once, so that
/// several services in one process (the tests) share it.
pub fn prometheus() -> &'static PrometheusHandle {
    static HANDLE: OnceLock<PrometheusHandle> = OnceLock::new();
    HANDLE.get_or_init(|| {
        let builder = PrometheusBuilder::new()
            .set_buckets(BUCKETS_S)
            .and_then(|b| {
                b.set_buckets_for_metric(
                    Matcher::Full("fm2cover_redis_seconds".into()),
                    REDIS_BUCKETS_S,
                )
            })
            .expect("the bucket lists are not empty");
        let handle = match builder.install_recorder() {
            Ok(h) => h,
            Err(e) => {
                tracing::warn!(error = %e, "another metrics recorder is installed; /metrics stays empty");
                PrometheusBuilder::new().build_recorder().handle()
            }
        };
        let upkeep = handle.clone();
        // Drains histogram samples even when nobody scrapes.
        let _ = std::thread::Builder::new()
            .name("fm2cover-metrics".into())
            .spawn(move || loop {
                std::thread::sleep(Duration::from_secs(5));
                upkeep.run_upkeep();
            });
        handle
    })
}

/// Count each request by route template and status, and time it.
pub async fn track(req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let method = req.method().as_str().to_string();
    let t = Instant::now();
    let response = next.run(req).await;
    let status = response.status().as_u16().to_string();
    metrics::counter!("http_requests_total", "method" => method.clone(), "route" => route.clone(), "status" => status)
        .increment(1);
    metrics::histogram!("http_request_duration_seconds", "method" => method, "route" => route)
        .record(t.elapsed());
    response
}

/// Record a finished plan's stage timings (`kind`: plan or zigzag).
pub fn record_timings(kind: &'static str, t: &Timings) {
    let stages: &[(&'static str, f64)] = if kind == "zigzag" {
        &[
            ("validate", t.validate),
            ("de", t.de),
            ("metrics", t.metrics),
            ("total", t.total),
        ]
    } else {
        &[
            ("validate", t.validate),
            ("de", t.de),
            ("fm2", t.fm2),
            ("velocity", t.velocity),
            ("flight_level", t.flight_level),
            ("arrival", t.arrival),
            ("descent", t.descent),
            ("metrics", t.metrics),
            ("total", t.total),
        ]
    };
    for &(stage, ms) in stages {
        metrics::histogram!("fm2cover_plan_stage_seconds", "kind" => kind, "stage" => stage)
            .record(ms / 1e3);
    }
}
