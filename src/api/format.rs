//! Answering a result in the format asked for: [`crate::export::render`]'s bytes as
//! an HTTP response, with their media type and, for mission files, as a download.

use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use crate::export::format::{Exportable, Layout, RenderError};
use crate::export::mission::MissionOptions;
use crate::export::{self, ExportError, Format};

impl From<ExportError> for ApiError {
    fn from(e: ExportError) -> Self {
        match e {
            ExportError::NoOrigin => Self::NeedsOrigin(e.to_string()),
            ExportError::NoPath => Self::NoPath(e.to_string()),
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

/// `result` in `format`, compact where the format is JSON.
pub fn render<R: Exportable>(
    result: &R,
    format: Format,
    mission: &MissionOptions,
) -> Result<Response, ApiError> {
    let rendered = export::render(result, format, mission, Layout::Compact)?;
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
