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

use super::budget::{Ledger, OverBudget, Reservation};
use super::clock::{Clock, SystemClock};
use super::held::HeldPlans;
use super::job::{Failure, JobInput, JobSnapshot, JobStatus, Outcome, Planned, Progress};
use super::memory::{MemoryStore, Retention};
use super::pool::{Pool, Rejected};
use super::store::{Cancel, Claim, Finished, JobStore, Standing, StoreError};
use crate::control::{Control, Stage};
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
    /// Most memory (bytes) the queued, running and finished jobs and the
    /// answered-when-done runs may hold, besides the held plans (see
    /// [`super::budget`]): past it, new work is refused.
    pub memory_bytes: usize,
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
            held_bytes: config.held_plans_bytes(),
            memory_bytes: config.jobs_memory_bytes(),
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
    /// Not accepted: it would not fit the memory budget.
    OverBudget(OverBudget),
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
    ledger: Arc<Ledger>,
    held: HeldPlans,
    clock: Arc<dyn Clock>,
    planner: Arc<Planner>,
    settings: JobSettings,
    runtime: tokio::runtime::Handle,
    /// Cancel flags of the jobs this replica has queued or runs.
    local: Mutex<HashMap<Uuid, Arc<AtomicBool>>>,
    /// Leases of the jobs this replica took from a shared queue, for shutdown.
    claimed: Mutex<HashMap<Uuid, super::store::Lease>>,
    /// Cancel flags of the answered-when-done runs in progress, for shutdown.
    direct: Mutex<HashMap<u64, Arc<AtomicBool>>>,
    next_direct: AtomicU64,
    /// Set when fleet jobs are spread as sub-jobs: the limits their requests are
    /// checked with ([`Jobs::spread_fleets`]).
    fleet_limits: std::sync::OnceLock<crate::request::Limits>,
    /// Vehicle shares planned here ([`Jobs::parts_run`]).
    parts_run: std::sync::atomic::AtomicUsize,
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
        let ledger = Ledger::new(settings.memory_bytes);
        let store = MemoryStore::with_ledger(
            settings.retention(),
            Arc::clone(&clock),
            Arc::clone(&ledger),
        );
        Self::with_store(settings, planner, Arc::new(store), ledger, clock)
    }

    /// Jobs kept in `store`, whose jobs count their bytes in `ledger` (the
    /// answered-when-done runs count theirs there too), run by `planner`, timed by
    /// `clock`.
    pub fn with_store(
        settings: JobSettings,
        planner: impl Fn(JobInput, &Control) -> Result<Planned, PlanError> + Send + Sync + 'static,
        store: Arc<dyn JobStore>,
        ledger: Arc<Ledger>,
        clock: Arc<dyn Clock>,
    ) -> std::io::Result<Arc<Self>> {
        let jobs = Arc::new(Self {
            pool: Pool::new(settings.workers, settings.queue_size)?,
            store,
            ledger,
            held: HeldPlans::new(settings.held_bytes),
            clock,
            planner: Arc::new(planner),
            settings,
            runtime: tokio::runtime::Handle::current(),
            local: Mutex::new(HashMap::new()),
            claimed: Mutex::new(HashMap::new()),
            direct: Mutex::new(HashMap::new()),
            next_direct: 0.into(),
            fleet_limits: std::sync::OnceLock::new(),
            parts_run: 0.into(),
        });
        spawn_sweeper(Arc::downgrade(&jobs), settings.ttl);
        if jobs.store.pulls() {
            pull::spawn_puller(Arc::downgrade(&jobs))?;
        }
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
        if self.store.pulls() {
            return self.submit_shared(input);
        }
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
        if claim.input.part.is_some() {
            return self.run_part(claim, cancel, None);
        }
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
        let holding = self.held.enabled();
        let control =
            Control::new()
                .with_cancel_flag(cancel)
                .with_progress(move |stage, fraction| {
                    // The plan's end is not the job's: its held plan may build
                    // next, and it shows done only once it has finished.
                    let progress = match stage {
                        Stage::Done if holding => Progress::new(Stage::Hold, 0.0),
                        Stage::Done => Progress::new(Stage::Path, 1.0),
                        _ => Progress::new(stage, fraction),
                    };
                    match store.set_progress(&progress_lease, progress) {
                        Ok(Standing::Running) => {}
                        Ok(Standing::CancelRequested | Standing::Lost) => {
                            flag.store(true, Ordering::SeqCst);
                        }
                        // Progress is advisory: the run goes on.
                        Err(e) => tracing::warn!(job = %id, error = %e, "progress not recorded"),
                    }
                });
        let planner = Arc::clone(&self.planner);
        let run = |c: &Control| {
            let planned = match self.run_parent(&lease, &input, c) {
                Some(parent) => match parent? {
                    Ok(planned) => planned,
                    Err(child_failed) => return Ok(Err(child_failed)),
                },
                None => planner(input, c)?,
            };
            self.hold(id, planned, c).map(Ok)
        };
        let outcome = match self.guarded(&control, run) {
            Ok(Ok(result)) => Outcome::Succeeded(result),
            Ok(Err(child_failed)) => Outcome::Failed(child_failed),
            Err(RunError::Failed(f)) => Outcome::Failed(f),
            Err(RunError::Cancelled | RunError::Rejected(_) | RunError::OverBudget(_)) => {
                Outcome::Cancelled
            }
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
    /// shows, so that a replan naming a succeeded job finds it: only if its estimate
    /// fits the budget, and as a stage of the run (progress, cancel, time limit).
    fn hold(
        &self,
        id: Uuid,
        planned: Planned,
        control: &Control,
    ) -> Result<Arc<PlanResult>, PlanError> {
        let Planned { result, keep } = planned;
        let result = Arc::new(result);
        let Some((request, mission)) = keep.filter(|_| self.held.enabled()) else {
            return Ok(result);
        };
        let unbuilt = HeldPlan::prepare(request, mission, Arc::clone(&result));
        let estimate = unbuilt.estimate();
        if !self.held.fits(estimate) {
            // The plan stands; only its replans will parse the map again.
            tracing::info!(job = %id, bytes = estimate, "the held plan would not fit its budget");
            return Ok(result);
        }
        match catch_unwind(AssertUnwindSafe(|| unbuilt.build(control))) {
            Ok(Ok(h)) => {
                metrics::histogram!("fm2cover_held_plan_build_seconds").record(h.build_ms() / 1e3);
                self.held.insert(id, h);
            }
            Ok(Err(_)) => return Err(PlanError::Cancelled),
            // The plan stands; only its replans will parse the map again.
            Err(_) => tracing::error!(job = %id, "building the held plan panicked"),
        }
        Ok(result)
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

    /// `bytes` of the memory budget until the reservation drops, the oldest
    /// finished jobs giving way if that makes room.
    fn reserve(&self, bytes: usize) -> Result<Reservation, RunError> {
        if let Some(r) = self.ledger.reserve(bytes) {
            return Ok(r);
        }
        let over = || OverBudget {
            needed: bytes,
            free: self.ledger.budget().saturating_sub(self.ledger.used()),
            budget: self.ledger.budget(),
        };
        match self.store.make_room(bytes) {
            Ok(evicted) => self.held.remove(&evicted),
            Err(StoreError::OverBudget(o)) => return Err(RunError::OverBudget(o)),
            Err(e) => {
                tracing::warn!(error = %e, "no room made for a run");
                return Err(RunError::OverBudget(over()));
            }
        }
        self.ledger
            .reserve(bytes)
            .ok_or_else(|| RunError::OverBudget(over()))
    }

    /// Run `work` on the pool and wait for it without blocking the runtime
    /// (the answered-when-done endpoints), holding `bytes` of the memory budget
    /// from now until it ends. Dropping the future cancels the run.
    pub async fn run<T: Send + 'static>(
        self: &Arc<Self>,
        bytes: usize,
        work: impl FnOnce(&Control) -> Result<T, PlanError> + Send + 'static,
    ) -> Result<T, RunError> {
        let reservation = self.reserve(bytes)?;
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
                // Held while the work waits and runs, given back when it ends.
                let _reservation = reservation;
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
        if matches!(cancel, Some(Cancel::Cancelled(_) | Cancel::Requested(_))) {
            self.cancel_children(id);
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
        if self.store.pulls() {
            // Queued again for another replica, not cancelled.
            tracing::warn!("grace period over: handing the running jobs back");
            self.hand_back();
        } else {
            tracing::warn!("grace period over: cancelling the remaining plans");
            let ids: Vec<Uuid> = lock(&self.local).keys().copied().collect();
            for id in ids {
                if let Err(e) = self.cancel(id) {
                    tracing::warn!(job = %id, error = %e, "cancel at shutdown not recorded");
                    self.stop_local(id);
                }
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

mod fleet;
mod pull;
#[cfg(test)]
mod tests;
