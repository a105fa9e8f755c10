//! A deterministic global minimiser in one dimension: the objective sampled on a
//! uniform grid and at the caller's breakpoints, then every promising local minimum
//! of the samples refined by golden-section search.
//!
//! Meant for objectives that are piecewise smooth with jumps at known points (Ct(α)
//! of the zigzag, whose band count changes where the area's width crosses a multiple
//! of D): a breakpoint passed in is sampled exactly, so a basin that only exists
//! between two close breakpoints is not missed however narrow it is; elsewhere the
//! grid step bounds how narrow a missed basin can be.

use rayon::prelude::*;

use crate::control::{Cancelled, Control};

/// The interval searched: `[lo, hi]`, or `[lo, hi)` on a circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end, above `lo`.
    pub hi: f64,
    /// The objective is periodic with period `hi − lo`: the first and last samples
    /// are neighbours.
    pub periodic: bool,
}

/// How finely [`minimize_scan`] looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanSettings {
    /// Grid step, in the units of x.
    pub step: f64,
    /// Refinement stops once the bracket is narrower than this.
    pub tolerance: f64,
    /// A local minimum of the samples is refined only if its sample is within this
    /// fraction of the best sample: a basin whose samples are all higher than that
    /// cannot hold the minimum unless the objective drops by more than the margin
    /// within one grid step.
    pub margin: f64,
    /// Most local minima refined, the best samples first.
    pub max_refined: usize,
}

/// What [`minimize_scan`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanOutcome {
    /// The best point, in `[lo, hi]` (`[lo, hi)` on a circle).
    pub x: f64,
    /// The objective there (a NaN is read as +∞).
    pub cost: f64,
    /// Points sampled: the grid and both sides of the breakpoints within the interval.
    pub samples: usize,
    /// Local minima refined.
    pub refined: usize,
    /// Objective evaluations in all: samples and refinement.
    pub evaluations: usize,
    /// The evaluation budget cut the scan short: breakpoints were merged, or basins
    /// left unrefined or refined less finely (see [`minimize_scan_within`]).
    pub cut_short: bool,
}

/// Why [`minimize_scan`] did not run or did not finish.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// The interval is empty or not finite.
    #[error("the interval [{lo}, {hi}] is empty or not finite")]
    Interval {
        /// Its lower end.
        lo: f64,
        /// Its upper end.
        hi: f64,
    },
    /// A step or tolerance not positive and finite, a negative margin, or a grid of
    /// more than [`MAX_SAMPLES`] points.
    #[error("scan settings out of range: step {step}, tolerance {tolerance}, margin {margin}")]
    Settings {
        /// The grid step.
        step: f64,
        /// The refinement tolerance.
        tolerance: f64,
        /// The margin.
        margin: f64,
    },
    /// The control was cancelled at a checkpoint.
    #[error("cancelled")]
    Cancelled,
}

impl From<Cancelled> for ScanError {
    fn from(_: Cancelled) -> Self {
        ScanError::Cancelled
    }
}

/// Most grid points one scan samples (a step absurdly small for its interval is refused).
pub const MAX_SAMPLES: usize = 1 << 20;

/// Evaluations between two cancel checkpoints.
const CHECK_EVERY: usize = 256;

/// 2 − φ: golden section's fraction of the larger sub-bracket.
const GOLDEN: f64 = 0.381_966_011_250_105_1;

