//! Jobs: plans queued on the [`Pool`], followed by id, kept in memory for a time
//! to live and up to a bounded count once finished.
//!
//! Both the asynchronous jobs (`POST /v1/jobs`) and the answered-when-done plans
//! (`POST /v1/plan`, `/v1/zigzag`, through [`Jobs::run`]) go through the same pool,
//! so load is bounded everywhere. Each run gets a [`Control`]: its progress callback
//! updates the job, its cancel flag is set by a cancel, by the per-job time limit
//! and by shutdown.

use std::collections::{HashMap, VecDeque};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, Weak};
use std::time::{Duration, Instant, SystemTime};

use serde::Serialize;
use tokio::sync::oneshot;
use utoipa::ToSchema;
use uuid::Uuid;

use super::pool::{Pool, Rejected};
use crate::control::{Control, Stage};
use crate::plan::{PlanError, PlanResult};
use crate::replan::HeldPlan;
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
    pub stage: Stage,
    /// Fraction of that stage done, 0 … 1.
    pub fraction: f64,
    /// Rough fraction of the whole plan done, 0 … 1 (stages weighted by their usual share of the time).
    pub overall: f64,
}

impl Progress {
    fn new(stage: Stage, fraction: f64) -> Self {
        // Rough shares of a plan's time per stage (FMM arrival dominates); `min`
        // keeps a stage's end from rounding past the next one's start.
        let (lo, hi) = match stage {
            Stage::Validate => (0.0, 0.02),
            Stage::De => (0.02, 0.30),
            Stage::Velocity => (0.30, 0.40),
            Stage::Arrival => (0.40, 0.90),
            Stage::Path => (0.90, 1.0),
            Stage::Done => (1.0, 1.0),
        };
        Self {
            stage,
            fraction,
            overall: (lo + (hi - lo) * fraction).min(hi),
        }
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
}

/// Why [`Jobs::run`] gave no result.
#[derive(Debug, Clone, PartialEq)]
pub enum RunError {
    /// Not accepted (queue full, shutting down).
    Rejected(Rejected),
    /// Ran and failed.
    Failed(Failure),
    /// Cancelled (by shutdown).
    Cancelled,
}

/// A job as seen from outside, at one instant.
#[derive(Debug, Clone)]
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
    /// Its result, once succeeded.
    pub result: Option<Arc<PlanResult>>,
}

/// Limits of the store and of each run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JobSettings {
    /// Worker threads.
    pub workers: usize,
    /// Jobs that may wait for a worker.
    pub queue_size: usize,
    /// How long a finished job is kept.
    pub ttl: Duration,
    /// Most finished jobs kept.
    pub max_finished: usize,
    /// Longest run of one plan.
    pub time_limit: Duration,
    /// Most memory (bytes) the finished jobs may hold for replans ([`HeldPlan`]):
    /// past it, the oldest jobs keep only their result, and a replan of them parses
    /// the map again.
    pub held_bytes: usize,
}

impl JobSettings {
    /// The settings a service configuration asks for.
    pub fn from_config(config: &crate::config::Config) -> Self {
        Self {
            workers: config.worker_count(),
            queue_size: config.queue_size,
            ttl: config.job_ttl,
            max_finished: config.max_finished_jobs,
            time_limit: config.job_time_limit,
            held_bytes: config.held_plans_mib.saturating_mul(1 << 20),
        }
    }
}

/// What a job's work gives: its result and, for a plan that replans may reuse, the
/// request and its parsed form.
pub struct Planned {
    /// The result.
    pub result: PlanResult,
    /// Kept (within [`JobSettings::held_bytes`]) to build a [`HeldPlan`].
    pub keep: Option<(PlanRequest, Mission)>,
}

impl From<PlanResult> for Planned {
    fn from(result: PlanResult) -> Self {
        Self { result, keep: None }
    }
}

struct Entry {
    snapshot: JobSnapshot,
    cancel: Arc<AtomicBool>,
    finished_instant: Option<Instant>,
    held: Option<(Arc<HeldPlan>, usize)>,
}

#[derive(Default)]
struct Store {
    jobs: HashMap<Uuid, Entry>,
    /// Finished jobs, oldest first: eviction by count and by age reads from the front.
    finished: VecDeque<Uuid>,
    /// Bytes of the [`HeldPlan`]s kept.
    held_bytes: usize,
}

