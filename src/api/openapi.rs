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
    let mut spec = super::routes().split_for_parts().1;
    link_fields_in_camel_case(&mut spec);
    spec
}

/// Name the fields of every response link as OpenAPI does (`operationId`,
/// `operationRef`, `requestBody`): utoipa 5 writes them in snake case, which tools
/// that follow links (schemathesis' stateful phase) do not read.
pub(crate) fn link_fields_in_camel_case(spec: &mut utoipa::openapi::OpenApi) {
    use utoipa::openapi::RefOr;
    for item in spec.paths.paths.values_mut() {
        let operations = [
            &mut item.get,
            &mut item.put,
            &mut item.post,
            &mut item.delete,
            &mut item.options,
            &mut item.head,
            &mut item.patch,
            &mut item.trace,
        ];
        for operation in operations.into_iter().flatten() {
            for response in operation.responses.responses.values_mut() {
                let RefOr::T(response) = response else {
                    continue;
                };
                for link in response.links.values_mut() {
                    let RefOr::T(link) = link else { continue };
                    let extensions = link.extensions.get_or_insert_with(Default::default);
                    let fields = [
                        ("operationId", std::mem::take(&mut link.operation_id).into()),
                        (
                            "operationRef",
                            std::mem::take(&mut link.operation_ref).into(),
                        ),
                        ("requestBody", link.request_body.take().unwrap_or_default()),
                    ];
                    for (name, value) in fields {
                        let empty = value.is_null() || value.as_str() == Some("");
                        if !empty {
                            extensions.insert(name.into(), value);
                        }
                    }
                }
            }
        }
    }
}

/// The document as committed at `openapi/openapi.json` (pretty JSON, final newline).
pub fn openapi_json() -> String {
    let mut text = openapi()
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    text.push('\n');
    text
}
