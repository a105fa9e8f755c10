//! `/v1/plan` and `/v1/zigzag`: planned on the same bounded pool, answered when done.

use std::sync::Arc;

use axum::extract::State;
use axum::response::Response;

use super::error::{ApiError, Problem};
use super::extract::{MissionQuery, PlanJson};
use super::format::render;
use super::jobs::check;
use super::telemetry::record_timings;
use super::AppState;
use crate::export::Format;
use crate::jobs::RunError;
use crate::plan::{plan, plan_zigzag, PlanResult, ZigzagResult};
use crate::request::PlanRequest;

impl From<RunError> for ApiError {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Rejected(r) => r.into(),
            RunError::OverBudget(o) => o.into(),
            RunError::Failed(f) => f.into(),
            RunError::Cancelled => Self::ShuttingDown,
        }
    }
}

/// Plan and answer when done (for curl and small maps; large maps: `/v1/jobs`).
#[utoipa::path(
    post, path = "/v1/plan", tag = "plans",
    request_body(content = PlanRequest, content_type = "application/json"),
    params(("format" = Option<String>, Query, description = "json (default), geojson, qgc, wpl or kml; overrides Accept"), ("altitude_frame" = Option<String>, Query, description = "mission files: absolute (AMSL, default) or relative (to home)"), ("firmware" = Option<String>, Query, description = "mission files: px4 (default), ardupilot or generic")),
    responses(
        (status = 200, description = "The plan", content(
            (PlanResult = "application/json"),
            (Object = "application/geo+json"),
        )),
        (status = 400, description = "Malformed JSON or unknown format", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body did not arrive within the body timeout", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body over the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Body not application/json, or compressed (only the identity Content-Encoding is read)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid values (with pointers), no feasible path, or over the time limit", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Queue full, or the memory budget held by other plans; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
        (status = 503, description = "Shutting down, or too many bodies being read at once; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
pub async fn post_plan(
    State(app): State<AppState>,
    format: Format,
    MissionQuery(mission): MissionQuery,
    PlanJson(request): PlanJson,
) -> Result<Response, ApiError> {
    let limits = app.limits;
    let checked = check(&app, request, true).await?;
    let bytes = checked.bytes;
    let result: PlanResult = app
        .jobs
        .run(bytes, move |control| {
            let mut result = plan(&checked.mission, &limits, control)?;
            result.timings_ms.add_validate(checked.validate_ms);
            record_timings("plan", &result.timings_ms);
            Ok(result)
        })
        .await?;
    render(&app, Arc::new(result), format, mission).await
}

/// Differential Evolution and the zigzag only (no FM²): α, cost, zigzag, statistics.
#[utoipa::path(
    post, path = "/v1/zigzag", tag = "plans",
    request_body(content = PlanRequest, content_type = "application/json"),
    params(("format" = Option<String>, Query, description = "json (default), geojson, qgc, wpl or kml; overrides Accept"), ("altitude_frame" = Option<String>, Query, description = "mission files: absolute (AMSL, default) or relative (to home)"), ("firmware" = Option<String>, Query, description = "mission files: px4 (default), ardupilot or generic")),
    responses(
        (status = 200, description = "The zigzag", content(
            (ZigzagResult = "application/json"),
            (Object = "application/geo+json"),
        )),
        (status = 400, description = "Malformed JSON or unknown format", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body did not arrive within the body timeout", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body over the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Body not application/json, or compressed (only the identity Content-Encoding is read)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid values (with pointers)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Queue full, or the memory budget held by other plans; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
        (status = 503, description = "Shutting down, or too many bodies being read at once; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
pub async fn post_zigzag(
    State(app): State<AppState>,
    format: Format,
    MissionQuery(mission): MissionQuery,
    PlanJson(request): PlanJson,
) -> Result<Response, ApiError> {
    let checked = check(&app, request, false).await?;
    let bytes = checked.bytes;
    let result: ZigzagResult = app
        .jobs
        .run(bytes, move |control| {
            let mut r = plan_zigzag(&checked.mission, control)?;
            r.timings_ms.add_validate(checked.validate_ms);
            record_timings("zigzag", &r.timings_ms);
            Ok(r)
        })
        .await?;
    render(&app, Arc::new(result), format, mission).await
}
