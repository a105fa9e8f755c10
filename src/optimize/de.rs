//! DE/rand/1/bin (Storn & Price 1997) over a box, as the paper uses it (§III-B, §IV).
//!
//! The optimiser knows nothing of angles: it minimises any `Fn(&[f64]) -> f64` over
//! a box whose dimensions are either periodic ([`Boundary::Wrap`]) or bounded
//! ([`Boundary::Midpoint`]).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::control::{Cancelled, Control, Stage};

/// The control parameters of DE. [`Default`] gives the paper's (§IV, §V):
/// 20 individuals, 30 generations, F = 0.8, CR = 0.9, seed 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DeSettings {
    /// Individuals per generation, N_p; at least [`MIN_POPULATION`] (the base and two difference
    /// vectors must differ from each other and from the target).
    pub population: usize,
    /// Generations, counted as in Storn's reference code `devec3`: the initial
    /// population is generation 1, so the objective is evaluated exactly
    /// `population × generations` times (20 × 30 = 600 with the defaults). At least 1.
    pub generations: usize,
    /// The differential weight F of the mutation `v = x_r1 + F·(x_r2 − x_r3)`, in (0, 2].
    pub f: f64,
    /// The crossover rate CR, in [0, 1]: the chance that a component of the trial
    /// comes from the donor rather than the target.
    pub cr: f64,
    /// Seed of the random number generator; equal seeds give bitwise-equal outcomes.
    pub seed: u64,
}

impl Default for DeSettings {
    fn default() -> Self {
        Self {
            population: 20,
            generations: 30,
            f: 0.8,
            cr: 0.9,
            seed: 1,
        }
    }
}

/// The smallest population DE/rand/1 runs with: the target and three others.
pub const MIN_POPULATION: usize = 4;

impl DeSettings {
    /// Checks the settings without running anything: the first of [`Self::problems`].
    pub fn validate(&self) -> Result<(), DeError> {
        self.problems().into_iter().next().map_or(Ok(()), Err)
    }

    /// Every setting out of its range, in field order (population, generations, F,
    /// CR): what a request is told all at once.
    pub fn problems(&self) -> Vec<DeError> {
        let mut problems = Vec::new();
        if self.population < MIN_POPULATION {
            problems.push(DeError::PopulationTooSmall {
                population: self.population,
            });
        }
        if self.generations == 0 {
            problems.push(DeError::NoGenerations);
        }
        // Written as negations so that NaN fails too.
        if !(self.f > 0.0 && self.f <= 2.0) {
            problems.push(DeError::MutationFactor { f: self.f });
        }
        if !(0.0..=1.0).contains(&self.cr) {
            problems.push(DeError::CrossoverRate { cr: self.cr });
        }
        problems
    }
}

/// How a trial component that leaves its range is brought back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// Every dimension is periodic (angles): components are wrapped into [lo, hi).
    Wrap,
    /// Out-of-range trial components are put halfway between the base vector's
    /// component and the violated bound, so the trial stays inside [lo, hi] while
    /// keeping the direction of the move (clamping instead would pile individuals
    /// up on the bound and collapse the population's spread there).
    Midpoint,
}

/// The box searched: `lo[j] < hi[j]` for every dimension j, all finite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower bound of each dimension.
    pub lo: Vec<f64>,
    /// Upper bound of each dimension.
    pub hi: Vec<f64>,
    /// How every dimension treats components that leave its range.
    pub boundary: Boundary,
}

impl Bounds {
    /// Checks the box: equal, non-zero lengths; finite bounds; `lo < hi` with a
    /// representable width.
    pub fn validate(&self) -> Result<(), DeError> {
        if self.lo.len() != self.hi.len() {
            return Err(DeError::BoundsLength {
                lo: self.lo.len(),
                hi: self.hi.len(),
            });
        }
        if self.lo.is_empty() {
            return Err(DeError::EmptyBounds);
        }
        for (dim, (&lo, &hi)) in self.lo.iter().zip(&self.hi).enumerate() {
            if !lo.is_finite() || !hi.is_finite() {
                return Err(DeError::NonFiniteBound { dim, lo, hi });
            }
            if lo >= hi {
                return Err(DeError::EmptyRange { dim, lo, hi });
            }
            // Initialisation computes lo + τ·(hi − lo); the width must not overflow.
            if !(hi - lo).is_finite() {
                return Err(DeError::RangeTooWide { dim, lo, hi });
            }
        }
        Ok(())
    }

