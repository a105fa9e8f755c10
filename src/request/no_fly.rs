//! No-fly zones (`no_fly`, top level): polygons the UAV never enters at any height,
//! each grown by a margin. Parsed from metres or from GeoJSON in lon/lat, checked
//! like the area's ring, and tested exactly against points and segments.
//!
//! A plan's `no_fly` and a replan's are read by the same [`parse_no_fly`].

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::geometry::inside_ring;
use crate::terrain::GeoOrigin;

use super::area::AreaPolygon;
use super::limits::{MAX_COORDINATE_M, MAX_RINGS};
use super::FieldError;

/// One no-fly zone as a request gives it: `polygon` in metres, or a GeoJSON Polygon
/// (`type` and `coordinates`, lon/lat, needs `map.origin`), and a margin.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NoFlySpec {
    /// Vertices [x, y] in metres, either orientation, closing vertex optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// `"Polygon"` for a GeoJSON geometry.
    #[serde(default, rename = "type", skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// GeoJSON rings of [lon, lat]: one ring, the zone's boundary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coordinates: Option<Vec<Vec<Vec<f64>>>>,
    /// Distance (m) kept from the zone, in [0, 10000] (default one planning cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_m: Option<f64>,
}

/// Largest margin of a no-fly zone (m).
pub const MAX_MARGIN_M: f64 = 10_000.0;

/// A checked no-fly zone: a simple ring in the local frame and the distance kept from
/// it. A point is forbidden when it lies inside the ring or closer than `margin_m` to
/// its boundary.
#[derive(Debug, Clone, PartialEq)]
pub struct NoFlyZone {
    ring: Vec<[f64; 2]>,
    margin_m: f64,
}

impl NoFlyZone {
    /// A zone from a checked ring and a margin (m, finite, ≥ 0).
    pub fn new(ring: AreaPolygon, margin_m: f64) -> Self {
        Self {
            ring: ring.vertices().to_vec(),
            margin_m,
        }
    }

    /// The ring's vertices (no closing duplicate).
    pub fn ring(&self) -> &[[f64; 2]] {
        &self.ring
    }

    /// The distance kept from the ring (m).
    pub fn margin_m(&self) -> f64 {
        self.margin_m
    }

