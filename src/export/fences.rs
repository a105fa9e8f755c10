//! What the exports draw of a plan's holes and no-fly zones, in the local frame:
//! the zones grown by their margin (the exclusion geofences), the inclusion fence,
//! and the uncovered parts as polygons with holes.
//!
//! The inclusion fence is the area's ring when the whole mission (path, transit
//! legs, home) lies in it, else the convex hull of the area and the mission: a
//! fence the mission itself breaches would stop it.

use ::geojson::{Feature, GeometryValue};
use serde_json::json;

use super::geojson::feature;
use crate::geometry::inside_ring;
use crate::plan::PlanResult;
use crate::terrain::GeoOrigin;

/// A polygon: its exterior ring and its holes, [x, y] in metres, no closing vertex.
pub type Rings = Vec<Vec<[f64; 2]>>;

/// The exclusion fences: each zone's rings grown by its margin, in the request's
/// order; empty without zones.
pub fn exclusion_rings(r: &PlanResult) -> Vec<Vec<[f64; 2]>> {
    r.exclusions
        .iter()
        .flat_map(|e| e.zones.iter().flat_map(|z| z.outline.iter().cloned()))
        .collect()
}

/// The inclusion fence with holes or zones, `None` without.
pub fn inclusion_ring(r: &PlanResult) -> Option<Vec<[f64; 2]>> {
    r.exclusions.as_ref()?;
    let xy = |l: &[[f64; 3]]| l.iter().map(|p| [p[0], p[1]]).collect::<Vec<_>>();
    let mut lines = vec![xy(&r.path), xy(&r.waypoints.points)];
    if let Some(t) = &r.transit {
        lines.push(vec![[t.home[0], t.home[1]]]);
        for l in [&t.out, &t.back, &t.out_waypoints, &t.back_waypoints] {
            lines.push(xy(l));
        }
    }
    if lines.iter().all(|l| inside_all(&r.area, l)) {
        return Some(r.area.clone());
    }
    let mut points: Vec<[f64; 2]> = lines.concat();
    points.extend_from_slice(&r.area);
    Some(convex_hull(points))
}

/// Whether every point and every segment between consecutive points lies in the
/// ring (on the boundary counts as in).
fn inside_all(ring: &[[f64; 2]], points: &[[f64; 2]]) -> bool {
    let on_or_in = |p: [f64; 2]| inside_ring(ring, p) || boundary_distance(ring, p) < 1e-6;
    let n = ring.len();
    points.iter().all(|&p| on_or_in(p))
        && points
            .windows(2)
            .all(|w| (0..n).all(|k| !proper_cross(w[0], w[1], ring[k], ring[(k + 1) % n])))
}

