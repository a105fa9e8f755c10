//! The area's holes (`area.holes` in metres, or a GeoJSON Polygon's interior rings):
//! parts not to cover, which may be flown over. Each is a checked ring inside the
//! outer one; holes may touch the outer ring and each other but not cross them, and
//! together they must leave something to cover.

use geo::{Area, BooleanOps, Intersects, MultiPolygon, Polygon, Relate};

use crate::coverage::cells::geo_polygon;

use crate::terrain::GeoOrigin;

use super::area::AreaPolygon;
use super::limits::MAX_RINGS;
use super::wire::AreaSpec;
use super::FieldError;

/// The pointer of hole `n` as the request gave it.
fn hole_pointer(spec: &AreaSpec, n: usize) -> String {
    if spec.holes.is_some() {
        format!("/area/holes/{n}")
    } else {
        format!("/area/coordinates/{}", n + 1)
    }
}

/// A ring and the pointer that names it.
type PointedRing = (String, Vec<[f64; 2]>);

/// The holes' rings in the local frame, unchecked, or the error of their form.
fn hole_rings(spec: &AreaSpec, origin: Option<&GeoOrigin>) -> Result<Vec<PointedRing>, FieldError> {
    match (&spec.holes, &spec.coordinates) {
        (Some(_), Some(_)) => Err(FieldError::new(
            "/area/holes",
            "a GeoJSON area gives its holes as interior rings, not as holes",
        )),
        (Some(holes), None) => Ok(holes
            .iter()
            .enumerate()
            .map(|(n, h)| (hole_pointer(spec, n), h.clone()))
            .collect()),
        (None, Some(rings)) if rings.len() > 1 => {
            let Some(origin) = origin else {
                return Ok(Vec::new()); // the exterior's own error says map.origin
            };
            rings[1..]
                .iter()
                .enumerate()
                .map(|(n, r)| {
                    let at = hole_pointer(spec, n);
                    super::no_fly::lonlat_ring(r, origin, &at).map(|l| (at, l))
                })
                .collect()
        }
        _ => Ok(Vec::new()),
    }
}

/// The area's holes, checked against each other and the outer ring `outer` (when it
/// parsed): every error pushed to `errors`; `None` when any is invalid.
pub(super) fn parse_holes(
    spec: &AreaSpec,
    outer: Option<&AreaPolygon>,
    origin: Option<&GeoOrigin>,
    max_vertices: usize,
    errors: &mut Vec<FieldError>,
) -> Option<Vec<AreaPolygon>> {
    let rings = hole_rings(spec, origin).map_err(|e| errors.push(e)).ok()?;
    if rings.len() > MAX_RINGS {
        let at = if spec.holes.is_some() {
            "/area/holes"
        } else {
            "/area/coordinates"
        };
        errors.push(FieldError::new(
            at,
            format!("{} holes, more than the limit of {MAX_RINGS}", rings.len()),
        ));
        return None;
    }
    let before = errors.len();
    let mut holes = Vec::with_capacity(rings.len());
    for (at, ring) in &rings {
        match AreaPolygon::parse(ring, at, max_vertices) {
            Ok(h) => holes.push((at.clone(), h)),
            Err(e) => errors.push(e),
        }
    }
    if errors.len() > before {
        return None;
    }
    if let Some(outer) = outer {
        check_layout(outer, &holes, errors);
    }
    (errors.len() == before).then(|| holes.into_iter().map(|h| h.1).collect())
}

/// Holes inside the outer ring (touching allowed), not overlapping each other
/// (sharing edges allowed), not covering the whole area.
fn check_layout(
    outer: &AreaPolygon,
    holes: &[(String, AreaPolygon)],
    errors: &mut Vec<FieldError>,
) {
    let outer_geo = geo_polygon(outer.vertices());
    let geos: Vec<Polygon> = holes.iter().map(|h| geo_polygon(h.1.vertices())).collect();
    let boxes: Vec<_> = holes
        .iter()
        .map(|h| crate::terrain::map::bbox(h.1.vertices()))
        .collect();
    let mut crossed = false;
    for (n, (at, _)) in holes.iter().enumerate() {
        if !outer_geo.relate(&geos[n]).is_covers() {
            errors.push(FieldError::new(
                at.clone(),
                "the hole crosses or lies outside the area's outer ring",
            ));
            crossed = true;
        }
    }
    // Pairs whose boxes meet, found by a sweep over x.
    let mut by_x: Vec<usize> = (0..holes.len()).collect();
    by_x.sort_by(|&a, &b| boxes[a].0[0].total_cmp(&boxes[b].0[0]));
    for (k, &a) in by_x.iter().enumerate() {
        for &b in &by_x[k + 1..] {
            if boxes[b].0[0] > boxes[a].1[0] {
                break;
            }
            if boxes[b].0[1] > boxes[a].1[1] || boxes[a].0[1] > boxes[b].1[1] {
                continue;
            }
            if geos[a].intersects(&geos[b]) && !geos[a].relate(&geos[b]).is_touches() {
                let (first, second) = (a.min(b), a.max(b));
                errors.push(FieldError::new(
                    holes[second].0.clone(),
                    format!("the hole overlaps hole {first} (holes may share edges, not overlap)"),
                ));
                crossed = true;
            }
        }
    }
    if crossed || holes.is_empty() {
        return;
    }
    let union: MultiPolygon = geo::unary_union(&geos);
    let left = MultiPolygon::new(vec![outer_geo])
        .difference(&union)
        .unsigned_area();
    if left <= 1e-6 * outer.area() {
        let at = holes[0].0.rsplit_once('/').map_or("/area", |s| s.0);
        errors.push(FieldError::new(
            at,
            format!(
                "the holes cover the whole area ({:.1} m² of {:.1} m² left to cover)",
                left,
                outer.area()
            ),
        ));
    }
}

