//! Holes and no-fly zones: the mission keeps out of every zone and its margin,
//! bands keep out of wide holes, and the rest of the area is covered. Checked with
//! `geo`'s distances and boolean operations, independently of the planner's tests.

use fm2cover::control::Control;
use fm2cover::export::kml::kml;
use fm2cover::export::mission::MissionOptions;
use fm2cover::export::plan_geojson;
use fm2cover::export::qgc::qgc_plan;
use fm2cover::plan::{plan_request, PlanResult};
use fm2cover::request::{Limits, PlanRequest};
use fm2cover::terrain::GeoOrigin;
use geo::{Area, BooleanOps, Buffer, Distance, Euclidean, Line, LineString, MultiPolygon, Polygon};
use serde_json::{json, Value};

/// A flat 90 × 70 map of 10 m cells, a pentagon, bands 80 m apart.
fn flat(extra: Value) -> Value {
    let (w, h) = (90, 70);
    let mut v = json!({
        "map": {"width": w, "height": h, "layers": 20, "cell_size_m": 10.0,
                "elevation_m": vec![50.0; w * h]},
        "area": {"polygon": [[150, 120], [600, 140], [720, 400], [420, 560], [130, 430]]},
        "params": {"band_spacing_m": 80.0, "flight_level_m": 15.0,
                   "de": {"population": 10, "generations": 10}}
    });
    if let (Value::Object(v), Value::Object(e)) = (&mut v, extra) {
        for (k, x) in e {
            if k == "holes" {
                v.get_mut("area").unwrap()["holes"] = x;
            } else {
                v.insert(k, x);
            }
        }
    }
    v
}

fn plan(v: &Value) -> PlanResult {
    let req: PlanRequest = serde_json::from_value(v.clone()).unwrap();
    plan_request(&req, &Limits::default(), &Control::new()).unwrap()
}

fn ring_of(ring: &Value) -> Vec<[f64; 2]> {
    ring.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

fn polygon(ring: &Value) -> Polygon {
    let pts: Vec<(f64, f64)> = ring
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    Polygon::new(LineString::from(pts), vec![])
}

/// The least distance from any segment of `line` to `zone` (0 inside or across).
fn closest(line: &[[f64; 2]], zone: &Polygon) -> f64 {
    line.windows(2)
        .map(|w| Euclidean.distance(&Line::new((w[0][0], w[0][1]), (w[1][0], w[1][1])), zone))
        .fold(f64::INFINITY, f64::min)
}

fn xy(points: &[[f64; 3]]) -> Vec<[f64; 2]> {
    points.iter().map(|p| [p[0], p[1]]).collect()
}

#[test]
fn a_zone_across_the_area_is_never_entered_and_the_rest_is_covered() {
    let zone = json!([[300, 300], [800, 300], [800, 360], [300, 360]]);
    let v = flat(json!({"no_fly": [{"polygon": zone, "margin_m": 15}]}));
    let r = plan(&v);
    let e = r.exclusions.as_ref().expect("an exclusion report");
    assert!(e.clear_of_no_fly);
    let z = polygon(&zone);
    for (what, line) in [
        ("path", xy(&r.path)),
        ("waypoints", xy(&r.waypoints.points)),
    ] {
        let d = closest(&line, &z);
        assert!(
            d >= 15.0,
            "the {what} comes {d:.2} m from the zone (margin 15 m)"
        );
    }
    // Coverage of area − zone(+margin) by the path's D-wide footprint, by geo.
    let area = MultiPolygon::new(vec![polygon(&v["area"]["polygon"])]);
    let target = area.difference(&z.buffer(15.0));
    let path: LineString = r
        .path
        .iter()
        .map(|p| (p[0], p[1]))
        .collect::<Vec<_>>()
        .into();
    let covered = target.intersection(&path.buffer(40.0)).unsigned_area();
    let fraction = covered / target.unsigned_area();
    // Measured 0.950 by the path's footprint (FM² rounds the turns and keeps to free
    // columns) and 0.9976 by the bands' (band ends stop at the first blocked column).
    assert!(
        fraction >= 0.94,
        "the path covers {fraction:.4} of what may be flown"
    );
    let by_bands = crate::exclusions_props::band_coverage(&target, &r.bands, 40.0);
    assert!(
        by_bands >= 0.99,
        "the bands cover {by_bands:.4} of what may be flown"
    );
    assert!(
        (e.covered_m2 / e.area_to_cover_m2 - fraction).abs() < 0.01,
        "{e:?}"
    );
    assert!((e.area_to_cover_m2 - target.unsigned_area()).abs() < 0.01 * target.unsigned_area());
    assert!(e.cells >= 2, "{e:?}");
}

#[test]
fn bands_keep_out_of_a_wide_hole_and_fly_over_a_narrow_one() {
    let wide = json!([[300, 250], [500, 250], [500, 400], [300, 400]]);
    let narrow = json!([[560, 300], [590, 300], [590, 330], [560, 330]]);
    let v = flat(json!({"holes": [wide, narrow]}));
    let r = plan(&v);
    let e = r.exclusions.as_ref().unwrap();
    assert_eq!((e.holes, e.holes_overflown), (2, 1), "{e:?}");
    // Bands reach over the wide hole only as far as their strips have something to
    // cover (within D/2 across of the area − holes).
    let holes: Vec<Vec<[f64; 2]>> = [&wide, &narrow].iter().map(|h| ring_of(h)).collect();
    let t = crate::exclusions_props::target(&ring_of(&v["area"]["polygon"]), &holes, &[]);
    let away = crate::exclusions_props::useless_over(&polygon(&wide), &t, &r.bands, 40.0);
    assert!(
        away < 1e-3,
        "bands run {away} m over the hole with nothing to cover"
    );
    // Measured 1.0: every strip is flown over its whole extent.
    let by_bands = crate::exclusions_props::band_coverage(&t, &r.bands, 40.0);
    assert!(by_bands >= 0.999, "the bands cover {by_bands:.4}");
    // Measured 0.974; the same area without holes: 0.979 by the same D-wide
    // footprint measure (the turns' corners).
    assert!(r.coverage.covered_fraction >= 0.96, "{:?}", r.coverage);
}

#[test]
fn a_zone_that_shuts_in_the_whole_area_is_refused() {
    let zone = json!([[0, 0], [890, 0], [890, 690], [0, 690]]);
    let v = flat(json!({"no_fly": [{"polygon": zone}]}));
    let req: PlanRequest = serde_json::from_value(v).unwrap();
    let e = plan_request(&req, &Limits::default(), &Control::new()).unwrap_err();
    assert!(e.to_string().contains("nothing of the area"), "{e}");
}

/// Lon/lat pairs (or [lat, lon] with `lat_first`) back in the local frame.
fn local(origin: &GeoOrigin, pts: &Value, lat_first: bool) -> Vec<(f64, f64)> {
    pts.as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let (a, b) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            let [x, y] = if lat_first {
                origin.to_local(b, a)
            } else {
                origin.to_local(a, b)
            };
            (x, y)
        })
        .collect()
}

