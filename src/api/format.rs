//! Answering a result in the format asked for: one `match` on [`ResultFormat`].

use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;

use super::error::ApiError;
use super::extract::ResultFormat;
use crate::export::{self, ExportError};
use crate::plan::{PlanResult, ZigzagResult};

/// The media type of GeoJSON (RFC 7946 §12).
pub const GEO_JSON: &str = "application/geo+json";

/// A result that can be exported.
pub trait Exportable: Serialize {
    /// As an RFC 7946 FeatureCollection.
    fn geojson(&self) -> Result<geojson::FeatureCollection, ExportError>;
}

impl Exportable for PlanResult {
    fn geojson(&self) -> Result<geojson::FeatureCollection, ExportError> {
        export::plan_geojson(self)
    }
}

impl Exportable for ZigzagResult {
    fn geojson(&self) -> Result<geojson::FeatureCollection, ExportError> {
        export::zigzag_geojson(self)
    }
}

impl From<ExportError> for ApiError {
    fn from(e: ExportError) -> Self {
        match e {
            ExportError::NoOrigin => Self::NeedsOrigin(e.to_string()),
        }
    }
}

/// `result` in `format`.
pub fn render<R: Exportable>(result: &R, format: ResultFormat) -> Result<Response, ApiError> {
    match format {
        ResultFormat::Json => Ok(Json(result).into_response()),
        ResultFormat::GeoJson => {
            let collection = result.geojson()?;
            let body = serde_json::to_vec(&collection)
                .map_err(|e| ApiError::Internal(format!("GeoJSON serialisation: {e}")))?;
            Ok((
                [(header::CONTENT_TYPE, HeaderValue::from_static(GEO_JSON))],
                body,
            )
                .into_response())
        }
    }
}
