//! Fleet jobs spread over replicas on a real redis-server: the shares taken by
//! both replicas, the result equal to the in-process plan, the parent's progress,
//! its cancel reaching the children, a child whose runner died taken over.

use std::sync::Arc;
use std::time::{Duration, Instant};

use uuid::Uuid;

use super::super::{JobSettings, Jobs};
use crate::control::Control;
use crate::jobs::job::{JobInput, JobSnapshot, JobStatus, Planned};
use crate::jobs::memory::Retention;
use crate::jobs::redis::testing::{self, Server};
use crate::jobs::store::JobStore;
use crate::jobs::{Ledger, RedisSettings, RedisStore, SystemClock};
use crate::plan::{PlanError, PlanResult};
use crate::request::{Limits, PlanRequest};

fn fleet_request() -> PlanRequest {
    serde_json::from_str(include_str!("../../../../examples/paper_fleet.json")).unwrap()
}

/// The example fleet on 5 m cells and with half the band spacing: shares of
/// seconds, longer than the heartbeats that carry their progress.
fn slow_fleet_request() -> PlanRequest {
    let mut v: serde_json::Value =
        serde_json::from_str(include_str!("../../../../examples/paper_fleet.json")).unwrap();
    let synthetic = &mut v["map"]["synthetic"];
    synthetic["width"] = 236.into();
    synthetic["height"] = 174.into();
    synthetic["layers"] = 80.into();
    synthetic["cell_size_m"] = 5.0.into();
    v["params"]["band_spacing_m"] = 40.0.into();
    serde_json::from_value(v).unwrap()
}

fn planner(input: JobInput, c: &Control) -> Result<Planned, PlanError> {
    let result = crate::plan::plan_request(&input.request, &Limits::default(), c)?;
    Ok(result.into())
}

fn settings(workers: usize) -> JobSettings {
    JobSettings {
        workers,
        queue_size: 16,
        ttl: Duration::from_secs(600),
        max_finished: 16,
        time_limit: Duration::from_secs(120),
        held_bytes: 0,
        memory_bytes: 1 << 30,
    }
}

/// The settings of replica `name` on `server`, sharing `prefix`.
fn store_settings(server: &Server, prefix: &str, name: &str, lease: Duration) -> RedisSettings {
    RedisSettings {
        prefix: prefix.to_string(),
        consumer: format!("{name}-{}", Uuid::new_v4().simple()),
        lease,
        queue_size: 16,
        ..testing::settings(
            &server.url,
            Retention {
                ttl: Duration::from_secs(600),
                max_finished: 16,
            },
        )
    }
}

/// A replica: jobs on a Redis store of its own, spreading fleets.
fn replica(settings: RedisSettings, workers: usize) -> Arc<Jobs> {
    let store = RedisStore::new(settings, Arc::new(SystemClock)).unwrap();
    let jobs = Jobs::with_store(
        self::settings(workers),
        planner,
        Arc::new(store),
        Ledger::new(1 << 30),
        Arc::new(SystemClock),
    )
    .unwrap();
    jobs.spread_fleets(Limits::default());
    jobs
}

fn prefix() -> String {
    format!("f{}", Uuid::new_v4().simple())
}

