//! The new obstacles: checked, expired ones dropped, and grown by the clearance onto
//! the plan's map.

use std::time::SystemTime;

use geo::{Buffer, LineString, Polygon};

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
    /// Its polygon grown by the clearance: one ring or more.
    pub inflated: Vec<Vec<[f64; 2]>>,
}

/// `map` with each obstacle grown by `clearance` (m), its top raised as much; and
/// the obstacles as added.
pub(super) fn add_to_map(
    map: &Map,
    obstacles: Vec<CheckedObstacle>,
    clearance: f64,
) -> (Map, Vec<UsedObstacle>) {
    let mut new_map = map.clone();
    let used = obstacles
        .into_iter()
        .map(|o| {
            let inflated = inflate(o.ring.vertices(), clearance);
            for ring in &inflated {
                new_map.add_obstacle(Obstacle {
                    polygon: ring.clone(),
                    top_m: o.top_m + clearance,
                });
            }
            UsedObstacle {
                index: o.index,
                ring: o.ring.vertices().to_vec(),
                inflated,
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
        let (new_map, used) = add_to_map(&map, checked, 7.0);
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
