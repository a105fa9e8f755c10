//! The heartbeat: a thread that, every [`PERIOD`], renews the lease of each run of
//! this process, writes its latest progress, and sets its cancel flag when a
//! cancel was asked for on any replica or the lease is lost (fenced out, or Redis
//! unreachable for longer than the lease).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Weak};
use std::time::{Duration, Instant};

use super::{lock, Shared};
use crate::jobs::job::Progress;
use crate::jobs::store::{Lease, Standing};

/// How often each run's lease is renewed and its cancel flag read: a cancel on
/// another replica stops the run within about this (plus its next checkpoint).
pub const PERIOD: Duration = Duration::from_millis(250);

/// A run kept alive.
pub struct Watch {
    /// Its lease.
    pub lease: Lease,
    /// Its latest progress, written at the next beat.
    pub progress: Progress,
    /// What the last beat learnt.
    pub standing: Standing,
    cancel: Arc<AtomicBool>,
    last_ok: Instant,
}

impl Watch {
    /// A run starting now.
    pub fn new(lease: Lease, cancel: Arc<AtomicBool>) -> Self {
        Self {
            lease,
            progress: Progress::start(),
            standing: Standing::Running,
            cancel,
            last_ok: Instant::now(),
        }
    }
}

/// Beat until the store is dropped.
pub fn spawn(shared: Weak<Shared>) {
    let spawned = std::thread::Builder::new()
        .name("fm2cover-heartbeat".into())
        .spawn(move || loop {
            std::thread::sleep(PERIOD);
            let Some(shared) = shared.upgrade() else {
                break;
            };
            beat_all(&shared);
        });
    if let Err(e) = spawned {
        tracing::error!(error = %e, "the heartbeat thread did not start: leases will run out");
    }
}

fn beat_all(shared: &Shared) {
    let runs: Vec<(Lease, Progress)> = lock(&shared.watched)
        .values()
        .filter(|w| w.standing != Standing::Lost)
        .map(|w| (w.lease.clone(), w.progress))
        .collect();
    metrics::gauge!("fm2cover_redis_jobs_in_flight").set(runs.len() as f64);
    for (lease, progress) in runs {
        let beat = shared.beat(&lease, progress);
        let mut watched = lock(&shared.watched);
        let Some(w) = watched.get_mut(&lease.id).filter(|w| w.lease == lease) else {
            continue;
        };
        let standing = match beat {
            Ok(s) => {
                w.last_ok = Instant::now();
                s
            }
            Err(e) if w.last_ok.elapsed() > shared.settings.lease => {
                tracing::warn!(job = %lease.id, error = %e, "redis unreachable for longer than the lease: the run stops");
                Standing::Lost
            }
            Err(_) => w.standing,
        };
        if standing == Standing::Lost && w.standing != Standing::Lost {
            metrics::counter!("fm2cover_redis_lease_losses_total").increment(1);
            tracing::warn!(job = %lease.id, attempt = lease.attempt, "the lease is lost: the run stops");
        }
        if standing != Standing::Running {
            w.cancel.store(true, Ordering::SeqCst);
        }
        w.standing = standing;
    }
}
