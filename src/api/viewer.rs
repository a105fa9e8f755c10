//! The viewer page at `/`: plain HTML, CSS and JavaScript embedded in the binary,
//! so it works offline and loads nothing from elsewhere (its content security
//! policy forbids it). It talks to the /v1 API only.

use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;

/// The page.
pub const INDEX_HTML: &str = include_str!("viewer/index.html");
/// Its script.
pub const VIEWER_JS: &str = include_str!("viewer/viewer.js");
/// Its holes and no-fly zones: drawing them, sending them, the uncovered part.
pub const ZONES_JS: &str = include_str!("viewer/zones.js");
/// Its fleet panel: each vehicle's colour and its sorties on a timeline.
pub const FLEET_JS: &str = include_str!("viewer/fleet.js");
/// Its style sheet.
pub const VIEWER_CSS: &str = include_str!("viewer/viewer.css");

/// Same-origin only: the page works without internet and cannot leak a plan.
const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// `/` and its scripts and style sheet under `/viewer/`: outside the OpenAPI
/// document (they are a page, not the API) and never behind the token (the page
/// asks for it and sends it to /v1 itself).
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route(
            "/",
            get(|| async { asset("text/html; charset=utf-8", INDEX_HTML) }),
        )
        .route(
            "/viewer/viewer.js",
            get(|| async { asset("text/javascript; charset=utf-8", VIEWER_JS) }),
        )
        .route(
            "/viewer/zones.js",
            get(|| async { asset("text/javascript; charset=utf-8", ZONES_JS) }),
        )
        .route(
            "/viewer/fleet.js",
            get(|| async { asset("text/javascript; charset=utf-8", FLEET_JS) }),
        )
        .route(
            "/viewer/viewer.css",
            get(|| async { asset("text/css; charset=utf-8", VIEWER_CSS) }),
        )
}

fn asset(media: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(media)),
            // Revalidate: a new binary may serve a new page at the same address.
            (header::CACHE_CONTROL, HeaderValue::from_static("no-cache")),
            (
                header::CONTENT_SECURITY_POLICY,
                HeaderValue::from_static(CSP),
            ),
            (
                header::X_CONTENT_TYPE_OPTIONS,
                HeaderValue::from_static("nosniff"),
            ),
            (
                header::REFERRER_POLICY,
                HeaderValue::from_static("no-referrer"),
            ),
        ],
        body,
    )
        .into_response()
}
