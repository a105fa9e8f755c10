//! Fleet plans spread over the replicas, on a store with sub-jobs
//! ([`JobStore::children`](crate::jobs::JobStore::children)): the fleet's job (the
//! parent) runs the angle search and the split, queues one child per vehicle share
//! for any replica to take, and joins them: progress, cancel, failure, then the
//! separation and the fleet's result ([`crate::plan::fleet::parts`]).
//!
//! The parent keeps its worker while it waits, and spends the wait running its own
//! children that are still queued, or whose runner was lost: so it never waits on
//! a child that nobody can run, even when every worker of every replica holds a
//! parent (no deadlock), and a lone replica plans a fleet as fast as in one process.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use uuid::Uuid;

use super::{Jobs, RunError};
use crate::control::{Control, Stage};
use crate::jobs::children::Children;
use crate::jobs::job::{Failure, JobInput, JobSnapshot, JobStatus, Outcome, Planned, Progress};
use crate::jobs::store::{Claim, Finished, Lease, Standing, StoreError};
use crate::plan::fleet::parts::{self, PartResult};
use crate::plan::PlanError;
use crate::request::{FieldError, InvalidRequest, Limits};

/// How often a waiting parent reads its children's states.
const POLL: Duration = Duration::from_millis(50);
/// How long to wait after the store failed before trying again.
const RETRY: Duration = Duration::from_millis(250);

/// A parent's run: its plan or a child's failure, or why it stopped.
pub(super) type ParentRun = Result<Result<Planned, Failure>, PlanError>;

impl Jobs {
    /// Spread fleet jobs over the replicas as sub-jobs, when the store has them,
    /// checking their requests with `limits` (those of the service's planner).
    pub fn spread_fleets(&self, limits: Limits) {
        let _ = self.fleet_limits.set(limits);
    }

    /// Vehicle shares of fleet jobs this replica has planned (to the end, whatever
    /// the outcome).
    pub fn parts_run(&self) -> usize {
        self.parts_run.load(Ordering::SeqCst)
    }

    fn spreads(&self) -> Option<(&dyn Children, Limits)> {
        Some((self.store.children()?, *self.fleet_limits.get()?))
    }

    /// Run `input` as the parent of its vehicle shares; `None` when it is not a
    /// fleet job to spread (the planner runs it).
    pub(super) fn run_parent(
        &self,
        lease: &Lease,
        input: &JobInput,
        control: &Control,
    ) -> Option<ParentRun> {
        let (children, limits) = self.spreads()?;
        input.request.fleet.as_ref()?;
        Some(self.parent(children, &limits, lease, input, control))
    }

    fn parent(
        &self,
        children: &dyn Children,
        limits: &Limits,
        lease: &Lease,
        input: &JobInput,
        control: &Control,
    ) -> ParentRun {
        let (mission, validate_ms) = crate::plan::validate(&input.request, limits, control)?;
        let Some(fleet) = mission.fleet.clone() else {
            return Err(no_fleet().into());
        };
        let split = parts::split(&mission, &fleet, control)?;
        let inputs: Vec<JobInput> = split
            .parts()
            .into_iter()
            .map(|part| JobInput {
                request: input.request.clone(),
                bytes: input.bytes,
                part: Some(part),
            })
            .collect();
        let ids = retry(control, || children.spawn(lease, inputs.clone()))?
            .ok_or(PlanError::Cancelled)?;
        tracing::info!(job = %lease.id, children = ids.len(), "fleet job: a sub-job for each vehicle's share");
        if let Err(f) = self.join(children, lease, &ids, control) {
            return match f {
                Joined::Failed(f) => Ok(Err(f)),
                Joined::Stopped => Err(PlanError::Cancelled),
            };
        }
        let outputs = retry(control, || {
            ids.iter()
                .map(|&id| children.output(id))
                .collect::<Result<Vec<_>, _>>()
        })?;
        let Some(outputs) = outputs.into_iter().collect::<Option<Vec<PartResult>>>() else {
            tracing::error!(job = %lease.id, "a vehicle share's output is gone (expired or evicted)");
            return Ok(Err(Failure::Panicked));
        };
        // Quiet: its stages would show the parent's progress going back.
        let quiet = control.clone().with_progress(|_, _| {});
        let mut result = parts::assemble(&mission, &fleet, split, outputs, &quiet)?;
        control.report(Stage::Done, 1.0);
        result.timings_ms.add_validate(validate_ms);
        for id in ids {
            if let Err(e) = self.store.delete(id) {
                tracing::warn!(job = %id, error = %e, "a finished sub-job stays until it expires");
            }
        }
        Ok(Ok(Planned {
            result,
            keep: Some((input.request.clone(), mission)),
        }))
    }

