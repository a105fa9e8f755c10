//! Sub-jobs: the jobs a running job queues for any replica to take (a fleet plan's
//! vehicle shares), which it waits for and whose results it joins.
//!
//! Only a store that several replicas share has them ([`JobStore::children`]): a
//! child is a job like any other (claimed by any replica with a free worker,
//! leased, fenced, redelivered when its runner is lost, cancelled by its flag), and
//! besides its parent may take it itself while it waits, so that a parent never
//! waits on a child nobody can run (every worker holding a parent).
//!
//! [`JobStore::children`]: super::JobStore::children

use uuid::Uuid;

use super::job::JobInput;
use super::store::{Claim, Finished, Lease, StoreError};
use crate::plan::fleet::parts::PartResult;

/// What a store that runs sub-jobs does besides [`super::JobStore`].
pub trait Children: Send + Sync {
    /// Queue `inputs` as the children of the run `parent` holds, once: when the
    /// job has children already (queued by an earlier run of it, lost since) their
    /// ids come back and nothing is queued. `Ok(None)` if the lease is not this
    /// run's any more.
    fn spawn(&self, parent: &Lease, inputs: Vec<JobInput>)
        -> Result<Option<Vec<Uuid>>, StoreError>;

    /// The children of job `parent`, in the order they were queued (none if it
    /// has none).
    fn of(&self, parent: Uuid) -> Result<Vec<Uuid>, StoreError>;

    /// Take child `id` for the run `parent` holds, to run it on the parent's own
    /// worker: if it is queued, or its runner is lost (its lease ran out, or the
    /// run of the parent that took it is not `parent`'s). `None` if it is running
    /// elsewhere, finished or gone.
    fn take(&self, parent: &Lease, id: Uuid) -> Result<Option<Claim>, StoreError>;

    /// Record a child's success with its output.
    fn succeed(&self, lease: &Lease, output: &PartResult) -> Result<Finished, StoreError>;

    /// The output of a child that has succeeded.
    fn output(&self, id: Uuid) -> Result<Option<PartResult>, StoreError>;
}
