//! Jobs from a store that several replicas share ([`JobStore::pulls`]): queued
//! there by any replica, taken by a replica only when one of its workers is free,
//! handed back at shutdown if they could not finish within the grace period.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Weak};
use std::time::Duration;

use super::{lock, Jobs, SubmitError};
use crate::jobs::job::{JobInput, JobSnapshot};
use crate::jobs::store::Claim;

/// Longest wait for a new job in one claim (a closed pool is noticed after it).
const CLAIM_WAIT: Duration = Duration::from_millis(500);
/// How often a replica with no free worker looks again.
const BUSY_POLL: Duration = Duration::from_millis(5);
/// How long to wait after the store failed before trying again.
const RETRY: Duration = Duration::from_millis(500);

impl Jobs {
    /// Queue a job in the shared store, for any replica to run.
    pub(super) fn submit_shared(&self, input: JobInput) -> Result<JobSnapshot, SubmitError> {
        if self.pool.is_closed() {
            return Err(crate::jobs::Rejected::ShuttingDown.into());
        }
        let snapshot = self.store.create(input)?;
        metrics::counter!("fm2cover_jobs_submitted_total").increment(1);
        Ok(snapshot)
    }

    /// Whether a worker is free for one more job.
    fn has_free_worker(&self) -> bool {
        self.pool.running() + self.pool.queue_depth() < self.pool.workers()
    }

    /// Run a claimed job on the pool, its lease kept alive from now; the job goes
    /// back to the store if the pool takes no more work.
    fn run_claimed(self: &Arc<Self>, claim: Claim) {
        let (id, lease) = (claim.lease.id, claim.lease.clone());
        let cancel = Arc::new(AtomicBool::new(false));
        self.store.watch(&lease, Arc::clone(&cancel));
        lock(&self.local).insert(id, Arc::clone(&cancel));
        lock(&self.claimed).insert(id, lease.clone());
        let me = Arc::downgrade(self);
        let submitted = self.pool.try_submit(move || {
            if let Some(jobs) = me.upgrade() {
                jobs.execute_claimed(claim, cancel);
                lock(&jobs.local).remove(&id);
                lock(&jobs.claimed).remove(&id);
            }
        });
        if submitted.is_err() {
            lock(&self.local).remove(&id);
            lock(&self.claimed).remove(&id);
            if let Err(e) = self.store.release(&lease) {
                tracing::warn!(job = %id, error = %e, "a job not run stays claimed until its lease runs out");
            }
        }
    }

    /// Give every job this replica still runs back to the store (and stop their
    /// runs, whose writes the store refuses from now on); returns how many.
    pub(super) fn hand_back(&self) -> usize {
        let leases: Vec<_> = lock(&self.claimed).drain().map(|(_, l)| l).collect();
        let mut handed = 0;
        for lease in &leases {
            match self.store.release(lease) {
                Ok(true) => handed += 1,
                Ok(false) => {}
                Err(e) => {
                    tracing::warn!(job = %lease.id, error = %e, "not handed back: another replica takes it once its lease runs out")
                }
            }
            if let Some(flag) = lock(&self.local).get(&lease.id) {
                flag.store(true, Ordering::SeqCst);
            }
        }
        tracing::info!(handed, "jobs handed back to the shared queue");
        handed
    }

    /// Whether the job store can answer now.
    pub fn check_store(&self) -> Result<(), crate::jobs::StoreError> {
        self.store.check()
    }
}

/// Take jobs from the shared store while a worker is free, until the pool closes
/// or the jobs are dropped.
pub(super) fn spawn_puller(jobs: Weak<Jobs>) -> std::io::Result<()> {
    std::thread::Builder::new()
        .name("fm2cover-puller".into())
        .spawn(move || loop {
            let Some(jobs) = jobs.upgrade() else { break };
            if jobs.pool.is_closed() {
                break;
            }
            if !jobs.has_free_worker() {
                drop(jobs);
                std::thread::sleep(BUSY_POLL);
                continue;
            }
            match jobs.store.claim(CLAIM_WAIT) {
                Ok(Some(claim)) => jobs.run_claimed(claim),
                Ok(None) => {}
                Err(e) => {
                    tracing::warn!(error = %e, "no job taken from the shared store");
                    drop(jobs);
                    std::thread::sleep(RETRY);
                }
            }
        })
        .map(|_| ())
}
