//! What the Redis store writes: compressed JSON blobs, and a job's hash fields
//! read back into a [`JobSnapshot`].

use std::collections::HashMap;
use std::io::{Read, Write};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use flate2::read::DeflateDecoder;
use flate2::write::DeflateEncoder;
use flate2::Compression;
use serde::{Deserialize, Serialize};
use uuid::Uuid;

use crate::control::Stage;
use crate::jobs::job::{Failure, JobSnapshot, JobStatus, Progress};
use crate::plan::PlanError;
use crate::request::{FieldError, InvalidRequest};

/// `value` as JSON, deflated at the fast level (the results are mostly floats
/// with many digits: about half their size at any level, so the fastest).
pub fn pack<T: Serialize>(value: &T) -> Result<Vec<u8>, String> {
    let json = serde_json::to_vec(value).map_err(|e| format!("encoding: {e}"))?;
    let mut out = DeflateEncoder::new(Vec::with_capacity(json.len() / 3), Compression::fast());
    out.write_all(&json)
        .and_then(|_| out.finish())
        .map_err(|e| format!("compressing: {e}"))
}

/// What [`pack`] wrote.
pub fn unpack<T: for<'de> Deserialize<'de>>(bytes: &[u8]) -> Result<T, String> {
    let mut json = Vec::with_capacity(bytes.len() * 4);
    DeflateDecoder::new(bytes)
        .read_to_end(&mut json)
        .map_err(|e| format!("decompressing: {e}"))?;
    serde_json::from_slice(&json).map_err(|e| format!("decoding: {e}"))
}

/// A failure as the store keeps it: what the API shows of it survives.
#[derive(Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Stored {
    Invalid { errors: Vec<FieldError> },
    Infeasible { error: FieldError },
    Cancelled,
    TimeLimit { ms: u64 },
    Panicked,
    WorkerLost { attempts: u32 },
}

/// `failure` as JSON text.
pub fn failure_text(failure: &Failure) -> String {
    let stored = match failure {
        Failure::Plan(PlanError::Invalid(InvalidRequest(errors))) => Stored::Invalid {
            errors: errors.clone(),
        },
        Failure::Plan(PlanError::Infeasible(why)) => Stored::Infeasible {
            error: why.field_error(),
        },
        Failure::Plan(PlanError::Cancelled) => Stored::Cancelled,
        Failure::TimeLimit(d) => Stored::TimeLimit {
            ms: d.as_millis() as u64,
        },
        Failure::Panicked => Stored::Panicked,
        Failure::Infeasible(error) => Stored::Infeasible {
            error: error.clone(),
        },
        Failure::WorkerLost { attempts } => Stored::WorkerLost {
            attempts: *attempts,
        },
    };
    serde_json::to_string(&stored).unwrap_or_default()
}

/// What [`failure_text`] wrote (`None` if unreadable).
pub fn failure(text: &str) -> Option<Failure> {
    Some(match serde_json::from_str::<Stored>(text).ok()? {
        Stored::Invalid { errors } => Failure::Plan(PlanError::Invalid(InvalidRequest(errors))),
        Stored::Infeasible { error } => Failure::Infeasible(error),
        Stored::Cancelled => Failure::Plan(PlanError::Cancelled),
        Stored::TimeLimit { ms } => Failure::TimeLimit(Duration::from_millis(ms)),
        Stored::Panicked => Failure::Panicked,
        Stored::WorkerLost { attempts } => Failure::WorkerLost { attempts },
    })
}

/// Milliseconds since the Unix epoch.
pub fn millis(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
}

fn time(ms: &str) -> Option<SystemTime> {
    let ms: u64 = ms.parse().ok().filter(|&m| m > 0)?;
    Some(UNIX_EPOCH + Duration::from_millis(ms))
}

/// A stage's name, as in JSON.
pub fn stage_name(stage: Stage) -> String {
    serde_json::to_value(stage)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn status(text: &str) -> Option<JobStatus> {
    JobStatus::ALL.into_iter().find(|s| s.as_str() == text)
}

/// The snapshot of job `id` from its hash (`None` if empty or unreadable).
pub fn snapshot(id: Uuid, h: &HashMap<String, String>) -> Option<JobSnapshot> {
    let get = |k: &str| h.get(k).map(String::as_str).unwrap_or("");
    let status = status(get("status"))?;
    let stage = serde_json::from_value(serde_json::Value::String(get("stage").into()))
        .unwrap_or(Stage::Validate);
    let progress = match status {
        JobStatus::Succeeded => Progress::done(),
        _ => Progress::new(stage, get("fraction").parse().unwrap_or(0.0)),
    };
    Some(JobSnapshot {
        id,
        status,
        progress,
        cancel_requested: get("cancel") == "1",
        created_at: time(get("created")).unwrap_or(UNIX_EPOCH),
        started_at: time(get("started")),
        finished_at: time(get("finished")),
        failure: h.get("failure").and_then(|t| failure(t)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failures_and_blobs_round_trip() {
        let cases = [
            Failure::Plan(PlanError::Invalid(InvalidRequest(vec![FieldError::new(
                "/map/width",
                "must be at least 2",
            )]))),
            Failure::Infeasible(FieldError::new("/start", "start is in terrain")),
            Failure::TimeLimit(Duration::from_millis(1500)),
            Failure::Panicked,
            Failure::WorkerLost { attempts: 3 },
        ];
        for f in cases {
            assert_eq!(failure(&failure_text(&f)), Some(f));
        }
        let input = crate::jobs::JobInput::plan(crate::examples::paper());
        let packed = pack(&input).unwrap();
        let json = serde_json::to_vec(&input).unwrap();
        assert!(
            packed.len() < json.len(),
            "{} vs {}",
            packed.len(),
            json.len()
        );
        assert_eq!(unpack::<crate::jobs::JobInput>(&packed).unwrap(), input);
        assert_eq!(stage_name(Stage::Arrival), "arrival");
    }
}
