//! Examples, liveness, readiness and metrics.

use std::sync::atomic::Ordering;
use std::time::Duration;

use axum::extract::{Path, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::error::{ApiError, Problem};
use super::telemetry::prometheus;
use super::AppState;
use crate::examples;
use crate::request::PlanRequest;

/// Names of the built-in examples.
// For the document only: the handler takes any string, 404 for an unknown one.
#[derive(ToSchema)]
#[schema(rename_all = "lowercase")]
pub enum ExampleName {
    /// The paper-like 118 × 87 × 40 scenario.
    Paper,
}

/// A ready request body (`paper`: the built-in paper-like scenario).
#[utoipa::path(
    get, path = "/v1/examples/{name}", tag = "examples",
    params(("name" = inline(ExampleName), Path, description = "The example's name: paper")),
    responses(
        (status = 200, description = "A request body for /v1/plan or /v1/jobs", body = PlanRequest),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such example", body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
pub async fn example(
    name: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Json<PlanRequest>, ApiError> {
    let name = name.map(|Path(n)| n).unwrap_or_default();
    examples::example(&name).map(Json).ok_or_else(|| {
        ApiError::NotFound(format!(
            "no example {:?}; known: {}",
            name.chars().take(64).collect::<String>(),
            examples::NAMES.join(", ")
        ))
    })
}

/// Liveness.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// `ok`.
    pub status: String,
}

/// The process is up.
#[utoipa::path(get, path = "/healthz", tag = "operations",
    responses((status = 200, description = "Alive", body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: "ok".into(),
    })
}

/// Readiness and load.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct Readiness {
    /// `ready`; `shutting_down`; `workers_stuck` when every worker has been
    /// running one plan for longer than the job time limit plus one second (a plan
    /// that did not stop at its deadline), so that no new plan could start; or
    /// `store_unavailable` when a shared job store (Redis) cannot be reached.
    pub status: String,
    /// Planning worker threads.
    pub workers: usize,
    /// Plans running now.
    pub running: usize,
    /// Workers running one plan for longer than the job time limit plus one second.
    pub stuck: usize,
    /// Plans waiting for a worker.
    pub queue_depth: usize,
    /// Plans that may wait; beyond, 429.
    pub queue_capacity: usize,
}

/// Whether the service takes plans, with its queue depth and workers.
#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses(
        (status = 200, description = "Ready", body = Readiness),
        (status = 503, description = "Shutting down (`status: shutting_down`), or every worker \
            stuck in a plan past the job time limit plus one second (`status: workers_stuck`), \
            or the shared job store unreachable (`status: store_unavailable`)",
            body = Readiness),
    ))]
pub async fn readyz(State(app): State<AppState>) -> Response {
    let pool = app.jobs.pool();
    let shutting_down = app.shutting_down.load(Ordering::SeqCst) || pool.is_closed();
    let stuck = pool.busy_longer_than(app.jobs.settings().time_limit + STUCK_AFTER_DEADLINE);
    let status = if shutting_down {
        "shutting_down"
    } else if stuck >= pool.workers() {
        "workers_stuck"
    } else if let Err(e) = app.jobs.check_store() {
        tracing::warn!(error = %e, "not ready: the job store cannot be reached");
        "store_unavailable"
    } else {
        "ready"
    };
    let body = Readiness {
        status: status.into(),
        workers: pool.workers(),
        running: pool.running(),
        stuck,
        queue_depth: pool.queue_depth(),
        queue_capacity: pool.capacity(),
    };
    let code = if status == "ready" {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (code, Json(body)).into_response()
}

/// How long past the job time limit a plan may take to reach its next checkpoint
/// before its worker counts as stuck (DECISIONS: "A stuck worker").
const STUCK_AFTER_DEADLINE: Duration = Duration::from_secs(1);

/// Prometheus text: requests by route and status, plan stage durations, queue
/// depth, jobs by status (with Redis: across every replica, `queued` being the
/// shared queue's length), and with Redis this replica's jobs in flight, claims,
/// re-deliveries, lease losses and command latency.
#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses((status = 200, description = "Prometheus text exposition format", body = String, content_type = "text/plain")))]
pub async fn metrics(State(app): State<AppState>) -> Response {
    // Gauges from this service's own state, set at scrape time.
    let pool = app.jobs.pool();
    metrics::gauge!("fm2cover_queue_depth").set(pool.queue_depth() as f64);
    metrics::gauge!("fm2cover_workers_busy").set(pool.running() as f64);
    metrics::gauge!("fm2cover_workers").set(pool.workers() as f64);
    for (status, n) in app.jobs.counts() {
        metrics::gauge!("fm2cover_jobs", "status" => status.as_str()).set(n as f64);
    }
    (
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/plain; version=0.0.4; charset=utf-8"),
        )],
        prometheus().render(),
    )
        .into_response()
}
