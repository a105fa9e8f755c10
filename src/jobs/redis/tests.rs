//! What only a shared store does: leases taken over, fencing, attempts, hand
//! back, the global queue bound, an unreachable server and its return.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::testing::{self, Server};
use super::RedisSettings;
use crate::jobs::job::{Failure, JobInput, JobStatus, Outcome};
use crate::jobs::memory::Retention;
use crate::jobs::pool::Rejected;
use crate::jobs::store::{Finished, JobStore, StoreError};

const RETENTION: Retention = Retention {
    ttl: Duration::from_secs(600),
    max_finished: 16,
};

fn input() -> JobInput {
    JobInput::plan(crate::examples::paper())
}

/// Two replicas' settings on one server (one prefix, two consumers).
fn pair(server: &Server, lease: Duration, max_attempts: u32) -> (RedisSettings, RedisSettings) {
    let a = RedisSettings {
        lease,
        max_attempts,
        ..testing::settings(&server.url, RETENTION)
    };
    let b = RedisSettings {
        consumer: format!("{}-b", a.consumer),
        ..a.clone()
    };
    (a, b)
}

const WAIT: Duration = Duration::from_millis(300);

#[test]
fn a_job_whose_runner_stops_beating_is_taken_over_and_the_old_run_is_fenced_out() {
    let Some(server) = testing::server() else {
        return;
    };
    let (a, b) = pair(&server, Duration::from_millis(300), 3);
    let (a, b) = (testing::store(a), testing::store(b));
    let id = a.create(input()).unwrap().id;
    let first = a.claim(WAIT).unwrap().expect("taken");
    assert_eq!(first.lease.attempt, 1);
    assert!(
        b.claim(Duration::from_millis(50)).unwrap().is_none(),
        "not before the lease ends"
    );
    std::thread::sleep(Duration::from_millis(400));
    let second = b.claim(WAIT).unwrap().expect("taken over after the lease");
    assert_eq!((second.lease.id, second.lease.attempt), (id, 2));
    assert_eq!(second.input, input());
    assert_eq!(
        a.finish(&first.lease, Outcome::Cancelled).unwrap(),
        Finished::Lost
    );
    assert!(matches!(
        b.finish(&second.lease, Outcome::Failed(Failure::Panicked))
            .unwrap(),
        Finished::Recorded { .. }
    ));
    let s = a.get(id).unwrap().unwrap();
    assert_eq!(
        (s.status, s.failure),
        (JobStatus::Failed, Some(Failure::Panicked))
    );
}

#[test]
fn the_heartbeat_keeps_the_lease_and_brings_a_cancel_from_another_replica() {
    let Some(server) = testing::server() else {
        return;
    };
    let (a, b) = pair(&server, Duration::from_millis(400), 3);
    let (a, b) = (testing::store(a), testing::store(b));
    let id = a.create(input()).unwrap().id;
    let claim = a.claim(WAIT).unwrap().unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    a.watch(&claim.lease, Arc::clone(&flag));
    std::thread::sleep(Duration::from_millis(1200));
    assert!(
        b.claim(Duration::from_millis(50)).unwrap().is_none(),
        "still a's"
    );
    assert!(!flag.load(Ordering::SeqCst));
    let asked = Instant::now();
    b.cancel(id).unwrap().unwrap();
    while !flag.load(Ordering::SeqCst) {
        assert!(
            asked.elapsed() < Duration::from_secs(1),
            "the cancel arrives within 1 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(matches!(
        a.finish(&claim.lease, Outcome::Cancelled).unwrap(),
        Finished::Recorded { .. }
    ));
    assert_eq!(b.get(id).unwrap().unwrap().status, JobStatus::Cancelled);
}

#[test]
fn a_job_that_loses_its_runner_max_attempts_times_fails_with_worker_lost() {
    let Some(server) = testing::server() else {
        return;
    };
    let (a, b) = pair(&server, Duration::from_millis(200), 2);
    let (a, b) = (testing::store(a), testing::store(b));
    let id = a.create(input()).unwrap().id;
    assert_eq!(a.claim(WAIT).unwrap().unwrap().lease.attempt, 1);
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(b.claim(WAIT).unwrap().unwrap().lease.attempt, 2);
    std::thread::sleep(Duration::from_millis(300));
    assert!(a.claim(WAIT).unwrap().is_none(), "not run a third time");
    let s = b.get(id).unwrap().unwrap();
    assert_eq!(s.status, JobStatus::Failed);
    assert_eq!(s.failure, Some(Failure::WorkerLost { attempts: 2 }));
    assert!(s.finished_at.is_some());
    assert!(b.claim(Duration::from_millis(50)).unwrap().is_none());
}

#[test]
fn a_released_job_is_taken_at_once_by_another_replica_without_counting_an_attempt() {
    let Some(server) = testing::server() else {
        return;
    };
    let (a, b) = pair(&server, Duration::from_secs(30), 3);
    let (a, b) = (testing::store(a), testing::store(b));
    let id = a.create(input()).unwrap().id;
    let claim = a.claim(WAIT).unwrap().unwrap();
    let waiting = std::thread::spawn(move || {
        let started = Instant::now();
        (
            b.claim(Duration::from_secs(5)).unwrap(),
            started.elapsed(),
            b,
        )
    });
    std::thread::sleep(Duration::from_millis(200));
    assert!(a.release(&claim.lease).unwrap());
    let (taken, waited, b) = waiting.join().unwrap();
    let taken = taken.expect("handed over");
    assert!(waited < Duration::from_secs(1), "{waited:?}");
    assert_eq!((taken.lease.id, taken.lease.attempt), (id, 1));
    assert_eq!(b.get(id).unwrap().unwrap().status, JobStatus::Running);
    assert_eq!(
        a.finish(&claim.lease, Outcome::Cancelled).unwrap(),
        Finished::Lost
    );
    assert!(
        !a.release(&claim.lease).unwrap(),
        "not the old run's any more"
    );
}

#[test]
fn the_queue_bound_holds_across_replicas() {
    let Some(server) = testing::server() else {
        return;
    };
    let (a, b) = pair(&server, Duration::from_secs(30), 3);
    let (a, b) = (
        testing::store(RedisSettings { queue_size: 2, ..a }),
        testing::store(RedisSettings { queue_size: 2, ..b }),
    );
    let first = a.create(input()).unwrap().id;
    b.create(input()).unwrap();
    assert_eq!(
        a.create(input()).unwrap_err(),
        StoreError::Rejected(Rejected::QueueFull { capacity: 2 })
    );
    b.cancel(first).unwrap();
    a.create(input()).expect("room again");
}

#[test]
fn an_unreachable_server_is_unavailable_fast_and_used_again_once_back() {
    let port = testing::free_port();
    let url = format!("redis://127.0.0.1:{port}");
    let store = testing::store(testing::settings(&url, RETENTION));
    let asked = Instant::now();
    let Err(StoreError::Unavailable(why)) = store.get(uuid::Uuid::new_v4()) else {
        panic!("unavailable");
    };
    assert!(
        asked.elapsed() < Duration::from_secs(2),
        "{:?}",
        asked.elapsed()
    );
    assert!(why.contains(&format!("127.0.0.1:{port}")), "{why}");
    assert!(store.check().is_err());
    let Some(_server) = testing::server_on(port) else {
        return;
    };
    store.check().expect("back without a restart");
    let id = store.create(input()).unwrap().id;
    assert_eq!(store.claim(WAIT).unwrap().unwrap().lease.id, id);
}
