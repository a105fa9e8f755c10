//! Obstacles as a request gives them, checked: at most the deployment's number, each
//! a simple polygon under a finite top. The plan's `map.obstacles` and a replan's
//! new `obstacles` are checked by the same function.

use crate::terrain::Obstacle;

use super::area::AreaPolygon;
use super::limits::Limits;
use super::FieldError;

/// What a request says of one obstacle: a ring in the local frame (m) and the
/// absolute height of its top (m, the map's datum).
pub trait ObstacleSpec {
    /// The ring's vertices.
    fn polygon(&self) -> &[[f64; 2]];
    /// The top.
    fn top_m(&self) -> f64;
}

impl ObstacleSpec for Obstacle {
    fn polygon(&self) -> &[[f64; 2]] {
        &self.polygon
    }

    fn top_m(&self) -> f64 {
        self.top_m
    }
}

/// Check `obstacles`, the array at pointer `at` (e.g. `/map/obstacles`): every
/// error is pushed to `errors`, named `{at}` for too many obstacles and
/// `{at}/{n}/top_m` or `{at}/{n}/polygon…` for obstacle `n`. The good ones come
/// back with their index, their ring checked (closing vertex dropped).
///
/// ```
/// use fm2cover::request::{check_obstacles, Limits};
/// use fm2cover::terrain::Obstacle;
/// let tower = Obstacle { polygon: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]], top_m: 50.0 };
/// let flat = Obstacle { polygon: vec![[0.0, 0.0], [10.0, 0.0]], top_m: 50.0 };
/// let mut errors = Vec::new();
/// let good = check_obstacles(&[tower, flat], "/obstacles", &Limits::default(), &mut errors);
/// assert_eq!(good.len(), 1);
/// assert_eq!(errors[0].pointer, "/obstacles/1/polygon");
/// ```
pub fn check_obstacles<O: ObstacleSpec>(
    obstacles: &[O],
    at: &str,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> Vec<(usize, Obstacle)> {
    if obstacles.len() > limits.max_obstacles {
        errors.push(FieldError::new(
            at,
            format!(
                "{} obstacles, more than the limit of {}",
                obstacles.len(),
                limits.max_obstacles
            ),
        ));
        return Vec::new();
    }
    let mut good = Vec::with_capacity(obstacles.len());
    for (n, o) in obstacles.iter().enumerate() {
        let at = format!("{at}/{n}");
        if !o.top_m().is_finite() {
            errors.push(FieldError::new(
                format!("{at}/top_m"),
                "must be a finite number",
            ));
            continue;
        }
        match AreaPolygon::parse(o.polygon(), &format!("{at}/polygon"), limits.max_vertices) {
            Ok(ring) => good.push((
                n,
                Obstacle {
                    polygon: ring.vertices().to_vec(),
                    top_m: o.top_m(),
                },
            )),
            Err(e) => errors.push(e),
        }
    }
    good
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(top_m: f64) -> Obstacle {
        Obstacle {
            polygon: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]],
            top_m,
        }
    }

    #[test]
    fn each_bad_obstacle_is_named_and_the_good_ones_kept_with_their_index() {
        let mut errors = Vec::new();
        let good = check_obstacles(
            &[square(f64::NAN), square(30.0)],
            "/map/obstacles",
            &Limits::default(),
            &mut errors,
        );
        assert_eq!(good.len(), 1);
        assert_eq!(good[0].0, 1);
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].pointer, "/map/obstacles/0/top_m");
    }

    #[test]
    fn more_obstacles_than_the_limit_is_one_error_at_the_array() {
        let limits = Limits {
            max_obstacles: 1,
            ..Limits::default()
        };
        let mut errors = Vec::new();
        let good = check_obstacles(
            &[square(30.0), square(40.0)],
            "/obstacles",
            &limits,
            &mut errors,
        );
        assert!(good.is_empty());
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].pointer, "/obstacles");
    }
}