    /// A uniform draw `tau` in [0, 1) mapped onto dimension `j` (the paper's
    /// x = α_max·τ, generalised to [lo, hi]).
    fn sample(&self, j: usize, tau: f64) -> f64 {
        let (lo, hi) = (self.lo[j], self.hi[j]);
        let x = lo + tau * (hi - lo);
        match self.boundary {
            // Rounding can land exactly on hi, which is lo again on a circle.
            Boundary::Wrap => wrap(x, lo, hi),
            Boundary::Midpoint => x.min(hi),
        }
    }

    /// Brings donor component `v` of dimension `j` back into range; `base` is the
    /// base vector's component, which is always in range.
    fn repair(&self, j: usize, v: f64, base: f64) -> f64 {
        let (lo, hi) = (self.lo[j], self.hi[j]);
        match self.boundary {
            Boundary::Wrap => {
                let w = wrap(v, lo, hi);
                // v is only non-finite if F·(x_r2 − x_r3) overflowed on a huge box.
                if w.is_finite() {
                    w
                } else {
                    base
                }
            }
            Boundary::Midpoint => {
                // base + ½(bound − base) rather than ½(base + bound): the sum can
                // overflow on a huge box, the difference cannot (it is ≤ the width).
                // The clamp only absorbs rounding.
                if v < lo {
                    (base + 0.5 * (lo - base)).clamp(lo, hi)
                } else if v > hi {
                    (base + 0.5 * (hi - base)).clamp(lo, hi)
                } else {
                    v
                }
            }
        }
    }
}

/// `x` wrapped into [lo, hi); NaN if `x` is not finite.
fn wrap(x: f64, lo: f64, hi: f64) -> f64 {
    if (lo..hi).contains(&x) {
        return x;
    }
    let r = lo + (x - lo).rem_euclid(hi - lo);
    // rem_euclid of a tiny negative number rounds up to the full width.
    if r >= hi {
        lo
    } else {
        r
    }
}

/// One evaluated individual: a point and its cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The point, one component per dimension of the [`Bounds`].
    pub x: Vec<f64>,
    /// The objective at `x`; a NaN from the objective is recorded as +∞.
    pub cost: f64,
}

/// What a run of [`minimize`] found, with its whole history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeOutcome {
    /// The evaluation of least cost; the first one on ties.
    pub best: Evaluation,
    /// Every individual evaluated, the initial population included, in the order
    /// drawn: generation by generation, target index by target index.
    pub evaluations: Vec<Evaluation>,
    /// Generations run, the initial population counting as the first.
    pub generations: usize,
}

