//! A bounded FIFO queue in front of `workers` planning threads.
//!
//! Each worker is a thread of its own that runs its plans, one at a time, on a rayon
//! pool of its own (as many threads as cores, at most 8), where the plan's
//! `par_iter`s run without a hand-off from outside.
//! The pools are separate so that a rayon thread only ever holds pieces of its
//! worker's plan. With one rayon pool for all workers, a worker waiting inside its
//! plan's `par_iter` could steal a newly spawned task, a whole other plan, and run
//! it, and the queue after it, nested on its stack: its own plan then waited until
//! the queue ran dry. Under a steady load that was one request held for the whole run
//! (7.3 s of a 7.3 s run at 16 clients) and one worker doing all the planning (137
//! instead of ~230 plans/s). With the workers outside rayon and plans' `par_iter`s on
//! rayon's global pool, the hand-offs cost 4 ms a plan (84 instead of 113 plans/s
//! at one client).
//! A task that panics is caught: the worker goes on with the next task.

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

type Task = Box<dyn FnOnce() + Send + 'static>;

/// Threads in each worker's rayon pool at most. As wide as the machine up to this,
/// so that one plan alone uses every core of a small machine, while the threads grow
/// with the workers, not with workers × cores. A plan's widest `par_iter` is DE's
/// generation, 20 points with the paper's settings.
const PLAN_THREADS_MAX: usize = 8;

/// Why a task was not accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Rejected {
    /// Every worker is busy and the queue is full: try again later.
    #[error("the queue is full ({capacity} jobs waiting)")]
    QueueFull {
        /// Jobs that may wait.
        capacity: usize,
    },
    /// The service is shutting down and takes no new work.
    #[error("the service is shutting down")]
    ShuttingDown,
}

/// The bounded queue and its workers. Dropping it lets the workers finish what is
/// queued and end.
pub struct Pool {
    inner: Arc<Inner>,
}

struct Inner {
    workers: usize,
    capacity: usize,
    state: Mutex<State>,
    /// Signalled when a task is handed to an idle worker, and on drop.
    handed: Condvar,
}

#[derive(Default)]
struct State {
    /// Tasks handed to a worker that has not taken them yet (counted in `running`).
    handed: VecDeque<Task>,
    /// Tasks waiting for a worker to be free.
    queue: VecDeque<Task>,
    running: usize,
    /// When each worker started the task it runs now (`None` while it waits).
    started: Vec<Option<Instant>>,
    closed: bool,
    dropped: bool,
}

impl Inner {
    fn state(&self) -> MutexGuard<'_, State> {
        // A panic never happens while the lock is held (tasks run outside it), but
        // a poisoned lock must not take the service down either.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Pool {
    /// `workers` threads (at least 1) and room for `capacity` waiting tasks.
    pub fn new(workers: usize, capacity: usize) -> std::io::Result<Self> {
        let workers = workers.max(1);
        // Built first, so that a failure below drops it and ends the workers started.
        let pool = Self {
            inner: Arc::new(Inner {
                workers,
                capacity,
                state: Mutex::new(State {
                    started: vec![None; workers],
                    ..State::default()
                }),
                handed: Condvar::new(),
            }),
        };
        let width = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(PLAN_THREADS_MAX);
        for i in 0..workers {
            let threads = rayon::ThreadPoolBuilder::new()
                .num_threads(width)
                .thread_name(move |j| format!("fm2cover-plan-{i}-{j}"))
                .panic_handler(|_| tracing::error!("a planning task panicked outside its guard"))
                .build()
                .map_err(std::io::Error::other)?;
            let inner = Arc::clone(&pool.inner);
            std::thread::Builder::new()
                .name(format!("fm2cover-worker-{i}"))
                .spawn(move || work(&inner, i, &threads))?;
        }
        Ok(pool)
    }

