//! The new obstacles: checked, expired ones dropped, and grown by the clearance onto
//! the plan's map.

use std::time::SystemTime;

use geo::{Buffer, ConvexHull, LineString, Polygon};

use super::along::Along;
use crate::geometry::dist2;

use super::request::NewObstacle;
use crate::request::{AreaPolygon, FieldError, Limits};
use crate::terrain::{Map, Obstacle};

/// A new obstacle that is valid and not expired.
#[derive(Debug, Clone)]
pub(super) struct CheckedObstacle {
    /// Its index in the request's `obstacles`.
    pub index: usize,
    /// Its polygon.
    pub ring: AreaPolygon,
    /// Absolute height of its top (m).
    pub top_m: f64,
    /// Its ground velocity (m/s), when it moves.
    pub velocity: Option<[f64; 2]>,
}

/// Check the new obstacles, pushing an error for each invalid field; give the valid
/// ones that have not expired by `now`. An expired obstacle is ignored whatever its
/// other fields hold. Every check of a new obstacle is here, so that it can give way
/// to the plan request's own obstacle check.
pub(super) fn check_obstacles(
    obstacles: &[NewObstacle],
    limits: &Limits,
    now: SystemTime,
    errors: &mut Vec<FieldError>,
) -> Vec<CheckedObstacle> {
    let mut checked = Vec::new();
    for (index, o) in obstacles.iter().enumerate() {
        let at = format!("/obstacles/{index}");
        let mut valid = true;
        if let Some(when) = &o.expires_at {
            match humantime::parse_rfc3339_weak(when) {
                Ok(expiry) if expiry <= now => continue,
                Ok(_) => {}
                Err(e) => {
                    errors.push(FieldError::new(
                        format!("{at}/expires_at"),
                        format!("not an RFC 3339 time: {e}"),
                    ));
                    valid = false;
                }
            }
        }
        if o.velocity_mps.is_some_and(|v| {
            !v.iter()
                .all(|c| c.is_finite() && c.abs() <= MAX_OBSTACLE_SPEED_MPS)
        }) {
            errors.push(FieldError::new(
                format!("{at}/velocity_mps"),
                format!("must be two finite speeds of at most {MAX_OBSTACLE_SPEED_MPS} m/s"),
            ));
            valid = false;
        }
        if !o.top_m.is_finite() {
            errors.push(FieldError::new(
                format!("{at}/top_m"),
                "must be a finite number",
            ));
            valid = false;
        }
        match AreaPolygon::parse(&o.polygon, &format!("{at}/polygon"), limits.max_vertices) {
            Ok(ring) if valid => checked.push(CheckedObstacle {
                index,
                ring,
                top_m: o.top_m,
                velocity: o.velocity_mps.filter(|v| v[0] != 0.0 || v[1] != 0.0),
            }),
            Ok(_) => {}
            Err(e) => errors.push(e),
        }
    }
    checked
}

/// A new obstacle as the replan flies around it.
#[derive(Debug, Clone)]
pub(super) struct UsedObstacle {
    /// Its index in the request's `obstacles`.
    pub index: usize,
    /// Its polygon as given.
    pub ring: Vec<[f64; 2]>,
    /// Its polygon grown by the clearance: one ring or more. A moving obstacle's is
    /// the volume it sweeps (see [`Moving`]), grown.
    pub inflated: Vec<Vec<[f64; 2]>>,
    /// A new obstacle or a no-fly zone.
    pub blocker: Blocker,
}

/// What a blocked column is blocked by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Blocker {
    /// A new obstacle (`obstacles`).
    Obstacle,
    /// A no-fly zone (`no_fly`).
    NoFly,
}

impl Blocker {
    /// Its name in words and the request's array holding it.
    pub fn names(self) -> (&'static str, &'static str) {
        match self {
            Self::Obstacle => ("obstacle", "obstacles"),
            Self::NoFly => ("no-fly zone", "no_fly"),
        }
    }
}

/// The fastest obstacle a replan takes (m/s along each axis).
pub const MAX_OBSTACLE_SPEED_MPS: f64 = 200.0;

/// The UAV's ground speed when `params.speed_mps` is not given (m/s): slow, so that a
/// moving obstacle's swept volume errs on the large side.
pub const DEFAULT_SPEED_MPS: f64 = 5.0;