impl Store {
    fn remove(&mut self, id: &Uuid) {
        if let Some(e) = self.jobs.remove(id) {
            self.held_bytes -= e.held.map_or(0, |(_, b)| b);
        }
    }

    /// Keep `held` for `id` within `budget` bytes, dropping the held plans of the
    /// oldest finished jobs first; a plan larger than the budget is not kept.
    fn hold(&mut self, id: Uuid, held: HeldPlan, budget: usize) {
        let bytes = held.bytes();
        if bytes > budget || !self.jobs.contains_key(&id) {
            return;
        }
        let mut oldest = 0;
        while self.held_bytes + bytes > budget && oldest < self.finished.len() {
            let old = self.finished[oldest];
            oldest += 1;
            if let Some((_, b)) = self.jobs.get_mut(&old).and_then(|e| e.held.take()) {
                self.held_bytes -= b;
            }
        }
        if self.held_bytes + bytes <= budget {
            if let Some(e) = self.jobs.get_mut(&id) {
                self.held_bytes += bytes;
                e.held = Some((Arc::new(held), bytes));
            }
        }
    }
}

/// The job store and its pool.
pub struct Jobs {
    pool: Pool,
    store: Mutex<Store>,
    settings: JobSettings,
    runtime: tokio::runtime::Handle,
    /// Cancel flags of the answered-when-done runs in progress, for shutdown.
    direct: Mutex<HashMap<u64, Arc<AtomicBool>>>,
    next_direct: std::sync::atomic::AtomicU64,
}

impl Jobs {
    /// A store and a pool; must be called inside a tokio runtime (the time-limit
    /// watchdogs and the sweeper run on it).
    pub fn new(settings: JobSettings) -> std::io::Result<Arc<Self>> {
        let jobs = Arc::new(Self {
            pool: Pool::new(settings.workers, settings.queue_size)?,
            store: Mutex::new(Store::default()),
            settings,
            runtime: tokio::runtime::Handle::current(),
            direct: Mutex::new(HashMap::new()),
            next_direct: 0.into(),
        });
        spawn_sweeper(Arc::downgrade(&jobs), settings.ttl);
        Ok(jobs)
    }

    fn store(&self) -> MutexGuard<'_, Store> {
        self.store.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The pool (for readiness and metrics).
    pub fn pool(&self) -> &Pool {
        &self.pool
    }

    /// The settings.
    pub fn settings(&self) -> &JobSettings {
        &self.settings
    }

    /// Queue a plan as a job; `work` runs on a worker with the job's [`Control`].
    pub fn submit<O: Into<Planned>>(
        self: &Arc<Self>,
        work: impl FnOnce(&Control) -> Result<O, PlanError> + Send + 'static,
    ) -> Result<JobSnapshot, Rejected> {
        let id = Uuid::new_v4();
        let cancel = Arc::new(AtomicBool::new(false));
        let snapshot = JobSnapshot {
            id,
            status: JobStatus::Queued,
            progress: Progress::new(Stage::Validate, 0.0),
            cancel_requested: false,
            created_at: SystemTime::now(),
            started_at: None,
            finished_at: None,
            failure: None,
            result: None,
        };
        self.store().jobs.insert(
            id,
            Entry {
                snapshot: snapshot.clone(),
                cancel: Arc::clone(&cancel),
                finished_instant: None,
                held: None,
            },
        );
        let me = Arc::downgrade(self);
        let submitted = self.pool.try_submit(move || {
            if let Some(jobs) = me.upgrade() {
                jobs.execute_job(id, cancel, work);
            }
        });
        if let Err(e) = submitted {
            self.store().remove(&id);
            return Err(e);
        }
        metrics::counter!("fm2cover_jobs_submitted_total").increment(1);
        Ok(snapshot)
    }

