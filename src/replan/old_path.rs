//! The old path from the UAV on: the held plan's, or FM² along the rest of the zigzag
//! on the map without the new obstacles.

use std::borrow::Cow;

use super::held::{no_held_path, Held};
use super::infeasible::from_position;
use super::request::Input;
use crate::control::Control;
use crate::fm2::{self, Fm2Error, Fm2Settings};
use crate::geometry::dist3;
use crate::plan::PlanError;
use crate::request::InvalidRequest;

/// The old path and where the UAV is on it.
#[derive(Debug)]
pub(super) struct OldPath<'h> {
    /// The whole old path, start to goal.
    pub full: Cow<'h, [[f64; 3]]>,
    /// Arc length along the zigzag of each of its points.
    params: Cow<'h, [f64]>,
    /// Index of its point nearest to the UAV, of those not behind it along the
    /// zigzag: the rest of the old path begins there.
    pub from: usize,
}

impl OldPath<'_> {
    /// The old path from the UAV's nearest point on.
    pub fn rest(&self) -> &[[f64; 3]] {
        &self.full[self.from..]
    }

    /// Arc lengths along the zigzag of the points of [`OldPath::rest`].
    pub fn rest_params(&self) -> &[f64] {
        &self.params[self.from..]
    }
}

/// Find the old path: the held plan's (with its arc lengths, kept by a held job), or
/// FM² from the UAV along the rest of the zigzag on the old map.
pub(super) fn find<'h>(
    input: &Input<'_>,
    held: Held<'h>,
    settings: &Fm2Settings,
    control: &Control,
) -> Result<OldPath<'h>, PlanError> {
    let (full, params): (Cow<'h, [[f64; 3]]>, Cow<'h, [f64]>) = match held {
        Held::Plan(h) => (Cow::Borrowed(&h.result.path), Cow::Borrowed(&h.params)),
        Held::Result(r) => {
            let params = input.along.project_path(&r.path);
            (Cow::Borrowed(&r.path), Cow::Owned(params))
        }
        Held::Nothing if input.old_path.is_some() => {
            let path = input.old_path.clone().unwrap_or_default();
            let params = input.along.project_path(&path);
            (Cow::Owned(path), Cow::Owned(params))
        }
        Held::Nothing => {
            let path = fm2_on_old_map(input, settings, control)?;
            let params = input.along.project_path(&path);
            (Cow::Owned(path), Cow::Owned(params))
        }
    };
    if full.is_empty() || full.len() != params.len() {
        return Err(InvalidRequest(vec![no_held_path()]).into());
    }
    let from = nearest_index(&full, input.position, &params, input.progress);
    Ok(OldPath { full, params, from })
}

/// Most points an `old_path` may hold once its steps are split to half a cell.
pub(super) const MAX_OLD_PATH_POINTS: usize = 2_000_000;

/// The request's `old_path` checked (at least two points, finite, over the map), its
/// steps split to at most half a cell so that the replan can leave and rejoin it
/// anywhere: a result's waypoints are as good as its path. `None` after pushing the
/// error when it is invalid.
pub(super) fn check(
    path: &[[f64; 3]],
    map: &crate::terrain::Map,
    errors: &mut Vec<crate::request::FieldError>,
) -> Option<Vec<[f64; 3]>> {
    use crate::request::FieldError;
    let [ex, ey] = map.extent();
    let bad = path.iter().position(|p| {
        !(p.iter().all(|v| v.is_finite())
            && (0.0..=ex).contains(&p[0])
            && (0.0..=ey).contains(&p[1]))
    });
    let problem = if path.len() < 2 {
        Some((
            "/old_path".to_string(),
            "needs at least two points".to_string(),
        ))
    } else if path.len() > MAX_OLD_PATH_POINTS {
        Some(("/old_path".into(), "has too many points".into()))
    } else {
        bad.map(|n| {
            (
                format!("/old_path/{n}"),
                "must be three finite numbers over the map".to_string(),
            )
        })
    };
    if let Some((pointer, message)) = problem {
        errors.push(FieldError::new(pointer, message));
        return None;
    }
    let half = 0.5 * map.cell_size();
    let mut out = Vec::with_capacity(path.len());
    for w in path.windows(2) {
        // Split in the plane (a path's steps climb too), a hair over half a cell kept.
        let run = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        let pieces = (run / half - 1e-6).ceil().max(1.0);
        if out.len() as f64 + pieces > MAX_OLD_PATH_POINTS as f64 {
            errors.push(FieldError::new(
                "/old_path",
                format!("is longer than {MAX_OLD_PATH_POINTS} half cells"),
            ));
            return None;
        }
        let n = pieces as usize;
        for q in 0..n {
            let t = q as f64 / n as f64;
            out.push(std::array::from_fn(|d| w[0][d] + t * (w[1][d] - w[0][d])));
        }
    }
    out.extend(path.last().copied());
    Some(out)
}

/// FM² from the UAV to the goal along the rest of the zigzag, on the plan's map.
fn fm2_on_old_map(
    input: &Input<'_>,
    settings: &Fm2Settings,
    control: &Control,
) -> Result<Vec<[f64; 3]>, PlanError> {
    let (along, position, map) = (&input.along, input.position, &input.mission.map);
    let rest = along.sub_line(
        input.progress,
        along.total,
        Some([position[0], position[1]]),
    );
    let end = along
        .line()
        .last()
        .copied()
        .unwrap_or_else(|| along.point_at(input.progress));
    let goal = fm2::flight_point(map, end, settings.flight_level_m).ok_or_else(|| {
        from_position(Fm2Error::Blocked {
            what: "goal",
            x: end[0],
            y: end[1],
        })
    })?;
    fm2::solve_between(map, &rest, settings, control, position, goal, true)
        .map(|solved| solved.points)
        .map_err(from_position)
}

/// The old path's point nearest to the UAV among those not behind it along the zigzag.
fn nearest_index(path: &[[f64; 3]], p: [f64; 3], params: &[f64], progress: f64) -> usize {
    path.iter()
        .zip(params)
        .enumerate()
        .filter(|(_, (_, s))| **s >= progress - 1.0)
        .min_by(|a, b| dist3(*a.1 .0, p).total_cmp(&dist3(*b.1 .0, p)))
        .map_or(0, |(n, _)| n)
}
