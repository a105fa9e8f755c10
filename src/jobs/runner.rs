//! Running plans: a job from submit to finish on the [`Pool`], and the
//! answered-when-done runs ([`Jobs::run`]), each under the per-job time limit, with
//! cancel flags for cancels and shutdown.
//!
//! Both the asynchronous jobs (`POST /v1/jobs`) and the answered-when-done plans
//! (`POST /v1/plan`, `/v1/zigzag`, `/v1/replan`) go through the same pool, so load is
//! bounded everywhere. Each run gets a [`Control`]: its progress goes to the store,
//! its cancel flag is set by a cancel, by the time limit and by shutdown. Jobs live
//! in a [`JobStore`]; the internals of finished plans that replans reuse live in this
//! replica's [`HeldPlans`].

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, Weak};
use std::time::Duration;

use tokio::sync::oneshot;
use uuid::Uuid;

use super::clock::{Clock, SystemClock};
use super::held::HeldPlans;
use super::job::{Failure, JobInput, JobSnapshot, JobStatus, Outcome, Planned, Progress};
use super::memory::{MemoryStore, Retention};
use super::pool::{Pool, Rejected};
use super::store::{Cancel, Claim, Finished, JobStore, Standing, StoreError};
use crate::control::Control;
use crate::plan::{PlanError, PlanResult};
use crate::replan::HeldPlan;

/// How a job's input becomes a plan. The API gives it: it knows the request limits
/// and records the stage timings.
pub type Planner = dyn Fn(JobInput, &Control) -> Result<Planned, PlanError> + Send + Sync;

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

    /// How long and how many finished jobs are kept.
    pub fn retention(&self) -> Retention {
        Retention {
            ttl: self.ttl,
            max_finished: self.max_finished,
        }
    }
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

/// Why [`Jobs::submit`] took no job.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SubmitError {
    /// Not accepted (queue full, shutting down).
    #[error(transparent)]
    Rejected(#[from] Rejected),
    /// The store could not keep it.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// What [`Jobs::delete`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum Deletion {
    /// The job had finished: it is gone (its last snapshot).
    Removed(JobSnapshot),
    /// The job was queued: it is cancelled and will not run.
    Cancelled(JobSnapshot),
    /// The job is running: it stops at its next checkpoint.
    Stopping(JobSnapshot),
}

/// A job with what a replan of it may reuse.
#[derive(Debug, Clone)]
pub struct HeldJob {
    /// The job.
    pub snapshot: JobSnapshot,
    /// Its result, once it has succeeded.
    pub result: Option<Arc<PlanResult>>,
    /// Its held plan, once built and while within the memory budget.
    pub plan: Option<Arc<HeldPlan>>,
}