    fn execute_job<O: Into<Planned>>(
        self: &Arc<Self>,
        id: Uuid,
        cancel: Arc<AtomicBool>,
        work: impl FnOnce(&Control) -> Result<O, PlanError>,
    ) {
        {
            let mut store = self.store();
            match store.jobs.get_mut(&id) {
                // Cancelled while queued (or evicted): nothing to do.
                Some(e) if e.snapshot.status == JobStatus::Queued => {
                    e.snapshot.status = JobStatus::Running;
                    e.snapshot.started_at = Some(SystemTime::now());
                    let waited = e.snapshot.created_at.elapsed().unwrap_or_default();
                    metrics::histogram!("fm2cover_queue_wait_seconds").record(waited);
                }
                _ => return,
            }
        }
        let me = Arc::downgrade(self);
        let control = Control::new()
            .with_cancel_flag(Arc::clone(&cancel))
            .with_progress(move |stage, fraction| {
                if let Some(jobs) = me.upgrade() {
                    if let Some(e) = jobs.store().jobs.get_mut(&id) {
                        e.snapshot.progress = Progress::new(stage, fraction);
                    }
                }
            });
        let outcome = self.guarded(&control, |c| work(c).map(Into::into));
        // What replans reuse is built before the result shows, so that a replan
        // naming a succeeded job always finds it (within the memory budget).
        let mut held = None;
        let outcome = outcome.map(|Planned { result, keep }| {
            let result = Arc::new(result);
            if let Some((request, problem)) = keep.filter(|_| self.settings.held_bytes > 0) {
                let r = Arc::clone(&result);
                match catch_unwind(AssertUnwindSafe(|| HeldPlan::new(request, problem, r))) {
                    Ok(h) => {
                        metrics::histogram!("fm2cover_held_plan_build_seconds")
                            .record(h.build_ms() / 1e3);
                        held = Some(h);
                    }
                    // The plan stands; only its replans will parse the map again.
                    Err(_) => tracing::error!(job = %id, "building the held plan panicked"),
                }
            }
            result
        });
        let mut store = self.store();
        let Some(e) = store.jobs.get_mut(&id) else {
            return;
        };
        let s = &mut e.snapshot;
        match outcome {
            Ok(result) => {
                s.status = JobStatus::Succeeded;
                s.progress = Progress::new(Stage::Done, 1.0);
                s.result = Some(result);
            }
            Err(RunError::Failed(f)) => {
                s.status = JobStatus::Failed;
                s.failure = Some(f);
            }
            Err(RunError::Cancelled | RunError::Rejected(_)) => s.status = JobStatus::Cancelled,
        }
        s.finished_at = Some(SystemTime::now());
        e.finished_instant = Some(Instant::now());
        metrics::counter!("fm2cover_jobs_finished_total", "status" => s.status.as_str())
            .increment(1);
        // The outcome is in the log too: a job that ends while the service shuts
        // down may have nobody left to poll it.
        tracing::info!(job = %id, status = s.status.as_str(), "job finished");
        if let Some(h) = held {
            store.hold(id, h, self.settings.held_bytes);
        }
        self.finish(&mut store, id);
    }

