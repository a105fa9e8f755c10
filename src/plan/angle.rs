//! The band angle: DE over α as the paper runs it (its Table I kept in the result),
//! then the deterministic global search that makes the reported α the optimum of Ct
//! whatever the seed (docs/DECISIONS.md, "The optimum, always").

use std::time::Instant;

use crate::control::{elapsed_ms, Control};
use crate::coverage;
use crate::optimize::{self, Boundary, Bounds, DeOutcome, Evaluation, Interval, ScanSettings};
use crate::request::Params;

use super::{CostAngle, DeReport, OptimumReport, OptimumSource, PlanError};

/// The scan after DE: a 0.25° grid (1440 samples on a full turn) besides the
/// breakpoints; refinement to 1e-6°; basins within 2 % of the best sample refined,
/// at most 64 (some 30 evaluations each).
pub const SCAN: ScanSettings = ScanSettings {
    step: 0.25,
    tolerance: 1e-6,
    margin: 0.02,
    max_refined: 64,
};

/// Ct evaluations the scan may make on a polygon of `vertices`: at least
/// [`MIN_SCAN_EVALUATIONS`], and [`SCAN_VERTEX_EVALUATIONS`] over the vertex count
/// (an evaluation costs time linear in the vertices). The scan samples the 1440 grid
/// points and both sides of each breakpoint (a few per vertex), and refines at most
/// 64 basins of some 30 evaluations: areas of up to a few hundred vertices stay far
/// below it. On a star of 10,000 long spikes it holds the scan to 3.3 times DE's
/// 600 evaluations.
pub fn scan_budget(vertices: usize) -> usize {
    let by_size = (SCAN_VERTEX_EVALUATIONS / vertices.max(1) as f64) as usize;
    by_size.max(MIN_SCAN_EVALUATIONS)
}

/// The least evaluation budget of the scan, whatever the polygon.
pub const MIN_SCAN_EVALUATIONS: usize = 2_000;

/// Vertex-evaluations the scan may spend: 2·10⁷ is some 7 s of Ct at 350 ns a vertex.
pub const SCAN_VERTEX_EVALUATIONS: f64 = 2e7;

/// The angle chosen, with the reports and timings of both stages.
#[derive(Debug, Clone)]
pub struct AngleSearch {
    /// α* (degrees).
    pub alpha_deg: f64,
    /// DE's Table I.
    pub de: DeReport,
    /// The optimum and which stage found it.
    pub optimum: OptimumReport,
    /// DE's time (ms).
    pub de_ms: f64,
    /// The scan's and the refinements' time (ms).
    pub optimum_ms: f64,
}

/// DE, then the scan of Ct over `p.angle_range_deg` on `polygon` at band spacing
/// `p.band_spacing_m`: the least Ct of the two is reported. With `p.home` the
/// objective is the whole mission instead ([`coverage::mission_estimate`]: the best
/// of the zigzag's four flight orders, Ct plus both legs in the plane).
///
/// The scan's answer does not depend on the seed. If DE's best is lower (the scan
/// missed a basin narrower than its grid), DE's point is refined within one grid step
/// and reported instead, so the answer is never worse than DE's.
pub fn search(
    polygon: &[[f64; 2]],
    p: &Params,
    control: &Control,
) -> Result<AngleSearch, PlanError> {
    let d = p.band_spacing_m;
    // With a home the objective is the whole mission: the flown Ct plus both transit
    // legs, estimated in the plane (docs/DECISIONS.md, "Home, take-off and return").
    let home = p.home;
    let ct = |a: f64| match home {
        None => coverage::cost(polygon, a, d),
        Some(h) => coverage::mission_estimate(polygon, a, d, h),
    };
    let breaks = coverage::breakpoints(polygon, d);
    search_with(ct, &breaks, scan_budget(polygon.len()), p, control)
}

