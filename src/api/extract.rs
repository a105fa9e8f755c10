//! Extractors whose rejections are problem documents: the JSON body, path
//! segments and the `format` of results.

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{header, request::Parts, HeaderMap, StatusCode};
use serde::de::DeserializeOwned;

use super::error::ApiError;
use super::AppState;
use crate::export::Format;
use crate::request::{check_declared_sizes, from_json, read_request, PlanRequest, ReadError};

/// A JSON body read with [`crate::request::from_json`]: malformed JSON is 400, a
/// missing or wrong content type 415, a body over the limit 413, a type error,
/// unknown field or non-finite number 422 with its pointer.
pub struct ApiJson<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let bytes = json_body(req, state).await?;
        read(&bytes).map(Self)
    }
}

/// A plan request body: as [`ApiJson`], and first the grid sizes it declares are
/// checked against the cell limits ([`check_declared_sizes`]), so an oversized grid
/// is refused (422 at `/map`) before its elevation array is built.
pub struct PlanJson(pub PlanRequest);

impl FromRequest<AppState> for PlanJson {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let bytes = json_body(req, state).await?;
        check_declared_sizes(&bytes, &state.limits).map_err(ApiError::Invalid)?;
        read_request(&bytes).map(Self).map_err(ApiError::from)
    }
}

/// The body's bytes, once its content type says JSON and within the limit.
async fn json_body(req: Request, state: &AppState) -> Result<Bytes, ApiError> {
    check_json_content_type(req.headers())?;
    Bytes::from_request(req, state).await.map_err(|rejection| {
        if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::PayloadTooLarge {
                limit: state.body_limit,
            }
        } else {
            ApiError::MalformedJson(format!(
                "the body could not be read: {}",
                rejection.body_text()
            ))
        }
    })
}

fn read<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    from_json(bytes).map_err(ApiError::from)
}

impl From<ReadError> for ApiError {
    fn from(e: ReadError) -> Self {
        match e {
            ReadError::Syntax(m) => Self::MalformedJson(m),
            ReadError::Type(e) => Self::Invalid(vec![e]),
        }
    }
}

/// `application/json`, or any `…+json` type, with any parameters.
fn check_json_content_type(headers: &HeaderMap) -> Result<(), ApiError> {
    let Some(value) = headers.get(header::CONTENT_TYPE) else {
        return Err(ApiError::UnsupportedMediaType(None));
    };
    let text = value.to_str().unwrap_or("").to_ascii_lowercase();
    let essence = text.split(';').next().unwrap_or("").trim();
    if essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
    {
        Ok(())
    } else {
        Err(ApiError::UnsupportedMediaType(Some(essence.to_string())))
    }
}

/// The `{id}` of a job route: an id that is not a UUID names no job (404).
pub struct JobId(pub uuid::Uuid);

impl FromRequestParts<AppState> for JobId {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let axum::extract::Path(raw) =
            axum::extract::Path::<String>::from_request_parts(parts, state)
                .await
                .map_err(|_| ApiError::JobNotFound("(unreadable id)".into()))?;
        raw.parse()
            .map(Self)
            .map_err(|_| ApiError::JobNotFound(raw.chars().take(64).collect()))
    }
}

/// Mission-file settings from the query: `altitude_frame=absolute|relative` and
/// `firmware=px4|ardupilot|generic` (defaults absolute, PX4).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MissionQuery(pub crate::export::mission::MissionOptions);

impl FromRequestParts<AppState> for MissionQuery {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &AppState) -> Result<Self, ApiError> {
        let mut options = crate::export::mission::MissionOptions::default();
        for pair in parts
            .uri
            .query()
            .unwrap_or("")
            .split('&')
            .filter(|p| !p.is_empty())
        {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            let word = serde_json::Value::String(value.to_string());
            match key {
                "altitude_frame" => {
                    options.altitude_frame =
                        serde_json::from_value(word).map_err(|_| ApiError::BadParameter {
                            name: "altitude_frame",
                            detail: "absolute or relative".into(),
                        })?
                }
                "firmware" => {
                    options.firmware =
                        serde_json::from_value(word).map_err(|_| ApiError::BadParameter {
                            name: "firmware",
                            detail: "px4, ardupilot or generic".into(),
                        })?
                }
                _ => {}
            }
        }
        Ok(Self(options))
    }
}

/// `?format=` wins; else the first known media type in `Accept`; else JSON.
impl FromRequestParts<AppState> for Format {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &AppState) -> Result<Self, ApiError> {
        let query = parts.uri.query().unwrap_or("");
        let mut asked = None;
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            if key == "format" {
                if asked.is_some() {
                    return Err(ApiError::BadParameter {
                        name: "format",
                        detail: "give it once".into(),
                    });
                }
                asked = Some(value.to_string());
            }
        }
        if let Some(name) = asked {
            return Self::from_name(&name).ok_or_else(|| ApiError::BadParameter {
                name: "format",
                detail: format!(
                    "unknown format {:?}; known: {}",
                    name.chars().take(64).collect::<String>(),
                    Self::NAMES.join(", ")
                ),
            });
        }
        let accept = parts
            .headers
            .get(header::ACCEPT)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        Ok(accept
            .split(',')
            .filter_map(|m| Self::from_media_type(m.split(';').next().unwrap_or("").trim()))
            .next()
            .unwrap_or(Self::Json))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    #[test]
    fn json_content_types_are_recognised() {
        let mut h = HeaderMap::new();
        assert_eq!(
            check_json_content_type(&h),
            Err(ApiError::UnsupportedMediaType(None))
        );
        for ok in [
            "application/json",
            "Application/JSON; charset=utf-8",
            "application/merge-patch+json",
        ] {
            h.insert(header::CONTENT_TYPE, HeaderValue::from_static(ok));
            assert_eq!(check_json_content_type(&h), Ok(()), "{ok}");
        }
        h.insert(header::CONTENT_TYPE, HeaderValue::from_static("text/plain"));
        assert!(check_json_content_type(&h).is_err());
    }
}
