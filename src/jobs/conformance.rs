//! One suite of the [`JobStore`] contract, run against every store: the memory
//! store, and the Redis store on a real redis-server (see
//! [`super::redis::testing`]). Each test takes a store made with the retention it
//! asks for; times are real (the Redis server expires keys on its own clock).

use std::sync::{Arc, OnceLock};
use std::time::Duration;

use uuid::Uuid;

use super::job::{Failure, JobInput, JobStatus, Outcome, Progress};
use super::memory::Retention;
use super::store::{Cancel, Claim, Finished, JobStore, Lease, Standing};
use crate::control::{Control, Stage};
use crate::plan::PlanResult;

/// Makes a store with this retention (`None`: skip, no server).
pub type Make = dyn Fn(Retention) -> Option<Box<dyn JobStore>>;

const LONG: Duration = Duration::from_secs(600);

fn input() -> JobInput {
    JobInput::plan(crate::examples::paper())
}

/// The paper example's plan, computed once.
fn plan() -> Arc<PlanResult> {
    static PLAN: OnceLock<Arc<PlanResult>> = OnceLock::new();
    Arc::clone(PLAN.get_or_init(|| {
        let r = crate::plan::plan_request(
            &crate::examples::paper(),
            &crate::request::Limits::default(),
            &Control::new(),
        )
        .expect("the paper example plans");
        Arc::new(r)
    }))
}

/// Take job `id` for running, as this store's runners do.
fn take(store: &dyn JobStore, id: Uuid) -> Option<Claim> {
    if store.pulls() {
        let claim = store.claim(Duration::from_millis(500)).unwrap()?;
        assert_eq!(claim.lease.id, id, "the oldest queued job comes first");
        Some(claim)
    } else {
        store.start(id).unwrap()
    }
}

fn finish(store: &dyn JobStore, lease: &Lease, outcome: Outcome) -> Vec<Uuid> {
    match store.finish(lease, outcome).unwrap() {
        Finished::Recorded { evicted, .. } => evicted,
        Finished::Lost => panic!("the lease is the run's"),
    }
}

fn count(store: &dyn JobStore, status: JobStatus) -> usize {
    let counts = store.counts().unwrap();
    counts.iter().find(|(s, _)| *s == status).map_or(0, |c| c.1)
}

/// Queued, running with progress, succeeded with its result; the input comes
/// back as it went in; a stale lease writes nothing.
pub fn lifecycle(make: &Make) {
    let Some(store) = make(Retention {
        ttl: LONG,
        max_finished: 8,
    }) else {
        return;
    };
    let store = store.as_ref();
    let created = store.create(input()).unwrap();
    assert_eq!(created.status, JobStatus::Queued);
    let got = store.get(created.id).unwrap().unwrap();
    assert_eq!(
        (got.status, got.progress),
        (JobStatus::Queued, Progress::start())
    );
    assert_eq!(count(store, JobStatus::Queued), 1);
    let claim = take(store, created.id).expect("a queued job is taken");
    assert_eq!(claim.input, input());
    assert_eq!(claim.lease.attempt, 1);
    let running = store.get(created.id).unwrap().unwrap();
    assert_eq!(running.status, JobStatus::Running);
    assert!(running.started_at.is_some());
    assert_eq!(
        (
            count(store, JobStatus::Queued),
            count(store, JobStatus::Running)
        ),
        (0, 1)
    );
    let progress = Progress::new(Stage::Arrival, 0.25);
    let stale = Lease {
        attempt: 7,
        ..claim.lease.clone()
    };
    assert_eq!(
        store.set_progress(&stale, progress).unwrap(),
        Standing::Lost
    );
    assert_eq!(
        store.set_progress(&claim.lease, progress).unwrap(),
        Standing::Running
    );
    assert_eq!(store.get(created.id).unwrap().unwrap().progress, progress);
    assert!(
        store.result(created.id).unwrap().is_none(),
        "no result before it succeeds"
    );
    assert_eq!(
        store.finish(&stale, Outcome::Cancelled).unwrap(),
        Finished::Lost
    );
    finish(store, &claim.lease, Outcome::Succeeded(plan()));
    let done = store.get(created.id).unwrap().unwrap();
    assert_eq!(done.status, JobStatus::Succeeded);
    assert_eq!(done.progress, Progress::done());
    assert!(done.finished_at >= done.started_at);
    let result = store.result(created.id).unwrap().expect("its result");
    // As JSON text reads back (a shared store keeps JSON: floats round-trip).
    let text = serde_json::to_vec(&*plan()).unwrap();
    let expected: serde_json::Value = serde_json::from_slice(&text).unwrap();
    let got: serde_json::Value =
        serde_json::from_slice(&serde_json::to_vec(&*result).unwrap()).unwrap();
    assert!(got == expected, "the result differs");
    assert_eq!(result.path.len(), plan().path.len());
    assert_eq!(
        store.finish(&claim.lease, Outcome::Cancelled).unwrap(),
        Finished::Lost,
        "finished once"
    );
    assert_eq!(
        (
            count(store, JobStatus::Running),
            count(store, JobStatus::Succeeded)
        ),
        (0, 1)
    );
    // A failure keeps what the API shows of it.
    let failed = store.create(input()).unwrap().id;
    let claim = take(store, failed).unwrap();
    finish(
        store,
        &claim.lease,
        Outcome::Failed(Failure::TimeLimit(Duration::from_secs(3))),
    );
    let s = store.get(failed).unwrap().unwrap();
    assert_eq!(
        (s.status, s.failure),
        (
            JobStatus::Failed,
            Some(Failure::TimeLimit(Duration::from_secs(3)))
        )
    );
    assert!(store.get(Uuid::new_v4()).unwrap().is_none());
}