/// Minimises `objective` over `interval` by a scan and golden-section refinement.
///
/// 1. Samples: the grid `lo + k·step` (and `hi` on a bounded interval) together with
///    both sides of every `breakpoint` (b ± 2·`tolerance`) in the interval (taken
///    modulo the period on a circle), sorted. Points closer than `tolerance` to the
///    previous one are dropped.
/// 2. Local minima of the samples: a sample below its left neighbour and not above
///    its right one (the first of a plateau), the ends counting with their one
///    neighbour on a bounded interval; the best sample always counts.
/// 3. Each local minimum within `margin` of the best sample, best first and at most
///    `max_refined` of them, is refined by golden section within its two neighbours
///    until the bracket is narrower than `tolerance`; the least value seen anywhere
///    is the answer.
///
/// The samples are evaluated on the current rayon pool, the refinements on the
/// calling thread. Deterministic: the same inputs give bitwise the same outcome,
/// whatever the number of threads. Cancellation is polled every few hundred
/// evaluations.
///
/// ```
/// use fm2cover::control::Control;
/// use fm2cover::optimize::global::{minimize_scan, Interval, ScanSettings};
///
/// // Two basins; the deeper one is narrow, at x = 3.
/// let f = |x: f64| (x - 1.0).powi(2).min(0.5 * (x - 3.0).abs() - 0.2);
/// let interval = Interval { lo: 0.0, hi: 4.0, periodic: false };
/// let settings = ScanSettings { step: 0.1, tolerance: 1e-9, margin: 0.5, max_refined: 8 };
/// let out = minimize_scan(f, &interval, &[], &settings, &Control::new())?;
/// assert!((out.x - 3.0).abs() < 1e-6 && (out.cost + 0.2).abs() < 1e-6);
/// # Ok::<(), fm2cover::optimize::global::ScanError>(())
/// ```
pub fn minimize_scan<F: Fn(f64) -> f64 + Sync>(
    objective: F,
    interval: &Interval,
    breakpoints: &[f64],
    settings: &ScanSettings,
    control: &Control,
) -> Result<ScanOutcome, ScanError> {
    minimize_scan_within(
        objective,
        interval,
        breakpoints,
        settings,
        usize::MAX,
        control,
    )
}

/// [`minimize_scan`] with at most `budget` objective evaluations.
///
/// When the samples and the refinements would need more (many breakpoints: a
/// polygon of thousands of long edges), fewer basins are refined (at most a
/// quarter of the budget goes to them, [`REFINE_EVALUATIONS`] each), and the samples
/// are thinned to the rest: the sorted grid and breakpoint sides are kept greedily
/// no closer than a gap, the least gap that leaves few enough. The refinements then
/// stop once the budget is spent. The outcome says `cut_short`; it is still the
/// least value seen, and never above the best sample kept.
pub fn minimize_scan_within<F: Fn(f64) -> f64 + Sync>(
    objective: F,
    interval: &Interval,
    breakpoints: &[f64],
    settings: &ScanSettings,
    budget: usize,
    control: &Control,
) -> Result<ScanOutcome, ScanError> {
    let mut xs = sample_points(interval, breakpoints, settings)?;
    let mut max_refined = settings.max_refined.max(1);
    let planned = xs
        .len()
        .saturating_add(max_refined.saturating_mul(REFINE_EVALUATIONS));
    let thinned = planned > budget;
    if thinned {
        max_refined = max_refined.min((budget / (4 * REFINE_EVALUATIONS)).max(1));
        let room = budget
            .saturating_sub(max_refined * REFINE_EVALUATIONS)
            .max(2);
        xs = thin(&xs, room, settings.tolerance);
    }
    // The samples on the rayon pool, in order; a checkpoint before each chunk.
    let mut fs = Vec::with_capacity(xs.len());
    for chunk in xs.chunks(CHECK_EVERY) {
        control.checkpoint()?;
        fs.par_extend(chunk.par_iter().map(|&x| nan_as_inf(objective(x))));
    }
    let mut counter = Counter::new(&objective, interval, control);
    counter.limit = budget.saturating_sub(xs.len());
    let mut best = best_sample(&xs, &fs);
    let mut minima = local_minima(&fs, interval.periodic, settings.margin);
    minima.truncate(max_refined);
    let mut refined = 0;
    for &i in &minima {
        if counter.exhausted() {
            break;
        }
        let (a, c) = neighbours(&xs, i, interval);
        let (x, f) = golden(&mut counter, a, (xs[i], fs[i]), c, settings.tolerance)?;
        refined += 1;
        if f < best.1 {
            best = (x, f);
        }
    }
    Ok(ScanOutcome {
        x: counter.wrap(best.0),
        cost: best.1,
        samples: xs.len(),
        refined,
        evaluations: xs.len() + counter.evaluations,
        cut_short: thinned || counter.cut || refined < minima.len(),
    })
}

/// Evaluations a golden-section refinement takes from a bracket of two grid steps
/// to the tolerance, as [`minimize_scan_within`] plans its budget: 2·0.25° down to
/// 10⁻⁶° takes 27.
pub const REFINE_EVALUATIONS: usize = 30;

