//! The job store's interface: where jobs are kept from submit until they expire.
//!
//! [`MemoryStore`](super::MemoryStore) keeps them in this process. The interface is
//! shaped for a store that several replicas share as well: every method may fail
//! with [`StoreError::Unavailable`], a run's writes carry the [`Lease`] its start
//! gave (so that such a store can refuse the writes of a run it has handed to
//! another replica since), a cancel is a flag any replica can set and the running
//! one learns at its next progress report, and the input and the result are data.
//! Methods are synchronous and short (the memory store answers under a lock).

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use uuid::Uuid;

use super::budget::OverBudget;
use super::job::{JobInput, JobSnapshot, JobStatus, Outcome, Progress};
use super::pool::Rejected;
use crate::plan::PlanResult;

/// Why the store could not answer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StoreError {
    /// The store cannot be reached now; the request may be retried later.
    #[error("the job store is unavailable: {0}")]
    Unavailable(String),
    /// The job would not fit the memory budget, even with the finished jobs that
    /// could give way gone (only [`JobStore::create`] and
    /// [`JobStore::make_room`] answer so).
    #[error(transparent)]
    OverBudget(#[from] OverBudget),
    /// A shared queue refused the job (full), as a local pool would.
    #[error(transparent)]
    Rejected(#[from] Rejected),
}

/// The right to write a run's progress and outcome, given by [`JobStore::start`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lease {
    /// The job.
    pub id: Uuid,
    /// Which start of the job this is (1 for the first): a store that re-runs the
    /// jobs of a lost replica refuses the writes of an older attempt.
    pub attempt: u32,
}

/// A job taken for running.
#[derive(Debug, Clone)]
pub struct Claim {
    /// For the run's later writes.
    pub lease: Lease,
    /// What to run.
    pub input: JobInput,
    /// When the job was submitted.
    pub created_at: SystemTime,
}

/// What a running job learns when it reports progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Standing {
    /// Carry on.
    Running,
    /// A cancel was asked for: stop at the next checkpoint.
    CancelRequested,
    /// The lease is no longer this run's (the job was deleted or handed on): stop,
    /// and expect the finish to be refused.
    Lost,
}

/// What [`JobStore::finish`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum Finished {
    /// The outcome is recorded.
    Recorded {
        /// The job as it now is.
        snapshot: JobSnapshot,
        /// Older finished jobs dropped to keep the store within its bound.
        evicted: Vec<Uuid>,
    },
    /// The lease was no longer this run's: nothing was written.
    Lost,
}

/// What [`JobStore::cancel`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum Cancel {
    /// The job was queued: it is cancelled now and will not run.
    Cancelled(JobSnapshot),
    /// The job is running: it stops at its next checkpoint.
    Requested(JobSnapshot),
    /// The job had already finished: nothing changed.
    Finished(JobSnapshot),
}

impl Cancel {
    /// The job after the cancel.
    pub fn snapshot(&self) -> &JobSnapshot {
        match self {
            Self::Cancelled(s) | Self::Requested(s) | Self::Finished(s) => s,
        }
    }
}

/// Where jobs live between submit and expiry.
///
/// A job is created queued, taken by one runner ([`start`](Self::start)), reports
/// progress and is finished with an outcome under the lease it was given. Finished
/// jobs are kept for a time to live and up to a bounded count; reads treat an
/// expired job as gone even before [`expire`](Self::expire) drops it. Unknown ids
/// give `Ok(None)`.
pub trait JobStore: Send + Sync {
    /// Keep a new job, queued, with what it needs to run, counting its
    /// [`JobInput::bytes`] against the memory budget until it finishes (then its
    /// result's). If they do not fit, the oldest finished jobs give way (reported by
    /// the next [`expire`](Self::expire)); if that is not enough, nothing changes and
    /// the answer is [`StoreError::OverBudget`]. Queued and running jobs never give way.
    fn create(&self, input: JobInput) -> Result<JobSnapshot, StoreError>;

    /// Take a queued job for running: it becomes running, and its input comes back
    /// with the lease for its writes. `None` if it is not queued any more
    /// (cancelled while it waited, or gone).
    fn start(&self, id: Uuid) -> Result<Option<Claim>, StoreError>;

    /// The job `id`.
    fn get(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError>;

    /// The result of `id`, once it has succeeded.
    fn result(&self, id: Uuid) -> Result<Option<Arc<PlanResult>>, StoreError>;

    /// Record a running job's progress; the answer says whether to go on.
    fn set_progress(&self, lease: &Lease, progress: Progress) -> Result<Standing, StoreError>;

    /// Record how a run ended, and drop the oldest finished jobs beyond the bound.
    fn finish(&self, lease: &Lease, outcome: Outcome) -> Result<Finished, StoreError>;

    /// Ask `id` to stop: a queued job is cancelled at once, a running one is flagged
    /// (its runner learns it at its next progress report), a finished one is left.
    fn cancel(&self, id: Uuid) -> Result<Option<Cancel>, StoreError>;

    /// Forget `id` whatever its state, returning its last snapshot. A run still
    /// going is not stopped by this (cancel it first); its finish is then refused.
    fn delete(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError>;

    /// Drop the finished jobs older than the time to live; returns their ids, and
    /// those of the finished jobs that gave way to new ones since the last call.
    fn expire(&self) -> Result<Vec<Uuid>, StoreError>;

    /// Drop the oldest finished jobs until `bytes` more would fit the memory budget
    /// (for work held outside the store: the answered-when-done plans), returning
    /// their ids; [`StoreError::OverBudget`], dropping nothing, if that cannot be
    /// done.
    fn make_room(&self, bytes: usize) -> Result<Vec<Uuid>, StoreError>;

    /// Jobs kept, by status (every status, in [`JobStatus::ALL`] order).
    fn counts(&self) -> Result<Vec<(JobStatus, usize)>, StoreError>;

    /// Whether runners take their jobs from the store ([`claim`](Self::claim)),
    /// as from a queue that several replicas share, rather than by the id that
    /// [`create`](Self::create) gave to the replica that queued it.
    fn pulls(&self) -> bool {
        false
    }

    /// Take the next job any replica queued for running (waiting at most `wait`
    /// for one), jobs whose runner was lost past their lease first. `None` if none
    /// came. Only for a store that [`pulls`](Self::pulls).
    fn claim(&self, wait: Duration) -> Result<Option<Claim>, StoreError> {
        let _ = wait;
        Ok(None)
    }

    /// Keep the lease of a run alive while it goes, and set `cancel` when a cancel
    /// is asked for anywhere or the lease is lost; until [`finish`](Self::finish)
    /// or [`release`](Self::release). A store in this process needs nothing.
    fn watch(&self, lease: &Lease, cancel: Arc<AtomicBool>) {
        let _ = (lease, cancel);
    }

    /// Give an unfinished run's job back to the queue (shutdown), for another
    /// runner to take at once; `false` if the lease was no longer this run's.
    fn release(&self, lease: &Lease) -> Result<bool, StoreError> {
        let _ = lease;
        Ok(false)
    }

    /// Sub-jobs, when this store runs them (a store that replicas share).
    fn children(&self) -> Option<&dyn super::children::Children> {
        None
    }

    /// Whether the store can answer now (readiness).
    fn check(&self) -> Result<(), StoreError> {
        Ok(())
    }
}
