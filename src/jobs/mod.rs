//! The bounded queue onto a rayon pool and the in-memory job store with a time to live.
//!
//! Nothing here knows HTTP: the API hands in closures that plan, and reads back
//! snapshots of jobs. Planning never runs on the async runtime.

pub mod pool;
pub mod store;
mod time;

pub use pool::{Pool, Rejected};
pub use store::{Failure, JobSettings, JobSnapshot, JobStatus, Jobs, Planned, Progress, RunError};
pub use time::rfc3339;
