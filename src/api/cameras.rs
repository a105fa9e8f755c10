//! `GET /v1/cameras`: the built-in survey cameras that `params.camera` names.

use axum::Json;

use super::error::Problem;
use crate::request::camera::{self, Camera};

/// The built-in survey cameras, with their published figures.
#[utoipa::path(
    get, path = "/v1/cameras", tag = "examples",
    responses(
        (status = 200, description = "The cameras `params.camera` can name", body = Vec<Camera>),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
    ),
    security((), ("bearer" = []))
)]
pub async fn cameras() -> Json<Vec<Camera>> {
    Json(camera::builtin())
}