    /// Run `work` under the time limit, catching a panic.
    fn guarded<T>(
        &self,
        control: &Control,
        work: impl FnOnce(&Control) -> Result<T, PlanError>,
    ) -> Result<T, RunError> {
        let timed_out = Arc::new(AtomicBool::new(false));
        let (done_tx, done_rx) = oneshot::channel::<()>();
        {
            let (timed_out, control, limit) = (
                Arc::clone(&timed_out),
                control.clone(),
                self.settings.time_limit,
            );
            self.runtime.spawn(async move {
                tokio::select! {
                    _ = tokio::time::sleep(limit) => {
                        timed_out.store(true, Ordering::SeqCst);
                        control.cancel();
                    }
                    _ = done_rx => {}
                }
            });
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| work(control)));
        drop(done_tx);
        match outcome {
            Ok(Ok(t)) => Ok(t),
            Ok(Err(PlanError::Cancelled)) if timed_out.load(Ordering::SeqCst) => Err(
                RunError::Failed(Failure::TimeLimit(self.settings.time_limit)),
            ),
            Ok(Err(PlanError::Cancelled)) => Err(RunError::Cancelled),
            Ok(Err(e)) => Err(RunError::Failed(Failure::Plan(e))),
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(no message)".into());
                tracing::error!(panic = %what, "the planner panicked");
                Err(RunError::Failed(Failure::Panicked))
            }
        }
    }

    /// Mark `id` finished: evict the oldest finished jobs beyond the bound.
    fn finish(&self, store: &mut Store, id: Uuid) {
        store.finished.push_back(id);
        while store.finished.len() > self.settings.max_finished {
            if let Some(old) = store.finished.pop_front() {
                store.remove(&old);
            }
        }
    }

    /// Run `work` on the pool and wait for it without blocking the runtime
    /// (the answered-when-done endpoints). Dropping the future cancels the run.
    pub async fn run<T: Send + 'static>(
        self: &Arc<Self>,
        work: impl FnOnce(&Control) -> Result<T, PlanError> + Send + 'static,
    ) -> Result<T, RunError> {
        let cancel = Arc::new(AtomicBool::new(false));
        let key = self.next_direct.fetch_add(1, Ordering::Relaxed);
        self.direct
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(key, Arc::clone(&cancel));
        // Cancels the run if the client goes away, and forgets its flag either way.
        let _guard = DirectGuard {
            jobs: Arc::clone(self),
            key,
            cancel: Arc::clone(&cancel),
        };
        let (tx, rx) = oneshot::channel();
        let me = Arc::downgrade(self);
        let flag = Arc::clone(&cancel);
        self.pool
            .try_submit(move || {
                if flag.load(Ordering::SeqCst) {
                    let _ = tx.send(Err(RunError::Cancelled));
                    return;
                }
                let Some(jobs) = me.upgrade() else { return };
                let control = Control::new().with_cancel_flag(flag);
                let _ = tx.send(jobs.guarded(&control, work));
            })
            .map_err(RunError::Rejected)?;
        rx.await.unwrap_or(Err(RunError::Cancelled))
    }

    /// The job `id`, if it is known.
    pub fn get(&self, id: Uuid) -> Option<JobSnapshot> {
        self.store().jobs.get(&id).map(|e| e.snapshot.clone())
    }

    /// The job `id` and, once built and while within the memory budget, what
    /// replans of it reuse.
    pub fn get_held(&self, id: Uuid) -> Option<(JobSnapshot, Option<Arc<HeldPlan>>)> {
        self.store().jobs.get(&id).map(|e| {
            (
                e.snapshot.clone(),
                e.held.as_ref().map(|(h, _)| Arc::clone(h)),
            )
        })
    }

    /// Bytes held for replans (see [`JobSettings::held_bytes`]).
    pub fn held_bytes(&self) -> usize {
        self.store().held_bytes
    }

    /// Cancel `id`: a queued job is cancelled at once, a running one stops at its
    /// next checkpoint, a finished one stays as it is. `None` for an unknown id.
    pub fn cancel(&self, id: Uuid) -> Option<JobSnapshot> {
        let mut store = self.store();
        let e = store.jobs.get_mut(&id)?;
        let s = &mut e.snapshot;
        if !s.status.is_terminal() {
            e.cancel.store(true, Ordering::SeqCst);
            s.cancel_requested = true;
        }
        if s.status == JobStatus::Queued {
            s.status = JobStatus::Cancelled;
            s.finished_at = Some(SystemTime::now());
            e.finished_instant = Some(Instant::now());
            metrics::counter!("fm2cover_jobs_finished_total", "status" => "cancelled").increment(1);
            let snapshot = s.clone();
            self.finish(&mut store, id);
            return Some(snapshot);
        }
        Some(s.clone())
    }

    /// Jobs in the store by status.
    pub fn counts(&self) -> Vec<(JobStatus, usize)> {
        let store = self.store();
        JobStatus::ALL
            .iter()
            .map(|&st| {
                let n = store
                    .jobs
                    .values()
                    .filter(|e| e.snapshot.status == st)
                    .count();
                (st, n)
            })
            .collect()
    }

    /// Drop finished jobs older than the time to live; returns how many.
    pub fn sweep(&self) -> usize {
        let mut store = self.store();
        let mut dropped = 0;
        while let Some(&id) = store.finished.front() {
            let expired = store
                .jobs
                .get(&id)
                .and_then(|e| e.finished_instant)
                .is_none_or(|t| t.elapsed() >= self.settings.ttl);
            if !expired {
                break;
            }
            store.finished.pop_front();
            store.remove(&id);
            dropped += 1;
        }
        dropped
    }

    /// Stop taking work, let queued and running work finish within `grace`, then
    /// cancel what is left and wait briefly for it to reach a checkpoint.
    /// Returns whether everything finished within the grace period.
    pub async fn shutdown(&self, grace: Duration) -> bool {
        self.pool.close();
        if self.pool.wait_idle(grace).await {
            return true;
        }
        tracing::warn!("grace period over: cancelling the remaining plans");
        let ids: Vec<Uuid> = self.store().jobs.keys().copied().collect();
        for id in ids {
            self.cancel(id);
        }
        for flag in self
            .direct
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .values()
        {
            flag.store(true, Ordering::SeqCst);
        }
        self.pool.wait_idle(Duration::from_secs(5)).await;
        false
    }
}

