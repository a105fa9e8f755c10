//! The job store in this process's memory: a map of jobs, finished ones kept for a
//! time to live and up to a bounded count, every job's bytes counted in a
//! [`Ledger`] (the memory budget).

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use uuid::Uuid;

use super::budget::{result_bytes, Ledger, OverBudget};
use super::clock::Clock;
use super::job::{JobInput, JobSnapshot, JobStatus, Outcome, Progress};
use super::store::{Cancel, Claim, Finished, JobStore, Lease, Standing, StoreError};
use crate::plan::PlanResult;

/// How long finished jobs are kept, and how many.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Retention {
    /// Time to live of a finished job.
    pub ttl: Duration,
    /// Most finished jobs kept; beyond, the oldest go first.
    pub max_finished: usize,
}

/// Jobs in memory. Never fails, but refuses a job that would not fit its ledger.
#[derive(Debug)]
pub struct MemoryStore {
    inner: Mutex<Inner>,
    retention: Retention,
    clock: Arc<dyn Clock>,
    ledger: Arc<Ledger>,
}

/// Bytes a job holds once its input and result are gone (its snapshot).
const SNAPSHOT_BYTES: usize = 1024;

#[derive(Debug, Default)]
struct Inner {
    jobs: HashMap<Uuid, Entry>,
    /// Finished jobs, oldest first: eviction by count and by age reads from the front.
    finished: VecDeque<Uuid>,
    /// Finished jobs dropped to make room for a new one, until [`JobStore::expire`]
    /// reports them.
    evicted: Vec<Uuid>,
}

#[derive(Debug)]
struct Entry {
    snapshot: JobSnapshot,
    /// Kept while queued; the run takes it.
    input: Option<JobInput>,
    result: Option<Arc<PlanResult>>,
    attempt: u32,
    finished_instant: Option<Instant>,
    /// Taken from the ledger: the input's run while queued or running, the
    /// result's once finished.
    bytes: usize,
}

impl Entry {
    fn expired(&self, now: Instant, ttl: Duration) -> bool {
        self.finished_instant
            .is_some_and(|t| now.saturating_duration_since(t) >= ttl)
    }
}

impl MemoryStore {
    /// An empty store that keeps finished jobs as `retention` says, reading time
    /// from `clock`.
    pub fn new(retention: Retention, clock: Arc<dyn Clock>) -> Self {
        Self::with_ledger(retention, clock, Ledger::new(usize::MAX))
    }

    /// [`MemoryStore::new`] whose jobs count their bytes in `ledger`.
    pub fn with_ledger(retention: Retention, clock: Arc<dyn Clock>, ledger: Arc<Ledger>) -> Self {
        Self {
            inner: Mutex::new(Inner::default()),
            retention,
            clock,
            ledger,
        }
    }

    /// Drop `id`, giving back its bytes.
    fn drop_entry(&self, inner: &mut Inner, id: Uuid) -> Option<Entry> {
        let e = inner.jobs.remove(&id)?;
        self.ledger.give(e.bytes);
        Some(e)
    }

    /// Let `e` hold `bytes` from now on (what it holds is in memory already).
    fn recharge(&self, e: &mut Entry, bytes: usize) {
        self.ledger.give(e.bytes);
        self.ledger.force_take(bytes);
        e.bytes = bytes;
    }

    /// Take `bytes` from the ledger, dropping the oldest finished jobs first if that
    /// makes room (queued and running ones are never dropped); the dropped ids, or
    /// why it could not.
    fn take(&self, inner: &mut Inner, bytes: usize) -> Result<Vec<Uuid>, OverBudget> {
        let mut evicted = Vec::new();
        let room = self.ledger.budget().saturating_sub(self.ledger.used());
        let freeable: usize = inner
            .finished
            .iter()
            .filter_map(|id| inner.jobs.get(id))
            .map(|e| e.bytes)
            .sum();
        if bytes > room.saturating_add(freeable) {
            return Err(OverBudget {
                needed: bytes,
                free: room,
                budget: self.ledger.budget(),
            });
        }
        while !self.ledger.try_take(bytes) {
            let Some(old) = inner.finished.pop_front() else {
                return Err(OverBudget {
                    needed: bytes,
                    free: self.ledger.budget().saturating_sub(self.ledger.used()),
                    budget: self.ledger.budget(),
                });
            };
            self.drop_entry(inner, old);
            evicted.push(old);
        }
        Ok(evicted)
    }

