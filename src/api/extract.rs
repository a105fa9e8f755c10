//! Extractors whose rejections are problem documents: the JSON body, path
//! segments and the `format` of results.

use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{header, request::Parts, HeaderMap};
use serde::de::DeserializeOwned;

use super::error::{ApiError, BodyError};
use super::limit::ReadBody;
use super::AppState;
use crate::export::Format;
use crate::request::{check_declared_sizes, from_json, read_request, PlanRequest, ReadError};

/// A JSON body read with [`crate::request::from_json`]: malformed JSON is 400, a
/// missing or wrong content type or a compressed body 415, a body over the limit
/// 413, one slower than the body timeout 408, one past the budget of bodies read at
/// once 503, a type error, unknown field or non-finite number 422 with its pointer.
pub struct ApiJson<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let body = json_body(req, state).await?;
        read(&body.bytes).map(Self)
    }
}

/// A plan request body: as [`ApiJson`], and first the grid sizes it declares are
/// checked against the cell limits ([`check_declared_sizes`]), so an oversized grid
/// is refused (422 at `/map`) before its elevation array is built.
pub struct PlanJson(pub PlanRequest);

impl FromRequest<AppState> for PlanJson {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, ApiError> {
        let body = json_body(req, state).await?;
        check_declared_sizes(&body.bytes, &state.limits).map_err(ApiError::Invalid)?;
        read_request(&body.bytes).map(Self).map_err(ApiError::from)
    }
}

/// The body, once its headers say uncompressed JSON, read by the state's
/// [`super::limit::BodyReader`]; it holds its share of the budget of bodies read
/// at once until it is dropped.
async fn json_body(req: Request, state: &AppState) -> Result<ReadBody, ApiError> {
    check_json_content_type(req.headers())?;
    check_identity_encoding(req.headers())?;
    state.bodies.read(req.into_body()).await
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

/// No `Content-Encoding`, or only `identity`: the service decodes no compression
/// (RFC 9110 §8.4; RFC 7694 has 415 for a coding the server does not take).
fn check_identity_encoding(headers: &HeaderMap) -> Result<(), ApiError> {
    for value in headers.get_all(header::CONTENT_ENCODING) {
        let text = String::from_utf8_lossy(value.as_bytes()).to_ascii_lowercase();
        if let Some(coding) = text
            .split(',')
            .map(str::trim)
            .find(|c| !c.is_empty() && *c != "identity")
        {
            return Err(ApiError::Body(BodyError::Encoding(coding.to_string())));
        }
    }
    Ok(())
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
            .map_err(|_| ApiError::JobNotFound(not_an_id(&raw)))
    }
}

/// What a 404 says of a path segment that is not a UUID: its first 36 characters
/// (a UUID's length) and `…` if there were more.
fn not_an_id(raw: &str) -> String {
    let mut shown: String = raw.chars().take(36).collect();
    if shown.len() < raw.len() {
        shown.push('…');
    }
    format!("{shown:?} (not a job id, which is a UUID)")
}

/// Mission-file settings from the query: `altitude_frame=absolute|relative`,
/// `firmware=px4|ardupilot|generic` (defaults absolute, PX4), `footprints=true`
/// (GeoJSON photo footprints) and `survey=true` (QGC Survey item).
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
                "footprints" | "survey" => {
                    let on = match value {
                        "true" | "1" => true,
                        "false" | "0" => false,
                        _ => {
                            return Err(ApiError::BadParameter {
                                name: if key == "survey" {
                                    "survey"
                                } else {
                                    "footprints"
                                },
                                detail: "true or false".into(),
                            })
                        }
                    };
                    if key == "survey" {
                        options.survey = on;
                    } else {
                        options.footprints = on;
                    }
                }
                "vehicle" | "sortie" => {
                    let n = value.parse::<usize>().ok().filter(|n| *n >= 1);
                    let Some(n) = n else {
                        return Err(ApiError::BadParameter {
                            name: if key == "vehicle" {
                                "vehicle"
                            } else {
                                "sortie"
                            },
                            detail: "a number from 1".into(),
                        });
                    };
                    if key == "vehicle" {
                        options.vehicle = Some(n);
                    } else {
                        options.sortie = Some(n);
                    }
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

    #[test]
    fn only_identity_content_encoding_is_taken() {
        let mut h = HeaderMap::new();
        assert_eq!(check_identity_encoding(&h), Ok(()));
        h.insert(
            header::CONTENT_ENCODING,
            HeaderValue::from_static("Identity"),
        );
        assert_eq!(check_identity_encoding(&h), Ok(()));
        for coding in ["gzip", "identity, br", "x-custom"] {
            h.insert(header::CONTENT_ENCODING, HeaderValue::from_static(coding));
            let e = check_identity_encoding(&h).unwrap_err();
            assert_eq!(e.status().as_u16(), 415, "{coding}");
            assert!(
                matches!(e, ApiError::Body(BodyError::Encoding(_))),
                "{coding}"
            );
        }
    }

    #[test]
    fn a_path_segment_that_is_not_a_job_id_is_shown_cut_short() {
        let shown = not_an_id(&"x".repeat(10_000));
        assert!(shown.len() < 100, "{shown}");
        assert!(shown.contains("not a job id"), "{shown}");
        assert_eq!(not_an_id("abc"), "\"abc\" (not a job id, which is a UUID)");
    }
}