/// Why [`minimize`] did not run or did not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DeError {
    /// Fewer than [`MIN_POPULATION`] individuals: DE/rand/1 needs the target and three others.
    #[error("population must be at least {MIN_POPULATION}, got {population}")]
    PopulationTooSmall {
        /// The population asked for.
        population: usize,
    },
    /// Zero generations: the initial population is the first generation.
    #[error("generations must be at least 1")]
    NoGenerations,
    /// F outside (0, 2].
    #[error("mutation factor F must be in (0, 2], got {f}")]
    MutationFactor {
        /// The F asked for.
        f: f64,
    },
    /// CR outside [0, 1].
    #[error("crossover rate CR must be in [0, 1], got {cr}")]
    CrossoverRate {
        /// The CR asked for.
        cr: f64,
    },
    /// `lo` and `hi` have different lengths.
    #[error("bounds have {lo} lower and {hi} upper values")]
    BoundsLength {
        /// Length of `lo`.
        lo: usize,
        /// Length of `hi`.
        hi: usize,
    },
    /// No dimensions.
    #[error("bounds are empty")]
    EmptyBounds,
    /// A bound is NaN or infinite.
    #[error("bounds of dimension {dim} are not finite: [{lo}, {hi}]")]
    NonFiniteBound {
        /// The dimension.
        dim: usize,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
    /// `lo ≥ hi`.
    #[error("bounds of dimension {dim} are empty: [{lo}, {hi}]")]
    EmptyRange {
        /// The dimension.
        dim: usize,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
    /// `hi − lo` overflows.
    #[error("bounds of dimension {dim} are too wide: [{lo}, {hi}]")]
    RangeTooWide {
        /// The dimension.
        dim: usize,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
    /// The control was cancelled at a checkpoint between generations.
    #[error("cancelled")]
    Cancelled,
}

impl From<Cancelled> for DeError {
    fn from(_: Cancelled) -> Self {
        DeError::Cancelled
    }
}

/// Computes the costs of one generation's points, in order. The two strategies
/// differ only in where the objective runs, never in what it returns.
trait Evaluator {
    fn costs(&self, points: &[Vec<f64>]) -> Vec<f64>;
}

/// Evaluates on the current rayon pool.
struct Parallel<'a, F>(&'a F);

/// Evaluates on the calling thread.
struct Serial<'a, F>(&'a F);

impl<F: Fn(&[f64]) -> f64 + Sync> Evaluator for Parallel<'_, F> {
    fn costs(&self, points: &[Vec<f64>]) -> Vec<f64> {
        points.par_iter().map(|x| cost_of(self.0, x)).collect()
    }
}

impl<F: Fn(&[f64]) -> f64> Evaluator for Serial<'_, F> {
    fn costs(&self, points: &[Vec<f64>]) -> Vec<f64> {
        points.iter().map(|x| cost_of(self.0, x)).collect()
    }
}

/// The objective at `x`, NaN read as +∞: NaN compares false with everything, so
/// it would never be replaced under `≤` selection; +∞ has the order we want.
fn cost_of<F: Fn(&[f64]) -> f64>(objective: &F, x: &[f64]) -> f64 {
    let c = objective(x);
    if c.is_nan() {
        f64::INFINITY
    } else {
        c
    }
}

/// Minimises `objective` over `bounds` by DE/rand/1/bin.
///
/// - Initialisation: each component uniform in [lo, hi] (the paper's x = α_max·τ).
/// - Mutation: `v = x_r1 + F·(x_r2 − x_r3)` with r1, r2, r3 distinct and ≠ i (§IV).
/// - Binomial crossover: each component from the donor with probability CR, and
///   component `j_rand` always, so in 1D the trial is the donor.
/// - Out-of-range components are repaired per [`Boundary`].
/// - Greedy, generation-synchronous selection: the trial replaces its target if
///   `cost(trial) ≤ cost(target)`. `≤` (as in Storn's `devec3`) rather than `<`
///   lets the population drift across plateaus of equal cost instead of stalling.
///
/// Generations count as in `devec3`: the initial population is generation 1, so
/// the objective is called exactly `population × generations` times (600 with the
/// paper's 20 × 30).
///
/// NaN costs are recorded as +∞: they lose every comparison with a finite cost and
/// are never the best unless every cost is NaN or +∞.
///
/// Determinism: one ChaCha8 generator seeded from `settings.seed` draws every
/// random number of a generation in sequence; only then are that generation's
/// points evaluated in parallel on the current rayon pool. The outcome is
/// therefore bitwise the same for a seed whatever the number of threads, and the
/// same as [`minimize_serial`]'s.
///
/// Progress: `control.report(Stage::De, g / generations)` after each generation g;
/// `control.checkpoint()` before each, returning [`DeError::Cancelled`] once a
/// cancel is asked for.
///
/// ```
/// use fm2cover::control::Control;
/// use fm2cover::optimize::{minimize, Boundary, Bounds, DeSettings};
///
/// let bounds = Bounds { lo: vec![-5.0], hi: vec![5.0], boundary: Boundary::Midpoint };
/// let settings = DeSettings { generations: 60, ..DeSettings::default() };
/// let out = minimize(|x| (x[0] - 1.5).powi(2), &bounds, &settings, &Control::new())?;
/// assert!((out.best.x[0] - 1.5).abs() < 1e-3);
/// assert_eq!(out.evaluations.len(), 20 * 60);
/// # Ok::<(), fm2cover::optimize::DeError>(())
/// ```
pub fn minimize<F>(
    objective: F,
    bounds: &Bounds,
    settings: &DeSettings,
    control: &Control,
) -> Result<DeOutcome, DeError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    run(&Parallel(&objective), bounds, settings, control)
}