    /// Wait until every child in `ids` has succeeded, reporting the mean of their
    /// progress and running those still queued (or lost) on this worker; on a
    /// child's failure or cancel, or the parent's, the other children are cancelled.
    fn join(
        &self,
        children: &dyn Children,
        lease: &Lease,
        ids: &[Uuid],
        control: &Control,
    ) -> Result<(), Joined> {
        // Each child's overall progress so far: a share's sorties each go through
        // the stages again, so its reports rise and fall.
        let mut best = vec![0.0_f64; ids.len()];
        let mut last = Progress::new(Stage::De, 1.0);
        loop {
            if control.is_cancelled() {
                self.stop_children(lease, ids, last);
                return Err(Joined::Stopped);
            }
            let snaps = match snapshots(self, ids) {
                Ok(s) => s,
                Err(e) => {
                    tracing::warn!(job = %lease.id, error = %e, "the sub-jobs' states are unavailable");
                    std::thread::sleep(RETRY);
                    continue;
                }
            };
            let mut done = 0;
            for (k, s) in snaps.iter().enumerate() {
                let status = s.as_ref().map(|s| s.status);
                match status {
                    Some(JobStatus::Succeeded) => {
                        best[k] = 1.0;
                        done += 1;
                    }
                    Some(JobStatus::Failed) => {
                        let failure = s.as_ref().and_then(|s| s.failure.clone());
                        tracing::warn!(job = %lease.id, child = %ids[k], "a vehicle's share failed: the fleet job fails");
                        self.stop_children(lease, ids, last);
                        return Err(Joined::Failed(failure.unwrap_or(Failure::Panicked)));
                    }
                    Some(JobStatus::Cancelled) | None => {
                        self.stop_children(lease, ids, last);
                        return Err(Joined::Stopped);
                    }
                    Some(_) => {
                        let overall = s.as_ref().map_or(0.0, |s| s.progress.overall);
                        best[k] = best[k].max(overall);
                    }
                }
            }
            if done == ids.len() {
                return Ok(());
            }
            let mean = best.iter().sum::<f64>() / best.len() as f64;
            let (stage, fraction) = progress_at(mean);
            last = Progress::new(stage, fraction);
            control.report(stage, fraction);
            let waiting = ids.iter().zip(&snaps).filter(|(_, s)| {
                s.as_ref()
                    .is_some_and(|s| matches!(s.status, JobStatus::Queued | JobStatus::Running))
            });
            let mut ran = false;
            for (&id, _) in waiting {
                match children.take(lease, id) {
                    Ok(Some(claim)) => {
                        // Its progress counts in the parent's as it goes.
                        let k = ids.iter().position(|&c| c == id).unwrap_or(0);
                        let (others, parent) = (best.clone(), control.clone());
                        let report = move |x: f64| {
                            let mut b = others.clone();
                            b[k] = b[k].max(x);
                            let (stage, fraction) =
                                progress_at(b.iter().sum::<f64>() / b.len() as f64);
                            parent.report(stage, fraction);
                        };
                        let inline = Inline {
                            control,
                            report: Arc::new(report),
                        };
                        self.run_part(claim, Arc::new(AtomicBool::new(false)), Some(inline));
                        ran = true;
                        break;
                    }
                    Ok(None) => {}
                    Err(e) => tracing::warn!(job = %id, error = %e, "a sub-job not taken"),
                }
            }
            if !ran {
                std::thread::sleep(POLL);
            }
        }
    }

    /// Cancel the children in `ids`, unless the parent's run has lost its lease
    /// (handed back at shutdown, or taken over): its next run joins them.
    fn stop_children(&self, lease: &Lease, ids: &[Uuid], last: Progress) {
        if matches!(self.store.set_progress(lease, last), Ok(Standing::Lost)) {
            return;
        }
        for &id in ids {
            if let Err(e) = self.store.cancel(id) {
                tracing::warn!(job = %id, error = %e, "a sub-job not cancelled: it stops when its parent's outcome is known");
            }
        }
    }

    /// Cancel the children of `id` (after a cancel of `id` itself, on any replica).
    pub(super) fn cancel_children(&self, id: Uuid) {
        let Some(children) = self.store.children() else {
            return;
        };
        match children.of(id) {
            Ok(ids) => {
                for child in ids {
                    if let Err(e) = self.store.cancel(child) {
                        tracing::warn!(job = %child, error = %e, "a sub-job not cancelled");
                    }
                }
            }
            Err(e) => {
                tracing::warn!(job = %id, error = %e, "the sub-jobs of a cancelled job not found")
            }
        }
    }