    /// Queue `task`, or say why not. Never blocks.
    pub fn try_submit(&self, task: impl FnOnce() + Send + 'static) -> Result<(), Rejected> {
        let task: Task = Box::new(task);
        let mut state = self.inner.state();
        if state.closed {
            return Err(Rejected::ShuttingDown);
        }
        // A worker is idle only when nothing waits (a worker that ends a task takes
        // the queue's next), so handing over keeps the order of submission.
        if state.running < self.inner.workers {
            state.running += 1;
            state.handed.push_back(task);
            drop(state);
            self.inner.handed.notify_one();
            Ok(())
        } else if state.queue.len() < self.inner.capacity {
            state.queue.push_back(task);
            metrics::gauge!("fm2cover_queue_depth").set(state.queue.len() as f64);
            Ok(())
        } else {
            Err(Rejected::QueueFull {
                capacity: self.inner.capacity,
            })
        }
    }

    /// Tasks waiting for a worker.
    pub fn queue_depth(&self) -> usize {
        self.inner.state().queue.len()
    }

    /// Tasks running now (or handed to a worker about to run them).
    pub fn running(&self) -> usize {
        self.inner.state().running
    }

    /// Workers that have been running their current task for longer than `limit`:
    /// with `limit` the job time limit plus the second a plan has to stop in, the
    /// workers stuck in a task that ignored its deadline.
    pub fn busy_longer_than(&self, limit: Duration) -> usize {
        let now = Instant::now();
        self.inner
            .state()
            .started
            .iter()
            .filter(|s| s.is_some_and(|t| now.saturating_duration_since(t) > limit))
            .count()
    }

    /// Worker threads.
    pub fn workers(&self) -> usize {
        self.inner.workers
    }

    /// Tasks that may wait.
    pub fn capacity(&self) -> usize {
        self.inner.capacity
    }

    /// Take no new tasks; queued and running ones still run.
    pub fn close(&self) {
        self.inner.state().closed = true;
    }

    /// Whether [`Pool::close`] was called.
    pub fn is_closed(&self) -> bool {
        self.inner.state().closed
    }

