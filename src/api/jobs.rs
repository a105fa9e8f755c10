//! `/v1/jobs`: queue a plan, follow it, fetch its result, cancel it.

use std::sync::Arc;

use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use uuid::Uuid;

use super::error::{ApiError, Problem};
use super::extract::{JobId, MissionQuery, PlanJson};
use super::format::render;
use super::telemetry::record_timings;
use super::AppState;
use crate::control::Control;
use crate::export::Format;
use crate::jobs::{budget, rfc3339, Deletion, JobInput, JobSnapshot, JobStatus, Planned, Progress};
use crate::plan::{plan, validate, PlanResult};
use crate::request::{Mission, PlanRequest};

/// A queued job.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct JobAccepted {
    /// The job's id.
    pub id: Uuid,
    /// `queued`.
    #[schema(value_type = JobStatus)]
    pub status: String,
    /// The replica that took the job (also in the X-Fm2cover-Replica header): with
    /// the memory backend jobs live in its memory, so follow-up requests must reach
    /// it; with Redis any replica serves them.
    pub replica: String,
}

/// A job's state.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobView {
    /// The job's id.
    pub id: Uuid,
    /// queued, running, succeeded, failed or cancelled.
    pub status: JobStatus,
    /// The stage reached and how far into it.
    pub progress: Progress,
    /// A cancel was asked for (a running job stops at its next checkpoint).
    pub cancel_requested: bool,
    /// Why the job failed: a problem document, as an immediate answer would have been.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<Problem>,
    /// When the job was submitted (RFC 3339, UTC).
    pub created_at: String,
    /// When a worker took it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub started_at: Option<String>,
    /// When it finished.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub finished_at: Option<String>,
    /// Where the result is, once the job has succeeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result: Option<String>,
    /// The replica that answered (with the memory backend, the one holding the job).
    pub replica: String,
}

impl JobView {
    /// The view of `s`, held by `replica`.
    fn new(s: JobSnapshot, replica: &str) -> Self {
        Self {
            id: s.id,
            status: s.status,
            progress: s.progress,
            cancel_requested: s.cancel_requested,
            error: s.failure.map(|f| ApiError::from(f).problem()),
            created_at: rfc3339(s.created_at),
            started_at: s.started_at.map(rfc3339),
            finished_at: s.finished_at.map(rfc3339),
            result: (s.status == JobStatus::Succeeded).then(|| format!("/v1/jobs/{}/result", s.id)),
            replica: replica.to_string(),
        }
    }
}

/// The plan of a job, with its stage timings recorded; the request and its parsed
/// form come back too, for a job to keep for replans.
pub(super) fn planned(
    request: PlanRequest,
    limits: crate::request::Limits,
) -> impl FnOnce(&Control) -> Result<Planned, crate::plan::PlanError> + Send + 'static {
    move |control| {
        let (mission, validate_ms) = validate(&request, &limits, control)?;
        let mut result = plan(&mission, &limits, control)?;
        result.timings_ms.add_validate(validate_ms);
        record_timings("plan", &result.timings_ms);
        Ok(Planned {
            result,
            keep: Some((request, mission)),
        })
    }
}

/// A request checked before it is queued, with the bytes of the memory budget its
/// run holds.
pub(super) struct Checked {
    pub request: PlanRequest,
    pub mission: Mission,
    pub validate_ms: f64,
    pub bytes: usize,
}

/// Check `request` into its mission off the async runtime (building the map is
/// the heavy part, bounded by the body limit and the cell limits, and as many at
/// once as there are workers), so that invalid values are 422 at once with all
/// their pointers; `bytes` estimates what its run holds from the map's sizes
/// (`fm2`: with an FM² window).
pub(super) async fn check(
    app: &AppState,
    request: PlanRequest,
    fm2: bool,
) -> Result<Checked, ApiError> {
    let limits = app.limits;
    let permit = Arc::clone(&app.checks)
        .acquire_owned()
        .await
        .map_err(|_| ApiError::ShuttingDown)?;
    tokio::task::spawn_blocking(move || {
        let _permit = permit;
        let (mission, validate_ms) = validate(&request, &limits, &Control::new())
            .map_err(|e| ApiError::from(crate::plan::PlanError::from(e)))?;
        let bytes = if fm2 {
            budget::run_bytes(&request.map, &mission, &limits)
        } else {
            budget::map_bytes(&request.map, &mission)
        };
        Ok(Checked {
            request,
            mission,
            validate_ms,
            bytes,
        })
    })
    .await
    .map_err(|e| ApiError::Internal(format!("checking a request: {e}")))?
}

/// What runs the service's jobs: [`planned`] within `limits`.
pub fn planner(
    limits: crate::request::Limits,
) -> impl Fn(JobInput, &Control) -> Result<Planned, crate::plan::PlanError> + Send + Sync + 'static
{
    move |input, control| planned(input.request, limits)(control)
}