/// [`search`] on any objective of α: DE, then the scan over `p.angle_range_deg`
/// with `breaks` among its sample points and at most `budget` evaluations.
pub fn search_with<F: Fn(f64) -> f64 + Sync>(
    ct: F,
    breaks: &[f64],
    budget: usize,
    p: &Params,
    control: &Control,
) -> Result<AngleSearch, PlanError> {
    let [lo, hi] = p.angle_range_deg;
    // A full turn is periodic; a partial range (the paper's [1°, 89°]) has walls.
    let periodic = hi - lo >= 360.0;
    let bounds = Bounds {
        lo: vec![lo],
        hi: vec![hi],
        boundary: if periodic {
            Boundary::Wrap
        } else {
            Boundary::Midpoint
        },
    };
    let t = Instant::now();
    let outcome = optimize::minimize(|x: &[f64]| ct(x[0]), &bounds, &p.de, control)?;
    let de_ms = elapsed_ms(t);
    let de = de_report(&outcome, p, periodic);

    let t = Instant::now();
    let interval = Interval { lo, hi, periodic };
    let scan = optimize::minimize_scan_within(&ct, &interval, breaks, &SCAN, budget, control)?;
    let de_best = outcome.best.cost;
    let (best, found_by, evaluations) = if scan.cost <= de_best {
        (scan, OptimumSource::Scan, scan.evaluations)
    } else {
        let x = outcome.best.x[0];
        let r = optimize::refine(ct, &interval, x, SCAN.step, SCAN.tolerance, control)?;
        (r, OptimumSource::De, scan.evaluations + r.evaluations)
    };
    let optimum = OptimumReport {
        found_by,
        alpha_deg: best.x,
        cost_m: best.cost,
        de_excess: if best.cost > 0.0 && best.cost.is_finite() {
            (de_best - best.cost) / best.cost
        } else {
            0.0
        },
        evaluations,
        breakpoints: breaks.len(),
        refined: scan.refined,
        grid_step_deg: SCAN.step,
        evaluation_budget: budget,
        cut_short: scan.cut_short,
    };
    Ok(AngleSearch {
        alpha_deg: best.x,
        de,
        optimum,
        de_ms,
        optimum_ms: elapsed_ms(t),
    })
}

/// DE's Table I over every evaluated individual.
fn de_report(outcome: &DeOutcome, p: &Params, periodic: bool) -> DeReport {
    let stats = outcome.statistics();
    let row = |e: &Evaluation| CostAngle {
        cost_m: e.cost,
        alpha_deg: e.x[0],
    };
    let mut mean = row(&stats.mean);
    if periodic {
        let lo = p.angle_range_deg[0];
        mean.alpha_deg = circular_mean_deg(outcome.evaluations.iter().map(|e| e.x[0]), lo);
    }
    DeReport {
        evaluations: outcome.evaluations.len(),
        best: row(&stats.best),
        worst: row(&stats.worst),
        median: row(&stats.median),
        mean,
        population: p.de.population,
        generations: p.de.generations,
        seed: p.de.seed,
    }
}

/// The circular mean of angles (degrees), placed in [lo, lo + 360). On a full turn
/// the arithmetic mean is meaningless: 350° and 10° would average to 180°.
fn circular_mean_deg(angles: impl Iterator<Item = f64>, lo: f64) -> f64 {
    let (s, c) = angles.fold((0.0, 0.0), |(s, c), a| {
        let r = a.to_radians();
        (s + r.sin(), c + r.cos())
    });
    let mean = s.atan2(c).to_degrees();
    lo + (mean - lo).rem_euclid(360.0)
}

#[cfg(test)]
mod tests {
    use super::circular_mean_deg;

    #[test]
    fn circular_mean_wraps_around_north() {
        let m = circular_mean_deg([350.0, 10.0, 0.0].into_iter(), 0.0);
        assert!(m.abs() < 1e-9 || (m - 360.0).abs() < 1e-9, "{m}");
        let m = circular_mean_deg([80.0, 100.0].into_iter(), 0.0);
        assert!((m - 90.0).abs() < 1e-9);
        let m = circular_mean_deg([350.0, 340.0].into_iter(), 0.0);
        assert!((m - 345.0).abs() < 1e-9);
    }
}
