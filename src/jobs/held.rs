//! This replica's cache of finished plans' internals ([`HeldPlan`]) for fast replans,
//! within a byte budget (`--held-plans-mib`).
//!
//! It is local, not store state: a replan that finds nothing here falls back to
//! parsing the map again, so losing an entry costs time, never an answer.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};

use uuid::Uuid;

use crate::replan::HeldPlan;

/// Held plans by job id, oldest first, within a budget.
#[derive(Debug)]
pub struct HeldPlans {
    budget: usize,
    inner: Mutex<Inner>,
}

#[derive(Debug, Default)]
struct Inner {
    /// Oldest first: the budget gives way from the front.
    plans: VecDeque<(Uuid, Arc<HeldPlan>, usize)>,
    bytes: usize,
}

impl HeldPlans {
    /// An empty cache of at most `budget` bytes (0 keeps nothing).
    pub fn new(budget: usize) -> Self {
        Self {
            budget,
            inner: Mutex::new(Inner::default()),
        }
    }

    fn inner(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Whether anything can be held (a budget above 0).
    pub fn enabled(&self) -> bool {
        self.budget > 0
    }

    /// Whether a plan of `bytes` can be held at all (within the whole budget).
    pub fn fits(&self, bytes: usize) -> bool {
        bytes <= self.budget
    }

    /// Hold `plan` for `id`, dropping the oldest plans first to make room; a plan
    /// larger than the whole budget is not held.
    pub fn insert(&self, id: Uuid, plan: HeldPlan) {
        let bytes = plan.bytes();
        if bytes > self.budget {
            return;
        }
        let mut inner = self.inner();
        while inner.bytes + bytes > self.budget {
            match inner.plans.pop_front() {
                Some((_, _, b)) => inner.bytes -= b,
                None => break,
            }
        }
        inner.bytes += bytes;
        inner.plans.push_back((id, Arc::new(plan), bytes));
    }

    /// The plan held for `id`.
    pub fn get(&self, id: Uuid) -> Option<Arc<HeldPlan>> {
        let inner = self.inner();
        inner
            .plans
            .iter()
            .find(|(i, _, _)| *i == id)
            .map(|(_, p, _)| Arc::clone(p))
    }

    /// Drop the plans of `ids` (their jobs are gone).
    pub fn remove(&self, ids: &[Uuid]) {
        if ids.is_empty() {
            return;
        }
        let mut inner = self.inner();
        let mut freed = 0;
        inner.plans.retain(|(i, _, b)| {
            let gone = ids.contains(i);
            if gone {
                freed += b;
            }
            !gone
        });
        inner.bytes -= freed;
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.inner().bytes
    }
}