/// Queue a plan.
///
/// The request is read and checked at once: malformed JSON, wrong types, unknown
/// fields and invalid values (with a pointer for each) are answered here, as by
/// `/v1/plan`; what is found only while planning (no feasible path, the time limit)
/// is in the job's status. A job whose estimated memory would not fit the memory
/// budget is refused (429 while other work holds it).
#[utoipa::path(
    post, path = "/v1/jobs", tag = "jobs",
    request_body(content = PlanRequest, content_type = "application/json"),
    responses(
        (status = 202, description = "Queued", body = JobAccepted,
            headers(("Location" = String, description = "The job's status URL, /v1/jobs/{id}")),
            links(
                ("GetJob" = (operation_id = "job_status", parameters(("id" = "$response.body#/id")),
                    description = "The job's status")),
                ("GetJobResult" = (operation_id = "job_result", parameters(("id" = "$response.body#/id")),
                    description = "The job's result, once it has succeeded")),
                ("DeleteJob" = (operation_id = "cancel_job", parameters(("id" = "$response.body#/id")),
                    description = "Cancel the job, or remove it once finished")),
            )),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body did not arrive within the body timeout", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body over the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Body not application/json, or compressed (only the identity Content-Encoding is read)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid values (with pointers): wrong type, unknown field, non-finite number, a value out of range, or a map whose plan would hold more than the whole memory budget", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Queue full, or the memory budget held by other plans; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
        (status = 503, description = "Shutting down, too many bodies being read at once, or the job store (Redis) unreachable; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
pub async fn submit_job(
    State(app): State<AppState>,
    PlanJson(request): PlanJson,
) -> Result<Response, ApiError> {
    // The mission is dropped: a job's input is data a shared store can keep (the
    // request, 8 bytes a column, not the parsed map's 24), parsed again on its worker.
    let Checked { request, bytes, .. } = check(&app, request, true).await?;
    let snapshot = app.jobs.submit(JobInput::with_bytes(request, bytes))?;
    let location = format!("/v1/jobs/{}", snapshot.id);
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        Json(JobAccepted {
            id: snapshot.id,
            status: snapshot.status.as_str().into(),
            replica: app.replica.to_string(),
        }),
    )
        .into_response())
}

/// A job's status, progress and error.
#[utoipa::path(
    get, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = Uuid, Path, description = "The job's id")),
    responses(
        (status = 200, description = "The job", body = JobView),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job (or expired)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store (Redis) cannot be reached now; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
pub async fn job_status(
    State(app): State<AppState>,
    JobId(id): JobId,
) -> Result<Json<JobView>, ApiError> {
    let s = app
        .jobs
        .get(id)?
        .ok_or_else(|| ApiError::JobNotFound(id.to_string()))?;
    Ok(Json(JobView::new(s, &app.replica)))
}

/// A succeeded job's result: JSON (default) or GeoJSON (`?format=geojson` or
/// `Accept: application/geo+json`).
#[utoipa::path(
    get, path = "/v1/jobs/{id}/result", tag = "jobs",
    params(
        ("id" = Uuid, Path, description = "The job's id"),
        ("format" = Option<String>, Query, description = "json (default), geojson, qgc, wpl, kml or zip (a fleet plan's mission files); overrides Accept"), ("vehicle" = Option<usize>, Query, description = "a fleet plan's vehicle (1-based): its sortie's mission file"), ("sortie" = Option<usize>, Query, description = "with vehicle: the sortie (1-based, default 1)"), ("altitude_frame" = Option<String>, Query, description = "mission files: absolute (AMSL, default) or relative (to home)"), ("firmware" = Option<String>, Query, description = "mission files: px4 (default), ardupilot or generic"),
    ),
    responses(
        (status = 200, description = "The result", content(
            (PlanResult = "application/json"),
            (Object = "application/geo+json"),
        )),
        (status = 400, description = "Unknown format", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job (or expired)", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job has no result (yet)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "GeoJSON asked for a request without map.origin, or writing the result ran past the per-job time limit", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store (Redis) cannot be reached now; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
pub async fn job_result(
    State(app): State<AppState>,
    JobId(id): JobId,
    format: Format,
    MissionQuery(mission): MissionQuery,
) -> Result<Response, ApiError> {
    let s = app
        .jobs
        .get(id)?
        .ok_or_else(|| ApiError::JobNotFound(id.to_string()))?;
    match app.jobs.result(id)? {
        Some(result) => render(&app, result, format, mission).await,
        // Succeeded but gone since: it has just expired or been deleted.
        None if s.status == JobStatus::Succeeded => Err(ApiError::JobNotFound(id.to_string())),
        None => Err(ApiError::NotReady(s.status)),
    }
}

/// Cancel or remove a job: a queued job is cancelled at once (200), a running one
/// stops at its next checkpoint (202), a finished one (succeeded, failed or
/// cancelled) is removed (200, with its last state): then it answers 404.
#[utoipa::path(
    delete, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = Uuid, Path, description = "The job's id")),
    responses(
        (status = 200, description = "Queued: cancelled now (kept until it expires); or finished: removed (its last state)", body = JobView),
        (status = 202, description = "Running: it stops at its next checkpoint", body = JobView),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job (or expired, or removed)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The job store (Redis) cannot be reached now; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
pub async fn cancel_job(
    State(app): State<AppState>,
    JobId(id): JobId,
) -> Result<Response, ApiError> {
    let (status, s) = match app.jobs.delete(id)? {
        None => return Err(ApiError::JobNotFound(id.to_string())),
        Some(Deletion::Removed(s) | Deletion::Cancelled(s)) => (StatusCode::OK, s),
        Some(Deletion::Stopping(s)) => (StatusCode::ACCEPTED, s),
    };
    Ok((status, Json(JobView::new(s, &app.replica))).into_response())
}
