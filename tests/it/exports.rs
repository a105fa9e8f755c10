//! Mission files of the built-in example read back by independent readers:
//! serde_json for the `.plan`, a hand parser for WPL, roxmltree for KML.

use std::sync::OnceLock;

use serde_json::Value;

use fm2cover::control::Control;
use fm2cover::examples;
use fm2cover::export::kml::kml;
use fm2cover::export::mission::{AltitudeFrame, Firmware, MissionOptions};
use fm2cover::export::qgc::qgc_plan;
use fm2cover::export::waypoints::{default_tolerance, simplify_path, Waypoints};
use fm2cover::export::wpl::wpl;
use fm2cover::export::{plan_geojson, ExportError};
use fm2cover::geometry::distance_to_segment;
use fm2cover::plan::{plan_request, PlanResult};
use fm2cover::request::Limits;
use fm2cover::terrain::{GeoOrigin, Map};

struct Example {
    result: PlanResult,
    map: Map,
    waypoints: Waypoints,
    /// The GeoJSON export's path coordinates, [lon, lat, alt].
    geojson_path: Vec<[f64; 3]>,
}

/// The example planned once for all tests.
fn example() -> &'static Example {
    static EXAMPLE: OnceLock<Example> = OnceLock::new();
    EXAMPLE.get_or_init(|| {
        let req = examples::paper();
        let result =
            plan_request(&req, &Limits::default(), &Control::new()).expect("the example plans");
        let map = req
            .parse(&Limits::default())
            .expect("the example is valid")
            .map;
        let tolerance = default_tolerance(result.grid.cell_size_m);
        let waypoints = simplify_path(&map, &result.path, result.flight_level.target_m, tolerance);
        let geojson = serde_json::to_value(plan_geojson(&result).expect("georeferenced")).unwrap();
        let path = geojson["features"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["properties"]["role"] == "path")
            .expect("a path feature");
        let geojson_path = path["geometry"]["coordinates"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| [0, 1, 2].map(|k| c[k].as_f64().unwrap()))
            .collect();
        Example {
            result,
            map,
            waypoints,
            geojson_path,
        }
    })
}

fn origin() -> GeoOrigin {
    example().result.origin.expect("the example has an origin")
}

/// East and north (m) of a WGS84 point from the origin on the local tangent plane
/// through ECEF: independent of the crate's projection, within centimetres of it
/// over the example's 1.2 km.
fn enu(origin: &GeoOrigin, lon: f64, lat: f64) -> [f64; 2] {
    let (a, f) = (6_378_137.0, 1.0 / 298.257_223_563);
    let e2 = f * (2.0 - f);
    let ecef = |lon: f64, lat: f64| {
        let (p, l) = (f64::to_radians(lat), f64::to_radians(lon));
        let n = a / (1.0 - e2 * p.sin().powi(2)).sqrt();
        [
            n * p.cos() * l.cos(),
            n * p.cos() * l.sin(),
            n * (1.0 - e2) * p.sin(),
        ]
    };
    let (o, q) = (ecef(origin.lon, origin.lat), ecef(lon, lat));
    let d = [q[0] - o[0], q[1] - o[1], q[2] - o[2]];
    let (p, l) = (origin.lat.to_radians(), origin.lon.to_radians());
    [
        -l.sin() * d[0] + l.cos() * d[1],
        -p.sin() * l.cos() * d[0] - p.sin() * l.sin() * d[1] + p.cos() * d[2],
    ]
}

/// Ground distance (m) between two nearby WGS84 points.
fn metres_between(lon_lat_a: [f64; 2], lon_lat_b: [f64; 2]) -> f64 {
    let lat = lon_lat_a[1].to_radians();
    let north = (lon_lat_b[1] - lon_lat_a[1]).to_radians() * 6_367_449.0;
    let east = (lon_lat_b[0] - lon_lat_a[0]).to_radians() * 6_378_137.0 * lat.cos();
    north.hypot(east)
}

