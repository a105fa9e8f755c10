//! The area to cover: a checked simple polygon in the local frame, from metres or
//! from a GeoJSON Polygon in lon/lat.

use crate::terrain::GeoOrigin;

use super::limits::MAX_COORDINATE_M;
use super::ring::{self_intersection, signed_area};
use super::wire::AreaSpec;
use super::FieldError;

/// A simple polygon in the local frame, checked: ≥ 3 distinct vertices, finite and
/// within ±[`MAX_COORDINATE_M`], no self-intersection, non-zero area, no closing duplicate.
#[derive(Debug, Clone, PartialEq)]
pub struct AreaPolygon(Vec<[f64; 2]>);

impl AreaPolygon {
    /// Check a ring; `pointer` names it in errors.
    pub fn parse(
        points: &[[f64; 2]],
        pointer: &str,
        max_vertices: usize,
    ) -> Result<Self, FieldError> {
        let mut ring: Vec<[f64; 2]> = points.to_vec();
        if ring.len() > max_vertices {
            return Err(FieldError::new(
                pointer,
                format!(
                    "{} vertices, more than the limit of {max_vertices}",
                    ring.len()
                ),
            ));
        }
        if let Some(n) = ring
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(FieldError::new(
                format!("{pointer}/{n}"),
                "coordinates must be finite numbers",
            ));
        }
        if let Some(n) = ring
            .iter()
            .position(|p| p[0].abs() > MAX_COORDINATE_M || p[1].abs() > MAX_COORDINATE_M)
        {
            let p = ring[n];
            return Err(FieldError::new(
                format!("{pointer}/{n}"),
                format!(
                    "vertex ({}, {}) is out of range: coordinates must be within ±{MAX_COORDINATE_M:e} m",
                    short(p[0]),
                    short(p[1])
                ),
            ));
        }
        if ring.len() > 1 && ring.first() == ring.last() {
            ring.pop();
        }
        if ring.len() < 3 {
            let mut distinct = ring.clone();
            distinct.dedup();
            return Err(FieldError::new(
                pointer,
                format!(
                    "a polygon needs at least 3 distinct vertices, got {} ({} given)",
                    distinct.len(),
                    points.len()
                ),
            ));
        }
        let n = ring.len();
        for k in 0..n {
            if ring[k] == ring[(k + 1) % n] {
                return Err(FieldError::new(
                    format!("{pointer}/{}", (k + 1) % n),
                    format!("vertex {} repeats vertex {k}", (k + 1) % n),
                ));
            }
        }
        if let Some((a, b)) = self_intersection(&ring) {
            return Err(FieldError::new(
                pointer,
                format!(
                    "the polygon intersects itself: edge {a}–{} crosses edge {b}–{}",
                    (a + 1) % n,
                    (b + 1) % n
                ),
            ));
        }
        let area = signed_area(&ring);
        let (lo, hi) = crate::terrain::map::bbox(&ring);
        let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if area.abs() <= 1e-9 * size * size {
            return Err(FieldError::new(pointer, "the polygon has zero area"));
        }
        Ok(Self(ring))
    }

    /// The vertices (no closing duplicate), in the given order.
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.0
    }

    /// Unsigned area in m².
    pub fn area(&self) -> f64 {
        signed_area(&self.0).abs()
    }
}

/// The first vertex of a GeoJSON area as an origin, when it is a usable one.
pub(super) fn first_vertex(area: &AreaSpec) -> Option<GeoOrigin> {
    let p = area.coordinates.as_ref()?.first()?.first()?;
    let o = GeoOrigin {
        lon: *p.first()?,
        lat: *p.get(1)?,
    };
    o.is_valid().then_some(o)
}

/// A coordinate in few characters: plain when ordinary, in scientific notation
/// when huge (1e300 written out is 301 digits).
fn short(v: f64) -> String {
    if v.abs() < 1e7 {
        v.to_string()
    } else {
        format!("{v:e}")
    }
}

/// The request's area as a checked polygon; its error is pushed to `errors`.
pub(super) fn parse_area(
    spec: &AreaSpec,
    origin: Option<&GeoOrigin>,
    max_vertices: usize,
    errors: &mut Vec<FieldError>,
) -> Option<AreaPolygon> {
    let parsed = match (&spec.polygon, &spec.kind, &spec.coordinates) {
        (Some(points), None, None) => AreaPolygon::parse(points, "/area/polygon", max_vertices),
        (None, Some(kind), Some(rings)) => geojson_ring(kind, rings, origin).and_then(|local| {
            AreaPolygon::parse(&local, "/area/coordinates/0", max_vertices)
        }),
        _ => Err(FieldError::new(
            "/area",
            "give either polygon ([[x, y], …] in metres) or a GeoJSON Polygon (type and coordinates)",
        )),
    };
    parsed.map_err(|e| errors.push(e)).ok()
}

/// The exterior ring of a GeoJSON Polygon, in the local frame of `origin`.
fn geojson_ring(
    kind: &str,
    rings: &[Vec<Vec<f64>>],
    origin: Option<&GeoOrigin>,
) -> Result<Vec<[f64; 2]>, FieldError> {
    if kind != "Polygon" {
        return Err(FieldError::new(
            "/area/type",
            format!("expected \"Polygon\", got {kind:?}"),
        ));
    }
    let Some(origin) = origin else {
        return Err(FieldError::new(
            "/map/origin",
            "a GeoJSON area (lon/lat) needs map.origin",
        ));
    };
    let Some(ring) = rings.first() else {
        return Err(FieldError::new(
            "/area/coordinates",
            "a Polygon needs its exterior ring",
        ));
    };
    super::no_fly::lonlat_ring(ring, origin, "/area/coordinates/0")
}

/// The pointer of the area's vertex `n`, as the request gave it.
pub(super) fn vertex_pointer(area: &AreaSpec, n: usize) -> String {
    if area.polygon.is_some() {
        format!("/area/polygon/{n}")
    } else {
        format!("/area/coordinates/0/{n}")
    }
}

#[cfg(test)]
mod tests {
    use crate::request::{flat, from_json, Limits, PlanRequest};
    use crate::terrain::GeoOrigin;

    #[test]
    fn a_geojson_area_is_converted_with_the_origin() {
        let mut v = flat();
        v["map"]["origin"] = serde_json::json!({"lat": 40.0, "lon": -3.0});
        let o = GeoOrigin {
            lat: 40.0,
            lon: -3.0,
        };
        let ring: Vec<Vec<f64>> = [
            [40.0, 40.0],
            [160.0, 40.0],
            [160.0, 110.0],
            [40.0, 110.0],
            [40.0, 40.0],
        ]
        .iter()
        .map(|p| o.to_lon_lat(p[0], p[1]).to_vec())
        .collect();
        v["area"] = serde_json::json!({"type": "Polygon", "coordinates": [ring]});
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        let p = req.parse(&Limits::default()).unwrap();
        assert!((p.area.area() - 8400.0).abs() < 1e-3, "{}", p.area.area());
    }
}
