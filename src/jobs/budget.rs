//! The memory budget (`--memory-budget`): the bytes that queued, running and
//! finished work may hold in this process, estimated from sizes (map cells, path
//! points) when the work is accepted, so that a request that would not fit is
//! refused before it holds anything.
//!
//! A [`Ledger`] is shared by the job store (queued, running and finished jobs) and
//! the answered-when-done runs; a [`Reservation`] gives its bytes back when dropped.

use std::sync::{Arc, Mutex, MutexGuard};

use crate::plan::PlanResult;
use crate::request::{Limits, MapSpec, Mission};

/// Bytes taken out of a budget of `budget`.
#[derive(Debug)]
pub struct Ledger {
    budget: usize,
    used: Mutex<usize>,
}

impl Ledger {
    /// An empty ledger of `budget` bytes.
    pub fn new(budget: usize) -> Arc<Self> {
        Arc::new(Self {
            budget,
            used: Mutex::new(0),
        })
    }

    fn used_mut(&self) -> MutexGuard<'_, usize> {
        self.used.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Publish `used` (under the lock, so that the gauge ends at the last value).
    fn publish(&self, used: usize) {
        metrics::gauge!("fm2cover_memory_used_bytes").set(used as f64);
        metrics::gauge!("fm2cover_memory_budget_bytes").set(self.budget as f64);
    }

    /// The budget (bytes).
    pub fn budget(&self) -> usize {
        self.budget
    }

    /// Bytes taken now.
    pub fn used(&self) -> usize {
        *self.used_mut()
    }

    /// Take `bytes` if they fit; whether they did.
    pub fn try_take(&self, bytes: usize) -> bool {
        let mut used = self.used_mut();
        if bytes <= self.budget.saturating_sub(*used) {
            *used += bytes;
            self.publish(*used);
            true
        } else {
            false
        }
    }

    /// Take `bytes` whether they fit or not: for what is already in memory (a
    /// finished job's result), which refusing would not free.
    pub fn force_take(&self, bytes: usize) {
        let mut used = self.used_mut();
        *used = used.saturating_add(bytes);
        self.publish(*used);
    }

    /// Give back `bytes` taken before.
    pub fn give(&self, bytes: usize) {
        let mut used = self.used_mut();
        *used = used.saturating_sub(bytes);
        self.publish(*used);
    }

    /// Take `bytes` as a [`Reservation`] that gives them back when dropped.
    pub fn reserve(self: &Arc<Self>, bytes: usize) -> Option<Reservation> {
        self.try_take(bytes).then(|| Reservation {
            ledger: Arc::clone(self),
            bytes,
        })
    }
}

/// Bytes of a [`Ledger`] held until dropped.
#[derive(Debug)]
pub struct Reservation {
    ledger: Arc<Ledger>,
    bytes: usize,
}

impl Drop for Reservation {
    fn drop(&mut self) {
        self.ledger.give(self.bytes);
    }
}

/// A request that does not fit the memory budget now.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the work needs {needed} bytes, and {free} of the memory budget of {budget} are free")]
pub struct OverBudget {
    /// Bytes the refused work would hold.
    pub needed: usize,
    /// Bytes free when it was refused.
    pub free: usize,
    /// The whole budget.
    pub budget: usize,
}

impl OverBudget {
    /// Whether the work could never fit, even with nothing else held.
    pub fn never_fits(&self) -> bool {
        self.needed > self.budget
    }
}

/// Bytes a parsed map holds a column (as in the limits: elevation, ground and
/// flight level).
const MAP_BYTES_PER_COLUMN: usize = 24;

/// Bytes FM² holds a cell of its window (as in the limits: velocity, arrival
/// times, heap and state).
const FM2_BYTES_PER_CELL: usize = 40;

/// Bytes a request's map holds as read (its own grid), with 64 KiB for the area's
/// vertices and the rest of the request, before it is parsed: what a queued job
/// keeps.
pub fn request_bytes(map: &MapSpec) -> usize {
    let grid = map.elevation_m.as_ref().map_or(0, |e| 8 * e.len())
        + map.esri_ascii.as_ref().map_or(0, String::len)
        + crate::terrain::dem::file_bytes(
            map.geotiff.as_deref(),
            map.hgt.as_ref().map(|h| h.data.as_str()),
        );
    grid + 64 * 1024
}

/// The request as read and its parsed map: what a run without FM² holds (the
/// zigzag alone).
pub fn map_bytes(map: &MapSpec, mission: &Mission) -> usize {
    let columns = mission.map.width() * mission.map.height();
    request_bytes(map).saturating_add(MAP_BYTES_PER_COLUMN.saturating_mul(columns))
}

/// The most bytes the plan of `mission` (from a request with `map`) holds at once
/// while it runs: [`map_bytes`] and the FM² window, which is at most the whole map
/// and at most the FM² cell limit.
pub fn run_bytes(map: &MapSpec, mission: &Mission, limits: &Limits) -> usize {
    let m = &mission.map;
    let cells = ((m.width() * m.height()) as u64).saturating_mul(m.layers() as u64);
    let fm2 = cells.min(limits.max_fm2_cells) as usize;
    map_bytes(map, mission).saturating_add(FM2_BYTES_PER_CELL.saturating_mul(fm2))
}

/// What a replan of a request with `map` holds, from the request alone (it is
/// parsed on the worker): its grid as read, and parsed at most one column a value
/// (an ESRI ASCII value takes 2 bytes of text at least).
pub fn replan_bytes(map: &MapSpec) -> usize {
    let columns = map.elevation_m.as_ref().map_or(0, Vec::len)
        + map.esri_ascii.as_ref().map_or(0, |t| t.len() / 2);
    request_bytes(map).saturating_add(MAP_BYTES_PER_COLUMN.saturating_mul(columns))
}

/// Bytes a finished job's result holds: its path (3 numbers a point), zigzag, area
/// and waypoints (2 or 3 numbers a point), the transit legs with a home, and a few
/// kilobytes of reports.
pub fn result_bytes(result: &PlanResult) -> usize {
    24 * result.path.len()
        + 16 * (result.zigzag.len() + result.area.len())
        + 64 * result.bands.len()
        + 32 * result.waypoints.points.len()
        + result.transit.as_ref().map_or(0, |t| {
            24 * (t.out.len() + t.back.len() + t.out_waypoints.len() + t.back_waypoints.len())
        })
        + 4096
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ledger_takes_only_what_fits_and_a_reservation_gives_it_back() {
        let ledger = Ledger::new(100);
        assert!(ledger.try_take(60));
        assert!(!ledger.try_take(41), "60 + 41 > 100");
        {
            let r = ledger.reserve(40).expect("60 + 40 fits");
            assert_eq!(ledger.used(), 100);
            assert!(ledger.reserve(1).is_none());
            drop(r);
        }
        assert_eq!(ledger.used(), 60);
        ledger.force_take(70);
        assert_eq!(ledger.used(), 130, "what is already held is counted");
        assert!(!ledger.try_take(1), "over the budget, nothing more fits");
        ledger.give(200);
        assert_eq!(ledger.used(), 0, "never below zero");
        let over = OverBudget {
            needed: 101,
            free: 100,
            budget: 100,
        };
        assert!(over.never_fits());
    }
}
