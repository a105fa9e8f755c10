//! Answering a result in the format asked for: one `match` on [`ResultFormat`].

use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;

use super::error::ApiError;
use super::extract::ResultFormat;
use crate::export::mission::MissionOptions;
use crate::export::{self, ExportError};
use crate::plan::{PlanResult, ZigzagResult};

/// The media type of GeoJSON (RFC 7946 §12).
pub const GEO_JSON: &str = "application/geo+json";

/// A result that can be exported.
pub trait Exportable: Serialize {
    /// As an RFC 7946 FeatureCollection.
    fn geojson(&self) -> Result<geojson::FeatureCollection, ExportError>;
    /// The plan with a path, for mission files; `None` for a zigzag-only answer.
    fn with_path(&self) -> Option<&PlanResult>;
}

impl Exportable for PlanResult {
    fn geojson(&self) -> Result<geojson::FeatureCollection, ExportError> {
        export::plan_geojson(self)
    }
    fn with_path(&self) -> Option<&PlanResult> {
        Some(self)
    }
}

impl Exportable for ZigzagResult {
    fn geojson(&self) -> Result<geojson::FeatureCollection, ExportError> {
        export::zigzag_geojson(self)
    }
    fn with_path(&self) -> Option<&PlanResult> {
        None
    }
}

impl Exportable for crate::replan::ReplanResult {
    fn geojson(&self) -> Result<geojson::FeatureCollection, ExportError> {
        export::plan_geojson(&self.plan)
    }
    fn with_path(&self) -> Option<&PlanResult> {
        Some(&self.plan)
    }
}

/// A text body with its media type, offered as a download.
fn file(media: &'static str, name: &'static str, body: Vec<u8>) -> Response {
    (
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(media)),
            (header::CONTENT_DISPOSITION, HeaderValue::from_static(name)),
        ],
        body,
    )
        .into_response()
}

impl From<ExportError> for ApiError {
    fn from(e: ExportError) -> Self {
        match e {
            ExportError::NoOrigin => Self::NeedsOrigin(e.to_string()),
            ExportError::NoPath => Self::NoPath(e.to_string()),
        }
    }
}

/// `result` in `format`.
pub fn render<R: Exportable>(
    result: &R,
    format: ResultFormat,
    mission: &MissionOptions,
) -> Result<Response, ApiError> {
    let with_path = || result.with_path().ok_or(ExportError::NoPath);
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
        ResultFormat::Qgc => {
            let r = with_path()?;
            let plan = export::qgc::qgc_plan(r, &r.waypoints, mission)?;
            let body = serde_json::to_vec_pretty(&plan)
                .map_err(|e| ApiError::Internal(format!(".plan serialisation: {e}")))?;
            Ok(file(
                "application/json",
                "attachment; filename=\"fm2cover.plan\"",
                body,
            ))
        }
        ResultFormat::Wpl => {
            let r = with_path()?;
            let text = export::wpl::wpl(r, &r.waypoints, mission)?;
            Ok(file(
                "text/plain; charset=utf-8",
                "attachment; filename=\"fm2cover.waypoints\"",
                text.into_bytes(),
            ))
        }
        ResultFormat::Kml => {
            let text = export::kml::kml(with_path()?)?;
            Ok(file(
                "application/vnd.google-earth.kml+xml",
                "attachment; filename=\"fm2cover.kml\"",
                text.into_bytes(),
            ))
        }
    }
}
