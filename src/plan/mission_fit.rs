//! The mission's waypoints: the path simplified with each band's entry and exit kept
//! (the camera commands hang on them), and simplified further until the mission
//! fits `params.max_mission_items`.

use crate::control::{Cancelled, Control};
use crate::export::waypoints::{simplify_path_in, Waypoints};
use crate::fm2::Fm2Path;
use crate::request::Params;
use crate::terrain::Map;

use super::survey::SurveyReport;

/// How finely the tolerance is searched for a budget: a tenth of a percent of the
/// bound, or a millimetre.
const TOLERANCE_STEPS: usize = 24;

/// Why the mission cannot fit the budget.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the mission needs at least {needed} items (waypoints, camera commands, and with a home the take-off, transit and landing) even at the largest waypoint tolerance, {tolerance_m} m, and params.max_mission_items is {budget}: allow {needed} or more")]
pub struct DoesNotFit {
    /// Items of the mission at the largest tolerance.
    pub needed: usize,
    /// The budget.
    pub budget: usize,
    /// The largest tolerance tried (m).
    pub tolerance_m: f64,
}

/// The mission's waypoints of `path`: simplified at `tolerance_m`, each piece between
/// two `breaks` (dense path indices, increasing) on its own so the breaks are kept.
pub fn simplify_with_breaks(
    path: &Fm2Path,
    map: &Map,
    level: f64,
    tolerance_m: f64,
    breaks: &[usize],
    control: &Control,
) -> Result<Waypoints, Cancelled> {
    let n = path.points.len();
    let mut cuts: Vec<usize> = breaks
        .iter()
        .copied()
        .filter(|&b| b > 0 && b + 1 < n)
        .collect();
    cuts.dedup();
    let mut bounds = vec![0];
    bounds.extend(cuts);
    bounds.push(n.saturating_sub(1));
    let mut whole: Option<Waypoints> = None;
    for w in bounds.windows(2) {
        let piece = simplify_piece(path, map, level, tolerance_m, w[0], w[1], control)?;
        whole = Some(match whole {
            None => piece,
            Some(mut acc) => {
                acc.points.extend_from_slice(&piece.points[1..]);
                acc.path_indices.extend_from_slice(&piece.path_indices[1..]);
                acc.max_deviation_m = acc.max_deviation_m.max(piece.max_deviation_m);
                acc.blocked_steps += piece.blocked_steps;
                acc
            }
        });
    }
    let mut w = whole.unwrap_or_else(|| Waypoints {
        points: Vec::new(),
        path_indices: Vec::new(),
        dense_points: 0,
        tolerance_m,
        max_deviation_m: 0.0,
        blocked_steps: 0,
        home_ground_m: None,
    });
    w.dense_points = n;
    Ok(w)
}

/// Points `from..=to` of the path simplified on the grid FM² planned on (its free
/// space is the one the path keeps to), indices into the whole path.
fn simplify_piece(
    path: &Fm2Path,
    map: &Map,
    level: f64,
    tolerance_m: f64,
    from: usize,
    to: usize,
    control: &Control,
) -> Result<Waypoints, Cancelled> {
    let slice = &path.points[from..=to];
    let mut w = match &path.planning {
        None => simplify_path_in(map, slice, level, tolerance_m, control)?,
        Some(grid) => {
            let local: Vec<[f64; 3]> = slice.iter().map(|q| grid.to_local(*q)).collect();
            let mut w = simplify_path_in(&grid.map, &local, level, tolerance_m, control)?;
            for q in &mut w.points {
                *q = grid.to_map(*q);
            }
            w
        }
    };
    for i in &mut w.path_indices {
        *i += from;
    }
    Ok(w)
}

/// The dense path indices the mission keeps: each band's entry and exit.
pub fn breaks(survey: Option<&SurveyReport>) -> Vec<usize> {
    survey.map_or_else(Vec::new, |s| {
        s.bands
            .iter()
            .flat_map(|b| [b.entry.index, b.exit.index])
            .collect()
    })
}

/// The waypoints of the mission within `p.max_mission_items`: at the request's
/// tolerance when they fit, else at the smallest tolerance up to the largest the
/// request could give (the larger of the flight level and 4 cells) that fits,
/// found by bisection. `count` gives a mission's items from its waypoints.
pub fn fit(
    path: &Fm2Path,
    map: &Map,
    p: &Params,
    survey: Option<&SurveyReport>,
    count: impl Fn(&Waypoints) -> usize,
    control: &Control,
) -> Result<Result<Waypoints, DoesNotFit>, Cancelled> {
    let level = p.flight_level_m;
    let cuts = breaks(survey);
    let at = |tol: f64| simplify_with_breaks(path, map, level, tol, &cuts, control);
    let first = at(p.waypoint_tolerance_m)?;
    let Some(budget) = p.max_mission_items else {
        return Ok(Ok(first));
    };
    if count(&first) <= budget {
        return Ok(Ok(first));
    }
    let most = crate::request::limits::max_waypoint_tolerance_m(level, map.cell_size());
    let widest = at(most)?;
    if count(&widest) > budget {
        return Ok(Err(DoesNotFit {
            needed: count(&widest),
            budget,
            tolerance_m: most,
        }));
    }
    let (mut lo, mut hi, mut best) = (p.waypoint_tolerance_m, most, widest);
    for _ in 0..TOLERANCE_STEPS {
        if hi - lo < (most * 1e-3).max(1e-3) {
            break;
        }
        let mid = 0.5 * (lo + hi);
        let w = at(mid)?;
        if count(&w) <= budget {
            hi = mid;
            best = w;
        } else {
            lo = mid;
        }
    }
    Ok(Ok(best))
}