/// The sorted `xs` thinned to at most `room` points: kept greedily, each at least a
/// gap beyond the last kept one, with the least gap (found by bisection between
/// `tolerance` and the whole span) that keeps few enough.
fn thin(xs: &[f64], room: usize, tolerance: f64) -> Vec<f64> {
    let keep = |gap: f64| {
        let mut kept: Vec<f64> = Vec::with_capacity(room.min(xs.len()));
        for &x in xs {
            if kept.last().is_none_or(|&p| x - p >= gap) {
                kept.push(x);
            }
        }
        kept
    };
    let span = xs.last().zip(xs.first()).map_or(0.0, |(b, a)| b - a);
    let (mut lo, mut hi) = (tolerance, span.max(tolerance));
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if keep(mid).len() <= room {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    keep(hi)
}

/// Refines a known point `x` by golden section within `half_width` of it (clipped
/// to a bounded interval): the least value seen, its point, and the evaluations.
///
/// For a point another method found (DE's best): the scan's answer stays
/// independent of it, and this only ever improves on it.
pub fn refine<F: Fn(f64) -> f64>(
    objective: F,
    interval: &Interval,
    x: f64,
    half_width: f64,
    tolerance: f64,
    control: &Control,
) -> Result<ScanOutcome, ScanError> {
    let settings = ScanSettings {
        step: half_width,
        tolerance,
        margin: 0.0,
        max_refined: 1,
    };
    check(interval, &settings)?;
    let mut counter = Counter::new(&objective, interval, control);
    let fx = counter.eval(x)?;
    let (a, c) = if interval.periodic {
        (x - half_width, x + half_width)
    } else {
        (
            (x - half_width).max(interval.lo),
            (x + half_width).min(interval.hi),
        )
    };
    let (x, cost) = golden(&mut counter, a.min(x), (x, fx), c.max(x), tolerance)?;
    Ok(ScanOutcome {
        x: counter.wrap(x),
        cost,
        samples: 1,
        refined: 1,
        evaluations: counter.evaluations,
        cut_short: false,
    })
}

/// The sorted sample points: grid and breakpoints, no two closer than `tolerance`.
fn sample_points(
    interval: &Interval,
    breakpoints: &[f64],
    settings: &ScanSettings,
) -> Result<Vec<f64>, ScanError> {
    let steps = check(interval, settings)?;
    let Interval { lo, hi, periodic } = *interval;
    let width = hi - lo;
    let tolerance = settings.tolerance;
    let mut xs: Vec<f64> = (0..steps).map(|k| lo + k as f64 * settings.step).collect();
    if !periodic {
        xs.push(hi);
    }
    // Each breakpoint on both sides: the objective may jump there either way, and
    // the lower side's basin can be narrower than anything else would see.
    let sides = breakpoints
        .iter()
        .filter(|b| b.is_finite())
        .flat_map(|&b| [b - 2.0 * tolerance, b + 2.0 * tolerance]);
    for b in sides {
        if periodic {
            xs.push(lo + (b - lo).rem_euclid(width));
        } else if (lo..=hi).contains(&b) {
            xs.push(b);
        }
    }
    // rem_euclid can round up to the full width: that point is lo again.
    xs.retain(|&x| x < hi || !periodic);
    xs.sort_by(f64::total_cmp);
    let mut kept: Vec<f64> = Vec::with_capacity(xs.len());
    for x in xs {
        if kept.last().is_none_or(|&p| x - p >= tolerance) {
            kept.push(x);
        }
    }
    Ok(kept)
}

/// Checks the interval and the settings; the number of grid steps.
fn check(interval: &Interval, settings: &ScanSettings) -> Result<usize, ScanError> {
    let Interval { lo, hi, .. } = *interval;
    let width = hi - lo;
    if !(lo.is_finite() && hi.is_finite() && width.is_finite() && width > 0.0) {
        return Err(ScanError::Interval { lo, hi });
    }
    let ScanSettings {
        step,
        tolerance,
        margin,
        ..
    } = *settings;
    let steps = (width / step).ceil();
    let usable = |v: f64| v.is_finite() && v > 0.0;
    if !(usable(step) && usable(tolerance) && margin >= 0.0 && steps <= MAX_SAMPLES as f64) {
        return Err(ScanError::Settings {
            step,
            tolerance,
            margin,
        });
    }
    Ok(steps as usize)
}

/// Evaluates the objective at points wrapped into the interval, counting the calls
/// and polling for a cancel.
struct Counter<'a, F> {
    objective: &'a F,
    interval: &'a Interval,
    control: &'a Control,
    evaluations: usize,
    /// Most evaluations allowed.
    limit: usize,
    /// A refinement stopped at the limit before its tolerance.
    cut: bool,
}

