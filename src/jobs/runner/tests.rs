//! Tests of the runner: the held plans' budget and stage, panics, retention,
//! cancels, the time limit, and a store that cannot answer.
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
        memory_bytes: 256 << 20,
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
        HeldPlan::new(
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
        .run(0, |c: &Control| {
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
    let ok = jobs.run(0, |_| Ok::<_, PlanError>(7)).await;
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

/// The memory store, recording every progress a run reports.
struct Recording {
    store: MemoryStore,
    seen: Mutex<Vec<Progress>>,
}

impl JobStore for Recording {
    fn create(&self, input: JobInput) -> Result<JobSnapshot, StoreError> {
        self.store.create(input)
    }
    fn start(&self, id: Uuid) -> Result<Option<Claim>, StoreError> {
        self.store.start(id)
    }
    fn get(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        self.store.get(id)
    }
    fn result(&self, id: Uuid) -> Result<Option<Arc<PlanResult>>, StoreError> {
        self.store.result(id)
    }
    fn set_progress(&self, lease: &Lease, progress: Progress) -> Result<Standing, StoreError> {
        lock(&self.seen).push(progress);
        self.store.set_progress(lease, progress)
    }
    fn finish(&self, lease: &Lease, outcome: Outcome) -> Result<Finished, StoreError> {
        self.store.finish(lease, outcome)
    }
    fn cancel(&self, id: Uuid) -> Result<Option<Cancel>, StoreError> {
        self.store.cancel(id)
    }
    fn delete(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        self.store.delete(id)
    }
    fn expire(&self) -> Result<Vec<Uuid>, StoreError> {
        self.store.expire()
    }
    fn make_room(&self, bytes: usize) -> Result<Vec<Uuid>, StoreError> {
        self.store.make_room(bytes)
    }
    fn counts(&self) -> Result<Vec<(JobStatus, usize)>, StoreError> {
        self.store.counts()
    }
}

#[tokio::test]
async fn a_running_job_shows_the_hold_stage_while_its_held_plan_builds_never_done() {
    let clock: Arc<dyn Clock> = Arc::new(SystemClock);
    let store = Arc::new(Recording {
        store: MemoryStore::new(settings().retention(), Arc::clone(&clock)),
        seen: Mutex::new(Vec::new()),
    });
    let ledger = Ledger::new(usize::MAX);
    let jobs = Jobs::with_store(settings(), kept, store.clone(), ledger, clock).unwrap();
    let id = jobs.submit(paper()).unwrap().id;
    let done = wait_terminal(&jobs, id).await;
    assert_eq!(done.status, JobStatus::Succeeded);
    assert_eq!(done.progress, Progress::done(), "done once it has finished");
    let seen = lock(&store.seen).clone();
    assert!(
        seen.iter().all(|p| p.stage != Stage::Done),
        "a running job never shows done"
    );
    let hold: Vec<f64> = seen
        .iter()
        .filter(|p| p.stage == Stage::Hold)
        .map(|p| p.fraction)
        .collect();
    assert!(hold.len() > 2, "{seen:?}");
    assert_eq!((hold[0], *hold.last().unwrap()), (0.0, 1.0));
    assert!(hold.windows(2).all(|w| w[0] <= w[1]), "{hold:?}");
    // Overall progress never goes back.
    assert!(
        seen.windows(2).all(|w| w[0].overall <= w[1].overall),
        "{seen:?}"
    );
    assert!(jobs.get_held(id).unwrap().unwrap().plan.is_some());
}

#[tokio::test]
async fn a_held_plan_whose_estimate_exceeds_its_budget_is_not_built() {
    let small = JobSettings {
        held_bytes: 100_000,
        ..settings()
    };
    let jobs = Jobs::new(small, kept).unwrap();
    let id = jobs.submit(paper()).unwrap().id;
    let done = wait_terminal(&jobs, id).await;
    assert_eq!(done.status, JobStatus::Succeeded, "the plan stands");
    assert!(jobs.get_held(id).unwrap().unwrap().plan.is_none());
    assert_eq!(jobs.held_bytes(), 0);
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
    fn make_room(&self, _: usize) -> Result<Vec<Uuid>, StoreError> {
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
        Ledger::new(1 << 20),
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
    assert_eq!(jobs.run(0, |_| Ok::<_, PlanError>(7)).await, Ok(7));
}
