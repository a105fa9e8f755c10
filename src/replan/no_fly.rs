//! No-fly zones in a replan: walls at every height on the new map, grown by their
//! margin and half a cell more, and the new path checked never to enter one.

use super::obstacles::{Blocker, UsedObstacle};
use crate::plan::{Infeasible, PlanError};
use crate::request::{parse_no_fly, FieldError, Limits, NoFlySpec, NoFlyZone};
use crate::terrain::{Map, Obstacle};

/// The request's `no_fly`, checked as a plan's (margin one cell by default).
pub(super) fn parse(
    specs: &[NoFlySpec],
    map: &Map,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> Option<Vec<NoFlyZone>> {
    parse_no_fly(
        specs,
        map.origin(),
        "/no_fly",
        map.cell_size(),
        limits.max_vertices,
        errors,
    )
}

/// Each zone on `map` up to the grid's top, grown by its margin and half a cell: a
/// path's steps (at most half a cell) between points of free columns then stay out of
/// the zone and its margin. Gives the zones as obstacles the replan flies around.
pub(super) fn add_to_map(map: &mut Map, zones: &[NoFlyZone]) -> Vec<UsedObstacle> {
    let wall = map.ceiling() + map.cell_size();
    let extra = 0.5 * map.cell_size();
    zones
        .iter()
        .enumerate()
        .map(|(index, zone)| {
            let inflated = zone.grown(extra);
            for ring in &inflated {
                map.add_obstacle(Obstacle {
                    polygon: ring.clone(),
                    top_m: wall,
                });
            }
            UsedObstacle {
                index,
                ring: zone.ring().to_vec(),
                inflated,
                blocker: Blocker::NoFly,
            }
        })
        .collect()
}

/// The first zone the path enters (exactly, segment by segment), as the 422 that
/// names it; `limit_m` is the detour window's.
pub(super) fn check_path(
    zones: &[NoFlyZone],
    path: &[[f64; 3]],
    limit_m: f64,
) -> Result<(), PlanError> {
    let xy: Vec<[f64; 2]> = path.iter().map(|p| [p[0], p[1]]).collect();
    for (index, zone) in zones.iter().enumerate() {
        if let Some(k) = zone.polyline_enters(&xy) {
            return Err(Infeasible::NoDetour {
                what: "no-fly zone",
                field: "no_fly",
                index,
                limit_m,
                x: xy[k][0],
                y: xy[k][1],
            }
            .into());
        }
    }
    Ok(())
}
