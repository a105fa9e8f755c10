//! `/v1/replan`: a new path from where the UAV is, around new obstacles.

use std::sync::Arc;

use axum::extract::State;
use axum::response::Response;

use super::error::{ApiError, Problem};
use super::extract::{ApiJson, MissionQuery};
use super::format::render;
use super::telemetry::record_timings;
use super::AppState;
use crate::export::Format;
use crate::jobs::budget;
use crate::replan::{invalid_fields, replan, replan_held, ReplanRequest, ReplanResult};
use crate::request::FieldError;

/// Replan in flight: the path from the UAV's `position` to the goal along the rest
/// of the zigzag at α, around the new `obstacles`. With the `plan_id` of a job the
/// service still holds, its path is reused and only the stretch the obstacles touch
/// is recomputed.
#[utoipa::path(
    post, path = "/v1/replan", tag = "plans",
    request_body(content = ReplanRequest, content_type = "application/json"),
    params(("format" = Option<String>, Query, description = "json (default), geojson, qgc, wpl or kml; overrides Accept"), ("altitude_frame" = Option<String>, Query, description = "mission files: absolute (AMSL, default) or relative (to home)"), ("firmware" = Option<String>, Query, description = "mission files: px4 (default), ardupilot or generic")),
    responses(
        (status = 200, description = "The new path and what changed", content(
            (ReplanResult = "application/json"),
            (Object = "application/geo+json"),
        )),
        (status = 400, description = "Malformed JSON or unknown format", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "plan_id names no held job", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body did not arrive within the body timeout", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body over the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Body not application/json, or compressed (only the identity Content-Encoding is read)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid values, a position in terrain or off the corridor, or an obstacle that closes the corridor (its pointer names it)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Queue full, or the memory budget held by other plans; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
        (status = 503, description = "Shutting down, or too many bodies being read at once; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
pub async fn post_replan(
    State(app): State<AppState>,
    format: Format,
    MissionQuery(mission): MissionQuery,
    ApiJson(request): ApiJson<ReplanRequest>,
) -> Result<Response, ApiError> {
    let limits = app.limits;
    let bytes = budget::replan_bytes(&request.map);
    let held = match request.plan_id.as_deref().map(uuid::Uuid::parse_str) {
        None => None,
        Some(Ok(id)) => {
            let job = app
                .jobs
                .get_held(id)?
                .ok_or_else(|| ApiError::JobNotFound(id.to_string()))?;
            let result = job.result.ok_or(ApiError::NotReady(job.snapshot.status))?;
            Some((result, job.plan))
        }
        Some(Err(_)) => {
            // Reported with every other invalid field, which checking needs the map for.
            let mut errors = app
                .jobs
                .run(bytes, move |_| Ok(invalid_fields(&request, &limits)))
                .await?;
            errors.push(FieldError::new("/plan_id", "not a job id (a UUID)"));
            return Err(ApiError::Invalid(errors));
        }
    };
    let result: ReplanResult = app
        .jobs
        .run(bytes, move |control| {
            let r = match &held {
                Some((_, Some(plan))) => replan_held(&request, &limits, control, plan),
                Some((result, None)) => replan(&request, &limits, control, Some(result)),
                None => replan(&request, &limits, control, None),
            };
            if let Ok(r) = &r {
                record_timings("replan", &r.plan.timings_ms);
            }
            r
        })
        .await?;
    render(&app, Arc::new(result), format, mission).await
}
