//! Answering a result in the format asked for: [`crate::export::render`]'s bytes as
//! an HTTP response, with their media type and, for mission files, as a download.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use super::AppState;
use crate::control::Control;
use crate::export::format::{Exportable, Layout, RenderError};
use crate::export::mission::MissionOptions;
use crate::export::{self, ExportError, Format};

impl From<ExportError> for ApiError {
    fn from(e: ExportError) -> Self {
        match e {
            ExportError::NoOrigin => Self::NeedsOrigin(e.to_string()),
            ExportError::NoPath => Self::NoPath(e.to_string()),
            ExportError::NoSurvey => Self::BadParameter {
                name: "survey",
                detail: e.to_string(),
            },
            ExportError::NoSortie(detail) => Self::BadParameter {
                name: "vehicle",
                detail,
            },
            // Only `render` cancels, and it answers for its cancellations itself.
            ExportError::Cancelled => Self::Internal(e.to_string()),
        }
    }
}

impl From<RenderError> for ApiError {
    fn from(e: RenderError) -> Self {
        match e {
            RenderError::Export(e) => e.into(),
            e @ RenderError::Serialise { .. } => Self::Internal(e.to_string()),
        }
    }
}

/// Sets its flag when dropped: axum drops a handler's future when its client goes.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// `result` in `format`, compact where the format is JSON, written on a blocking
/// thread under a control that a dropped connection or the per-job time limit
/// cancels: a result of millions of points takes the writer a while.
pub async fn render<R>(
    app: &AppState,
    result: Arc<R>,
    format: Format,
    mission: MissionOptions,
) -> Result<Response, ApiError>
where
    R: Exportable + Send + Sync + 'static,
{
    let limit: Duration = app.jobs.settings().time_limit;
    let flag = Arc::new(AtomicBool::new(false));
    let _gone = CancelOnDrop(Arc::clone(&flag));
    let control = Control::new().with_cancel_flag(Arc::clone(&flag));
    let write =
        move || export::render(result.as_ref(), format, &mission, Layout::Compact, &control);
    let rendered = match tokio::time::timeout(limit, tokio::task::spawn_blocking(write)).await {
        Ok(Ok(rendered)) => rendered,
        Ok(Err(e)) => return Err(ApiError::Internal(format!("writing the result: {e}"))),
        Err(_) => {
            flag.store(true, Ordering::Relaxed);
            return Err(ApiError::TimeLimit(limit));
        }
    };
    let rendered = rendered.map_err(|e| match e {
        RenderError::Export(ExportError::Cancelled) => ApiError::TimeLimit(limit),
        e => e.into(),
    })?;
    let media = HeaderValue::from_static(rendered.media_type);
    let Some(name) = rendered.file_name else {
        return Ok(([(header::CONTENT_TYPE, media)], rendered.bytes).into_response());
    };
    let disposition = HeaderValue::try_from(format!("attachment; filename=\"{name}\""))
        .map_err(|e| ApiError::Internal(format!("Content-Disposition of {name:?}: {e}")))?;
    Ok((
        [
            (header::CONTENT_TYPE, media),
            (header::CONTENT_DISPOSITION, disposition),
        ],
        rendered.bytes,
    )
        .into_response())
}
