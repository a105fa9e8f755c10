//! The OpenAPI schema of the waypoints a result carries, kept at the wire so the
//! export module stays free of the API's derives.
//!
//! [`Waypoints`] mirrors [`export::waypoints::Waypoints`](crate::export::waypoints::Waypoints)
//! (fields, serde attributes and doc comments, which give the schema its
//! descriptions); the test below checks that both read and write the same JSON.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The simplified path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Waypoints {
    /// The waypoints, [x, y, z] in metres in the local frame (z in the map's vertical
    /// datum); the first and last are the dense path's ends.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub points: Vec<[f64; 3]>,
    /// Index of each waypoint in the dense path.
    pub path_indices: Vec<usize>,
    /// Points of the dense path.
    pub dense_points: usize,
    /// The tolerance used (m).
    pub tolerance_m: f64,
    /// Worst 3D distance of a dense point from the simplified polyline (m), measured
    /// to the segment that replaces it: an upper bound of the distance to the whole
    /// polyline, and never above `tolerance_m`.
    pub max_deviation_m: f64,
    /// Segments between waypoints that are neighbours on the dense path and cross a
    /// blocked cell: the dense path's own step does (the planner guarantees free
    /// points, not free steps), and no simplification can help there. 0 when every
    /// segment is in free space.
    pub blocked_steps: usize,
    /// Ground height under the first waypoint (m, the map's datum): the home position
    /// of the mission files, and the reference of relative altitudes. `None` for an
    /// empty path.
    pub home_ground_m: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::waypoints;

    /// The JSON of `core` reads into the mirror and writes back unchanged.
    fn same_json(core: &waypoints::Waypoints) {
        let json = serde_json::to_value(core).unwrap();
        let mirror: Waypoints = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(serde_json::to_value(mirror).unwrap(), json);
    }

    #[test]
    fn waypoints_schema_has_the_export_json() {
        let mut core = waypoints::Waypoints {
            points: vec![[0.0, 1.0, 2.0], [3.0, 4.0, 5.5]],
            path_indices: vec![0, 9],
            dense_points: 10,
            tolerance_m: 2.5,
            max_deviation_m: 0.75,
            blocked_steps: 1,
            home_ground_m: Some(101.5),
        };
        same_json(&core);
        core.home_ground_m = None;
        same_json(&core);
    }
}
