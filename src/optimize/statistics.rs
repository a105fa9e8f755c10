//! The paper's Table I over a DE run: best, worst, median and mean cost, each with
//! its point.

use serde::{Deserialize, Serialize};

use super::de::{DeOutcome, Evaluation};

/// Summary of every individual a run evaluated (the paper's Table I: minimum,
/// maximum, median and average cost, each with its α).
///
/// Costs that are not finite (an objective's NaN is recorded as +∞) mark failed
/// evaluations: `worst`, `median` and `mean` are taken over the finite ones, so a
/// single failure does not make the worst +∞ and the mean meaningless. If no cost
/// is finite, they are taken over all evaluations. `best` is always over all.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Statistics {
    /// Least cost, the first on ties: for an outcome of `minimize`, the same as
    /// [`DeOutcome::best`].
    pub best: Evaluation,
    /// Greatest finite cost, the first on ties.
    pub worst: Evaluation,
    /// The individual at the lower-middle position of the costs sorted ascending
    /// (index ⌊(n − 1)/2⌋, ties in evaluation order), so that it is an actual
    /// individual with its point rather than an average of two.
    pub median: Evaluation,
    /// Mean cost, with the componentwise arithmetic mean of the points. For
    /// periodic dimensions (angles) this is the plain arithmetic mean, not a
    /// circular one, as the paper's table reports it.
    pub mean: Evaluation,
}

impl DeOutcome {
    /// The Table I statistics over [`DeOutcome::evaluations`].
    ///
    /// An outcome built by hand with no evaluations reports `best` for all four.
    pub fn statistics(&self) -> Statistics {
        let finite: Vec<&Evaluation> = self
            .evaluations
            .iter()
            .filter(|e| e.cost.is_finite())
            .collect();
        let pool: Vec<&Evaluation> = if finite.is_empty() {
            self.evaluations.iter().collect()
        } else {
            finite
        };
        let Some(&first) = pool.first() else {
            return Statistics {
                best: self.best.clone(),
                worst: self.best.clone(),
                median: self.best.clone(),
                mean: self.best.clone(),
            };
        };

        let best = self.evaluations[1..]
            .iter()
            .fold(
                &self.evaluations[0],
                |b, e| if e.cost < b.cost { e } else { b },
            );
        let worst = pool
            .iter()
            .fold(first, |w, &e| if e.cost > w.cost { e } else { w });

        // Stable sort: equal costs keep evaluation order. NaN cannot occur in an
        // outcome from `minimize`, and `total_cmp` orders it anyway.
        let mut sorted = pool.clone();
        sorted.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        let median = sorted[(sorted.len() - 1) / 2];

        let dims = first.x.len();
        let mut x = vec![0.0; dims];
        let mut cost = 0.0;
        for e in &pool {
            cost += e.cost;
            for (s, v) in x.iter_mut().zip(&e.x) {
                *s += v;
            }
        }
        let count = pool.len() as f64;
        x.iter_mut().for_each(|s| *s /= count);

        Statistics {
            best: best.clone(),
            worst: worst.clone(),
            median: median.clone(),
            mean: Evaluation {
                x,
                cost: cost / count,
            },
        }
    }
}