impl<'a, F: Fn(f64) -> f64> Counter<'a, F> {
    fn new(objective: &'a F, interval: &'a Interval, control: &'a Control) -> Self {
        Self {
            objective,
            interval,
            control,
            evaluations: 0,
            limit: usize::MAX,
            cut: false,
        }
    }

    /// Whether the limit is reached.
    fn exhausted(&self) -> bool {
        self.evaluations >= self.limit
    }

    /// x in the interval: on a circle, modulo the period.
    fn wrap(&self, x: f64) -> f64 {
        let Interval { lo, hi, periodic } = *self.interval;
        if !periodic || (lo..hi).contains(&x) {
            return x;
        }
        let r = lo + (x - lo).rem_euclid(hi - lo);
        if r >= hi {
            lo
        } else {
            r
        }
    }

    /// The objective at `x` (wrapped), NaN read as +∞.
    fn eval(&mut self, x: f64) -> Result<f64, Cancelled> {
        if self.evaluations % CHECK_EVERY == 0 {
            self.control.checkpoint()?;
        }
        self.evaluations += 1;
        Ok(nan_as_inf((self.objective)(self.wrap(x))))
    }
}

/// NaN read as +∞, so that it loses every comparison.
fn nan_as_inf(f: f64) -> f64 {
    if f.is_nan() {
        f64::INFINITY
    } else {
        f
    }
}

/// The first sample of least value.
fn best_sample(xs: &[f64], fs: &[f64]) -> (f64, f64) {
    let mut best = (xs[0], fs[0]);
    for (&x, &f) in xs.iter().zip(fs).skip(1) {
        if f < best.1 {
            best = (x, f);
        }
    }
    best
}

/// Indices of the local minima worth refining (see [`minimize_scan`]), best first.
fn local_minima(fs: &[f64], periodic: bool, margin: f64) -> Vec<usize> {
    let n = fs.len();
    let best = fs.iter().copied().fold(f64::INFINITY, f64::min);
    if !best.is_finite() {
        return Vec::new();
    }
    let threshold = best + margin * best.abs();
    let side = |i: usize, d: isize| -> f64 {
        let j = i as isize + d;
        match (j, periodic) {
            (j, _) if (0..n as isize).contains(&j) => fs[j as usize],
            (j, true) => fs[j.rem_euclid(n as isize) as usize],
            _ => f64::INFINITY,
        }
    };
    let first_best = fs.iter().position(|&f| f == best);
    let mut minima: Vec<usize> = (0..n)
        .filter(|&i| {
            let is_min = fs[i] < side(i, -1) && fs[i] <= side(i, 1);
            (is_min || Some(i) == first_best) && fs[i] <= threshold
        })
        .collect();
    minima.sort_by(|&a, &b| fs[a].total_cmp(&fs[b]).then(a.cmp(&b)));
    minima
}

/// The neighbours of sample `i` as a bracket, unwrapped across the period on a
/// circle; on a bounded interval an end is its own outer neighbour.
fn neighbours(xs: &[f64], i: usize, interval: &Interval) -> (f64, f64) {
    let n = xs.len();
    let period = interval.hi - interval.lo;
    let left = match i.checked_sub(1) {
        Some(j) => xs[j],
        None if interval.periodic && n > 1 => xs[n - 1] - period,
        None => xs[i],
    };
    let right = match xs.get(i + 1) {
        Some(&x) => x,
        None if interval.periodic && n > 1 => xs[0] + period,
        None => xs[i],
    };
    (left, right)
}