/// A cancel in each state: queued (at once, never runs), running (flagged, the run
/// learns it), finished (left), unknown (none).
pub fn cancel_in_each_state(make: &Make) {
    let Some(store) = make(Retention {
        ttl: LONG,
        max_finished: 8,
    }) else {
        return;
    };
    let store = store.as_ref();
    let queued = store.create(input()).unwrap().id;
    let Some(Cancel::Cancelled(s)) = store.cancel(queued).unwrap() else {
        panic!("a queued job is cancelled at once");
    };
    assert_eq!(s.status, JobStatus::Cancelled);
    assert!(s.cancel_requested && s.finished_at.is_some());
    assert_eq!(count(store, JobStatus::Queued), 0);
    let running = store.create(input()).unwrap().id;
    let claim = take(store, running).expect("the cancelled job is skipped, the next taken");
    let Some(Cancel::Requested(s)) = store.cancel(running).unwrap() else {
        panic!("a running job is flagged");
    };
    assert_eq!((s.status, s.cancel_requested), (JobStatus::Running, true));
    let p = Progress::new(Stage::De, 0.5);
    assert_eq!(
        store.set_progress(&claim.lease, p).unwrap(),
        Standing::CancelRequested
    );
    finish(store, &claim.lease, Outcome::Cancelled);
    assert_eq!(
        store.get(running).unwrap().unwrap().status,
        JobStatus::Cancelled
    );
    let Some(Cancel::Finished(s)) = store.cancel(running).unwrap() else {
        panic!("a finished job is left");
    };
    assert_eq!(s.status, JobStatus::Cancelled);
    assert!(store.cancel(Uuid::new_v4()).unwrap().is_none());
    assert_eq!(count(store, JobStatus::Cancelled), 2);
    if store.pulls() {
        assert!(
            store.claim(Duration::from_millis(100)).unwrap().is_none(),
            "nothing left to run"
        );
    } else {
        assert!(
            store.start(queued).unwrap().is_none(),
            "a cancelled job never runs"
        );
    }
}

/// Finished jobs are gone after their time to live, queued and running ones not.
pub fn time_to_live(make: &Make) {
    let ttl = Duration::from_millis(400);
    let Some(store) = make(Retention {
        ttl,
        max_finished: 8,
    }) else {
        return;
    };
    let store = store.as_ref();
    let done = store.create(input()).unwrap().id;
    let claim = take(store, done).unwrap();
    finish(store, &claim.lease, Outcome::Succeeded(plan()));
    let waiting = store.create(input()).unwrap().id;
    assert!(store.get(done).unwrap().is_some() && store.result(done).unwrap().is_some());
    std::thread::sleep(ttl + Duration::from_millis(200));
    assert!(store.get(done).unwrap().is_none(), "expired");
    assert!(store.result(done).unwrap().is_none(), "its result too");
    assert_eq!(store.expire().unwrap(), vec![done]);
    assert_eq!(
        store.get(waiting).unwrap().unwrap().status,
        JobStatus::Queued,
        "a queued job never expires"
    );
    assert_eq!(count(store, JobStatus::Succeeded), 0);
}