/// [`minimize`] with every evaluation on the calling thread.
///
/// The outcome is bitwise identical to [`minimize`]'s for the same inputs. Use it
/// when the objective is so cheap that handing 20 points to rayon costs more than
/// computing them, or when the caller already runs many optimisations in parallel.
pub fn minimize_serial<F>(
    objective: F,
    bounds: &Bounds,
    settings: &DeSettings,
    control: &Control,
) -> Result<DeOutcome, DeError>
where
    F: Fn(&[f64]) -> f64,
{
    run(&Serial(&objective), bounds, settings, control)
}

fn run<E: Evaluator>(
    evaluator: &E,
    bounds: &Bounds,
    settings: &DeSettings,
    control: &Control,
) -> Result<DeOutcome, DeError> {
    settings.validate()?;
    bounds.validate()?;
    let n = settings.population;
    let dims = bounds.lo.len();
    let generations = settings.generations;
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    // Reserve for the whole history, but not absurd amounts for absurd settings.
    let mut evaluations = Vec::with_capacity(n.saturating_mul(generations).min(1 << 16));

    control.checkpoint()?;
    let initial: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..dims).map(|j| bounds.sample(j, rng.random())).collect())
        .collect();
    let costs = evaluator.costs(&initial);
    let mut population: Vec<Evaluation> = initial
        .into_iter()
        .zip(costs)
        .map(|(x, cost)| Evaluation { x, cost })
        .collect();
    evaluations.extend(population.iter().cloned());
    let mut best = first_least(&population).clone();
    control.report(Stage::De, 1.0 / generations as f64);

    for g in 2..=generations {
        control.checkpoint()?;
        // All random numbers of the generation first, in target order, so that
        // parallel evaluation cannot change what is drawn.
        let trials: Vec<Vec<f64>> = (0..n)
            .map(|i| trial(&mut rng, &population, i, bounds, settings))
            .collect();
        let costs = evaluator.costs(&trials);
        for (i, (x, cost)) in trials.into_iter().zip(costs).enumerate() {
            let candidate = Evaluation { x, cost };
            // Strict: the earliest of equal costs stays the best.
            if candidate.cost < best.cost {
                best = candidate.clone();
            }
            if candidate.cost <= population[i].cost {
                evaluations.push(candidate.clone());
                population[i] = candidate;
            } else {
                evaluations.push(candidate);
            }
        }
        control.report(Stage::De, g as f64 / generations as f64);
    }

    Ok(DeOutcome {
        best,
        evaluations,
        generations,
    })
}

/// The first individual of least cost; `individuals` is never empty here.
fn first_least(individuals: &[Evaluation]) -> &Evaluation {
    let mut best = &individuals[0];
    for e in &individuals[1..] {
        if e.cost < best.cost {
            best = e;
        }
    }
    best
}