    /// Distance (m) from `p` to the ring's boundary.
    pub fn boundary_distance(&self, p: [f64; 2]) -> f64 {
        let n = self.ring.len();
        (0..n)
            .map(|k| point_segment(p, self.ring[k], self.ring[(k + 1) % n]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether `p` is forbidden: inside the ring or within the margin of it.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        inside_ring(&self.ring, p) || self.boundary_distance(p) < self.margin_m
    }

    /// Whether any point of the segment a–b is forbidden, exactly: an end inside the
    /// ring, a crossing of its boundary, or a closest approach below the margin.
    pub fn segment_enters(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        if self.contains(a) || self.contains(b) {
            return true;
        }
        let n = self.ring.len();
        (0..n).any(|k| {
            let (p, q) = (self.ring[k], self.ring[(k + 1) % n]);
            segments_cross(a, b, p, q) || segment_segment(a, b, p, q) < self.margin_m
        })
    }

    /// The first segment (index of its start) of `line` that enters the zone; a
    /// one-point line is tested as a point.
    pub fn polyline_enters(&self, line: &[[f64; 2]]) -> Option<usize> {
        match line {
            [] => None,
            [p] => self.contains(*p).then_some(0),
            _ => line
                .windows(2)
                .position(|w| self.segment_enters(w[0], w[1])),
        }
    }

    /// Polygons whose union holds every forbidden point with `extra_m` more to spare:
    /// the ring, each edge swept by ±r and each vertex's 16-gon circumscribing the
    /// circle of radius r (r = margin + extra), unioned; holes of the union are
    /// filled (they are shut in by the zone). With r = 0, the ring.
    pub fn grown(&self, extra_m: f64) -> Vec<Vec<[f64; 2]>> {
        use geo::{Coord, LineString, MultiPolygon, Polygon};
        let r = (self.margin_m + extra_m.max(0.0)) * (1.0 + 1e-9) + 1e-9;
        if self.margin_m + extra_m <= 0.0 {
            return vec![self.ring.clone()];
        }
        // Every part counter-clockwise: the union's fill rule counts windings.
        let poly = |mut pts: Vec<[f64; 2]>| {
            if super::ring::signed_area(&pts) < 0.0 {
                pts.reverse();
            }
            Polygon::new(
                LineString::from(pts.into_iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
                vec![],
            )
        };
        let n = self.ring.len();
        let sides = 16;
        let rv = r / (std::f64::consts::PI / sides as f64).cos();
        let mut parts = vec![poly(self.ring.clone())];
        for k in 0..n {
            let (a, b) = (self.ring[k], self.ring[(k + 1) % n]);
            let l = (b[0] - a[0]).hypot(b[1] - a[1]);
            let (nx, ny) = (-(b[1] - a[1]) / l * r, (b[0] - a[0]) / l * r);
            parts.push(poly(vec![
                [a[0] + nx, a[1] + ny],
                [b[0] + nx, b[1] + ny],
                [b[0] - nx, b[1] - ny],
                [a[0] - nx, a[1] - ny],
            ]));
            parts.push(poly(
                (0..sides)
                    .map(|s| {
                        let t = std::f64::consts::TAU * s as f64 / sides as f64;
                        [a[0] + rv * t.cos(), a[1] + rv * t.sin()]
                    })
                    .collect(),
            ));
        }
        let union: MultiPolygon = geo::unary_union(&parts);
        union
            .0
            .iter()
            .map(|p| {
                let c: &[Coord] = &p.exterior().0;
                let mut ring: Vec<[f64; 2]> = c.iter().map(|c| [c.x, c.y]).collect();
                if ring.len() > 1 && ring.first() == ring.last() {
                    ring.pop();
                }
                ring
            })
            .collect()
    }
}

/// Distance from `p` to the segment a–b.
fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * d[0]).hypot(p[1] - a[1] - t * d[1])
}

/// Distance between two segments that do not cross: the least of the four
/// end-to-segment distances.
fn segment_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2], q: [f64; 2]) -> f64 {
    point_segment(a, p, q)
        .min(point_segment(b, p, q))
        .min(point_segment(p, a, b))
        .min(point_segment(q, a, b))
}

/// Whether segments a–b and p–q share a point (touching included).
fn segments_cross(a: [f64; 2], b: [f64; 2], p: [f64; 2], q: [f64; 2]) -> bool {
    let orient = |o: [f64; 2], u: [f64; 2], v: [f64; 2]| {
        let c = (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0]);
        c.partial_cmp(&0.0).map_or(0, |o| o as i8)
    };
    let (d1, d2) = (orient(p, q, a), orient(p, q, b));
    let (d3, d4) = (orient(a, b, p), orient(a, b, q));
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    let on = |o: [f64; 2], u: [f64; 2], v: [f64; 2]| {
        v[0] >= o[0].min(u[0])
            && v[0] <= o[0].max(u[0])
            && v[1] >= o[1].min(u[1])
            && v[1] <= o[1].max(u[1])
    };
    (d1 == 0 && on(p, q, a))
        || (d2 == 0 && on(p, q, b))
        || (d3 == 0 && on(a, b, p))
        || (d4 == 0 && on(a, b, q))
}