/// The jobs: their store, the held plans, the pool that runs them.
pub struct Jobs {
    pool: Pool,
    store: Arc<dyn JobStore>,
    held: HeldPlans,
    clock: Arc<dyn Clock>,
    planner: Arc<Planner>,
    settings: JobSettings,
    runtime: tokio::runtime::Handle,
    /// Cancel flags of the jobs this replica has queued or runs.
    local: Mutex<HashMap<Uuid, Arc<AtomicBool>>>,
    /// Cancel flags of the answered-when-done runs in progress, for shutdown.
    direct: Mutex<HashMap<u64, Arc<AtomicBool>>>,
    next_direct: AtomicU64,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Jobs {
    /// Jobs in memory on the system clock, run by `planner`; must be called inside a
    /// tokio runtime (the time-limit watchdogs and the sweeper run on it).
    pub fn new(
        settings: JobSettings,
        planner: impl Fn(JobInput, &Control) -> Result<Planned, PlanError> + Send + Sync + 'static,
    ) -> std::io::Result<Arc<Self>> {
        Self::with_clock(settings, planner, Arc::new(SystemClock))
    }

    /// [`Jobs::new`] on `clock` (tests advance a
    /// [`ManualClock`](super::ManualClock) instead of sleeping).
    pub fn with_clock(
        settings: JobSettings,
        planner: impl Fn(JobInput, &Control) -> Result<Planned, PlanError> + Send + Sync + 'static,
        clock: Arc<dyn Clock>,
    ) -> std::io::Result<Arc<Self>> {
        let store = MemoryStore::new(settings.retention(), Arc::clone(&clock));
        Self::with_store(settings, planner, Arc::new(store), clock)
    }

    /// Jobs kept in `store`, run by `planner`, timed by `clock`.
    pub fn with_store(
        settings: JobSettings,
        planner: impl Fn(JobInput, &Control) -> Result<Planned, PlanError> + Send + Sync + 'static,
        store: Arc<dyn JobStore>,
        clock: Arc<dyn Clock>,
    ) -> std::io::Result<Arc<Self>> {
        let jobs = Arc::new(Self {
            pool: Pool::new(settings.workers, settings.queue_size)?,
            store,
            held: HeldPlans::new(settings.held_bytes),
            clock,
            planner: Arc::new(planner),
            settings,
            runtime: tokio::runtime::Handle::current(),
            local: Mutex::new(HashMap::new()),
            direct: Mutex::new(HashMap::new()),
            next_direct: 0.into(),
        });
        spawn_sweeper(Arc::downgrade(&jobs), settings.ttl);
        Ok(jobs)
    }

    /// The pool (for readiness and metrics).
    pub fn pool(&self) -> &Pool {
        &self.pool
    }

    /// The settings.
    pub fn settings(&self) -> &JobSettings {
        &self.settings
    }

    /// Queue a job; a worker runs its input through the planner.
    pub fn submit(self: &Arc<Self>, input: JobInput) -> Result<JobSnapshot, SubmitError> {
        let snapshot = self.store.create(input)?;
        let id = snapshot.id;
        let cancel = Arc::new(AtomicBool::new(false));
        lock(&self.local).insert(id, Arc::clone(&cancel));
        let me = Arc::downgrade(self);
        let submitted = self.pool.try_submit(move || {
            if let Some(jobs) = me.upgrade() {
                jobs.execute(id, cancel);
            }
        });
        if let Err(rejected) = submitted {
            // Nobody has seen its id: it leaves no trace.
            lock(&self.local).remove(&id);
            if let Err(e) = self.store.delete(id) {
                tracing::warn!(job = %id, error = %e, "a refused job stays in the store");
            }
            return Err(rejected.into());
        }
        metrics::counter!("fm2cover_jobs_submitted_total").increment(1);
        Ok(snapshot)
    }

    /// Run job `id` on this worker, unless it was cancelled while it waited.
    fn execute(self: &Arc<Self>, id: Uuid, cancel: Arc<AtomicBool>) {
        match self.store.start(id) {
            Ok(Some(claim)) => self.execute_claimed(claim, cancel),
            Ok(None) => {}
            Err(e) => tracing::error!(job = %id, error = %e, "the job could not be started"),
        }
        lock(&self.local).remove(&id);
    }

    fn execute_claimed(self: &Arc<Self>, claim: Claim, cancel: Arc<AtomicBool>) {
        let Claim {
            lease,
            input,
            created_at,
        } = claim;
        let id = lease.id;
        let waited = self
            .clock
            .now()
            .duration_since(created_at)
            .unwrap_or_default();
        metrics::histogram!("fm2cover_queue_wait_seconds").record(waited);
        let (store, flag, progress_lease) =
            (Arc::clone(&self.store), Arc::clone(&cancel), lease.clone());
        let control =
            Control::new()
                .with_cancel_flag(cancel)
                .with_progress(move |stage, fraction| {
                    match store.set_progress(&progress_lease, Progress::new(stage, fraction)) {
                        Ok(Standing::Running) => {}
                        Ok(Standing::CancelRequested | Standing::Lost) => {
                            flag.store(true, Ordering::SeqCst);
                        }
                        // Progress is advisory: the run goes on.
                        Err(e) => tracing::warn!(job = %id, error = %e, "progress not recorded"),
                    }
                });
        let planner = Arc::clone(&self.planner);
        let outcome = match self.guarded(&control, |c| planner(input, c)) {
            Ok(planned) => Outcome::Succeeded(self.hold(id, planned, &control)),
            Err(RunError::Failed(f)) => Outcome::Failed(f),
            Err(RunError::Cancelled | RunError::Rejected(_)) => Outcome::Cancelled,
        };
        let status = outcome.status();
        match self.store.finish(&lease, outcome) {
            Ok(Finished::Recorded { evicted, .. }) => {
                self.held.remove(&evicted);
                metrics::counter!("fm2cover_jobs_finished_total", "status" => status.as_str())
                    .increment(1);
                // The outcome is in the log too: a job that ends while the service
                // shuts down may have nobody left to poll it.
                tracing::info!(job = %id, status = status.as_str(), "job finished");
            }
            Ok(Finished::Lost) => {
                self.held.remove(&[id]);
                tracing::warn!(job = %id, "the job was gone when its run finished");
            }
            Err(e) => {
                self.held.remove(&[id]);
                tracing::error!(job = %id, error = %e, "the job's outcome was not recorded");
            }
        }
    }

    /// Build and hold what replans of a succeeded job reuse, before its result
    /// shows, so that a replan naming a succeeded job finds it (within the budget).
    /// A cancel while it builds (DELETE, shutdown) leaves the plan without it.
    fn hold(&self, id: Uuid, planned: Planned, control: &Control) -> Arc<PlanResult> {
        let Planned { result, keep } = planned;
        let result = Arc::new(result);
        if let Some((request, problem)) = keep.filter(|_| self.held.enabled()) {
            let r = Arc::clone(&result);
            let built = || HeldPlan::build(request, problem, r, control);
            match catch_unwind(AssertUnwindSafe(built)) {
                Ok(Ok(h)) => {
                    metrics::histogram!("fm2cover_held_plan_build_seconds")
                        .record(h.build_ms() / 1e3);
                    self.held.insert(id, h);
                }
                // The plan stands; only its replans will parse the map again.
                Ok(Err(_)) => tracing::info!(job = %id, "the held plan's build was cancelled"),
                Err(_) => tracing::error!(job = %id, "building the held plan panicked"),
            }
        }
        result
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

    /// Run `work` on the pool and wait for it without blocking the runtime
    /// (the answered-when-done endpoints). Dropping the future cancels the run.
    pub async fn run<T: Send + 'static>(
        self: &Arc<Self>,
        work: impl FnOnce(&Control) -> Result<T, PlanError> + Send + 'static,
    ) -> Result<T, RunError> {
        let cancel = Arc::new(AtomicBool::new(false));
        let key = self.next_direct.fetch_add(1, Ordering::Relaxed);
        lock(&self.direct).insert(key, Arc::clone(&cancel));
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
    pub fn get(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        self.store.get(id)
    }

    /// The result of `id`, once it has succeeded.
    pub fn result(&self, id: Uuid) -> Result<Option<Arc<PlanResult>>, StoreError> {
        self.store.result(id)
    }

    /// The job `id` with its result and what replans of it reuse.
    pub fn get_held(&self, id: Uuid) -> Result<Option<HeldJob>, StoreError> {
        let Some(snapshot) = self.store.get(id)? else {
            return Ok(None);
        };
        let result = match snapshot.status {
            JobStatus::Succeeded => self.store.result(id)?,
            _ => None,
        };
        let plan = result.as_ref().and_then(|_| self.held.get(id));
        Ok(Some(HeldJob {
            snapshot,
            result,
            plan,
        }))
    }

    /// Bytes held for replans (see [`JobSettings::held_bytes`]).
    pub fn held_bytes(&self) -> usize {
        self.held.bytes()
    }

    /// Cancel `id`: a queued job is cancelled at once, a running one stops at its
    /// next checkpoint, a finished one stays as it is. `None` for an unknown id.
    pub fn cancel(&self, id: Uuid) -> Result<Option<Cancel>, StoreError> {
        let cancel = self.store.cancel(id)?;
        match &cancel {
            Some(Cancel::Cancelled(_)) => {
                metrics::counter!("fm2cover_jobs_finished_total", "status" => "cancelled")
                    .increment(1);
                self.stop_local(id);
            }
            Some(Cancel::Requested(_)) => self.stop_local(id),
            Some(Cancel::Finished(_)) | None => {}
        }
        Ok(cancel)
    }

    /// Set the cancel flag of `id` if it runs here (one running elsewhere learns
    /// of the cancel at its next progress report).
    fn stop_local(&self, id: Uuid) {
        if let Some(flag) = lock(&self.local).get(&id) {
            flag.store(true, Ordering::SeqCst);
        }
    }

    /// Delete `id`: a finished job is removed, a queued or running one is
    /// cancelled (see [`Jobs::cancel`]). `None` for an unknown id.
    pub fn delete(&self, id: Uuid) -> Result<Option<Deletion>, StoreError> {
        Ok(match self.cancel(id)? {
            None => None,
            Some(Cancel::Cancelled(s)) => Some(Deletion::Cancelled(s)),
            Some(Cancel::Requested(s)) => Some(Deletion::Stopping(s)),
            Some(Cancel::Finished(_)) => {
                self.held.remove(&[id]);
                self.store.delete(id)?.map(Deletion::Removed)
            }
        })
    }

    /// Jobs in the store by status (none if the store cannot answer now).
    pub fn counts(&self) -> Vec<(JobStatus, usize)> {
        self.store.counts().unwrap_or_else(|e| {
            tracing::warn!(error = %e, "job counts unavailable");
            Vec::new()
        })
    }

    /// Drop finished jobs older than the time to live, with their held plans;
    /// returns how many.
    pub fn sweep(&self) -> Result<usize, StoreError> {
        let expired = self.store.expire()?;
        self.held.remove(&expired);
        Ok(expired.len())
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
        let ids: Vec<Uuid> = lock(&self.local).keys().copied().collect();
        for id in ids {
            if let Err(e) = self.cancel(id) {
                tracing::warn!(job = %id, error = %e, "cancel at shutdown not recorded");
                self.stop_local(id);
            }
        }
        for flag in lock(&self.direct).values() {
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
        lock(&self.jobs.direct).remove(&self.key);
    }
}

/// Sweep expired jobs every so often while the jobs live.
fn spawn_sweeper(jobs: Weak<Jobs>, ttl: Duration) {
    let period = (ttl / 4).clamp(Duration::from_millis(50), Duration::from_secs(30));
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(period);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tick.tick().await;
            let Some(jobs) = jobs.upgrade() else { break };
            if let Err(e) = jobs.sweep() {
                tracing::warn!(error = %e, "expired jobs not swept");
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;

    use super::*;
    use crate::jobs::{Lease, ManualClock};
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

    type Step = Box<dyn FnOnce(JobInput, &Control) -> Result<Planned, PlanError> + Send>;

    /// A planner that takes the next of `steps` for each run: with one worker, the
    /// runs come in the order of submission.
    fn scripted(
        steps: Vec<Step>,
    ) -> impl Fn(JobInput, &Control) -> Result<Planned, PlanError> + Send + Sync {
        let steps = Mutex::new(VecDeque::from(steps));
        move |input, control| {
            let step = lock(&steps).pop_front().expect("a step for each run");
            step(input, control)
        }
    }

    fn cancelled(_: JobInput, _: &Control) -> Result<Planned, PlanError> {
        Err(PlanError::Cancelled)
    }

    /// The plan of the input, kept for replans.
    fn kept(input: JobInput, c: &Control) -> Result<Planned, PlanError> {
        let mission = input.request.parse(&Limits::default())?;
        let result = crate::plan::plan(&mission, &Limits::default(), c)?;
        Ok(Planned {
            result,
            keep: Some((input.request, mission)),
        })
    }

    fn paper() -> JobInput {
        JobInput::plan(crate::examples::paper())
    }

    async fn wait_terminal(jobs: &Jobs, id: Uuid) -> JobSnapshot {
        for _ in 0..500 {
            let s = jobs.get(id).unwrap().expect("known");
            if s.status.is_terminal() {
                return s;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("job {id} did not finish");
    }

    #[tokio::test]
    async fn held_plans_stay_within_their_memory_budget_and_leave_with_their_jobs() {
        let one = {
            let mission = crate::examples::paper().parse(&Limits::default()).unwrap();
            let result = crate::plan::plan(&mission, &Limits::default(), &Control::new()).unwrap();
            HeldPlan::build(
                crate::examples::paper(),
                mission,
                Arc::new(result),
                &Control::new(),
            )
            .unwrap()
            .bytes()
        };
        assert!(one > 118 * 87 * 24, "{one} bytes");
        // Room for one and a half: the second job's plan pushes the first one's out.
        let steps: Vec<Step> = vec![
            Box::new(kept),
            Box::new(kept),
            Box::new(cancelled),
            Box::new(cancelled),
            Box::new(cancelled),
        ];
        let budget = JobSettings {
            held_bytes: one + one / 2,
            ..settings()
        };
        let jobs = Jobs::new(budget, scripted(steps)).unwrap();
        let a = jobs.submit(paper()).unwrap().id;
        wait_terminal(&jobs, a).await;
        let held = jobs.get_held(a).unwrap().unwrap();
        assert_eq!(held.snapshot.status, JobStatus::Succeeded);
        assert!(held.plan.is_some(), "held as soon as it shows as succeeded");
        assert_eq!(jobs.held_bytes(), one);
        let b = jobs.submit(paper()).unwrap().id;
        wait_terminal(&jobs, b).await;
        let a_now = jobs.get_held(a).unwrap().unwrap();
        assert!(a_now.plan.is_none(), "the oldest gave way");
        assert!(a_now.result.is_some(), "its result stays");
        assert!(jobs.get_held(b).unwrap().unwrap().plan.is_some());
        assert_eq!(jobs.held_bytes(), one);
        // Three more finished jobs evict b (3 kept): its bytes go with it.
        for _ in 0..3 {
            let s = jobs.submit(paper()).unwrap();
            wait_terminal(&jobs, s.id).await;
        }
        assert!(jobs.get(b).unwrap().is_none());
        assert_eq!(jobs.held_bytes(), 0);
        // A budget of 0 keeps nothing.
        let no_budget = JobSettings {
            held_bytes: 0,
            ..settings()
        };
        let none = Jobs::new(no_budget, kept).unwrap();
        let c = none.submit(paper()).unwrap().id;
        wait_terminal(&none, c).await;
        assert!(none.get_held(c).unwrap().unwrap().plan.is_none());
        assert_eq!(none.held_bytes(), 0);
    }

    #[tokio::test]
    async fn a_panic_fails_its_job_and_the_next_job_succeeds() {
        let steps: Vec<Step> = vec![
            Box::new(|_, _| panic!("a bug in the planner")),
            Box::new(kept),
        ];
        let jobs = Jobs::new(settings(), scripted(steps)).unwrap();
        let bad = jobs.submit(paper()).unwrap();
        let good = jobs.submit(paper()).unwrap();
        let bad = wait_terminal(&jobs, bad.id).await;
        assert_eq!(bad.status, JobStatus::Failed);
        assert_eq!(bad.failure, Some(Failure::Panicked));
        let good = wait_terminal(&jobs, good.id).await;
        assert_eq!(good.status, JobStatus::Succeeded);
        assert_eq!(jobs.result(good.id).unwrap().unwrap().de.evaluations, 600);
        assert_eq!(good.progress.overall, 1.0);
    }

    #[tokio::test]
    async fn finished_jobs_are_bounded_in_count_and_age() {
        let clock = Arc::new(ManualClock::new());
        let ttl = Duration::from_millis(300);
        let short = JobSettings { ttl, ..settings() };
        let jobs = Jobs::with_clock(short, cancelled, clock.clone()).unwrap();
        let mut ids = Vec::new();
        for _ in 0..5 {
            let s = jobs.submit(paper()).unwrap();
            ids.push(s.id);
            wait_terminal(&jobs, s.id).await;
        }
        // Only the 3 newest are kept.
        assert!(jobs.get(ids[0]).unwrap().is_none() && jobs.get(ids[1]).unwrap().is_none());
        assert!(ids[2..].iter().all(|id| jobs.get(*id).unwrap().is_some()));
        clock.advance(ttl - Duration::from_millis(1));
        assert!(ids[2..].iter().all(|id| jobs.get(*id).unwrap().is_some()));
        clock.advance(Duration::from_millis(1));
        assert!(
            ids.iter().all(|id| jobs.get(*id).unwrap().is_none()),
            "expired"
        );
        jobs.sweep().unwrap();
        assert!(jobs.counts().iter().all(|(_, n)| *n == 0), "swept");
    }

    #[tokio::test]
    async fn a_queued_job_is_cancelled_at_once_and_never_runs() {
        let (gate_tx, gate_rx) = std::sync::mpsc::channel::<()>();
        let ran = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&ran);
        let steps: Vec<Step> = vec![
            Box::new(move |_, _| {
                gate_rx.recv().ok();
                Err(PlanError::Cancelled)
            }),
            Box::new(move |input, c| {
                flag.store(true, Ordering::SeqCst);
                kept(input, c)
            }),
        ];
        let jobs = Jobs::new(settings(), scripted(steps)).unwrap();
        let blocker = jobs.submit(paper()).unwrap();
        let queued = jobs.submit(paper()).unwrap();
        let Some(Cancel::Cancelled(s)) = jobs.cancel(queued.id).unwrap() else {
            panic!("a queued job is cancelled at once");
        };
        assert_eq!(s.status, JobStatus::Cancelled);
        gate_tx.send(()).unwrap();
        wait_terminal(&jobs, blocker.id).await;
        assert!(jobs.pool().wait_idle(Duration::from_secs(5)).await);
        assert!(!ran.load(Ordering::SeqCst));
        assert!(jobs.cancel(Uuid::new_v4()).unwrap().is_none());
    }

    #[tokio::test]
    async fn a_run_past_the_time_limit_fails_with_time_limit() {
        let limited = JobSettings {
            time_limit: Duration::from_millis(100),
            ..settings()
        };
        let jobs = Jobs::new(limited, cancelled).unwrap();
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

    #[tokio::test]
    async fn delete_removes_a_finished_job_and_cancels_a_running_one() {
        let (started_tx, started_rx) = std::sync::mpsc::channel::<()>();
        let steps: Vec<Step> = vec![
            Box::new(kept),
            Box::new(move |_, c| {
                started_tx.send(()).ok();
                while !c.is_cancelled() {
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(PlanError::Cancelled)
            }),
        ];
        let jobs = Jobs::new(settings(), scripted(steps)).unwrap();
        let done = jobs.submit(paper()).unwrap().id;
        wait_terminal(&jobs, done).await;
        assert!(jobs.held_bytes() > 0);
        let Some(Deletion::Removed(s)) = jobs.delete(done).unwrap() else {
            panic!("a finished job is removed");
        };
        assert_eq!(s.status, JobStatus::Succeeded);
        assert!(jobs.get(done).unwrap().is_none());
        assert!(jobs.result(done).unwrap().is_none());
        assert_eq!(jobs.held_bytes(), 0, "its held plan goes with it");
        assert_eq!(jobs.delete(done).unwrap(), None);
        // A running job is asked to stop, and stays until its time to live.
        let running = jobs.submit(paper()).unwrap().id;
        started_rx.recv_timeout(Duration::from_secs(5)).unwrap();
        let Some(Deletion::Stopping(s)) = jobs.delete(running).unwrap() else {
            panic!("a running job is cancelled");
        };
        assert!(s.cancel_requested);
        assert_eq!(
            wait_terminal(&jobs, running).await.status,
            JobStatus::Cancelled
        );
        assert!(matches!(
            jobs.delete(running).unwrap(),
            Some(Deletion::Removed(_))
        ));
    }

    /// A store that never answers, as a shared one may while unreachable.
    struct Unreachable;

    impl JobStore for Unreachable {
        fn create(&self, _: JobInput) -> Result<JobSnapshot, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn start(&self, _: Uuid) -> Result<Option<Claim>, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn get(&self, _: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn result(&self, _: Uuid) -> Result<Option<Arc<PlanResult>>, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn set_progress(&self, _: &Lease, _: Progress) -> Result<Standing, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn finish(&self, _: &Lease, _: Outcome) -> Result<Finished, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn cancel(&self, _: Uuid) -> Result<Option<Cancel>, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn delete(&self, _: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn expire(&self) -> Result<Vec<Uuid>, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
        fn counts(&self) -> Result<Vec<(JobStatus, usize)>, StoreError> {
            Err(StoreError::Unavailable("down".into()))
        }
    }

    #[tokio::test]
    async fn a_store_that_cannot_answer_is_reported_not_hidden() {
        let jobs = Jobs::with_store(
            settings(),
            kept,
            Arc::new(Unreachable),
            Arc::new(SystemClock),
        )
        .unwrap();
        let down = StoreError::Unavailable("down".into());
        assert_eq!(
            jobs.submit(paper()).unwrap_err(),
            SubmitError::Store(down.clone())
        );
        let id = Uuid::new_v4();
        assert_eq!(jobs.get(id).unwrap_err(), down);
        assert_eq!(jobs.delete(id).unwrap_err(), down);
        assert_eq!(jobs.get_held(id).unwrap_err(), down);
        assert!(jobs.counts().is_empty());
        // Plans answered when done do not need the store.
        assert_eq!(jobs.run(|_| Ok::<_, PlanError>(7)).await, Ok(7));
    }
}