struct DirectGuard {
    jobs: Arc<Jobs>,
    key: u64,
    cancel: Arc<AtomicBool>,
}

impl Drop for DirectGuard {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::SeqCst);
        self.jobs
            .direct
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&self.key);
    }
}

/// Sweep expired jobs every so often while the store lives.
fn spawn_sweeper(jobs: Weak<Jobs>, ttl: Duration) {
    let period = (ttl / 4).clamp(Duration::from_millis(50), Duration::from_secs(30));
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(period);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tick.tick().await;
            let Some(jobs) = jobs.upgrade() else { break };
            jobs.sweep();
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::request::Limits;

    fn settings() -> JobSettings {
        JobSettings {
            workers: 1,
            queue_size: 4,
            ttl: Duration::from_secs(60),
            max_finished: 3,
            time_limit: Duration::from_secs(30),
            held_bytes: 64 << 20,
        }
    }

    async fn wait_terminal(jobs: &Jobs, id: Uuid) -> JobSnapshot {
        for _ in 0..500 {
            let s = jobs.get(id).expect("known");
            if s.status.is_terminal() {
                return s;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("job {id} did not finish");
    }

    fn example_plan(c: &Control) -> Result<PlanResult, PlanError> {
        crate::plan::plan_request(&crate::examples::paper(), &Limits::default(), c)
    }

    fn example_kept(c: &Control) -> Result<Planned, PlanError> {
        let request = crate::examples::paper();
        let (mission, _) = crate::plan::validate(&request, &Limits::default(), c)?;
        let result = crate::plan::plan(&mission, &Limits::default(), c)?;
        Ok(Planned {
            result,
            keep: Some((request, mission)),
        })
    }

    #[tokio::test]
    async fn held_plans_stay_within_their_memory_budget_and_leave_with_their_jobs() {
        let one = {
            let mission = crate::examples::paper().parse(&Limits::default()).unwrap();
            let result = crate::plan::plan(&mission, &Limits::default(), &Control::new()).unwrap();
            HeldPlan::new(crate::examples::paper(), mission, Arc::new(result)).bytes()
        };
        assert!(one > 118 * 87 * 24, "{one} bytes");
        // Room for one and a half: the second job's plan pushes the first one's out.
        let jobs = Jobs::new(JobSettings {
            held_bytes: one + one / 2,
            ..settings()
        })
        .unwrap();
        let a = jobs.submit(example_kept).unwrap().id;
        wait_terminal(&jobs, a).await;
        let (snapshot, held) = jobs.get_held(a).unwrap();
        assert_eq!(snapshot.status, JobStatus::Succeeded);
        assert!(held.is_some(), "held as soon as it shows as succeeded");
        assert_eq!(jobs.held_bytes(), one);
        let b = jobs.submit(example_kept).unwrap().id;
        wait_terminal(&jobs, b).await;
        assert!(jobs.get_held(a).unwrap().1.is_none(), "the oldest gave way");
        assert!(
            jobs.get_held(a).unwrap().0.result.is_some(),
            "its result stays"
        );
        assert!(jobs.get_held(b).unwrap().1.is_some());
        assert_eq!(jobs.held_bytes(), one);
        // Three more finished jobs evict b (3 kept): its bytes go with it.
        for _ in 0..3 {
            let s = jobs
                .submit(|_| Err::<PlanResult, _>(PlanError::Cancelled))
                .unwrap();
            wait_terminal(&jobs, s.id).await;
        }
        assert!(jobs.get(b).is_none());
        assert_eq!(jobs.held_bytes(), 0);
        // A budget of 0 keeps nothing.
        let none = Jobs::new(JobSettings {
            held_bytes: 0,
            ..settings()
        })
        .unwrap();
        let c = none.submit(example_kept).unwrap().id;
        wait_terminal(&none, c).await;
        assert!(none.get_held(c).unwrap().1.is_none());
        assert_eq!(none.held_bytes(), 0);
    }

    #[test]
    fn overall_progress_never_decreases_across_stages() {
        let mut last = 0.0;
        for stage in [
            Stage::Validate,
            Stage::De,
            Stage::Velocity,
            Stage::Arrival,
            Stage::Path,
            Stage::Done,
        ] {
            for f in [0.0, 0.3, 1.0] {
                let p = Progress::new(stage, f).overall;
                assert!(p >= last, "{stage:?} {f}: {p} < {last}");
                last = p;
            }
        }
        assert_eq!(last, 1.0);
    }

    #[tokio::test]
    async fn a_panic_fails_its_job_and_the_next_job_succeeds() {
        let jobs = Jobs::new(settings()).unwrap();
        let bad = jobs
            .submit(|_| -> Result<PlanResult, _> { panic!("a bug in the planner") })
            .unwrap();
        let good = jobs.submit(example_plan).unwrap();
        let bad = wait_terminal(&jobs, bad.id).await;
        assert_eq!(bad.status, JobStatus::Failed);
        assert_eq!(bad.failure, Some(Failure::Panicked));
        let good = wait_terminal(&jobs, good.id).await;
        assert_eq!(good.status, JobStatus::Succeeded);
        assert_eq!(good.result.unwrap().de.evaluations, 600);
        assert_eq!(good.progress.overall, 1.0);
    }

    #[tokio::test]
    async fn finished_jobs_are_bounded_in_count_and_age() {
        let jobs = Jobs::new(JobSettings {
            ttl: Duration::from_millis(300),
            ..settings()
        })
        .unwrap();
        let mut ids = Vec::new();
        for _ in 0..5 {
            let s = jobs
                .submit(|_| Err::<PlanResult, _>(PlanError::Cancelled))
                .unwrap();
            ids.push(s.id);
            wait_terminal(&jobs, s.id).await;
        }
        // Only the 3 newest are kept.
        assert!(jobs.get(ids[0]).is_none() && jobs.get(ids[1]).is_none());
        assert!(ids[2..].iter().all(|id| jobs.get(*id).is_some()));
        tokio::time::sleep(Duration::from_millis(500)).await;
        assert!(ids.iter().all(|id| jobs.get(*id).is_none()), "swept");
        assert!(jobs.counts().iter().all(|(_, n)| *n == 0));
    }

    #[tokio::test]
    async fn a_queued_job_is_cancelled_at_once_and_never_runs() {
        let jobs = Jobs::new(settings()).unwrap();
        let (gate_tx, gate_rx) = std::sync::mpsc::channel::<()>();
        let blocker = jobs
            .submit(move |_| {
                gate_rx.recv().ok();
                Err::<PlanResult, _>(PlanError::Cancelled)
            })
            .unwrap();
        let ran = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&ran);
        let queued = jobs
            .submit(move |c| {
                flag.store(true, Ordering::SeqCst);
                example_plan(c)
            })
            .unwrap();
        let s = jobs.cancel(queued.id).unwrap();
        assert_eq!(s.status, JobStatus::Cancelled);
        gate_tx.send(()).unwrap();
        wait_terminal(&jobs, blocker.id).await;
        assert!(jobs.pool().wait_idle(Duration::from_secs(5)).await);
        assert!(!ran.load(Ordering::SeqCst));
        assert!(jobs.cancel(Uuid::new_v4()).is_none());
    }

    #[tokio::test]
    async fn a_run_past_the_time_limit_fails_with_time_limit() {
        let jobs = Jobs::new(JobSettings {
            time_limit: Duration::from_millis(100),
            ..settings()
        })
        .unwrap();
        let out = jobs
            .run(|c: &Control| {
                while !c.is_cancelled() {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err::<(), _>(PlanError::Cancelled)
            })
            .await;
        assert_eq!(
            out,
            Err(RunError::Failed(Failure::TimeLimit(Duration::from_millis(
                100
            ))))
        );
        let ok = jobs.run(|_| Ok::<_, PlanError>(7)).await;
        assert_eq!(ok, Ok(7));
    }
}