/// A GeoJSON Polygon's single ring in the local frame of `origin`; `at` points at
/// the geometry (its `type`, `coordinates`).
pub(super) fn geojson_single_ring(
    kind: &str,
    rings: &[Vec<Vec<f64>>],
    origin: Option<&GeoOrigin>,
    at: &str,
) -> Result<Vec<[f64; 2]>, FieldError> {
    if kind != "Polygon" {
        return Err(FieldError::new(
            format!("{at}/type"),
            format!("expected \"Polygon\", got {kind:?}"),
        ));
    }
    let Some(origin) = origin else {
        return Err(FieldError::new(
            "/map/origin",
            "a GeoJSON polygon (lon/lat) needs map.origin",
        ));
    };
    let [ring] = rings else {
        return Err(FieldError::new(
            format!("{at}/coordinates"),
            format!(
                "exactly one ring (the zone's boundary) is supported, got {}",
                rings.len()
            ),
        ));
    };
    lonlat_ring(ring, origin, &format!("{at}/coordinates/0"))
}

/// A ring of [lon, lat] positions in the local frame of `origin`; `at` points at it.
pub(super) fn lonlat_ring(
    ring: &[Vec<f64>],
    origin: &GeoOrigin,
    at: &str,
) -> Result<Vec<[f64; 2]>, FieldError> {
    ring.iter()
        .enumerate()
        .map(|(n, pos)| {
            let ok = pos.len() >= 2
                && pos.iter().all(|v| v.is_finite())
                && pos[0].abs() <= 180.0
                && pos[1].abs() <= 90.0;
            if ok {
                Ok(origin.to_local(pos[0], pos[1]))
            } else {
                Err(FieldError::new(
                    format!("{at}/{n}"),
                    "a position is [lon, lat] with lon in ±180 and lat in ±90",
                ))
            }
        })
        .collect()
}

/// Check the zones of the array at pointer `at` (`/no_fly`): every error is pushed
/// to `errors`, named `{at}` for too many zones and `{at}/{n}/…` for zone `n`.
/// `default_margin_m` is the margin of a zone that gives none (one planning cell).
/// `None` when any zone is invalid; otherwise the zones in the request's order.
///
/// ```
/// use fm2cover::request::{parse_no_fly, NoFlySpec};
/// let square = NoFlySpec {
///     polygon: Some(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]),
///     ..NoFlySpec::default()
/// };
/// let mut errors = Vec::new();
/// let zones = parse_no_fly(&[square], None, "/no_fly", 2.0, 10_000, &mut errors).unwrap();
/// assert!(zones[0].contains([11.0, 5.0]) && !zones[0].contains([12.5, 5.0]));
/// assert!(zones[0].segment_enters([-5.0, -5.0], [15.0, -1.0]));
/// ```
pub fn parse_no_fly(
    specs: &[NoFlySpec],
    origin: Option<&GeoOrigin>,
    at: &str,
    default_margin_m: f64,
    max_vertices: usize,
    errors: &mut Vec<FieldError>,
) -> Option<Vec<NoFlyZone>> {
    if specs.len() > MAX_RINGS {
        errors.push(FieldError::new(
            at,
            format!(
                "{} no-fly zones, more than the limit of {MAX_RINGS}",
                specs.len()
            ),
        ));
        return None;
    }
    let before = errors.len();
    let mut zones = Vec::with_capacity(specs.len());
    for (n, spec) in specs.iter().enumerate() {
        let at = format!("{at}/{n}");
        let margin_m = spec.margin_m.unwrap_or(default_margin_m);
        if !(margin_m.is_finite() && (0.0..=MAX_MARGIN_M).contains(&margin_m)) {
            errors.push(FieldError::new(
                format!("{at}/margin_m"),
                format!("must be a number of metres from 0 to {MAX_MARGIN_M}, got {margin_m}"),
            ));
        }
        let ring = match (&spec.polygon, &spec.kind, &spec.coordinates) {
            (Some(points), None, None) => {
                AreaPolygon::parse(points, &format!("{at}/polygon"), max_vertices)
            }
            (None, Some(kind), Some(rings)) => geojson_single_ring(kind, rings, origin, &at)
                .and_then(|local| {
                    AreaPolygon::parse(&local, &format!("{at}/coordinates/0"), max_vertices)
                }),
            _ => Err(FieldError::new(
                at.clone(),
                "give either polygon ([[x, y], …] in metres) or a GeoJSON Polygon (type and coordinates)",
            )),
        };
        match ring {
            Ok(ring) => zones.push(NoFlyZone::new(ring, margin_m)),
            Err(e) => errors.push(e),
        }
    }
    (errors.len() == before).then_some(zones)
}