/// What a moving obstacle's swept volume depends on: where the UAV is along the
/// zigzag and how fast it flies.
pub(super) struct Moving<'a> {
    /// The zigzag's arc lengths.
    pub along: &'a Along<'a>,
    /// The UAV's arc length along it (m).
    pub progress: f64,
    /// `params.speed_mps`.
    pub speed_mps: Option<f64>,
    /// How far from the obstacle the UAV is clear of it (m): the span's margin, a
    /// corridor radius and a band spacing, past which the replan rejoins the old path.
    pub margin_m: f64,
    /// How often the UAV's flight is sampled (m along the zigzag): a cell.
    pub step_m: f64,
}

impl Moving<'_> {
    /// The polygons swept by `ring` moving at `w` (m/s) while the UAV passes it.
    ///
    /// The UAV is taken to fly the rest of the zigzag at the ground speed, sampled
    /// every `step_m`. It meets the obstacle at the samples where it is within the
    /// obstacle's radius plus the margin of the obstacle's centre at that moment. Each
    /// run of such moments, widened by the margin's flying time on both sides, gives
    /// the convex hull of the polygon at the run's first and last moment: where the
    /// obstacle can be while the UAV is near. No polygon when they never meet.
    pub fn swept(&self, ring: &[[f64; 2]], w: [f64; 2]) -> Vec<Vec<[f64; 2]>> {
        let speed = self.speed_mps.unwrap_or(DEFAULT_SPEED_MPS);
        let rest = (self.along.total - self.progress).max(0.0);
        let n = ring.len().max(1) as f64;
        let centre = ring
            .iter()
            .fold([0.0, 0.0], |c, p| [c[0] + p[0] / n, c[1] + p[1] / n]);
        let radius = ring.iter().map(|p| dist2(*p, centre)).fold(0.0, f64::max);
        let step = self.step_m.max(1e-3);
        let dt = step / speed;
        let reach = radius + self.margin_m + w[0].hypot(w[1]) * dt;
        let samples = (rest / step).ceil() as usize;
        let mut runs: Vec<(f64, f64)> = Vec::new();
        for k in 0..=samples {
            let travelled = (k as f64 * step).min(rest);
            let t = travelled / speed;
            let uav = self.along.point_at(self.progress + travelled);
            let c = [centre[0] + w[0] * t, centre[1] + w[1] * t];
            if dist2(uav, c) > reach {
                continue;
            }
            match runs.last_mut() {
                Some(run) if t - run.1 <= 1.5 * dt => run.1 = t,
                _ => runs.push((t, t)),
            }
        }
        let pad = self.margin_m / speed;
        runs.into_iter()
            .map(|(a, b)| {
                let (a, b) = ((a - pad).max(0.0), b + pad);
                hull_of_shifts(ring, [w[0] * a, w[1] * a], [w[0] * b, w[1] * b])
            })
            .collect()
    }
}

/// The convex hull of `ring` shifted by `d0` and by `d1`.
fn hull_of_shifts(ring: &[[f64; 2]], d0: [f64; 2], d1: [f64; 2]) -> Vec<[f64; 2]> {
    let points: Vec<geo::Point> = ring
        .iter()
        .flat_map(|p| {
            [
                geo::Point::new(p[0] + d0[0], p[1] + d0[1]),
                geo::Point::new(p[0] + d1[0], p[1] + d1[1]),
            ]
        })
        .collect();
    let hull = geo::MultiPoint::new(points).convex_hull();
    let mut out: Vec<[f64; 2]> = hull.exterior().0.iter().map(|c| [c.x, c.y]).collect();
    if out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    out
}