#[test]
fn geojson_qgc_and_kml_carry_the_zone_the_fences_and_the_uncovered_parts() {
    let zone = json!([[300, 300], [800, 300], [800, 360], [300, 360]]);
    let hole = json!([[200, 380], [300, 380], [300, 420], [200, 420]]);
    let mut v = flat(json!({"no_fly": [{"polygon": zone, "margin_m": 15}], "holes": [hole]}));
    v["map"]["origin"] = json!({"lat": 40.3325, "lon": -3.7654});
    let origin = GeoOrigin {
        lat: 40.3325,
        lon: -3.7654,
    };
    let r = plan(&v);
    let e = r.exclusions.as_ref().unwrap();
    let z = polygon(&zone);

    // GeoJSON: the zone's own ring, the grown ring at least 15 m out, the hole, the
    // uncovered parts summing to the report's uncovered area (1 m² pieces left out).
    let gj = serde_json::to_value(plan_geojson(&r).unwrap()).unwrap();
    let role = |f: &&Value, name: &str| f["properties"]["role"] == name;
    let features = gj["features"].as_array().unwrap();
    let of = |name: &str| {
        features
            .iter()
            .filter(|f| role(f, name))
            .collect::<Vec<_>>()
    };
    let [nf] = of("no_fly")[..] else {
        panic!("one no_fly feature")
    };
    assert_eq!(nf["properties"]["margin_m"].as_f64(), Some(15.0));
    let ring = local(&origin, &nf["geometry"]["coordinates"][0], false);
    let back = Polygon::new(LineString::from(ring), vec![]);
    assert!(
        (back.unsigned_area() - z.unsigned_area()).abs() < 1.0,
        "{back:?}"
    );
    let [grown] = of("no_fly_margin")[..] else {
        panic!("one margin feature")
    };
    let grown = Polygon::new(
        LineString::from(local(&origin, &grown["geometry"]["coordinates"][0], false)),
        vec![],
    );
    let rim = geo::MultiLineString::new(vec![grown.exterior().clone()]);
    let gap = Euclidean.distance(&rim, &z);
    assert!(
        (14.9..16.0).contains(&gap),
        "grown ring {gap:.3} m from the zone"
    );
    assert_eq!(of("hole").len(), 1);
    let uncovered: f64 = of("uncovered")
        .iter()
        .map(|f| f["properties"]["area_m2"].as_f64().unwrap())
        .sum();
    assert!(
        (uncovered - e.uncovered_m2).abs() < 0.01 * e.uncovered_m2 + 20.0,
        "{uncovered} vs {}",
        e.uncovered_m2
    );

    // QGC: an inclusion fence holding every waypoint, an exclusion fence (the grown
    // zone) holding none, [lat, lon] vertices, QGCFencePolygon's keys.
    let plan_file = qgc_plan(&r, &r.waypoints, &MissionOptions::default()).unwrap();
    let q: Value = serde_json::from_str(&serde_json::to_string(&plan_file).unwrap()).unwrap();
    let fences = q["geoFence"]["polygons"].as_array().unwrap();
    assert_eq!(fences.len(), 2, "{fences:?}");
    for f in fences {
        let mut keys: Vec<&str> = f.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        keys.sort();
        assert_eq!(keys, ["inclusion", "polygon", "version"]);
        assert_eq!(f["version"], 1);
    }
    let ring = |f: &Value| {
        Polygon::new(
            LineString::from(local(&origin, &f["polygon"], true)),
            vec![],
        )
    };
    let (inc, exc) = (ring(&fences[0]), ring(&fences[1]));
    assert_eq!(
        (
            fences[0]["inclusion"].as_bool(),
            fences[1]["inclusion"].as_bool()
        ),
        (Some(true), Some(false))
    );
    assert!((exc.unsigned_area() - grown.unsigned_area()).abs() < 1.0);
    use geo::Intersects;
    for w in r.waypoints.points.windows(2) {
        let seg = Line::new((w[0][0], w[0][1]), (w[1][0], w[1][1]));
        assert!(
            !seg.intersects(&exc),
            "waypoint leg {seg:?} enters the exclusion fence"
        );
        // Inside, or on a fence vertex up to the lon/lat round trip (1 mm).
        let p = geo::Point::new(w[0][0], w[0][1]);
        let d = Euclidean.distance(&p, &inc);
        assert!(d < 1e-3, "waypoint {p:?} {d} m outside the inclusion fence");
    }

    // KML: the same zone, hole and uncovered parts by their roles.
    let text = kml(&r, &Control::new()).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    let roles: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Data") && n.attribute("name") == Some("role"))
        .filter_map(|n| n.children().find(|c| c.has_tag_name("value"))?.text())
        .collect();
    let count = |name: &str| roles.iter().filter(|&&r| r == name).count();
    assert_eq!(
        (count("no_fly"), count("no_fly_margin"), count("hole")),
        (1, 1, 1)
    );
    assert_eq!(count("uncovered"), of("uncovered").len());
}