/// Push an error at `{at}/{n}` for each zone `n` that holds `p` (within its margin);
/// `what` names the point, e.g. `params.home`.
pub fn check_clear_of(
    zones: &[NoFlyZone],
    p: [f64; 2],
    at: &str,
    what: &str,
    errors: &mut Vec<FieldError>,
) {
    debug_assert!(p.iter().all(|v| v.abs() <= MAX_COORDINATE_M));
    for (n, z) in zones.iter().enumerate() {
        if z.contains(p) {
            errors.push(FieldError::new(
                format!("{at}/{n}"),
                format!(
                    "the zone (with its margin of {} m) covers {what} at ({:.1}, {:.1})",
                    z.margin_m, p[0], p[1]
                ),
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::request::{flat, from_json, Limits, PlanRequest};

    fn square(x: f64, y: f64, s: f64) -> Vec<[f64; 2]> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    fn zone(ring: Vec<[f64; 2]>, margin_m: f64) -> NoFlyZone {
        NoFlyZone::new(AreaPolygon::parse(&ring, "", 100).unwrap(), margin_m)
    }

    #[test]
    fn a_point_is_forbidden_inside_the_ring_and_within_its_margin_only() {
        let z = zone(square(0.0, 0.0, 10.0), 3.0);
        assert!(z.contains([5.0, 5.0]));
        assert!(z.contains([12.9, 5.0]));
        assert!(!z.contains([13.1, 5.0]));
        // Past a corner the margin is a circle: (12, 12) is 2.83 m away.
        assert!(z.contains([12.0, 12.0]));
        assert!(!z.contains([12.2, 12.2]));
    }

    #[test]
    fn a_segment_between_two_free_points_can_still_cross_the_zone() {
        let z = zone(square(0.0, 0.0, 10.0), 0.0);
        assert!(z.segment_enters([-5.0, 5.0], [15.0, 5.0]));
        assert!(!z.segment_enters([-5.0, 11.0], [15.0, 11.0]));
        let m = zone(square(0.0, 0.0, 10.0), 2.0);
        assert!(m.segment_enters([-5.0, 11.0], [15.0, 11.0]));
        assert!(!m.segment_enters([-5.0, 12.5], [15.0, 12.5]));
        assert_eq!(
            m.polyline_enters(&[[20.0, 20.0], [20.0, -20.0], [-5.0, 5.0]]),
            Some(1)
        );
    }

    #[test]
    fn the_grown_zone_holds_every_point_within_the_margin() {
        let ring = vec![
            [0.0, 0.0],
            [40.0, 0.0],
            [40.0, 30.0],
            [20.0, 10.0],
            [0.0, 30.0],
        ];
        let z = zone(ring, 5.0);
        let grown = z.grown(1.0);
        assert_eq!(grown.len(), 1);
        for i in -20..=60 {
            for j in -20..=50 {
                let p = [i as f64, j as f64];
                let (d, inside) = (z.boundary_distance(p), inside_ring(z.ring(), p));
                if inside || d < 6.0 {
                    assert!(inside_ring(&grown[0], p), "{p:?} at {d}");
                }
                // …and little more: 16-gon corners reach r / cos(π/16) ≈ 1.02 r.
                if !inside && d > 6.0 * 1.02 + 1e-6 {
                    assert!(!inside_ring(&grown[0], p), "{p:?} at {d}");
                }
            }
        }
    }

    #[test]
    fn zones_parse_from_metres_and_geojson_with_the_default_margin() {
        let o = GeoOrigin {
            lat: 40.0,
            lon: -3.0,
        };
        let geo: Vec<Vec<f64>> = square(50.0, 50.0, 20.0)
            .iter()
            .map(|p| o.to_lon_lat(p[0], p[1]).to_vec())
            .collect();
        let specs = [
            NoFlySpec {
                polygon: Some(square(0.0, 0.0, 10.0)),
                margin_m: Some(0.0),
                ..NoFlySpec::default()
            },
            NoFlySpec {
                kind: Some("Polygon".into()),
                coordinates: Some(vec![geo]),
                ..NoFlySpec::default()
            },
        ];
        let mut errors = Vec::new();
        let zones = parse_no_fly(&specs, Some(&o), "/no_fly", 2.5, 100, &mut errors).unwrap();
        assert_eq!(zones[0].margin_m(), 0.0);
        assert_eq!(zones[1].margin_m(), 2.5);
        assert!(
            (zones[1].ring()[2][0] - 70.0).abs() < 1e-3,
            "{:?}",
            zones[1].ring()
        );
    }

    #[test]
    fn every_bad_zone_is_named_by_its_pointer() {
        let bad = [
            NoFlySpec {
                polygon: Some(vec![[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]]),
                ..NoFlySpec::default()
            },
            NoFlySpec {
                polygon: Some(vec![[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]),
                margin_m: Some(-1.0),
                ..NoFlySpec::default()
            },
            NoFlySpec {
                polygon: Some(vec![[0.0, 0.0], [5.0, 5.0], [10.0, 10.0]]),
                ..NoFlySpec::default()
            },
            NoFlySpec::default(),
            NoFlySpec {
                kind: Some("Polygon".into()),
                coordinates: Some(vec![vec![vec![0.0, 0.0]; 4]]),
                ..NoFlySpec::default()
            },
        ];
        let mut errors = Vec::new();
        assert!(parse_no_fly(&bad, None, "/no_fly", 1.0, 100, &mut errors).is_none());
        let got: Vec<(&str, bool)> = errors
            .iter()
            .map(|e| (e.pointer.as_str(), !e.message.is_empty()))
            .collect();
        let pointers: Vec<&str> = got.iter().map(|g| g.0).collect();
        assert_eq!(
            pointers,
            [
                "/no_fly/0/polygon",
                "/no_fly/1/margin_m",
                "/no_fly/1/polygon",
                "/no_fly/2/polygon",
                "/no_fly/3",
                "/map/origin",
            ],
            "{errors:?}"
        );
        assert!(errors[0].message.contains("intersects itself"));
        // A flat ring doubles back on itself: refused as self-intersecting.
        assert!(
            errors[3].message.contains("intersects itself"),
            "{errors:?}"
        );
        let many = vec![NoFlySpec::default(); MAX_RINGS + 1];
        let mut errors = Vec::new();
        assert!(parse_no_fly(&many, None, "/no_fly", 1.0, 100, &mut errors).is_none());
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].pointer, "/no_fly");
    }

    #[test]
    fn a_request_carries_its_zones_and_refuses_one_over_home() {
        let mut v = flat();
        v["no_fly"] = serde_json::json!([{"polygon": [[90, 60], [110, 60], [110, 80], [90, 80]]}]);
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        let m = req.parse(&Limits::default()).unwrap();
        // The default margin: one planning cell (10 m cells, 50 m bands: not refined).
        assert_eq!(m.no_fly.len(), 1);
        assert_eq!(m.no_fly[0].margin_m(), 10.0);
        v["params"]["home"] = serde_json::json!([115, 70]);
        let e = crate::request::errors_of(v);
        assert_eq!(e.len(), 1, "{e:?}");
        assert_eq!(e[0].pointer, "/no_fly/0");
        assert!(e[0].message.contains("params.home"), "{e:?}");
    }
}
