//! A bounded FIFO queue in front of a rayon pool of `workers` threads.
//!
//! At most `workers` tasks are handed to rayon at a time; the rest wait in our own
//! queue, so its depth is exact and bounded. (Handing every task to rayon at once
//! would let a worker idle inside a plan's `par_iter` steal a whole other plan.)
//! A task that panics is caught: the worker goes on with the next task.

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

type Task = Box<dyn FnOnce() + Send + 'static>;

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

/// The bounded queue and its workers.
pub struct Pool {
    inner: Arc<Inner>,
}

struct Inner {
    threads: rayon::ThreadPool,
    workers: usize,
    capacity: usize,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    queue: VecDeque<Task>,
    running: usize,
    closed: bool,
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
        let threads = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .thread_name(|i| format!("fm2cover-plan-{i}"))
            .panic_handler(|_| tracing::error!("a planning task panicked outside its guard"))
            .build()
            .map_err(std::io::Error::other)?;
        Ok(Self {
            inner: Arc::new(Inner {
                threads,
                workers,
                capacity,
                state: Mutex::new(State::default()),
            }),
        })
    }

    /// Queue `task`, or say why not. Never blocks.
    pub fn try_submit(&self, task: impl FnOnce() + Send + 'static) -> Result<(), Rejected> {
        let task: Task = Box::new(task);
        let mut state = self.inner.state();
        if state.closed {
            return Err(Rejected::ShuttingDown);
        }
        if state.running < self.inner.workers {
            state.running += 1;
            drop(state);
            let inner = Arc::clone(&self.inner);
            self.inner.threads.spawn(move || work(&inner, task));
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

    /// Tasks running now.
    pub fn running(&self) -> usize {
        self.inner.state().running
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

/// A worker's loop: run the task, then the queue's next, until the queue is empty.
fn work(inner: &Inner, first: Task) {
    let mut next = Some(first);
    while let Some(task) = next {
        if catch_unwind(AssertUnwindSafe(task)).is_err() {
            tracing::error!("a planning task panicked; the worker goes on");
        }
        let mut state = inner.state();
        next = state.queue.pop_front();
        if next.is_none() {
            state.running -= 1;
        }
        metrics::gauge!("fm2cover_queue_depth").set(state.queue.len() as f64);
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