    /// Wait (asynchronously) until no task is queued or running, at most `limit`.
    /// Returns whether the pool is idle.
    pub async fn wait_idle(&self, limit: Duration) -> bool {
        let deadline = tokio::time::Instant::now() + limit;
        loop {
            {
                let s = self.inner.state();
                if s.running == 0 && s.queue.is_empty() {
                    return true;
                }
            }
            if tokio::time::Instant::now() >= deadline {
                return false;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        self.inner.state().dropped = true;
        self.inner.handed.notify_all();
    }
}

/// A worker's loop: take a handed task, run it on `threads` and then the queue's next
/// until the queue is empty, then wait for the next hand-over; end once the pool is
/// dropped. Worker `me` records when it starts each task.
fn work(inner: &Inner, me: usize, threads: &rayon::ThreadPool) {
    let mut state = inner.state();
    loop {
        let Some(mut task) = state.handed.pop_front() else {
            if state.dropped {
                return;
            }
            state = inner.handed.wait(state).unwrap_or_else(|e| e.into_inner());
            continue;
        };
        loop {
            state.started[me] = Some(Instant::now());
            drop(state);
            if threads
                .install(|| catch_unwind(AssertUnwindSafe(task)))
                .is_err()
            {
                tracing::error!("a planning task panicked; the worker goes on");
            }
            state = inner.state();
            state.started[me] = None;
            let next = state.queue.pop_front();
            metrics::gauge!("fm2cover_queue_depth").set(state.queue.len() as f64);
            match next {
                Some(t) => task = t,
                None => {
                    state.running -= 1;
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::mpsc;

    #[tokio::test]
    async fn the_queue_is_bounded_and_drains_in_order() {
        let pool = Pool::new(1, 2).unwrap();
        let (gate_tx, gate_rx) = mpsc::channel::<()>();
        let order = Arc::new(Mutex::new(Vec::new()));
        // The first task holds the only worker until the gate opens.
        pool.try_submit(move || gate_rx.recv().unwrap()).unwrap();
        for n in 0..2 {
            let order = Arc::clone(&order);
            pool.try_submit(move || order.lock().unwrap().push(n))
                .unwrap();
        }
        assert_eq!(pool.queue_depth(), 2);
        assert_eq!(pool.running(), 1);
        assert_eq!(
            pool.try_submit(|| {}),
            Err(Rejected::QueueFull { capacity: 2 })
        );
        gate_tx.send(()).unwrap();
        assert!(pool.wait_idle(Duration::from_secs(5)).await);
        assert_eq!(*order.lock().unwrap(), [0, 1]);
        pool.close();
        assert_eq!(pool.try_submit(|| {}), Err(Rejected::ShuttingDown));
    }

    /// The fault the per-worker rayon pools remove: with one pool for all workers,
    /// a plan whose `par_iter` held every rayon thread left no thread for the next
    /// plan, and a thread waiting inside it could run other plans nested.
    #[tokio::test]
    async fn a_plan_inside_its_par_iter_leaves_the_other_worker_free() {
        use rayon::prelude::*;
        let pool = Pool::new(2, 4).unwrap();
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        // Pieces of the first plan's par_iter running now, and whether the second
        // plan has run.
        let inside = Arc::new((Mutex::new((0usize, false)), Condvar::new()));
        let all_saw_it = Arc::new(Mutex::new(None));
        {
            let (inside, all_saw_it) = (Arc::clone(&inside), Arc::clone(&all_saw_it));
            pool.try_submit(move || {
                let saw: Vec<bool> = (0..8)
                    .into_par_iter()
                    .map(|_| {
                        let (lock, cv) = &*inside;
                        let mut g = lock.lock().unwrap();
                        g.0 += 1;
                        cv.notify_all();
                        // Every piece waits for the second plan (at most 5 s).
                        let (g, _) = cv
                            .wait_timeout_while(g, Duration::from_secs(5), |g| !g.1)
                            .unwrap();
                        g.1
                    })
                    .collect();
                *all_saw_it.lock().unwrap() = Some(saw.iter().all(|&x| x));
            })
            .unwrap();
        }
        // Once the first plan holds as many threads as its pool has...
        {
            let (lock, cv) = &*inside;
            let g = lock.lock().unwrap();
            let (g, _) = cv
                .wait_timeout_while(g, Duration::from_secs(5), |g| g.0 < threads.min(2))
                .unwrap();
            assert!(g.0 >= threads.min(2), "{} pieces started", g.0);
        }
        // ...the second still runs, on the other worker.
        let inside2 = Arc::clone(&inside);
        pool.try_submit(move || {
            let (lock, cv) = &*inside2;
            lock.lock().unwrap().1 = true;
            cv.notify_all();
        })
        .unwrap();
        assert!(pool.wait_idle(Duration::from_secs(20)).await);
        assert_eq!(*all_saw_it.lock().unwrap(), Some(true));
    }

    #[tokio::test]
    async fn a_worker_counts_as_busy_longer_than_a_limit_only_while_its_task_runs() {
        let pool = Pool::new(2, 4).unwrap();
        let (gate_tx, gate_rx) = mpsc::channel::<()>();
        pool.try_submit(move || gate_rx.recv().unwrap()).unwrap();
        std::thread::sleep(Duration::from_millis(150));
        assert_eq!(pool.busy_longer_than(Duration::from_millis(100)), 1);
        assert_eq!(pool.busy_longer_than(Duration::from_secs(60)), 0);
        gate_tx.send(()).unwrap();
        assert!(pool.wait_idle(Duration::from_secs(5)).await);
        assert_eq!(pool.busy_longer_than(Duration::ZERO), 0);
    }

    #[tokio::test]
    async fn a_panicking_task_leaves_the_worker_running() {
        let pool = Pool::new(1, 4).unwrap();
        let done = Arc::new(AtomicUsize::new(0));
        pool.try_submit(|| panic!("boom")).unwrap();
        for _ in 0..3 {
            let done = Arc::clone(&done);
            pool.try_submit(move || {
                done.fetch_add(1, Ordering::SeqCst);
            })
            .unwrap();
        }
        assert!(pool.wait_idle(Duration::from_secs(5)).await);
        assert_eq!(done.load(Ordering::SeqCst), 3);
        assert_eq!(pool.running(), 0);
    }
}