async fn wait_terminal(jobs: &Jobs, id: Uuid, limit: Duration) -> JobSnapshot {
    let t = Instant::now();
    loop {
        let s = jobs.get(id).unwrap().expect("known");
        if s.status.is_terminal() {
            return s;
        }
        assert!(t.elapsed() < limit, "job {id} not finished: {s:?}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// The in-process plan's JSON and the job's, without the measured times.
fn same_plan(a: &PlanResult, b: &PlanResult) {
    use crate::plan::fleet::parts::tests::without_timings;
    let a = without_timings(serde_json::to_value(a).unwrap());
    let b = without_timings(serde_json::to_value(b).unwrap());
    assert!(a == b, "the spread plan differs from the in-process one");
}

fn children_of(jobs: &Jobs, id: Uuid) -> Vec<Uuid> {
    jobs.store.children().unwrap().of(id).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_fleet_jobs_shares_run_on_both_replicas_and_plan_as_in_one_process() {
    let Some(server) = testing::server() else {
        return;
    };
    let p = prefix();
    let lease = Duration::from_secs(10);
    let a = replica(store_settings(&server, &p, "a", lease), 2);
    let b = replica(store_settings(&server, &p, "b", lease), 2);
    let req = slow_fleet_request();
    let id = a.submit(JobInput::plan(req.clone())).unwrap().id;
    // The parent's progress as any replica reads it, until it ends.
    let mut seen = Vec::new();
    let t = Instant::now();
    let s = loop {
        let s = b.get(id).unwrap().unwrap();
        seen.push(s.progress.overall);
        if s.status.is_terminal() {
            break s;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "{s:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert_eq!(s.status, JobStatus::Succeeded, "{s:?}");
    let (ran_a, ran_b) = (a.parts_run(), b.parts_run());
    assert_eq!(ran_a + ran_b, 3, "three shares, each planned once");
    assert!(ran_a >= 1 && ran_b >= 1, "a {ran_a}, b {ran_b}");
    // The parent's progress never went back, and ended done. (Values between the
    // search's end and the hold show only when the shares outlast the heartbeats
    // that carry theirs and the parent's: not asserted, timing-dependent.)
    assert!(seen.windows(2).all(|w| w[1] >= w[0] - 1e-12), "{seen:?}");
    assert_eq!(seen.last().copied(), Some(1.0));
    let spread = b.result(id).unwrap().unwrap();
    let here = crate::plan::plan_request(&req, &Limits::default(), &Control::new()).unwrap();
    same_plan(&here, &spread);
    // The sub-jobs are gone with their parent's success.
    for child in children_of(&a, id) {
        assert!(a.get(child).unwrap().is_none());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_fleet_job_on_another_replica_cancels_its_shares() {
    let Some(server) = testing::server() else {
        return;
    };
    let p = prefix();
    let lease = Duration::from_secs(10);
    let a = replica(store_settings(&server, &p, "a", lease), 1);
    let b = replica(store_settings(&server, &p, "b", lease), 1);
    let id = a.submit(JobInput::plan(slow_fleet_request())).unwrap().id;
    let t = Instant::now();
    let children = loop {
        let ids = children_of(&a, id);
        let running = ids
            .iter()
            .filter(|&&c| {
                a.get(c)
                    .unwrap()
                    .is_some_and(|s| s.status == JobStatus::Running)
            })
            .count();
        if running > 0 {
            break ids;
        }
        assert!(t.elapsed() < Duration::from_secs(60), "no share running");
        tokio::time::sleep(Duration::from_millis(5)).await;
    };
    assert_eq!(children.len(), 3);
    let asked = Instant::now();
    b.cancel(id).unwrap().unwrap();
    let s = wait_terminal(&b, id, Duration::from_secs(10)).await;
    assert_eq!(s.status, JobStatus::Cancelled);
    // Every share stops too: none is left queued or running.
    let mut cancelled = 0;
    for &c in &children {
        let s = wait_terminal(&b, c, Duration::from_secs(5)).await;
        assert_ne!(s.status, JobStatus::Failed, "{s:?}");
        cancelled += usize::from(s.status == JobStatus::Cancelled);
    }
    assert!(cancelled >= 1, "at least the running share was cancelled");
    assert!(
        asked.elapsed() < Duration::from_secs(3),
        "{:?}",
        asked.elapsed()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_share_whose_runner_died_is_taken_over_and_the_plan_is_unchanged() {
    let Some(server) = testing::server() else {
        return;
    };
    let p = prefix();
    let lease = Duration::from_millis(500);
    // One replica with one worker, which the parent holds.
    let a = replica(store_settings(&server, &p, "a", lease), 1);
    // A replica that takes a share and dies at once: it never beats.
    let dead = RedisStore::new(
        store_settings(&server, &p, "dead", lease),
        Arc::new(SystemClock),
    )
    .unwrap();
    let req = fleet_request();
    let id = a.submit(JobInput::plan(req.clone())).unwrap().id;
    let t = Instant::now();
    while children_of(&a, id).is_empty() {
        assert!(t.elapsed() < Duration::from_secs(60), "no shares queued");
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    let taken = tokio::task::spawn_blocking(move || {
        let claim = dead.claim(Duration::from_secs(5)).unwrap();
        (claim, dead)
    })
    .await
    .unwrap();
    let (claim, dead) = taken;
    let claim = claim.expect("the dead replica took a share");
    assert!(claim.input.part.is_some(), "a share, not the parent");
    let s = wait_terminal(&a, id, Duration::from_secs(60)).await;
    assert_eq!(s.status, JobStatus::Succeeded, "{s:?}");
    assert_eq!(a.parts_run(), 3, "the dead replica's share ran here");
    // The dead run's late finish is refused.
    assert_eq!(
        dead.finish(&claim.lease, crate::jobs::Outcome::Cancelled)
            .unwrap(),
        crate::jobs::Finished::Lost
    );
    let here = crate::plan::plan_request(&req, &Limits::default(), &Control::new()).unwrap();
    same_plan(&here, &a.result(id).unwrap().unwrap());
}

#[test]
fn the_parents_progress_maps_its_childrens_mean_onto_the_stages_after_the_search() {
    use crate::control::Stage;
    let at = |m: f64| {
        let (s, f) = super::progress_at(m);
        s.overall(f)
    };
    assert!((at(0.0) - 0.30).abs() < 1e-12);
    assert!((at(1.0) - 0.97).abs() < 1e-12);
    assert!((at(0.5) - (0.30 + 0.5 * 0.67)).abs() < 1e-12);
    assert_eq!(super::progress_at(0.5).0, Stage::Arrival);
    let mut last = 0.0;
    for i in 0..=100 {
        let x = at(i as f64 / 100.0);
        assert!(x >= last);
        last = x;
    }
}
