//! The OpenAPI 3.1 document, built from the handlers' `#[utoipa::path]`s.

use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::{Modify, OpenApi};

use super::error::Problem;

/// The document's fixed parts; the paths come from the router's `routes!` lists.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "fm2cover",
        description = "UAV coverage missions: the zigzag band angle by Differential Evolution, a smooth terrain-following 3D path by Fast Marching Square. Errors are RFC 9457 problem documents (application/problem+json). When the service is started with a token, every /v1 route needs `Authorization: Bearer <token>`. Every response names the replica that answered in `X-Fm2cover-Replica`; a job lives in the memory of the replica that took it (its `replica` field), so a load balancer must send `/v1/jobs/{id}` back there, for example by session affinity.",
        license(name = "MIT OR Apache-2.0"),
    ),
    components(schemas(Problem, crate::request::FieldError)),
    modifiers(&BearerScheme),
    tags(
        (name = "plans", description = "Plans answered when done"),
        (name = "jobs", description = "Plans queued as jobs: follow, fetch, cancel"),
        (name = "examples", description = "Ready request bodies"),
        (name = "terrain", description = "A map's terrain grid and the ground under points, for drawing"),
        (name = "operations", description = "Liveness, readiness, metrics"),
    )
)]
pub struct ApiDoc;

struct BearerScheme;

impl Modify for BearerScheme {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "Needed on /v1 routes only when the service has a token (FM2COVER_TOKEN)",
                    ))
                    .build(),
            ),
        );
    }
}

/// The OpenAPI document of the service, as served at `/openapi.json`.
pub fn openapi() -> utoipa::openapi::OpenApi {
    super::routes().split_for_parts().1
}

/// The document as committed at `openapi/openapi.json` (pretty JSON, final newline).
pub fn openapi_json() -> String {
    let mut text = openapi()
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    text.push('\n');
    text
}
