//! Progress reporting and cooperative cancellation shared by every pipeline stage.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// A stage of the pipeline, as reported in progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Checking the request and building the map.
    Validate,
    /// Differential Evolution over the band angle.
    De,
    /// The corridor W0 and the velocity map W.
    Velocity,
    /// Arrival times from the goal over W.
    Arrival,
    /// Gradient descent and the path's metrics.
    Path,
    /// A finished job's plan kept for its replans (the footprints of its path).
    Hold,
    /// Finished.
    Done,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 7] = [
        Self::Validate,
        Self::De,
        Self::Velocity,
        Self::Arrival,
        Self::Path,
        Self::Hold,
        Self::Done,
    ];

    /// Rough fraction of a whole plan done once `fraction` (0 … 1) of this stage is:
    /// each stage weighted by its usual share of a plan's time (FMM arrival dominates).
    pub fn overall(self, fraction: f64) -> f64 {
        let (lo, hi) = match self {
            Self::Validate => (0.0, 0.02),
            Self::De => (0.02, 0.30),
            Self::Velocity => (0.30, 0.40),
            Self::Arrival => (0.40, 0.90),
            Self::Path => (0.90, 0.97),
            Self::Hold => (0.97, 1.0),
            Self::Done => (1.0, 1.0),
        };
        // `min` keeps a stage's end from rounding past the next one's start.
        (lo + (hi - lo) * fraction).min(hi)
    }
}

/// The work was cancelled at a checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("cancelled")]
pub struct Cancelled;

type ProgressFn = dyn Fn(Stage, f64) + Send + Sync;

/// Handed to every stage: where to report progress and how to learn of a cancel.
///
/// Cloning is cheap; clones share the flag and the callback.
#[derive(Clone, Default)]
pub struct Control {
    cancel: Arc<AtomicBool>,
    progress: Option<Arc<ProgressFn>>,
}

impl std::fmt::Debug for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("cancelled", &self.is_cancelled())
            .finish()
    }
}

impl Control {
    /// A control with no progress callback and a fresh cancel flag.
    pub fn new() -> Self {
        Self::default()
    }

    /// Report progress to `f` as (stage, fraction of that stage in [0, 1]).
    pub fn with_progress(mut self, f: impl Fn(Stage, f64) + Send + Sync + 'static) -> Self {
        self.progress = Some(Arc::new(f));
        self
    }

    /// Share an existing cancel flag (the job store owns it).
    pub fn with_cancel_flag(mut self, flag: Arc<AtomicBool>) -> Self {
        self.cancel = flag;
        self
    }

    /// Ask the work to stop at its next checkpoint.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether a cancel was asked for.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// A checkpoint: `Err(Cancelled)` once a cancel was asked for.
    pub fn checkpoint(&self) -> Result<(), Cancelled> {
        if self.is_cancelled() {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }

    /// Report progress of `stage`.
    pub fn report(&self, stage: Stage, fraction: f64) {
        if let Some(f) = &self.progress {
            f(stage, fraction.clamp(0.0, 1.0));
        }
    }
}

/// Milliseconds since `start`: how every stage reports its timings.
pub fn elapsed_ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overall_progress_never_decreases_across_stages() {
        let mut last = 0.0;
        for stage in Stage::ALL {
            for f in [0.0, 0.3, 1.0] {
                let p = stage.overall(f);
                assert!(p >= last, "{stage:?} {f}: {p} < {last}");
                last = p;
            }
        }
        assert_eq!(last, 1.0);
    }
}
