//! `/v1/terrain`: a request's terrain grid as the planner builds it, and the ground
//! under given points — what a client needs to draw a map and a height profile.

use axum::extract::State;
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::error::{ApiError, Problem};
use super::extract::ApiJson;
use super::AppState;
use crate::request::{FieldError, MapSpec};
use crate::terrain::GeoOrigin;

/// Most points whose ground one request may ask for.
pub const MAX_POINTS: usize = 1_000_000;

/// A map, and optionally points to read the ground under.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TerrainRequest {
    /// The map, exactly as in a plan request (`synthetic`, `elevation_m` or `esri_ascii`).
    pub map: MapSpec,
    /// Points [x, y] in the local frame (metres): the answer's `ground_m` gives the
    /// ground under each, bilinear between cell centres as the planner measures it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Vec<Vec<f64>>)]
    pub points: Vec<[f64; 2]>,
}

/// A terrain grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Terrain {
    /// Cells along x (east).
    pub width: usize,
    /// Cells along y (north).
    pub height: usize,
    /// Layers along z.
    pub layers: usize,
    /// Cell edge (m).
    pub cell_size_m: f64,
    /// Bottom of layer 0 (m).
    pub datum_m: f64,
    /// Lowest ground value (m).
    pub min_m: f64,
    /// Highest ground value (m).
    pub max_m: f64,
    /// Ground height at each cell centre, row-major, `width × height` values, row 0 southmost.
    pub elevation_m: Vec<f64>,
    /// The ground under each of the request's `points` (m), in their order.
    pub ground_m: Vec<f64>,
    /// The map's georeference, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub origin: Option<GeoOrigin>,
}

/// The terrain of a map as the planner builds it (the same parsing and errors as a
/// plan's `map`), with the ground under the given points.
#[utoipa::path(
    post, path = "/v1/terrain", tag = "terrain",
    request_body(content = TerrainRequest, content_type = "application/json"),
    responses(
        (status = 200, description = "The terrain grid", body = Terrain),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body did not arrive within the body timeout", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body over the limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "Body not application/json, or compressed (only the identity Content-Encoding is read)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid map values or too many points (with pointers)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "Too many bodies being read at once; see Retry-After", body = Problem, content_type = "application/problem+json",
            headers(("Retry-After" = u64, description = "Seconds to wait"))),
    ),
    security((), ("bearer" = []))
)]
pub async fn post_terrain(
    State(app): State<AppState>,
    ApiJson(request): ApiJson<TerrainRequest>,
) -> Result<Json<Terrain>, ApiError> {
    if request.points.len() > MAX_POINTS {
        return Err(ApiError::Invalid(vec![FieldError::new(
            "/points",
            format!(
                "{} points: at most {MAX_POINTS} per request",
                request.points.len()
            ),
        )]));
    }
    let limits = app.limits;
    // Building a large map (a DEM, a synthetic grid) is CPU work: off the async runtime.
    let terrain = tokio::task::spawn_blocking(move || terrain(&request, &limits))
        .await
        .map_err(|e| ApiError::Internal(format!("the terrain task failed: {e}")))??;
    Ok(Json(terrain))
}

/// The terrain answer for a request, from the core's map parsing.
pub fn terrain(
    request: &TerrainRequest,
    limits: &crate::request::Limits,
) -> Result<Terrain, ApiError> {
    let map = request
        .map
        .parse(limits)
        .map_err(|e| ApiError::Invalid(e.0))?;
    let elevation = map.elevation();
    let (min_m, max_m) = elevation
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &z| {
            (lo.min(z), hi.max(z))
        });
    Ok(Terrain {
        width: map.width(),
        height: map.height(),
        layers: map.layers(),
        cell_size_m: map.cell_size(),
        datum_m: map.datum(),
        min_m,
        max_m,
        elevation_m: elevation.to_vec(),
        ground_m: request
            .points
            .iter()
            .map(|p| map.ground(p[0], p[1]))
            .collect(),
        origin: map.origin().copied(),
    })
}
