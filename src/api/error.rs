//! One error type for every handler, answered as an RFC 9457 problem document
//! (`application/problem+json`). Internal errors are logged and hidden.

use std::time::Duration;

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::jobs::{Failure, JobStatus, OverBudget, Rejected, StoreError, SubmitError};
use crate::plan::PlanError;
use crate::request::{FieldError, InvalidRequest};

/// The media type of problem documents.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// An RFC 9457 problem document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Problem {
    /// A URI naming the kind of problem, e.g. `urn:fm2cover:problem:invalid-request`.
    #[serde(rename = "type")]
    pub kind: String,
    /// A short summary of the kind of problem.
    pub title: String,
    /// The HTTP status code.
    pub status: u16,
    /// What went wrong in this occurrence.
    pub detail: String,
    /// For invalid values: each field with a JSON Pointer (RFC 6901) into the request.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldError>,
}

/// Why a request failed.
#[derive(Debug, Clone, PartialEq)]
pub enum ApiError {
    /// The body is not JSON.
    MalformedJson(String),
    /// The body is not declared as JSON.
    UnsupportedMediaType(Option<String>),
    /// The body exceeds the configured limit.
    PayloadTooLarge {
        /// The limit in bytes.
        limit: usize,
    },
    /// The body was refused while it was read, or cannot be decoded.
    Body(BodyError),
    /// Values of the request are unusable (each with its pointer).
    Invalid(Vec<FieldError>),
    /// The request is valid but has no path.
    Infeasible(FieldError),
    /// The result has no georeference for a geographic format.
    NeedsOrigin(String),
    /// A mission file was asked for a result without a path (a zigzag-only answer).
    NoPath(String),
    /// A query parameter has an unusable value.
    BadParameter {
        /// The parameter.
        name: &'static str,
        /// What is wrong.
        detail: String,
    },
    /// No such resource.
    NotFound(String),
    /// No job with that id (or it expired).
    JobNotFound(String),
    /// The job has no result (yet).
    NotReady(JobStatus),
    /// No worker free and the queue is full.
    QueueFull {
        /// Jobs that may wait.
        capacity: usize,
    },
    /// The work would not fit the memory budget now (it would with less held).
    OverBudget(OverBudget),
    /// The service is shutting down.
    ShuttingDown,
    /// The job store cannot answer now (logged with its details).
    StoreUnavailable(String),
    /// The plan ran past the per-job time limit.
    TimeLimit(Duration),
    /// No or a wrong bearer token.
    Unauthorized {
        /// A token was sent but is wrong.
        wrong: bool,
    },
    /// The path exists, the method does not.
    MethodNotAllowed,
    /// A bug: logged with its details, answered without them.
    Internal(String),
    /// A job's runner was lost this many times while it ran (a shared store gave
    /// up re-running it).
    WorkerLost(u32),
}

impl From<Rejected> for ApiError {
    fn from(r: Rejected) -> Self {
        match r {
            Rejected::QueueFull { capacity } => Self::QueueFull { capacity },
            Rejected::ShuttingDown => Self::ShuttingDown,
        }
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        match e {
            StoreError::Unavailable(what) => Self::StoreUnavailable(what),
            StoreError::OverBudget(over) => over.into(),
            StoreError::Rejected(r) => r.into(),
        }
    }
}

impl From<OverBudget> for ApiError {
    /// 429 if it would fit once other work is done; 422 on the map if it never
    /// would, even with nothing else held.
    fn from(over: OverBudget) -> Self {
        if over.never_fits() {
            return Self::Invalid(vec![FieldError::new(
                "/map",
                format!(
                    "planning this map holds about {} MiB, more than this service's memory budget of {} MiB: use a smaller or coarser map",
                    over.needed.div_ceil(1 << 20),
                    over.budget >> 20
                ),
            )]);
        }
        Self::OverBudget(over)
    }
}

impl From<SubmitError> for ApiError {
    fn from(e: SubmitError) -> Self {
        match e {
            SubmitError::Rejected(r) => r.into(),
            SubmitError::Store(s) => s.into(),
        }
    }
}