#[cfg(test)]
mod tests {
    use crate::request::{errors_of, flat, from_json, Limits, PlanRequest};

    fn square(x: f64, y: f64, s: f64) -> serde_json::Value {
        serde_json::json!([[x, y], [x + s, y], [x + s, y + s], [x, y + s]])
    }

    fn with_holes(holes: Vec<serde_json::Value>) -> serde_json::Value {
        let mut v = flat();
        v["area"]["holes"] = serde_json::Value::Array(holes);
        v
    }

    #[test]
    fn touching_sharing_tiny_and_many_holes_parse() {
        // The area is [40, 160] × [40, 110].
        let mut holes = vec![
            square(40.0, 40.0, 20.0), // touches the outer ring's corner
            square(60.0, 40.0, 20.0), // shares an edge with the first
            square(100.0, 80.0, 0.5), // smaller than a cell
        ];
        for i in 0..30 {
            for j in 0..30 {
                holes.push(square(90.0 + i as f64 * 2.0, 45.0 + j as f64, 0.4));
            }
        }
        let v = with_holes(holes);
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        let m = req.parse(&Limits::default()).unwrap();
        assert_eq!(m.holes.len(), 903);
    }

    #[test]
    fn holes_crossing_the_outer_ring_or_each_other_or_covering_it_all_are_refused() {
        let e = errors_of(with_holes(vec![square(150.0, 50.0, 20.0)]));
        assert_eq!(e[0].pointer, "/area/holes/0", "{e:?}");
        assert!(e[0].message.contains("outer ring"), "{e:?}");
        let e = errors_of(with_holes(vec![
            square(50.0, 50.0, 20.0),
            square(60.0, 60.0, 20.0),
        ]));
        assert_eq!(e[0].pointer, "/area/holes/1", "{e:?}");
        assert!(e[0].message.contains("overlaps hole 0"), "{e:?}");
        let e = errors_of(with_holes(vec![
            serde_json::json!([[40, 40], [160, 40], [160, 110]]),
            serde_json::json!([[40, 40], [160, 110], [40, 110]]),
        ]));
        assert_eq!(e[0].pointer, "/area/holes", "{e:?}");
        assert!(e[0].message.contains("whole area"), "{e:?}");
        let e = errors_of(with_holes(vec![
            serde_json::json!([[50, 50], [70, 70], [70, 50], [50, 70]]),
            serde_json::json!([[50, 50], [50, 50], [50, 50]]),
        ]));
        let pointers: Vec<&str> = e.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(pointers, ["/area/holes/0", "/area/holes/1"], "{e:?}");
    }

    #[test]
    fn geojson_interior_rings_are_holes() {
        let o = crate::terrain::GeoOrigin {
            lat: 40.0,
            lon: -3.0,
        };
        let ring = |pts: &[[f64; 2]]| -> Vec<Vec<f64>> {
            pts.iter()
                .map(|p| o.to_lon_lat(p[0], p[1]).to_vec())
                .collect()
        };
        let mut v = flat();
        v["map"]["origin"] = serde_json::json!({"lat": 40.0, "lon": -3.0});
        v["area"] = serde_json::json!({"type": "Polygon", "coordinates": [
            ring(&[[40.0, 40.0], [160.0, 40.0], [160.0, 110.0], [40.0, 110.0], [40.0, 40.0]]),
            ring(&[[60.0, 60.0], [80.0, 60.0], [80.0, 80.0], [60.0, 80.0], [60.0, 60.0]]),
        ]});
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        let m = req.parse(&Limits::default()).unwrap();
        assert_eq!(m.holes.len(), 1);
        assert!(
            (m.holes[0].area() - 400.0).abs() < 0.01,
            "{}",
            m.holes[0].area()
        );
    }
}