    fn inner(&self) -> MutexGuard<'_, Inner> {
        // Nothing panics while the lock is held, but a poisoned lock must not take
        // the service down either.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The live (not expired) entry of `id`.
    fn live<'a>(&self, inner: &'a mut Inner, id: Uuid) -> Option<&'a mut Entry> {
        let now = self.clock.instant();
        inner
            .jobs
            .get_mut(&id)
            .filter(|e| !e.expired(now, self.retention.ttl))
    }

    /// The running entry `lease` names, if the lease is still its run's.
    fn leased<'a>(&self, inner: &'a mut Inner, lease: &Lease) -> Option<&'a mut Entry> {
        inner
            .jobs
            .get_mut(&lease.id)
            .filter(|e| e.attempt == lease.attempt && e.snapshot.status == JobStatus::Running)
    }

    /// Mark `id` finished now and drop the oldest finished jobs beyond the bound.
    fn retire(&self, inner: &mut Inner, id: Uuid) -> Vec<Uuid> {
        inner.finished.push_back(id);
        let mut evicted = Vec::new();
        while inner.finished.len() > self.retention.max_finished {
            if let Some(old) = inner.finished.pop_front() {
                self.drop_entry(inner, old);
                evicted.push(old);
            }
        }
        evicted
    }
}

impl JobStore for MemoryStore {
    fn create(&self, input: JobInput) -> Result<JobSnapshot, StoreError> {
        let snapshot = JobSnapshot {
            id: Uuid::new_v4(),
            status: JobStatus::Queued,
            progress: Progress::start(),
            cancel_requested: false,
            created_at: self.clock.now(),
            started_at: None,
            finished_at: None,
            failure: None,
        };
        let bytes = input.bytes;
        let mut inner = self.inner();
        // Finished jobs dropped to make room are gone as if evicted by count: their
        // held plans (outside the store) go when their ids are next swept.
        let evicted = self
            .take(&mut inner, bytes)
            .map_err(StoreError::OverBudget)?;
        inner.evicted.extend(evicted);
        let entry = Entry {
            snapshot: snapshot.clone(),
            input: Some(input),
            result: None,
            attempt: 0,
            finished_instant: None,
            bytes,
        };
        inner.jobs.insert(snapshot.id, entry);
        Ok(snapshot)
    }

    fn start(&self, id: Uuid) -> Result<Option<Claim>, StoreError> {
        let now = self.clock.now();
        let mut inner = self.inner();
        let Some(e) = inner.jobs.get_mut(&id) else {
            return Ok(None);
        };
        if e.snapshot.status != JobStatus::Queued {
            return Ok(None);
        }
        let Some(input) = e.input.take() else {
            return Ok(None);
        };
        e.attempt += 1;
        e.snapshot.status = JobStatus::Running;
        e.snapshot.started_at = Some(now);
        Ok(Some(Claim {
            lease: Lease {
                id,
                attempt: e.attempt,
            },
            input,
            created_at: e.snapshot.created_at,
        }))
    }

    fn get(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        let mut inner = self.inner();
        Ok(self.live(&mut inner, id).map(|e| e.snapshot.clone()))
    }

    fn result(&self, id: Uuid) -> Result<Option<Arc<PlanResult>>, StoreError> {
        let mut inner = self.inner();
        Ok(self.live(&mut inner, id).and_then(|e| e.result.clone()))
    }

    fn set_progress(&self, lease: &Lease, progress: Progress) -> Result<Standing, StoreError> {
        let mut inner = self.inner();
        let Some(e) = self.leased(&mut inner, lease) else {
            return Ok(Standing::Lost);
        };
        e.snapshot.progress = progress;
        Ok(if e.snapshot.cancel_requested {
            Standing::CancelRequested
        } else {
            Standing::Running
        })
    }

    fn finish(&self, lease: &Lease, outcome: Outcome) -> Result<Finished, StoreError> {
        let (now, instant) = (self.clock.now(), self.clock.instant());
        let mut inner = self.inner();
        let Some(e) = self.leased(&mut inner, lease) else {
            return Ok(Finished::Lost);
        };
        let s = &mut e.snapshot;
        s.status = outcome.status();
        let bytes = match outcome {
            Outcome::Succeeded(result) => {
                s.progress = Progress::done();
                let bytes = result_bytes(&result);
                e.result = Some(result);
                bytes
            }
            Outcome::Failed(failure) => {
                s.failure = Some(failure);
                SNAPSHOT_BYTES
            }
            Outcome::Cancelled => SNAPSHOT_BYTES,
        };
        s.finished_at = Some(now);
        e.finished_instant = Some(instant);
        let snapshot = s.clone();
        self.recharge(e, bytes);
        let evicted = self.retire(&mut inner, lease.id);
        Ok(Finished::Recorded { snapshot, evicted })
    }