/// The trial vector for target `i`: DE/rand/1 mutation, binomial crossover,
/// boundary repair.
fn trial(
    rng: &mut ChaCha8Rng,
    population: &[Evaluation],
    i: usize,
    bounds: &Bounds,
    settings: &DeSettings,
) -> Vec<f64> {
    let [r1, r2, r3] = three_others(rng, population.len(), i);
    let dims = bounds.lo.len();
    let j_rand = rng.random_range(0..dims);
    let (target, base) = (&population[i].x, &population[r1].x);
    let (a, b) = (&population[r2].x, &population[r3].x);
    (0..dims)
        .map(|j| {
            // j_rand guarantees the trial differs from the target in at least one
            // component; its CR draw is skipped, which is deterministic all the same.
            if j == j_rand || rng.random::<f64>() < settings.cr {
                let donor = base[j] + settings.f * (a[j] - b[j]);
                bounds.repair(j, donor, base[j])
            } else {
                target[j]
            }
        })
        .collect()
}

/// Three distinct indices in 0..n, all different from `i`; `n ≥ 4`.
///
/// Each is drawn uniformly from the indices not yet taken by mapping a draw in
/// 0..(n − taken) past the taken ones, so every pick costs exactly one draw (no
/// rejection loop).
fn three_others(rng: &mut ChaCha8Rng, n: usize, i: usize) -> [usize; 3] {
    let mut taken = [i, usize::MAX, usize::MAX, usize::MAX];
    let mut picks = [0; 3];
    for (len, pick) in (1..).zip(picks.iter_mut()) {
        let mut k = rng.random_range(0..n - len);
        // `taken[..len]` is sorted, so one pass skips every taken index below k.
        for &t in &taken[..len] {
            if k >= t {
                k += 1;
            } else {
                break;
            }
        }
        *pick = k;
        taken[len] = k;
        taken[..=len].sort_unstable();
    }
    picks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_others_are_distinct_differ_from_the_target_and_cover_all() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for n in 4..9 {
            let mut seen = vec![0usize; n];
            for draw in 0..2000 {
                let i = draw % n;
                let [a, b, c] = three_others(&mut rng, n, i);
                assert!(a < n && b < n && c < n);
                assert!(a != b && b != c && a != c);
                assert!(a != i && b != i && c != i);
                seen[a] += 1;
            }
            // Every index but the target's is reachable as r1.
            assert!(seen.iter().all(|&k| k > 0), "n = {n}: {seen:?}");
        }
    }

    #[test]
    fn three_others_are_uniform_in_every_position() {
        // n = 5, target 2: each of the 4 others should appear a quarter of the time
        // as r1, as r2 and as r3 (±10 % of 2000 over 8000 draws, ≈ 5 σ).
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut counts = [[0usize; 5]; 3];
        for _ in 0..8000 {
            for (slot, r) in three_others(&mut rng, 5, 2).into_iter().enumerate() {
                counts[slot][r] += 1;
            }
        }
        for slot in counts {
            assert_eq!(slot[2], 0);
            for (r, &c) in slot.iter().enumerate().filter(|&(r, _)| r != 2) {
                assert!((1800..=2200).contains(&c), "index {r}: {c} of 8000");
            }
        }
    }

    #[test]
    fn wrap_maps_onto_the_half_open_range() {
        assert_eq!(wrap(360.0, 0.0, 360.0), 0.0);
        assert_eq!(wrap(370.0, 0.0, 360.0), 10.0);
        assert_eq!(wrap(-10.0, 0.0, 360.0), 350.0);
        assert_eq!(wrap(725.0, 0.0, 360.0), 5.0);
        // A tiny negative number's remainder rounds up to the width: it is lo.
        assert_eq!(wrap(-1e-300, 0.0, 360.0), 0.0);
        assert!(wrap(f64::INFINITY, 0.0, 360.0).is_nan());
    }

    #[test]
    fn midpoint_goes_halfway_to_the_violated_bound() {
        let b = Bounds {
            lo: vec![1.0],
            hi: vec![89.0],
            boundary: Boundary::Midpoint,
        };
        assert_eq!(b.repair(0, -20.0, 5.0), 3.0);
        assert_eq!(b.repair(0, 100.0, 80.0), 84.5);
        assert_eq!(b.repair(0, 42.0, 80.0), 42.0);
        assert_eq!(b.repair(0, f64::NEG_INFINITY, 1.0), 1.0);
    }
}