/// A waypoint's position read back from a file, checked against the local point it
/// came from (independent conversion) and against the GeoJSON export's point.
fn assert_position(k: usize, lon: f64, lat: f64) {
    let ex = example();
    let p = ex.waypoints.points[k];
    let [e, n] = enu(&origin(), lon, lat);
    let off = (e - p[0]).hypot(n - p[1]);
    assert!(off < 0.5, "waypoint {k}: {off:.3} m from its local point");
    let g = ex.geojson_path[ex.waypoints.path_indices[k]];
    let off = metres_between([g[0], g[1]], [lon, lat]);
    assert!(
        off < 0.5,
        "waypoint {k}: {off:.3} m from the GeoJSON's point"
    );
}

fn sample(s: &[[f64; 3]], t: f64) -> [f64; 3] {
    [0, 1, 2].map(|c| s[0][c] + t * (s[1][c] - s[0][c]))
}

#[test]
fn the_example_simplifies_to_few_waypoints_that_stay_free_and_within_the_tolerance() {
    let ex = example();
    let (path, w, map) = (&ex.result.path, &ex.waypoints, &ex.map);
    let cell = ex.result.grid.cell_size_m;
    assert_eq!(w.tolerance_m, 0.25 * cell);
    assert_eq!(w.dense_points, path.len());
    assert_eq!(w.points.len(), w.path_indices.len());
    assert_eq!(w.points[0], path[0]);
    assert_eq!(w.points.last(), path.last());
    for (p, &k) in w.points.iter().zip(&w.path_indices) {
        assert_eq!(*p, path[k]);
    }
    assert!(
        w.points.len() * 3 < path.len(),
        "{} waypoints from {} points",
        w.points.len(),
        path.len()
    );
    // Measured deviation: each dense point's distance to the whole polyline.
    let measured = path
        .iter()
        .map(|p| {
            w.points
                .windows(2)
                .map(|s| distance_to_segment(*p, s[0], s[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    assert!(
        measured <= w.max_deviation_m + 1e-9 && w.max_deviation_m <= w.tolerance_m,
        "measured {measured}, reported {}, tolerance {}",
        w.max_deviation_m,
        w.tolerance_m
    );
    // Every segment, sampled every hundredth of a cell, is free, but for the dense
    // path's own steps that cross a blocked cell, which are counted.
    let level = ex.result.flight_level.target_m;
    let level_error = |p: [f64; 3]| (p[2] - map.ground(p[0], p[1]) - level).abs();
    let mut worst_level_error = 0.0f64;
    let mut blocked_steps = 0;
    for (s, k) in w.points.windows(2).zip(w.path_indices.windows(2)) {
        let len = ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt();
        let n = (len / (0.01 * cell)).ceil().max(1.0) as usize;
        let mut free = true;
        for j in 0..=n {
            let p = sample(s, j as f64 / n as f64);
            free &= map.is_free_point(p);
            assert!(
                free || k[1] == k[0] + 1,
                "{p:?} on segment {k:?} is blocked"
            );
            worst_level_error = worst_level_error.max(level_error(p));
        }
        blocked_steps += usize::from(!free);
    }
    assert!(
        blocked_steps <= w.blocked_steps,
        "{blocked_steps} vs {}",
        w.blocked_steps
    );
    let dense_blocked_steps = path
        .windows(2)
        .filter(|s| (0..=100).any(|j| !map.is_free_point(sample(s, j as f64 / 100.0))))
        .count();
    // The dense path's own flight-level error plus the tolerance bounds the waypoints'.
    assert!(
        worst_level_error <= ex.result.flight_level.max_abs_error_m + w.tolerance_m,
        "{worst_level_error} vs {:?}",
        ex.result.flight_level
    );
    let coarse = simplify_path(map, path, level, 0.5 * cell);
    assert!(coarse.points.len() <= w.points.len());
    assert!(coarse.max_deviation_m <= 0.5 * cell);
    eprintln!(
        "example: {} dense points → {} waypoints at {} m (max deviation {:.3} m), {} at {} m \
         (max deviation {:.3} m); worst flight-level error on segments {:.3} m (dense path {:.3} m); \
         blocked steps: {} reported, {blocked_steps} sampled, {dense_blocked_steps} on the dense path",
        path.len(),
        w.points.len(),
        w.tolerance_m,
        w.max_deviation_m,
        coarse.points.len(),
        coarse.tolerance_m,
        coarse.max_deviation_m,
        worst_level_error,
        ex.result.flight_level.max_abs_error_m,
        w.blocked_steps,
    );
}

#[test]
fn the_qgc_plan_reads_back_field_by_field_with_absolute_altitudes() {
    let ex = example();
    let w = &ex.waypoints;
    let plan = qgc_plan(&ex.result, w, &MissionOptions::default()).unwrap();
    let text = serde_json::to_string_pretty(&plan).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["fileType"], "Plan");
    assert_eq!(v["version"], 1);
    assert_eq!(v["groundStation"], "QGroundControl");
    assert_eq!(
        v["geoFence"],
        serde_json::json!({"circles": [], "polygons": [], "version": 2})
    );
    assert_eq!(
        v["rallyPoints"],
        serde_json::json!({"points": [], "version": 2})
    );
    let m = &v["mission"];
    assert_eq!(m["version"], 2);
    assert_eq!(m["firmwareType"], 12);
    assert_eq!(m["vehicleType"], 2);
    assert_eq!(m["cruiseSpeed"].as_f64(), Some(15.0));
    assert_eq!(m["hoverSpeed"].as_f64(), Some(5.0));
    assert_eq!(m["globalPlanAltitudeMode"], 2);
    let home = m["plannedHomePosition"].as_array().unwrap();
    let (hlat, hlon, halt) = (
        home[0].as_f64().unwrap(),
        home[1].as_f64().unwrap(),
        home[2].as_f64().unwrap(),
    );
    let start = w.points[0];
    assert_position(0, hlon, hlat);
    assert!((halt - ex.map.ground(start[0], start[1])).abs() < 1e-6);
    let items = m["items"].as_array().unwrap();
    assert_eq!(items.len(), w.points.len());
    for (k, item) in items.iter().enumerate() {
        assert_eq!(item["type"], "SimpleItem");
        assert_eq!(item["command"], 16);
        assert_eq!(item["doJumpId"], k + 1);
        assert_eq!(item["frame"], 0);
        assert_eq!(item["autoContinue"], true);
        assert_eq!(item["AltitudeMode"], 2);
        assert!(item["AMSLAltAboveTerrain"].is_null());
        let params = item["params"].as_array().unwrap();
        assert_eq!(params.len(), 7);
        assert!(params[3].is_null(), "yaw: unchanged");
        let [lat, lon, alt] = [4, 5, 6].map(|i| params[i].as_f64().unwrap());
        assert_eq!(item["Altitude"].as_f64(), Some(alt));
        assert!((alt - w.points[k][2]).abs() < 1e-9, "item {k}: {alt}");
        assert_position(k, lon, lat);
    }
    // The first and last items are the path's ends (to 1e-9 m: serde_json reads a
    // float back up to one unit in the last place off).
    let first = items[0]["params"].as_array().unwrap();
    let last = items[items.len() - 1]["params"].as_array().unwrap();
    let ends = [ex.result.path[0][2], ex.result.path.last().unwrap()[2]];
    for (item, end) in [first, last].into_iter().zip(ends) {
        assert!(
            (item[6].as_f64().unwrap() - end).abs() < 1e-9,
            "{item:?} vs {end}"
        );
    }
}

#[test]
fn the_qgc_plan_in_the_relative_frame_gives_heights_above_home_for_ardupilot() {
    let ex = example();
    let w = &ex.waypoints;
    let options = MissionOptions {
        altitude_frame: AltitudeFrame::Relative,
        firmware: Firmware::Ardupilot,
        ..MissionOptions::default()
    };
    let v = serde_json::to_value(qgc_plan(&ex.result, w, &options).unwrap()).unwrap();
    let m = &v["mission"];
    assert_eq!(m["firmwareType"], 3);
    assert_eq!(m["globalPlanAltitudeMode"], 1);
    let home_ground = w.home_ground_m.unwrap();
    let halt = m["plannedHomePosition"][2].as_f64().unwrap();
    assert!((halt - home_ground).abs() < 1e-9, "home stays AMSL");
    let items = m["items"].as_array().unwrap();
    assert_eq!(items.len(), w.points.len());
    for (k, item) in items.iter().enumerate() {
        assert_eq!(item["frame"], 3);
        assert_eq!(item["AltitudeMode"], 1);
        let alt = item["params"][6].as_f64().unwrap();
        assert!((alt - (w.points[k][2] - home_ground)).abs() < 1e-9);
    }
    // The start is above its own home: the flight level, within the path's error.
    let first = items[0]["params"][6].as_f64().unwrap();
    let fl = &ex.result.flight_level;
    assert!(
        (first - fl.target_m).abs() <= fl.max_abs_error_m + 1e-9,
        "{first}"
    );
}

/// One WPL line, split on tabs and parsed.
struct WplItem {
    index: usize,
    current: u8,
    frame: u8,
    command: u16,
    params: [f64; 4],
    lat: f64,
    lon: f64,
    alt: f64,
    autocontinue: u8,
}

fn parse_wpl(text: &str) -> Vec<WplItem> {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("QGC WPL 110"));
    lines
        .map(|line| {
            let f: Vec<&str> = line.split('\t').collect();
            assert_eq!(f.len(), 12, "{line:?}");
            let num = |i: usize| f[i].parse::<f64>().unwrap();
            WplItem {
                index: f[0].parse().unwrap(),
                current: f[1].parse().unwrap(),
                frame: f[2].parse().unwrap(),
                command: f[3].parse().unwrap(),
                params: [num(4), num(5), num(6), num(7)],
                lat: num(8),
                lon: num(9),
                alt: num(10),
                autocontinue: f[11].parse().unwrap(),
            }
        })
        .collect()
}

#[test]
fn the_wpl_file_reads_back_line_by_line_with_home_first_in_both_frames() {
    let ex = example();
    let w = &ex.waypoints;
    let home_ground = w.home_ground_m.unwrap();
    for (frame, mav_frame, reference) in [
        (AltitudeFrame::Absolute, 0, 0.0),
        (AltitudeFrame::Relative, 3, home_ground),
    ] {
        let options = MissionOptions {
            altitude_frame: frame,
            acceptance_radius_m: 2.0,
            ..MissionOptions::default()
        };
        let text = wpl(&ex.result, w, &options, &Control::new()).unwrap();
        assert!(text.ends_with('\n'));
        let items = parse_wpl(&text);
        assert_eq!(items.len(), w.points.len() + 1, "home, then the waypoints");
        let home = &items[0];
        assert_eq!(
            (home.index, home.current, home.frame, home.command),
            (0, 1, 0, 16)
        );
        assert!((home.alt - home_ground).abs() < 1e-5);
        assert_position(0, home.lon, home.lat);
        for (k, item) in items[1..].iter().enumerate() {
            assert_eq!(item.index, k + 1);
            assert_eq!((item.current, item.frame, item.command), (0, mav_frame, 16));
            assert_eq!(item.autocontinue, 1);
            assert_eq!(item.params, [0.0, 2.0, 0.0, 0.0]);
            // Six decimals on altitudes.
            assert!(
                (item.alt - (w.points[k][2] - reference)).abs() < 1e-5,
                "{frame:?} {k}"
            );
            assert_position(k, item.lon, item.lat);
        }
    }
}

/// The first element called `name` at or under `n`.
fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, name: &str) -> roxmltree::Node<'a, 'i> {
    n.descendants()
        .find(|c| c.tag_name().name() == name)
        .unwrap_or_else(|| panic!("no <{name}>"))
}

fn parse_coordinates(text: &str) -> Vec<Vec<f64>> {
    text.split_whitespace()
        .map(|t| t.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect()
}

#[test]
fn the_kml_document_parses_with_the_area_the_zigzag_and_the_absolute_3d_path() {
    let ex = example();
    let text = kml(&ex.result, &Control::new()).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "kml");
    assert_eq!(
        root.tag_name().namespace(),
        Some("http://www.opengis.net/kml/2.2")
    );
    let placemarks: Vec<_> = root
        .descendants()
        .filter(|n| n.tag_name().name() == "Placemark")
        .collect();
    let names: Vec<&str> = placemarks
        .iter()
        .map(|p| child(*p, "name").text().unwrap())
        .collect();
    assert_eq!(names, ["Area", "Zigzag", "FM² path"]);
    // Each placemark's style exists.
    for p in &placemarks {
        let url = child(*p, "styleUrl").text().unwrap();
        let id = url.trim_start_matches('#');
        assert!(root
            .descendants()
            .any(|n| n.tag_name().name() == "Style" && n.attribute("id") == Some(id)));
    }
    let o = origin();
    let near = |c: &[f64], x: f64, y: f64| {
        let [e, n] = enu(&o, c[0], c[1]);
        (e - x).hypot(n - y) < 0.5
    };

    let ring = parse_coordinates(child(placemarks[0], "coordinates").text().unwrap());
    assert_eq!(ring.len(), ex.result.area.len() + 1);
    assert_eq!(ring.first(), ring.last(), "closed ring");
    for (c, a) in ring.iter().zip(&ex.result.area) {
        assert!(near(c, a[0], a[1]), "{c:?} vs {a:?}");
    }

    let zz = placemarks[1];
    assert_eq!(child(zz, "altitudeMode").text(), Some("clampToGround"));
    let coords = parse_coordinates(child(zz, "coordinates").text().unwrap());
    assert_eq!(coords.len(), ex.result.zigzag.len());
    for (c, z) in coords.iter().zip(&ex.result.zigzag) {
        assert!(c.len() == 2 && near(c, z[0], z[1]));
    }

    let path = placemarks[2];
    assert_eq!(child(path, "altitudeMode").text(), Some("absolute"));
    let coords = parse_coordinates(child(path, "coordinates").text().unwrap());
    assert_eq!(coords.len(), ex.result.path.len());
    for ((c, p), g) in coords.iter().zip(&ex.result.path).zip(&ex.geojson_path) {
        assert_eq!(c.len(), 3);
        assert!(near(c, p[0], p[1]));
        assert!(metres_between([g[0], g[1]], [c[0], c[1]]) < 0.5);
        assert!((c[2] - p[2]).abs() < 1e-3, "3 decimals of a metre");
    }
    let description = child(root, "description").text().unwrap();
    assert!(description.contains("α ="), "{description}");
}

#[test]
fn without_an_origin_the_mission_files_are_refused() {
    let mut req = examples::paper();
    req.map.origin = None;
    let result =
        plan_request(&req, &Limits::default(), &Control::new()).expect("plans without origin");
    let map = req.parse(&Limits::default()).unwrap().map;
    let w = simplify_path(&map, &result.path, 10.0, 2.5);
    let options = MissionOptions::default();
    assert_eq!(
        qgc_plan(&result, &w, &options).unwrap_err(),
        ExportError::NoOrigin
    );
    assert_eq!(
        wpl(&result, &w, &options, &Control::new()).unwrap_err(),
        ExportError::NoOrigin
    );
    assert_eq!(
        kml(&result, &Control::new()).unwrap_err(),
        ExportError::NoOrigin
    );
}

#[test]
fn without_waypoints_the_mission_files_are_refused() {
    let ex = example();
    let empty = simplify_path(&ex.map, &[], 10.0, 2.5);
    let options = MissionOptions::default();
    assert_eq!(
        qgc_plan(&ex.result, &empty, &options).unwrap_err(),
        ExportError::NoPath
    );
    assert_eq!(
        wpl(&ex.result, &empty, &options, &Control::new()).unwrap_err(),
        ExportError::NoPath
    );
}

#[test]
fn a_cancelled_control_stops_every_format() {
    use fm2cover::export::format::{render, Layout, RenderError};
    use fm2cover::export::Format;
    let ex = example();
    let cancelled = Control::new();
    cancelled.cancel();
    let options = MissionOptions::default();
    for format in Format::ALL {
        let fresh = render(
            &ex.result,
            format,
            &options,
            Layout::Compact,
            &Control::new(),
        );
        assert!(fresh.is_ok(), "{format:?}: {fresh:?}");
        let stopped = render(&ex.result, format, &options, Layout::Compact, &cancelled);
        assert!(
            matches!(stopped, Err(RenderError::Export(ExportError::Cancelled))),
            "{format:?}: {:?}",
            stopped.map(|r| r.bytes.len())
        );
    }
    // The writers themselves poll too, past the check on entry.
    let w = &ex.result.waypoints;
    assert_eq!(
        wpl(&ex.result, w, &options, &cancelled).unwrap_err(),
        ExportError::Cancelled
    );
    assert_eq!(
        kml(&ex.result, &cancelled).unwrap_err(),
        ExportError::Cancelled
    );
}