    fn cancel(&self, id: Uuid) -> Result<Option<Cancel>, StoreError> {
        let (now, instant) = (self.clock.now(), self.clock.instant());
        let mut inner = self.inner();
        let Some(e) = self.live(&mut inner, id) else {
            return Ok(None);
        };
        let s = &mut e.snapshot;
        match s.status {
            JobStatus::Queued => {
                s.cancel_requested = true;
                s.status = JobStatus::Cancelled;
                s.finished_at = Some(now);
                e.finished_instant = Some(instant);
                e.input = None;
                let snapshot = s.clone();
                self.recharge(e, SNAPSHOT_BYTES);
                // From now on it counts among the finished jobs.
                self.retire(&mut inner, id);
                Ok(Some(Cancel::Cancelled(snapshot)))
            }
            JobStatus::Running => {
                s.cancel_requested = true;
                Ok(Some(Cancel::Requested(s.clone())))
            }
            _ => Ok(Some(Cancel::Finished(s.clone()))),
        }
    }

    fn delete(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        let now = self.clock.instant();
        let mut inner = self.inner();
        let Some(e) = self.drop_entry(&mut inner, id) else {
            return Ok(None);
        };
        if e.finished_instant.is_some() {
            inner.finished.retain(|f| *f != id);
        }
        Ok((!e.expired(now, self.retention.ttl)).then_some(e.snapshot))
    }

    fn expire(&self) -> Result<Vec<Uuid>, StoreError> {
        let now = self.clock.instant();
        let mut inner = self.inner();
        let mut dropped = std::mem::take(&mut inner.evicted);
        while let Some(&id) = inner.finished.front() {
            let expired = inner
                .jobs
                .get(&id)
                .is_none_or(|e| e.expired(now, self.retention.ttl));
            if !expired {
                break;
            }
            inner.finished.pop_front();
            self.drop_entry(&mut inner, id);
            dropped.push(id);
        }
        Ok(dropped)
    }

    fn make_room(&self, bytes: usize) -> Result<Vec<Uuid>, StoreError> {
        let mut inner = self.inner();
        let evicted = self
            .take(&mut inner, bytes)
            .map_err(StoreError::OverBudget)?;
        // Only room was asked for: the bytes are the caller's to take.
        self.ledger.give(bytes);
        Ok(evicted)
    }