    /// Run a child (a vehicle's share) to its outcome; `parent` is the parent's
    /// control when the parent runs it on its own worker (its cancel stops it too).
    pub(super) fn run_part(
        &self,
        claim: Claim,
        cancel: Arc<AtomicBool>,
        parent: Option<Inline<'_>>,
    ) {
        let Claim { lease, input, .. } = claim;
        let id = lease.id;
        let Some((children, limits)) = self.spreads() else {
            tracing::error!(job = %id, "a fleet's sub-job on a replica that does not spread fleets");
            let _ = self
                .store
                .finish(&lease, Outcome::Failed(Failure::Panicked));
            return;
        };
        if parent.is_some() {
            self.store.watch(&lease, Arc::clone(&cancel));
        }
        let inline = parent.is_some();
        let control = part_control(
            self,
            &lease,
            cancel,
            parent.map(|p| (p.control.clone(), p.report)),
        );
        let work = |c: &Control| {
            let mission = input.request.parse(&limits)?;
            let fleet = mission.fleet.as_ref().ok_or_else(no_fleet)?;
            let part = input.part.as_ref().ok_or_else(no_fleet)?;
            parts::plan_part(&mission, fleet, part, &limits, c)
        };
        let (finished, status) = match self.guarded(&control, work) {
            Ok(output) => (children.succeed(&lease, &output), JobStatus::Succeeded),
            Err(RunError::Failed(f)) => (
                self.store.finish(&lease, Outcome::Failed(f)),
                JobStatus::Failed,
            ),
            Err(_) => (
                self.store.finish(&lease, Outcome::Cancelled),
                JobStatus::Cancelled,
            ),
        };
        self.parts_run.fetch_add(1, Ordering::SeqCst);
        metrics::counter!("fm2cover_fleet_parts_total", "status" => status.as_str()).increment(1);
        match finished {
            Ok(Finished::Recorded { .. }) => {
                tracing::info!(job = %id, status = status.as_str(), inline, "a vehicle's share finished");
            }
            Ok(Finished::Lost) => {
                tracing::warn!(job = %id, "a sub-job was gone when its run finished")
            }
            Err(e) => {
                tracing::error!(job = %id, error = %e, "a sub-job's outcome was not recorded")
            }
        }
    }
}

/// The parent of a child it runs on its own worker.
pub(super) struct Inline<'a> {
    /// The parent's control: its cancel stops the child.
    control: &'a Control,
    /// Where the child's overall progress goes, for the parent's.
    report: Report,
}

/// Where a child run by its parent reports its overall progress.
type Report = Arc<dyn Fn(f64) + Send + Sync>;

/// Why a parent stopped waiting for its children.
enum Joined {
    /// A child failed so.
    Failed(Failure),
    /// A child was cancelled or is gone, or the parent was stopped.
    Stopped,
}

/// A fleet job's request without its fleet (cannot happen for a part of one).
fn no_fleet() -> InvalidRequest {
    InvalidRequest(vec![FieldError::new(
        "/fleet",
        "a fleet sub-job needs the fleet",
    )])
}

fn snapshots(jobs: &Jobs, ids: &[Uuid]) -> Result<Vec<Option<JobSnapshot>>, StoreError> {
    ids.iter().map(|&id| jobs.store.get(id)).collect()
}

/// `op` until the store answers, unless `control` is cancelled meanwhile.
fn retry<T>(
    control: &Control,
    mut op: impl FnMut() -> Result<T, StoreError>,
) -> Result<T, PlanError> {
    loop {
        match op() {
            Ok(v) => return Ok(v),
            Err(e) => {
                tracing::warn!(error = %e, "the job store did not answer: trying again");
                if control.is_cancelled() {
                    return Err(PlanError::Cancelled);
                }
                std::thread::sleep(RETRY);
            }
        }
    }
}

/// A child's control: its progress to the store (never lower than before) and,
/// run by its parent, to the parent's; its cancel flag set by a cancel, the
/// lease's loss, or its parent's stop.
fn part_control(
    jobs: &Jobs,
    lease: &Lease,
    cancel: Arc<AtomicBool>,
    parent: Option<(Control, Report)>,
) -> Control {
    let (store, lease, flag) = (Arc::clone(&jobs.store), lease.clone(), Arc::clone(&cancel));
    let best = std::sync::Mutex::new(0.0_f64);
    Control::new()
        .with_cancel_flag(cancel)
        .with_progress(move |stage, fraction| {
            if parent.as_ref().is_some_and(|(c, _)| c.is_cancelled()) {
                flag.store(true, Ordering::SeqCst);
            }
            let p = Progress::new(stage, fraction);
            let mut best = super::lock(&best);
            if p.overall < *best {
                return;
            }
            *best = p.overall;
            drop(best);
            if let Some((_, report)) = &parent {
                report(p.overall);
            }
            match store.set_progress(&lease, p) {
                Ok(Standing::Running) => {}
                Ok(_) => flag.store(true, Ordering::SeqCst),
                Err(e) => tracing::warn!(job = %lease.id, error = %e, "progress not recorded"),
            }
        })
}

/// The stage and fraction a parent reports when its children are `mean` done on
/// average: the stages after the angle search (its own) up to the result's hold.
pub(super) fn progress_at(mean: f64) -> (Stage, f64) {
    let (from, to) = (Stage::De.overall(1.0), Stage::Hold.overall(0.0));
    let x = from + (to - from) * mean.clamp(0.0, 1.0);
    for stage in [Stage::Velocity, Stage::Arrival, Stage::Path] {
        let (lo, hi) = (stage.overall(0.0), stage.overall(1.0));
        if x <= hi {
            return (stage, ((x - lo) / (hi - lo)).clamp(0.0, 1.0));
        }
    }
    (Stage::Path, 1.0)
}

#[cfg(test)]
mod tests;