/// Golden-section search in the bracket `a ≤ b.0 ≤ c` (b the best known point),
/// until it is narrower than `tolerance`; the least value seen, with its point.
fn golden<F: Fn(f64) -> f64>(
    counter: &mut Counter<'_, F>,
    mut a: f64,
    b: (f64, f64),
    mut c: f64,
    tolerance: f64,
) -> Result<(f64, f64), Cancelled> {
    let (mut b, mut fb) = b;
    while c - a > tolerance {
        if counter.exhausted() {
            counter.cut = true;
            break;
        }
        // Probe the larger side, so the bracket shrinks by the golden ratio.
        let x = if c - b > b - a {
            b + GOLDEN * (c - b)
        } else {
            b - GOLDEN * (b - a)
        };
        if x <= a || x >= c || x == b {
            break; // no representable point left inside
        }
        let fx = counter.eval(x)?;
        if fx < fb {
            if x > b {
                a = b;
            } else {
                c = b;
            }
            (b, fb) = (x, fx);
        } else if x > b {
            c = x;
        } else {
            a = x;
        }
    }
    Ok((b, fb))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(step: f64) -> ScanSettings {
        ScanSettings {
            step,
            tolerance: 1e-10,
            margin: 1.0,
            max_refined: 100,
        }
    }

    #[test]
    fn a_parabola_is_found_to_the_tolerance() {
        let interval = Interval {
            lo: -5.0,
            hi: 5.0,
            periodic: false,
        };
        let out = minimize_scan(
            |x| (x - 1.234_567).powi(2) + 2.0,
            &interval,
            &[],
            &settings(0.5),
            &Control::new(),
        )
        .unwrap();
        assert!((out.x - 1.234_567).abs() < 1e-6, "{}", out.x);
        assert!((out.cost - 2.0).abs() < 1e-12);
        assert_eq!(out.samples, 21);
        assert_eq!(out.refined, 1);
    }

    #[test]
    fn a_minimum_across_the_period_is_found_on_a_circle() {
        // The minimum at 359.9° is bracketed by the last sample and the first.
        let f = |x: f64| 1.0 - (x - 359.9).to_radians().cos();
        let interval = Interval {
            lo: 0.0,
            hi: 360.0,
            periodic: true,
        };
        let out = minimize_scan(f, &interval, &[], &settings(7.0), &Control::new()).unwrap();
        assert!((out.x - 359.9).abs() < 1e-5, "{}", out.x);
        assert!(out.x < 360.0);
    }

    #[test]
    fn a_jump_at_a_breakpoint_is_found_when_passed_in_and_missed_otherwise() {
        // Lower only on [2.0004, 2.0006], a basin far narrower than the grid step.
        let f = |x: f64| {
            if (2.0004..=2.0006).contains(&x) {
                1.0 + (x - 2.0005).abs()
            } else {
                2.0
            }
        };
        let interval = Interval {
            lo: 0.0,
            hi: 4.0,
            periodic: false,
        };
        let blind = minimize_scan(f, &interval, &[], &settings(0.01), &Control::new()).unwrap();
        assert_eq!(blind.cost, 2.0);
        let out = minimize_scan(f, &interval, &[2.0004], &settings(0.01), &Control::new()).unwrap();
        assert!((out.x - 2.0005).abs() < 1e-8, "{}", out.x);
        assert!((out.cost - 1.0).abs() < 1e-8);
    }

    #[test]
    fn the_best_of_several_basins_wins_and_the_margin_prunes_the_rest() {
        // Minima near 1, 3 and 5 of depth 0.3, 0.1 and 0.2.
        let f = |x: f64| {
            [(1.0, 0.3), (3.0, 0.1), (5.0, 0.2)]
                .iter()
                .map(|&(c, d)| 1.0 - d + (x - c).powi(2))
                .fold(f64::INFINITY, f64::min)
        };
        let interval = Interval {
            lo: 0.0,
            hi: 6.0,
            periodic: false,
        };
        let all = minimize_scan(f, &interval, &[], &settings(0.25), &Control::new()).unwrap();
        assert!((all.x - 1.0).abs() < 1e-6 && (all.cost - 0.7).abs() < 1e-12);
        assert_eq!(all.refined, 3);
        let pruned = ScanSettings {
            margin: 0.2,
            ..settings(0.25)
        };
        let some = minimize_scan(f, &interval, &[], &pruned, &Control::new()).unwrap();
        assert_eq!(some.refined, 2, "0.9 is more than 20 % above 0.7");
        assert_eq!(some.x, all.x);
    }

    #[test]
    fn refine_improves_a_point_within_its_reach_and_stays_inside_the_walls() {
        let interval = Interval {
            lo: 0.0,
            hi: 10.0,
            periodic: false,
        };
        let f = |x: f64| (x - 0.3).powi(2);
        let out = refine(f, &interval, 0.5, 1.0, 1e-10, &Control::new()).unwrap();
        assert!((out.x - 0.3).abs() < 1e-6 && out.cost <= f(0.5));
        // The least x is at the wall, 0.5 away: reached, never passed.
        let out = refine(|x| x, &interval, 0.5, 1.0, 1e-10, &Control::new()).unwrap();
        assert!(out.x >= 0.0 && out.x < 1e-8, "{}", out.x);
        // On a circle the bracket crosses the period and the answer is wrapped.
        let circle = Interval {
            periodic: true,
            ..interval
        };
        let g = |x: f64| -((x - 9.9) * std::f64::consts::TAU / 10.0).cos();
        let out = refine(g, &circle, 0.2, 1.0, 1e-10, &Control::new()).unwrap();
        assert!((out.x - 9.9).abs() < 1e-5, "{}", out.x);
    }

    #[test]
    fn nan_is_read_as_infinity_and_an_all_nan_objective_gives_infinity() {
        let interval = Interval {
            lo: 0.0,
            hi: 1.0,
            periodic: false,
        };
        let half = |x: f64| if x < 0.5 { f64::NAN } else { x };
        let out = minimize_scan(half, &interval, &[], &settings(0.1), &Control::new()).unwrap();
        assert!((out.x - 0.5).abs() < 1e-9 && out.cost.is_finite());
        let none = minimize_scan(
            |_| f64::NAN,
            &interval,
            &[],
            &settings(0.1),
            &Control::new(),
        );
        assert_eq!(none.unwrap().cost, f64::INFINITY);
    }

    #[test]
    fn bad_intervals_and_settings_are_refused_and_a_cancel_stops_it() {
        let ok = Interval {
            lo: 0.0,
            hi: 1.0,
            periodic: false,
        };
        let bad = Interval { lo: 1.0, ..ok };
        let run = |i: &Interval, s: &ScanSettings, c: &Control| minimize_scan(|x| x, i, &[], s, c);
        let c = Control::new();
        assert!(matches!(
            run(&bad, &settings(0.1), &c),
            Err(ScanError::Interval { .. })
        ));
        for s in [settings(0.0), settings(f64::NAN), settings(1e-12)] {
            assert!(matches!(run(&ok, &s, &c), Err(ScanError::Settings { .. })));
        }
        c.cancel();
        assert_eq!(run(&ok, &settings(0.1), &c), Err(ScanError::Cancelled));
    }

    /// Thousands of breakpoints over a rippled objective with one deep, wide basin:
    /// a budget below what the scan wants holds it to the budget, says so, and still
    /// finds the basin's minimum; an ample budget changes nothing.
    #[test]
    fn a_budget_bounds_the_evaluations_and_is_reported_when_it_cuts() {
        let f = |x: f64| 10.0 + 0.01 * (x * 7.0).sin() + ((x - 123.4) / 20.0).powi(2).min(4.0);
        let interval = Interval {
            lo: 0.0,
            hi: 360.0,
            periodic: true,
        };
        let breaks: Vec<f64> = (0..20_000).map(|k| k as f64 * 0.018 + 0.003).collect();
        let s = ScanSettings {
            step: 0.25,
            tolerance: 1e-6,
            margin: 0.02,
            max_refined: 64,
        };
        let full = minimize_scan(f, &interval, &breaks, &s, &Control::new()).unwrap();
        assert!(!full.cut_short && full.evaluations > 40_000, "{full:?}");
        let same = minimize_scan_within(f, &interval, &breaks, &s, 100_000, &Control::new());
        assert_eq!(same.unwrap(), full);
        // 2,000 evaluations still sample finer than the ripple's period (0.9°); 500
        // do not, and may land in a ripple next to the best one (depth 0.02).
        for (budget, within) in [(2_000, 1e-3), (500, 0.02)] {
            let cut = minimize_scan_within(f, &interval, &breaks, &s, budget, &Control::new());
            let cut = cut.unwrap();
            assert!(
                cut.cut_short && cut.evaluations <= budget,
                "{budget}: {cut:?}"
            );
            let excess = cut.cost - full.cost;
            assert!(
                (0.0..within).contains(&excess),
                "{budget}: {} vs {}",
                cut.cost,
                full.cost
            );
            assert!(
                (cut.x - full.x).abs() < 1.0,
                "{budget}: {} vs {}",
                cut.x,
                full.x
            );
        }
    }
}