/// Past the bound, the oldest finished jobs are dropped (and reported); queued
/// ones stay.
pub fn eviction_bound(make: &Make) {
    let Some(store) = make(Retention {
        ttl: LONG,
        max_finished: 2,
    }) else {
        return;
    };
    let store = store.as_ref();
    let mut ids = Vec::new();
    let mut evicted = Vec::new();
    for _ in 0..4 {
        let id = store.create(input()).unwrap().id;
        let claim = take(store, id).unwrap();
        evicted.extend(finish(
            store,
            &claim.lease,
            Outcome::Failed(Failure::Panicked),
        ));
        ids.push(id);
    }
    let queued = store.create(input()).unwrap().id;
    evicted.extend(store.expire().unwrap());
    evicted.sort();
    let mut oldest = ids[..2].to_vec();
    oldest.sort();
    assert_eq!(evicted, oldest);
    assert!(ids[..2].iter().all(|id| store.get(*id).unwrap().is_none()));
    assert!(ids[2..].iter().all(|id| store.get(*id).unwrap().is_some()));
    assert_eq!(count(store, JobStatus::Failed), 2);
    assert!(store.get(queued).unwrap().is_some());
}

/// Delete forgets a job in any state; a run of a deleted job writes nothing.
pub fn delete(make: &Make) {
    let Some(store) = make(Retention {
        ttl: LONG,
        max_finished: 8,
    }) else {
        return;
    };
    let store = store.as_ref();
    let done = store.create(input()).unwrap().id;
    let claim = take(store, done).unwrap();
    finish(store, &claim.lease, Outcome::Succeeded(plan()));
    let s = store.delete(done).unwrap().expect("its last snapshot");
    assert_eq!(s.status, JobStatus::Succeeded);
    assert!(store.get(done).unwrap().is_none() && store.result(done).unwrap().is_none());
    assert!(store.delete(done).unwrap().is_none());
    let running = store.create(input()).unwrap().id;
    let claim = take(store, running).unwrap();
    assert_eq!(
        store.delete(running).unwrap().unwrap().status,
        JobStatus::Running
    );
    assert_eq!(
        store.set_progress(&claim.lease, Progress::start()).unwrap(),
        Standing::Lost
    );
    assert_eq!(
        store
            .finish(&claim.lease, Outcome::Succeeded(plan()))
            .unwrap(),
        Finished::Lost
    );
    assert!(store.get(running).unwrap().is_none());
    let queued = store.create(input()).unwrap().id;
    assert_eq!(
        store.delete(queued).unwrap().unwrap().status,
        JobStatus::Queued
    );
    assert!(
        store.counts().unwrap().iter().all(|(_, n)| *n == 0),
        "{:?}",
        store.counts()
    );
}

/// The suite as tests of one store.
macro_rules! conformance {
    ($make:expr) => {
        #[test]
        fn lifecycle() {
            $crate::jobs::conformance::lifecycle(&$make)
        }
        #[test]
        fn cancel_in_each_state() {
            $crate::jobs::conformance::cancel_in_each_state(&$make)
        }
        #[test]
        fn time_to_live() {
            $crate::jobs::conformance::time_to_live(&$make)
        }
        #[test]
        fn eviction_bound() {
            $crate::jobs::conformance::eviction_bound(&$make)
        }
        #[test]
        fn delete() {
            $crate::jobs::conformance::delete(&$make)
        }
    };
}

mod memory {
    use super::*;
    use crate::jobs::{MemoryStore, SystemClock};

    fn make(retention: Retention) -> Option<Box<dyn JobStore>> {
        Some(Box::new(MemoryStore::new(retention, Arc::new(SystemClock))))
    }

    conformance!(make);
}

mod redis {
    use super::*;
    use crate::jobs::redis::testing;

    /// Each test has its own server (stopped by PID when the store goes).
    fn make(retention: Retention) -> Option<Box<dyn JobStore>> {
        let server = testing::server()?;
        Some(Box::new(testing::Stored::new(server, retention)))
    }

    conformance!(make);
}