/// The shoelace area: positive counter-clockwise (m²).
fn signed_area(ring: &[[f64; 2]]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|k| {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Whether segments a–b and p–q cross at a point interior to both.
fn proper_cross(a: [f64; 2], b: [f64; 2], p: [f64; 2], q: [f64; 2]) -> bool {
    let (d1, d2) = (cross(p, q, a), cross(p, q, b));
    let (d3, d4) = (cross(a, b, p), cross(a, b, q));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

fn boundary_distance(ring: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|k| {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Andrew's monotone chain, counter-clockwise, collinear points dropped.
fn convex_hull(mut points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * points.len());
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in ordered {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The uncovered parts as polygons: the report's even-odd rings, each ring at an
/// even depth (inside an even number of others) an exterior, each at an odd depth a
/// hole of the exterior that holds it most closely.
pub fn uncovered_polygons(r: &PlanResult) -> Vec<Rings> {
    let Some(e) = &r.exclusions else {
        return Vec::new();
    };
    let rings = &e.uncovered;
    let holders = |k: usize| -> Vec<usize> {
        (0..rings.len())
            .filter(|&j| j != k && rings[k].first().is_some_and(|&p| inside_ring(&rings[j], p)))
            .collect()
    };
    let depth: Vec<Vec<usize>> = (0..rings.len()).map(holders).collect();
    let mut polygons: Vec<(usize, Rings)> = (0..rings.len())
        .filter(|&k| depth[k].len() % 2 == 0)
        .map(|k| (k, vec![rings[k].clone()]))
        .collect();
    for k in (0..rings.len()).filter(|&k| depth[k].len() % 2 == 1) {
        // The closest holder is the one held by all the others.
        let holder = depth[k].iter().copied().max_by_key(|&j| depth[j].len());
        if let Some(p) = polygons.iter_mut().find(|p| Some(p.0) == holder) {
            p.1.push(rings[k].clone());
        }
    }
    polygons.into_iter().map(|p| p.1).collect()
}

/// A closed ring of [lon, lat] (RFC 7946: exteriors counter-clockwise, holes
/// clockwise).
fn lon_lat_ring(origin: &GeoOrigin, ring: &[[f64; 2]], exterior: bool) -> Vec<Vec<f64>> {
    let mut ring = ring.to_vec();
    if (signed_area(&ring) < 0.0) == exterior {
        ring.reverse();
    }
    if let Some(&first) = ring.first() {
        ring.push(first);
    }
    ring.iter()
        .map(|p| origin.to_lon_lat(p[0], p[1]).to_vec())
        .collect()
}

/// GeoJSON features of the holes (role `hole`), the zones (role `no_fly`, with
/// `margin_m`), the zones grown by their margin (role `no_fly_margin`) and the
/// uncovered parts (role `uncovered`, with `area_m2`), all Polygons.
pub fn geojson_features(origin: &GeoOrigin, r: &PlanResult) -> Vec<Feature> {
    let Some(e) = &r.exclusions else {
        return Vec::new();
    };
    let polygon = |rings: &[Vec<[f64; 2]>]| {
        GeometryValue::new_polygon(
            rings
                .iter()
                .enumerate()
                .map(|(k, ring)| lon_lat_ring(origin, ring, k == 0))
                .collect::<Vec<_>>(),
        )
    };
    let mut out = Vec::new();
    for (n, h) in e.hole_rings.iter().enumerate() {
        out.push(feature(
            polygon(std::slice::from_ref(h)),
            "hole",
            json!({ "hole": n }),
        ));
    }
    for (n, z) in e.zones.iter().enumerate() {
        let ring = std::slice::from_ref(&z.polygon);
        let extra = json!({ "zone": n, "margin_m": z.margin_m });
        out.push(feature(polygon(ring), "no_fly", extra.clone()));
        for o in &z.outline {
            let grown = polygon(std::slice::from_ref(o));
            out.push(feature(grown, "no_fly_margin", extra.clone()));
        }
    }
    for rings in uncovered_polygons(r) {
        let area_m2: f64 = rings
            .iter()
            .enumerate()
            .map(|(k, ring)| {
                let a = signed_area(ring).abs();
                if k == 0 {
                    a
                } else {
                    -a
                }
            })
            .sum();
        out.push(feature(
            polygon(&rings),
            "uncovered",
            json!({ "area_m2": area_m2 }),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_square_and_its_centre_is_the_square() {
        let hull = convex_hull(vec![
            [0.0, 0.0],
            [2.0, 0.0],
            [1.0, 1.0],
            [2.0, 2.0],
            [0.0, 2.0],
        ]);
        assert_eq!(hull, vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]);
    }

    #[test]
    fn a_segment_across_a_notch_is_not_inside() {
        let u = [
            [0.0, 0.0],
            [3.0, 0.0],
            [3.0, 3.0],
            [2.0, 3.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [0.0, 3.0],
        ];
        assert!(inside_all(&u, &[[0.5, 0.5], [2.5, 0.5]]));
        assert!(!inside_all(&u, &[[0.5, 2.5], [2.5, 2.5]]));
        assert!(inside_all(&u, &[[0.0, 0.0], [3.0, 0.0]]));
    }
}