#[test]
fn small_many_touching_and_edge_sharing_holes_are_planned_not_refused() {
    let square = |x: f64, y: f64, s: f64| json!([[x, y], [x + s, y], [x + s, y + s], [x, y + s]]);
    let thousand: Vec<Value> = (0..1000)
        .map(|k| {
            square(
                200.0 + 8.0 * (k % 40) as f64,
                200.0 + 8.0 * (k / 40) as f64,
                2.0,
            )
        })
        .collect();
    let cases = [
        (
            "a hole smaller than a cell",
            vec![square(400.0, 300.0, 5.0)],
        ),
        ("a thousand tiny holes", thousand),
        // Two vertices on the outer ring's first edge, (150, 120)–(600, 140).
        (
            "a hole touching the outer ring",
            vec![json!([[240, 124], [330, 128], [285, 200]])],
        ),
        (
            "two holes sharing an edge",
            vec![square(400.0, 250.0, 50.0), square(450.0, 250.0, 50.0)],
        ),
    ];
    for (what, holes) in cases {
        let n = holes.len();
        let v = flat(json!({"holes": holes}));
        let req: PlanRequest = serde_json::from_value(v.clone()).unwrap();
        let r = plan_request(&req, &Limits::default(), &Control::new())
            .unwrap_or_else(|e| panic!("{what}: refused: {e}"));
        let e = r.exclusions.as_ref().unwrap();
        // None of these holds a disc of one band's width: all flown over.
        assert_eq!((e.holes, e.holes_overflown), (n, n), "{what}: {e:?}");
        let rings: Vec<Vec<[f64; 2]>> = v["area"]["holes"]
            .as_array()
            .unwrap()
            .iter()
            .map(ring_of)
            .collect();
        let t = crate::exclusions_props::target(&ring_of(&v["area"]["polygon"]), &rings, &[]);
        let by_bands = crate::exclusions_props::band_coverage(&t, &r.bands, 40.0);
        assert!(by_bands >= 0.999, "{what}: the bands cover {by_bands:.4}");
        assert!(
            r.coverage.covered_fraction >= 0.96,
            "{what}: {:?}",
            r.coverage
        );
    }
}
