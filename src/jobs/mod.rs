//! Jobs: plans queued onto a bounded pool, kept in a store with a time to live.
//!
//! Nothing here knows HTTP: the API hands in the planner and job inputs, and reads
//! back snapshots of jobs. Planning never runs on the async runtime.
//!
//! - [`job`]: a job as data (status, progress, input, outcome, snapshot).
//! - [`store`]: the [`JobStore`] interface; [`memory`]: the in-memory store.
//! - [`runner`]: [`Jobs`], which takes a job from submit to finish and runs the
//!   answered-when-done plans; [`pool`]: the bounded queue and its workers.
//! - [`redis`]: the store in Redis, shared by every replica.
//! - [`children`]: sub-jobs that any replica may take (a fleet's vehicle shares).
//! - [`held`]: this replica's cache of plans kept for fast replans.
//! - [`budget`]: the memory budget's [`Ledger`] and the byte estimates it counts.
//! - [`clock`]: the time the store reads; [`time`]: RFC 3339 timestamps.

pub mod budget;
pub mod children;
pub mod clock;
#[cfg(test)]
mod conformance;
pub mod held;
pub mod job;
pub mod memory;
pub mod pool;
pub mod redis;
pub mod runner;
pub mod store;
mod time;

pub use self::redis::{RedisSettings, RedisStore};
pub use budget::{Ledger, OverBudget, Reservation};
pub use clock::{Clock, ManualClock, SystemClock};
pub use held::HeldPlans;
pub use job::{Failure, JobInput, JobSnapshot, JobStatus, Outcome, Planned, Progress};
pub use memory::{MemoryStore, Retention};
pub use pool::{Pool, Rejected};
pub use runner::{Deletion, HeldJob, JobSettings, Jobs, Planner, RunError, SubmitError};
pub use store::{Cancel, Claim, Finished, JobStore, Lease, Standing, StoreError};
pub use time::rfc3339;