/// `map` with each obstacle grown by `clearance` (m), its top raised as much (up to
/// the grid's top, every layer, without `overfly`); a moving one first swept over
/// the time the UAV takes to pass it. Gives the obstacles as added.
pub(super) fn add_to_map(
    map: &Map,
    obstacles: Vec<CheckedObstacle>,
    clearance: f64,
    overfly: bool,
    moving: &Moving<'_>,
) -> (Map, Vec<UsedObstacle>) {
    let mut new_map = map.clone();
    let wall = map.ceiling() + map.cell_size();
    let used = obstacles
        .into_iter()
        .map(|o| {
            let bases = match o.velocity {
                Some(v) => moving.swept(o.ring.vertices(), v),
                None => vec![o.ring.vertices().to_vec()],
            };
            let inflated: Vec<Vec<[f64; 2]>> = bases
                .iter()
                .filter(|b| b.len() >= 3)
                .flat_map(|b| inflate(b, clearance))
                .collect();
            let top_m = if overfly { o.top_m + clearance } else { wall };
            for ring in &inflated {
                new_map.add_obstacle(Obstacle {
                    polygon: ring.clone(),
                    top_m,
                });
            }
            UsedObstacle {
                index: o.index,
                ring: o.ring.vertices().to_vec(),
                inflated,
                blocker: Blocker::Obstacle,
            }
        })
        .collect();
    (new_map, used)
}

/// The ring as a `geo` polygon.
pub(super) fn polygon_of(ring: &[[f64; 2]]) -> Polygon {
    Polygon::new(
        LineString::from(ring.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
        vec![],
    )
}

/// The polygon grown by `by` metres (its exterior rings); itself when `by` is 0 or
/// the buffer gives nothing.
fn inflate(ring: &[[f64; 2]], by: f64) -> Vec<Vec<[f64; 2]>> {
    if by <= 0.0 {
        return vec![ring.to_vec()];
    }
    let grown: Vec<Vec<[f64; 2]>> = polygon_of(ring)
        .buffer(by)
        .0
        .iter()
        .map(|p| p.exterior().0.iter().map(|c| [c.x, c.y]).collect())
        .filter(|r: &Vec<[f64; 2]>| r.len() >= 3)
        .collect();
    if grown.is_empty() {
        vec![ring.to_vec()]
    } else {
        grown
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(top_m: f64, expires_at: Option<&str>) -> NewObstacle {
        NewObstacle {
            polygon: vec![[10.0, 10.0], [20.0, 10.0], [20.0, 20.0], [10.0, 20.0]],
            top_m,
            expires_at: expires_at.map(String::from),
            velocity_mps: None,
        }
    }

    #[test]
    fn every_invalid_field_is_reported_and_expired_obstacles_are_dropped() {
        let mut crossed = square(50.0, None);
        crossed.polygon.swap(1, 2);
        let obstacles = [
            square(50.0, None),
            square(f64::NAN, Some("tomorrow")),
            square(50.0, Some("2001-01-01T00:00:00Z")),
            crossed,
            square(50.0, Some("2999-01-01T00:00:00Z")),
        ];
        let mut errors = Vec::new();
        let checked = check_obstacles(
            &obstacles,
            &Limits::default(),
            SystemTime::now(),
            &mut errors,
        );
        let pointers: Vec<&str> = errors.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(
            pointers,
            [
                "/obstacles/1/expires_at",
                "/obstacles/1/top_m",
                "/obstacles/3/polygon"
            ]
        );
        let kept: Vec<usize> = checked.iter().map(|o| o.index).collect();
        assert_eq!(kept, [0, 4]);
    }

    #[test]
    fn an_obstacle_grows_by_the_clearance_on_the_map() {
        let map = Map::new(10, 10, 20, 5.0, 0.0, vec![0.0; 100]).unwrap();
        let mut errors = Vec::new();
        let checked = check_obstacles(
            &[square(30.0, None)],
            &Limits::default(),
            SystemTime::now(),
            &mut errors,
        );
        let along = Along::new(vec![[0.0, 0.0], [50.0, 0.0]]);
        let still = Moving {
            along: &along,
            progress: 0.0,
            speed_mps: None,
            margin_m: 0.0,
            step_m: 5.0,
        };
        let (new_map, used) = add_to_map(&map, checked, 7.0, true, &still);
        assert!(errors.is_empty());
        assert_eq!(used[0].ring, square(30.0, None).polygon);
        // The grown square spans x, y in [3, 27] up to 37 m: it reaches the first
        // column, and one layer higher than the square.
        for p in [[2.5, 15.0, 10.0], [15.0, 15.0, 37.5]] {
            assert!(!new_map.is_free_point(p) && map.is_free_point(p), "{p:?}");
        }
        assert!(new_map.is_free_point([32.5, 15.0, 10.0]));
    }
}