impl From<PlanError> for ApiError {
    fn from(e: PlanError) -> Self {
        match e {
            PlanError::Invalid(InvalidRequest(errors)) => Self::Invalid(errors),
            PlanError::Infeasible(why) => Self::Infeasible(why.field_error()),
            // Only shutdown cancels a run that a client waits for.
            PlanError::Cancelled => Self::ShuttingDown,
        }
    }
}

impl From<Failure> for ApiError {
    fn from(f: Failure) -> Self {
        match f {
            Failure::Plan(e) => e.into(),
            Failure::TimeLimit(limit) => Self::TimeLimit(limit),
            Failure::Panicked => Self::Internal("the planner panicked".into()),
            Failure::Infeasible(error) => Self::Infeasible(error),
            Failure::WorkerLost { attempts } => Self::WorkerLost(attempts),
        }
    }
}

/// Seconds a client should wait before retrying after a 429.
const RETRY_AFTER_FULL_S: u64 = 1;
/// … after a 503 while shutting down (by then another replica should take it).
const RETRY_AFTER_SHUTDOWN_S: u64 = 5;

impl ApiError {
    /// The HTTP status.
    pub fn status(&self) -> StatusCode {
        match self {
            Self::MalformedJson(_) | Self::BadParameter { .. } => StatusCode::BAD_REQUEST,
            Self::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            Self::Body(e) => e.status(),
            Self::PayloadTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            Self::Invalid(_)
            | Self::Infeasible(_)
            | Self::NeedsOrigin(_)
            | Self::NoPath(_)
            | Self::TimeLimit(_) => StatusCode::UNPROCESSABLE_ENTITY,
            Self::NotFound(_) | Self::JobNotFound(_) => StatusCode::NOT_FOUND,
            Self::NotReady(_) => StatusCode::CONFLICT,
            Self::QueueFull { .. } | Self::OverBudget(_) => StatusCode::TOO_MANY_REQUESTS,
            Self::ShuttingDown | Self::StoreUnavailable(_) => StatusCode::SERVICE_UNAVAILABLE,
            Self::Unauthorized { .. } => StatusCode::UNAUTHORIZED,
            Self::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            Self::Internal(_) | Self::WorkerLost(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// Whether the request's body is refused before it is all read: the
    /// connection then cannot carry another request, and the answer says it closes.
    pub fn leaves_the_body_unread(&self) -> bool {
        matches!(
            self,
            Self::PayloadTooLarge { .. }
                | Self::Body(BodyError::Timeout(_) | BodyError::Busy { .. })
        )
    }

    /// The problem document (what the client sees). Every text in it is cut by
    /// [`clip_echo`], so that no name or value of the request is echoed at length.
    pub fn problem(&self) -> Problem {
        let (slug, title, detail, errors): (&str, &str, String, Vec<FieldError>) = match self {
            Self::MalformedJson(m) => (
                "malformed-json",
                "Malformed JSON",
                format!("the body is not valid JSON: {m}"),
                vec![],
            ),
            Self::UnsupportedMediaType(got) => (
                "unsupported-media-type",
                "Unsupported media type",
                match got {
                    Some(t) => format!("the body must be application/json, not {t}"),
                    None => "the body must be application/json (set Content-Type)".into(),
                },
                vec![],
            ),
            Self::PayloadTooLarge { limit } => (
                "payload-too-large",
                "Payload too large",
                format!("the body exceeds the limit of {limit} bytes"),
                vec![],
            ),
            Self::Body(e) => {
                let (slug, title, detail) = e.parts();
                (slug, title, detail, vec![])
            }
            Self::Invalid(errors) => {
                // Cut before anything is copied or formatted: a field may echo megabytes.
                let listed: Vec<FieldError> = errors
                    .iter()
                    .take(MAX_LISTED_ERRORS)
                    .map(clip_field)
                    .collect();
                let detail = match (listed.as_slice(), errors.len()) {
                    ([one], 1) => one.to_string(),
                    (_, n) if n > MAX_LISTED_ERRORS => {
                        format!("{n} fields are invalid (the first {MAX_LISTED_ERRORS} are listed)")
                    }
                    (_, n) => format!("{n} fields are invalid"),
                };
                ("invalid-request", "Invalid request", detail, listed)
            }
            Self::Infeasible(e) => (
                "infeasible",
                "No path for this request",
                e.message.clone(),
                vec![e.clone()],
            ),
            Self::NeedsOrigin(m) => (
                "needs-origin",
                "The result has no georeference",
                m.clone(),
                vec![FieldError::new("/map/origin", m.clone())],
            ),
            Self::NoPath(m) => ("no-path", "The result has no path", m.clone(), vec![]),
            Self::BadParameter { name, detail } => (
                "invalid-parameter",
                "Invalid query parameter",
                format!("{name}: {detail}"),
                vec![],
            ),
            Self::NotFound(what) => ("not-found", "Not found", what.clone(), vec![]),
            Self::JobNotFound(id) => (
                "job-not-found",
                "No such job",
                format!("no job {id}: it never existed or has expired"),
                vec![],
            ),
            Self::NotReady(status) => (
                "not-ready",
                "The job has no result",
                match status {
                    JobStatus::Queued | JobStatus::Running => format!(
                        "the job is {}: poll its status and fetch the result once it has succeeded",
                        status.as_str()
                    ),
                    _ => format!(
                        "the job is {} and has no result; its status shows why",
                        status.as_str()
                    ),
                },
                vec![],
            ),
            Self::QueueFull { capacity } => (
                "queue-full",
                "Too many plans",
                format!(
                    "every worker is busy and {capacity} plans are waiting: retry after the Retry-After seconds"
                ),
                vec![],
            ),
            Self::OverBudget(over) => (
                "over-memory-budget",
                "Too much work held",
                format!(
                    "this plan would hold about {} MiB and {} MiB of the memory budget of {} MiB are free while other plans run or wait: retry after the Retry-After seconds",
                    over.needed.div_ceil(1 << 20),
                    over.free >> 20,
                    over.budget >> 20
                ),
                vec![],
            ),
            Self::ShuttingDown => (
                "shutting-down",
                "Shutting down",
                "the service is shutting down and takes no new plans: retry on another replica".into(),
                vec![],
            ),
            Self::StoreUnavailable(_) => (
                "store-unavailable",
                "Job store unavailable",
                "the job store cannot be reached now: retry after the Retry-After seconds".into(),
                vec![],
            ),
            Self::TimeLimit(limit) => (
                "time-limit",
                "The plan took too long",
                format!(
                    "planning was stopped after the per-job time limit of {:.0} s: use a smaller map, fewer DE evaluations or a coarser grid",
                    limit.as_secs_f64()
                ),
                vec![],
            ),
            Self::Unauthorized { wrong } => (
                "unauthorized",
                "Unauthorized",
                if *wrong {
                    "the bearer token is wrong".into()
                } else {
                    "this route needs `Authorization: Bearer <token>`".into()
                },
                vec![],
            ),
            Self::MethodNotAllowed => (
                "method-not-allowed",
                "Method not allowed",
                "this path does not take that method".into(),
                vec![],
            ),
            Self::WorkerLost(attempts) => (
                "worker-lost",
                "The job's worker was lost",
                format!(
                    "the replica running this job stopped (crash, kill or lost lease) {attempts} times, the most attempts allowed (--job-max-attempts): it is not run again; a request that makes its replica run out of memory fails so; check its map size"
                ),
                vec![],
            ),
            Self::Internal(_) => (
                "internal",
                "Internal error",
                "the service failed; the incident is logged with the request id".into(),
                vec![],
            ),
        };
        Problem {
            kind: format!("urn:fm2cover:problem:{slug}"),
            title: title.into(),
            status: self.status().as_u16(),
            detail: clip_echo(&detail),
            errors: errors.iter().map(clip_field).collect(),
        }
    }
}

/// Why a body was refused while it was read, or cannot be decoded.
#[derive(Debug, Clone, PartialEq)]
pub enum BodyError {
    /// The body is compressed (a `Content-Encoding` other than `identity`).
    Encoding(String),
    /// The body did not arrive within the body timeout.
    Timeout(Duration),
    /// Reading it would take the bodies being read at once past their budget.
    Busy {
        /// The budget in bytes.
        budget: usize,
    },
}

impl BodyError {
    /// The HTTP status.
    pub fn status(&self) -> StatusCode {
        match self {
            Self::Encoding(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            Self::Timeout(_) => StatusCode::REQUEST_TIMEOUT,
            Self::Busy { .. } => StatusCode::SERVICE_UNAVAILABLE,
        }
    }

    /// The problem's type slug, title and detail.
    fn parts(&self) -> (&'static str, &'static str, String) {
        match self {
            Self::Encoding(coding) => (
                "unsupported-encoding",
                "Unsupported content encoding",
                format!(
                    "the body is sent with Content-Encoding {coding}, which this service does not decode: send it uncompressed"
                ),
            ),
            Self::Timeout(limit) => (
                "body-timeout",
                "The body took too long",
                format!(
                    "the body did not arrive within the body timeout of {:.0} s",
                    limit.as_secs_f64()
                ),
            ),
            Self::Busy { budget } => (
                "bodies-busy",
                "Too many bodies at once",
                format!(
                    "the bodies being read at once would take more than their budget of {budget} bytes: retry after the Retry-After seconds"
                ),
            ),
        }
    }
}

/// `e` with its pointer and message cut by [`clip_echo`].
fn clip_field(e: &FieldError) -> FieldError {
    FieldError::new(clip_echo(&e.pointer), clip_echo(&e.message))
}

/// Most characters of one word (a run without white space) in a problem's texts:
/// longer words are names or values of the request, cut to this prefix and `…`.
pub const MAX_ECHOED_WORD: usize = 64;
/// Most characters of one text (the detail, a pointer, a message) of a problem.
pub const MAX_PROBLEM_TEXT: usize = 1024;
/// Most field errors a problem lists.
pub const MAX_LISTED_ERRORS: usize = 100;

/// `text` with every word over [`MAX_ECHOED_WORD`] characters cut to that prefix
/// and `…`, and the whole cut to [`MAX_PROBLEM_TEXT`] characters and `…`: the
/// service's own words are short, so what this cuts is a request's name or value
/// echoed back. Reads no further into `text` than the result needs.
///
/// ```
/// use fm2cover::api::error::clip_echo;
/// let name = "k".repeat(5_000_000);
/// let cut = clip_echo(&format!("unknown field `{name}`, expected `map`"));
/// assert_eq!(cut, format!("unknown field `{}… expected `map`", "k".repeat(63)));
/// ```
pub fn clip_echo(text: &str) -> String {
    let mut out = String::new();
    let (mut word, mut chars) = (0, 0);
    for c in text.chars() {
        if chars == MAX_PROBLEM_TEXT {
            out.push('…');
            break;
        }
        word = if c.is_whitespace() { 0 } else { word + 1 };
        match word.cmp(&(MAX_ECHOED_WORD + 1)) {
            std::cmp::Ordering::Less => out.push(c),
            std::cmp::Ordering::Equal => out.push('…'),
            std::cmp::Ordering::Greater => continue,
        }
        chars += 1;
    }
    out
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        match &self {
            Self::Internal(what) => tracing::error!(error = %what, "internal error"),
            Self::StoreUnavailable(what) => tracing::error!(error = %what, "job store unavailable"),
            _ => {}
        }
        let status = self.status();
        let body = serde_json::to_vec(&self.problem()).unwrap_or_default();
        let mut response = (
            status,
            [(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON))],
            body,
        )
            .into_response();
        let headers = response.headers_mut();
        if self.leaves_the_body_unread() {
            headers.insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        match self {
            Self::QueueFull { .. } | Self::OverBudget(_) => {
                headers.insert(header::RETRY_AFTER, RETRY_AFTER_FULL_S.into());
            }
            Self::ShuttingDown => {
                headers.insert(header::RETRY_AFTER, RETRY_AFTER_SHUTDOWN_S.into());
            }
            Self::Body(BodyError::Busy { .. }) => {
                headers.insert(header::RETRY_AFTER, RETRY_AFTER_FULL_S.into());
            }
            Self::Body(BodyError::Encoding(_)) => {
                // RFC 7694: the codings this service takes.
                headers.insert(
                    header::ACCEPT_ENCODING,
                    HeaderValue::from_static("identity"),
                );
            }
            Self::StoreUnavailable(_) => {
                headers.insert(header::RETRY_AFTER, RETRY_AFTER_FULL_S.into());
            }
            Self::Unauthorized { wrong } => {
                let value = if wrong {
                    r#"Bearer realm="fm2cover", error="invalid_token""#
                } else {
                    r#"Bearer realm="fm2cover""#
                };
                headers.insert(header::WWW_AUTHENTICATE, HeaderValue::from_static(value));
            }
            _ => {}
        }
        response
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fm2::Fm2Error;

    #[test]
    fn internal_errors_hide_their_details() {
        let p = ApiError::Internal("secret stack trace".into()).problem();
        assert_eq!(p.status, 500);
        assert!(!p.detail.contains("secret"));
    }

    #[test]
    fn plan_errors_map_to_422_with_pointers() {
        let blocked = Fm2Error::Blocked {
            what: "start",
            x: 15.0,
            y: 25.0,
        };
        let e: ApiError = PlanError::from(blocked.clone()).into();
        let p = e.problem();
        assert_eq!(
            (p.status, p.errors[0].pointer.as_str()),
            (422, "/params/flight_level_m")
        );
        // The wire shows the core's own words, at the problem's detail and its field.
        assert_eq!(p.detail, blocked.to_string());
        assert_eq!(p.errors[0].message, blocked.to_string());
        assert_eq!(p.kind, "urn:fm2cover:problem:infeasible");
        let e: ApiError = Failure::TimeLimit(Duration::from_secs(3)).into();
        assert_eq!(e.status(), StatusCode::UNPROCESSABLE_ENTITY);
    }

    #[test]
    fn echoed_names_are_cut_short_in_every_text_of_a_problem() {
        let name = "k".repeat(1_000_000);
        let e = ApiError::Invalid(vec![FieldError::new(
            format!("/{name}"),
            format!("unknown field `{name}`, expected one of `map`, `area`"),
        )]);
        let p = e.problem();
        let size = serde_json::to_string(&p).unwrap().len();
        assert!(size < 1024, "{size} bytes");
        assert_eq!(p.errors[0].pointer, format!("/{}…", "k".repeat(63)));
        assert!(p.errors[0]
            .message
            .ends_with("expected one of `map`, `area`"));
        assert!(p.detail.starts_with("/kkk"), "{}", p.detail);
        // A long text of short words is cut as a whole.
        let words = "ab ".repeat(100_000);
        let cut = clip_echo(&words);
        assert_eq!(cut.chars().count(), MAX_PROBLEM_TEXT + 1);
        assert!(cut.ends_with('…'));
        // Cut on characters, never inside one.
        let wide = "é".repeat(100);
        assert_eq!(clip_echo(&wide), format!("{}…", "é".repeat(64)));
        // The service's own words pass unchanged.
        let own = "the body exceeds the limit of 8388608 bytes";
        assert_eq!(clip_echo(own), own);
    }

    #[test]
    fn a_problem_lists_at_most_a_hundred_field_errors() {
        let errors = (0..5000)
            .map(|i| FieldError::new(format!("/map/obstacles/{i}"), "bad"))
            .collect();
        let p = ApiError::Invalid(errors).problem();
        assert_eq!(p.errors.len(), MAX_LISTED_ERRORS);
        assert!(
            p.detail.starts_with("5000 fields are invalid"),
            "{}",
            p.detail
        );
    }

    #[test]
    fn an_unavailable_store_is_503_with_retry_after_and_hides_its_details() {
        let e: ApiError =
            StoreError::Unavailable("redis at store-host:6379 refused the connection".into())
                .into();
        assert_eq!(e.status(), StatusCode::SERVICE_UNAVAILABLE);
        let p = e.problem();
        assert_eq!(p.kind, "urn:fm2cover:problem:store-unavailable");
        assert!(!p.detail.contains("store-host"), "{}", p.detail);
        let r = e.into_response();
        assert!(r.headers().contains_key(header::RETRY_AFTER));
    }
}
