//! A job as data: its status, progress, input, outcome and the snapshot readers see.
//!
//! Everything here is plain data (no closures, no locks), so that a store shared by
//! several replicas can keep it: the input and the result are serde types.

mod schema;

use std::sync::Arc;
use std::time::{Duration, SystemTime};

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use uuid::Uuid;

use crate::control::Stage;
use crate::plan::{PlanError, PlanResult};
use crate::request::{Mission, PlanRequest};

/// Where a job is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    /// Waiting for a worker.
    Queued,
    /// Planning.
    Running,
    /// Finished with a result.
    Succeeded,
    /// Finished with an error.
    Failed,
    /// Cancelled before it finished.
    Cancelled,
}

impl JobStatus {
    /// Every status, in life order.
    pub const ALL: [JobStatus; 5] = [
        Self::Queued,
        Self::Running,
        Self::Succeeded,
        Self::Failed,
        Self::Cancelled,
    ];

    /// The status's name, as in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Queued => "queued",
            Self::Running => "running",
            Self::Succeeded => "succeeded",
            Self::Failed => "failed",
            Self::Cancelled => "cancelled",
        }
    }

    /// Whether the job has finished (for good).
    pub fn is_terminal(self) -> bool {
        matches!(self, Self::Succeeded | Self::Failed | Self::Cancelled)
    }
}

/// How far a job has come.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct Progress {
    /// The stage running now (or the last one reached).
    #[schema(value_type = schema::Stage)]
    pub stage: Stage,
    /// Fraction of that stage done, 0 … 1.
    pub fraction: f64,
    /// Rough fraction of the whole plan done, 0 … 1 (stages weighted by their usual share of the time).
    pub overall: f64,
}

impl Progress {
    /// `fraction` of `stage` done; the pipeline's stage weights give the overall share.
    pub fn new(stage: Stage, fraction: f64) -> Self {
        Self {
            stage,
            fraction,
            overall: stage.overall(fraction),
        }
    }

    /// A job that has not started.
    pub fn start() -> Self {
        Self::new(Stage::Validate, 0.0)
    }

    /// A plan that is done.
    pub fn done() -> Self {
        Self::new(Stage::Done, 1.0)
    }
}

/// Why a run failed.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The planner's own error (invalid or infeasible request).
    Plan(PlanError),
    /// The run took longer than the per-job time limit.
    TimeLimit(Duration),
    /// The planner panicked (a bug); the details are in the log.
    Panicked,
    /// A plan found infeasible, as a shared store keeps it (the field error that
    /// [`crate::plan::Infeasible::field_error`] gave on the replica that ran it).
    Infeasible(crate::request::FieldError),
    /// The job's runner was lost (its replica died or lost the lease) on each of
    /// this many attempts, the most allowed: it is not run again.
    WorkerLost {
        /// Attempts made.
        attempts: u32,
    },
}

/// What a job needs to run: data only, so that any replica can run it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobInput {
    /// The plan request, as the client sent it (its values are checked by the run).
    pub request: PlanRequest,
    /// The most bytes the job holds while queued and running (estimated from its
    /// sizes, [`super::budget::run_bytes`]), counted against the memory budget.
    #[serde(default)]
    pub bytes: usize,
    /// For a sub-job of a fleet plan: the vehicle's share it plans (the request is
    /// the whole fleet's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub part: Option<crate::plan::fleet::parts::Part>,
}

impl JobInput {
    /// The input of a plan of `request`, counted as the request's own bytes
    /// ([`super::budget::request_bytes`]).
    pub fn plan(request: PlanRequest) -> Self {
        let bytes = super::budget::request_bytes(&request.map);
        Self {
            request,
            bytes,
            part: None,
        }
    }

    /// The input of a plan of `request` that holds at most `bytes` while it runs.
    pub fn with_bytes(request: PlanRequest, bytes: usize) -> Self {
        Self {
            request,
            bytes,
            part: None,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// With a result.
    Succeeded(Arc<PlanResult>),
    /// With an error.
    Failed(Failure),
    /// Stopped at a checkpoint after a cancel.
    Cancelled,
}

impl Outcome {
    /// The status a job ending so takes.
    pub fn status(&self) -> JobStatus {
        match self {
            Self::Succeeded(_) => JobStatus::Succeeded,
            Self::Failed(_) => JobStatus::Failed,
            Self::Cancelled => JobStatus::Cancelled,
        }
    }
}

/// A job as seen from outside, at one instant (its result is read on its own, see
/// [`super::JobStore::result`]).
#[derive(Debug, Clone, PartialEq)]
pub struct JobSnapshot {
    /// The job's id.
    pub id: Uuid,
    /// Its status.
    pub status: JobStatus,
    /// Its progress.
    pub progress: Progress,
    /// Whether a cancel was asked for.
    pub cancel_requested: bool,
    /// When it was submitted.
    pub created_at: SystemTime,
    /// When a worker took it.
    pub started_at: Option<SystemTime>,
    /// When it finished.
    pub finished_at: Option<SystemTime>,
    /// Why it failed.
    pub failure: Option<Failure>,
}

/// What a job's work gives: its result and, for a plan that replans may reuse, the
/// request and its parsed form.
pub struct Planned {
    /// The result.
    pub result: PlanResult,
    /// Kept (within [`super::JobSettings::held_bytes`]) to build a
    /// [`HeldPlan`](crate::replan::HeldPlan).
    pub keep: Option<(PlanRequest, Mission)>,
}

impl From<PlanResult> for Planned {
    fn from(result: PlanResult) -> Self {
        Self { result, keep: None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a shared store would write and read back: the input and the result.
    #[test]
    fn the_input_and_the_result_round_trip_through_json() {
        let input = JobInput::plan(crate::examples::paper());
        let text = serde_json::to_string(&input).unwrap();
        assert_eq!(serde_json::from_str::<JobInput>(&text).unwrap(), input);
        let result = crate::plan::plan_request(
            &input.request,
            &crate::request::Limits::default(),
            &crate::control::Control::new(),
        )
        .unwrap();
        let text = serde_json::to_string(&result).unwrap();
        let back: PlanResult = serde_json::from_str(&text).unwrap();
        let as_read: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_value(&back).unwrap(), as_read);
        assert_eq!(back.path.len(), result.path.len());
    }
}