    fn counts(&self) -> Result<Vec<(JobStatus, usize)>, StoreError> {
        let now = self.clock.instant();
        let inner = self.inner();
        let mut counts = JobStatus::ALL.map(|s| (s, 0));
        for e in inner.jobs.values() {
            if !e.expired(now, self.retention.ttl) {
                if let Some(c) = counts.iter_mut().find(|(s, _)| *s == e.snapshot.status) {
                    c.1 += 1;
                }
            }
        }
        Ok(counts.to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::{Failure, ManualClock};
    use crate::plan::PlanError;

    const TTL: Duration = Duration::from_secs(60);

    fn store(max_finished: usize) -> (MemoryStore, Arc<ManualClock>) {
        let clock = Arc::new(ManualClock::new());
        let retention = Retention {
            ttl: TTL,
            max_finished,
        };
        (MemoryStore::new(retention, clock.clone()), clock)
    }

    fn input() -> JobInput {
        JobInput::plan(crate::examples::paper())
    }

    /// A job created and finished with `outcome`.
    fn finished(store: &MemoryStore, outcome: Outcome) -> Uuid {
        let id = store.create(input()).unwrap().id;
        let claim = store.start(id).unwrap().unwrap();
        assert!(matches!(
            store.finish(&claim.lease, outcome).unwrap(),
            Finished::Recorded { .. }
        ));
        id
    }

    #[test]
    fn a_job_goes_from_queued_to_finished_under_its_lease_on_the_clock() {
        let (store, clock) = store(8);
        let created = store.create(input()).unwrap();
        assert_eq!(created.status, JobStatus::Queued);
        assert_eq!(created.created_at, clock.now());
        clock.advance(Duration::from_secs(2));
        let claim = store.start(created.id).unwrap().unwrap();
        assert_eq!(claim.input, input());
        assert_eq!(claim.created_at, created.created_at);
        assert!(store.start(created.id).unwrap().is_none(), "taken once");
        let running = store.get(created.id).unwrap().unwrap();
        assert_eq!(running.status, JobStatus::Running);
        assert_eq!(running.started_at, Some(clock.now()));
        let progress = Progress::new(crate::control::Stage::De, 0.5);
        assert_eq!(
            store.set_progress(&claim.lease, progress).unwrap(),
            Standing::Running
        );
        assert_eq!(store.get(created.id).unwrap().unwrap().progress, progress);
        clock.advance(Duration::from_secs(3));
        let failure = Failure::Plan(PlanError::Cancelled);
        let Finished::Recorded { snapshot, evicted } = store
            .finish(&claim.lease, Outcome::Failed(failure.clone()))
            .unwrap()
        else {
            panic!("recorded");
        };
        assert!(evicted.is_empty());
        assert_eq!(snapshot.status, JobStatus::Failed);
        assert_eq!(snapshot.failure, Some(failure));
        assert_eq!(snapshot.finished_at, Some(clock.now()));
        assert_eq!(store.get(created.id).unwrap().unwrap(), snapshot);
        assert!(store.result(created.id).unwrap().is_none());
        // Finished is final: the lease writes nothing more.
        assert_eq!(
            store.finish(&claim.lease, Outcome::Cancelled).unwrap(),
            Finished::Lost
        );
        assert_eq!(
            store.set_progress(&claim.lease, progress).unwrap(),
            Standing::Lost
        );
    }

    #[test]
    fn finished_jobs_expire_after_the_ttl_and_the_oldest_go_beyond_the_bound() {
        let (store, clock) = store(2);
        let a = finished(&store, Outcome::Cancelled);
        clock.advance(Duration::from_secs(10));
        let b = finished(&store, Outcome::Cancelled);
        let running = store.create(input()).unwrap().id;
        store.start(running).unwrap().unwrap();
        // A third finished job pushes the oldest out.
        clock.advance(Duration::from_secs(10));
        let id = store.create(input()).unwrap().id;
        let claim = store.start(id).unwrap().unwrap();
        let Finished::Recorded { evicted, .. } =
            store.finish(&claim.lease, Outcome::Cancelled).unwrap()
        else {
            panic!("recorded");
        };
        assert_eq!(evicted, [a]);
        assert!(store.get(a).unwrap().is_none());
        // b expires 10 s before the newest; reads see it gone before a sweep.
        clock.advance(TTL - Duration::from_secs(10));
        assert!(store.get(b).unwrap().is_none());
        assert!(store.get(id).unwrap().is_some());
        assert_eq!(store.expire().unwrap(), [b]);
        clock.advance(Duration::from_secs(10));
        assert_eq!(store.expire().unwrap(), [id]);
        // A running job never expires.
        assert!(store.get(running).unwrap().is_some());
        let counts = store.counts().unwrap();
        assert_eq!(counts.len(), JobStatus::ALL.len());
        assert!(counts
            .iter()
            .all(|&(s, n)| n == usize::from(s == JobStatus::Running)));
    }

    #[test]
    fn a_cancel_stops_a_queued_job_flags_a_running_one_and_leaves_a_finished_one() {
        let (store, _) = store(8);
        let queued = store.create(input()).unwrap().id;
        let Some(Cancel::Cancelled(s)) = store.cancel(queued).unwrap() else {
            panic!("cancelled at once");
        };
        assert_eq!((s.status, s.cancel_requested), (JobStatus::Cancelled, true));
        assert!(store.start(queued).unwrap().is_none(), "never runs");
        let running = store.create(input()).unwrap().id;
        let claim = store.start(running).unwrap().unwrap();
        let Some(Cancel::Requested(s)) = store.cancel(running).unwrap() else {
            panic!("flagged");
        };
        assert_eq!((s.status, s.cancel_requested), (JobStatus::Running, true));
        let at = Progress::new(crate::control::Stage::Arrival, 0.1);
        assert_eq!(
            store.set_progress(&claim.lease, at).unwrap(),
            Standing::CancelRequested,
            "the runner learns of it at its next report"
        );
        store.finish(&claim.lease, Outcome::Cancelled).unwrap();
        assert!(matches!(
            store.cancel(running).unwrap(),
            Some(Cancel::Finished(s)) if s.status == JobStatus::Cancelled
        ));
        assert!(store.cancel(Uuid::new_v4()).unwrap().is_none());
    }

    #[test]
    fn delete_forgets_a_job_and_refuses_its_run_afterwards() {
        let (store, clock) = store(8);
        let done = finished(&store, Outcome::Cancelled);
        assert_eq!(
            store.delete(done).unwrap().map(|s| s.status),
            Some(JobStatus::Cancelled)
        );
        assert!(store.get(done).unwrap().is_none());
        assert!(store.delete(done).unwrap().is_none());
        assert!(store.expire().unwrap().is_empty(), "not left to expire");
        // A running job deleted: its run's writes are refused.
        let running = store.create(input()).unwrap().id;
        let claim = store.start(running).unwrap().unwrap();
        assert!(store.delete(running).unwrap().is_some());
        assert_eq!(
            store.finish(&claim.lease, Outcome::Cancelled).unwrap(),
            Finished::Lost
        );
        // An expired job is gone for delete too.
        let old = finished(&store, Outcome::Cancelled);
        clock.advance(TTL);
        assert!(store.delete(old).unwrap().is_none());
    }

    #[test]
    fn a_lease_of_another_attempt_writes_nothing() {
        let (store, _) = store(8);
        let id = store.create(input()).unwrap().id;
        let claim = store.start(id).unwrap().unwrap();
        let stale = Lease {
            attempt: claim.lease.attempt + 1,
            ..claim.lease.clone()
        };
        assert_eq!(
            store.set_progress(&stale, Progress::done()).unwrap(),
            Standing::Lost
        );
        assert_eq!(
            store.finish(&stale, Outcome::Cancelled).unwrap(),
            Finished::Lost
        );
        assert_eq!(store.get(id).unwrap().unwrap().status, JobStatus::Running);
    }

    #[test]
    fn the_memory_budget_refuses_a_job_that_would_not_fit_and_finished_jobs_give_way() {
        let clock = Arc::new(ManualClock::new());
        let retention = Retention {
            ttl: TTL,
            max_finished: 8,
        };
        let ledger = Ledger::new(10_000);
        let store = MemoryStore::with_ledger(retention, clock, Arc::clone(&ledger));
        let sized = |bytes| JobInput::with_bytes(crate::examples::paper(), bytes);
        // One running, one queued: 8000 of 10000 bytes.
        let running = store.create(sized(4000)).unwrap().id;
        let claim = store.start(running).unwrap().unwrap();
        let queued = store.create(sized(4000)).unwrap().id;
        assert_eq!(ledger.used(), 8000);
        // 3000 more would not fit, and nothing finished can give way.
        let refused = store.create(sized(3000)).unwrap_err();
        let over = OverBudget {
            needed: 3000,
            free: 2000,
            budget: 10_000,
        };
        assert_eq!(refused, StoreError::OverBudget(over));
        assert_eq!(ledger.used(), 8000, "a refusal takes nothing");
        assert_eq!(store.counts().unwrap()[0], (JobStatus::Queued, 1));
        // The run fails: it now holds only its snapshot, and room is back.
        let failed = Outcome::Failed(Failure::Panicked);
        store.finish(&claim.lease, failed).unwrap();
        assert_eq!(ledger.used(), 4000 + SNAPSHOT_BYTES);
        let third = store.create(sized(3000)).unwrap().id;
        // 6000 would not fit even with the finished job gone: it stays.
        assert!(store.create(sized(6000)).is_err());
        assert!(store.get(running).unwrap().is_some());
        // 2500 fits once the finished job gives way; the queued ones stay.
        let id = store.create(sized(2500)).unwrap().id;
        assert!(
            store.get(running).unwrap().is_none(),
            "the finished job gave way"
        );
        assert!(store.get(queued).unwrap().is_some() && store.get(third).unwrap().is_some());
        assert_eq!(ledger.used(), 9500);
        assert_eq!(
            store.expire().unwrap(),
            vec![running],
            "reported for its held plan"
        );
        // A cancel while queued gives its bytes back; so does a delete.
        store.cancel(id).unwrap();
        assert_eq!(ledger.used(), 7000 + SNAPSHOT_BYTES);
        store.delete(id).unwrap();
        store.delete(queued).unwrap();
        assert_eq!(ledger.used(), 3000);
        // make_room frees finished jobs if it must, but takes nothing itself.
        assert!(store.make_room(7000).unwrap().is_empty());
        assert_eq!(ledger.used(), 3000);
        assert!(store.make_room(7001).is_err());
    }
}
