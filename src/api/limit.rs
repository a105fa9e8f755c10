//! The body limit on the declared `Content-Length`, checked before the body is read.

use axum::extract::Request;
use axum::http::{header, HeaderValue};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;

/// Answer 413 at once when `Content-Length` exceeds `limit`: the client is not made
/// to upload (nor the service to buffer) a body that would be refused anyway. A
/// client that sent `Expect: 100-continue` (curl does for large bodies) sends none of
/// it; one that streams its body regardless may see the connection reset after the
/// answer, as with any server that refuses before reading.
pub async fn refuse_declared_oversize(limit: usize, req: Request, next: Next) -> Response {
    let declared = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    match declared {
        Some(n) if n > limit as u64 => {
            // The unread body makes the connection unusable: say it will close.
            let mut r = ApiError::PayloadTooLarge { limit }.into_response();
            r.headers_mut()
                .insert(header::CONNECTION, HeaderValue::from_static("close"));
            r
        }
        _ => next.run(req).await,
    }
}
