//! The bad-input corpus: hand-written bad requests, each with the status,
//! the problem type and the JSON Pointer it must be answered with (and, where the
//! wording matters, words its detail must hold). Every case goes to `/v1/plan` and
//! `/v1/zigzag` (answered at once) and to `/v1/jobs` (refused at once, or accepted
//! and then failed with the same problem in the job's `error`). None may answer 5xx,
//! panic or hang: each request is bounded by a timeout. No answer may echo the
//! request at length: every problem document is under a few kilobytes. A second
//! list holds hostile headers and paths.

use std::time::Duration;

use fm2cover::config::Config;
use reqwest::header::{CONTENT_ENCODING, CONTENT_TYPE};
use serde_json::{json, Value};

use crate::api::{spawn_app_with, TestApp};

mod dem;
mod exclusions;
mod replan;

/// How a case's body is sent.
enum Body {
    /// A JSON value, serialised.
    Json(Value),
    /// Text sent as `application/json` (for what JSON cannot hold: NaN, broken syntax).
    Text(String),
    /// Bytes with their own content type.
    Raw(Vec<u8>, &'static str),
    /// JSON text sent with a `Content-Encoding`.
    Encoded(String, &'static str),
}

/// One bad request and its answer.
struct Case {
    name: &'static str,
    body: Body,
    status: u16,
    /// The problem's type, after `urn:fm2cover:problem:`.
    kind: &'static str,
    /// The pointer of `errors[0]`; `None` for problems without field errors.
    pointer: Option<String>,
    /// Words the problem's detail must hold.
    says: Option<&'static str>,
}

impl Case {
    /// The case, whose detail must also hold `words`.
    fn saying(self, words: &'static str) -> Self {
        Self {
            says: Some(words),
            ..self
        }
    }
}

/// A small valid request: a 20 × 15 × 10 flat grid of 10 m cells (200 × 150 × 100 m),
/// a rectangle well inside, 50 m bands.
fn base() -> Value {
    json!({
        "map": {"width": 20, "height": 15, "layers": 10, "cell_size_m": 10.0,
                "elevation_m": vec![5.0; 300]},
        "area": {"polygon": [[40, 40], [160, 40], [160, 110], [40, 110]]},
        "params": {"band_spacing_m": 50, "de": {"population": 8, "generations": 3}}
    })
}

/// The base request changed by `f`.
fn with(f: impl FnOnce(&mut Value)) -> Body {
    let mut v = base();
    f(&mut v);
    Body::Json(v)
}

/// The base request with the field that `f` sets to the placeholder `"@@"`
/// replaced by the literal `token` (NaN, Infinity, 1e999, -0 …).
fn with_literal(f: impl FnOnce(&mut Value), token: &str) -> Body {
    let mut v = base();
    f(&mut v);
    let text = v.to_string();
    assert!(text.contains("\"@@\""), "the placeholder is set");
    Body::Text(text.replacen("\"@@\"", token, 1))
}

fn invalid(name: &'static str, body: Body, pointer: impl Into<String>) -> Case {
    Case {
        name,
        body,
        status: 422,
        kind: "invalid-request",
        pointer: Some(pointer.into()),
        says: None,
    }
}

fn malformed(name: &'static str, body: Body) -> Case {
    Case {
        name,
        body,
        status: 400,
        kind: "malformed-json",
        pointer: None,
        says: None,
    }
}

/// The base request on an ESRI grid of `text`.
fn esri(text: &str) -> Body {
    with(|v| v["map"] = json!({ "esri_ascii": text }))
}

/// An ESRI header of `ncols` × `nrows` 10 m cells, then `rest`.
fn esri_grid(ncols: &str, nrows: &str, rest: &str) -> Body {
    esri(&format!(
        "ncols {ncols}\nnrows {nrows}\nxllcorner 0\nyllcorner 0\ncellsize 10\n{rest}"
    ))
}

/// The base request with `params` replaced by `params` (with the base's DE).
fn survey(params: Value) -> Body {
    with(|v| {
        let mut p = params;
        p["de"] = v["params"]["de"].clone();
        v["params"] = p;
    })
}

fn polygon(points: Value) -> Body {
    with(|v| v["area"]["polygon"] = points)
}

/// Every case: the ones below and the DEM files' ([`dem`]).
fn cases() -> Vec<Case> {
    let mut cases = base_cases();
    cases.extend(dem::cases());
    cases.extend(exclusions::cases());
    cases
}

fn base_cases() -> Vec<Case> {
    let nested_arrays = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    let nested_origin = format!(
        r#"{{"map": {{"origin": {}1{}}}, "area": {{}}}}"#,
        r#"{"a":"#.repeat(10_000),
        "}".repeat(10_000)
    );
    // 50 MB: a valid request padded with spaces.
    let mut fifty_mb = base().to_string();
    fifty_mb.push_str(&" ".repeat(50_000_000));
    vec![
        // Non-finite and signed-zero numbers.
        invalid(
            "NaN in the grid",
            with_literal(|v| v["map"]["elevation_m"][3] = json!("@@"), "NaN"),
            "/map/elevation_m/3",
        ),
        invalid(
            "Infinity as p1",
            with_literal(|v| v["params"]["p1"] = json!("@@"), "Infinity"),
            "/params/p1",
        ),
        invalid(
            "-Infinity in a vertex",
            with_literal(|v| v["area"]["polygon"][1][0] = json!("@@"), "-Infinity"),
            "/area/polygon/1/0",
        ),
        invalid(
            "1e999 cell size (overflows f64)",
            with_literal(|v| v["map"]["cell_size_m"] = json!("@@"), "1e999"),
            "/map/cell_size_m",
        ),
        invalid(
            "NaN in the angle range",
            with_literal(|v| v["params"]["angle_range_deg"] = json!([0, "@@"]), "NaN"),
            "/params/angle_range_deg/1",
        ),
        invalid(
            "-0 band spacing",
            with_literal(|v| v["params"]["band_spacing_m"] = json!("@@"), "-0.0"),
            "/params/band_spacing_m",
        ),
        invalid(
            "-0 width",
            with_literal(|v| v["map"]["width"] = json!("@@"), "-0"),
            "/map/width",
        ),
        invalid(
            "-0 cell size",
            with_literal(|v| v["map"]["cell_size_m"] = json!("@@"), "-0.0"),
            "/map/cell_size_m",
        ),
        // Absurd sizes.
        invalid(
            "1e308 width (not an integer)",
            with(|v| v["map"]["width"] = json!(1e308)),
            "/map/width",
        ),
        invalid(
            "2^64 width (overflows u64)",
            with_literal(|v| v["map"]["width"] = json!("@@"), "18446744073709551616"),
            "/map/width",
        ),
        invalid(
            "2^63 layers on 4.5e16 columns (a product past u128)",
            with_literal(
                |v| {
                    v["map"]["layers"] = json!("@@");
                    v["map"]["width"] = json!(44_754_311_714_237_736_u64);
                },
                "9223372036854775808",
            ),
            "/map/width",
        ),
        invalid(
            "2^63 layers alone (refused before a job is queued)",
            with_literal(|v| v["map"]["layers"] = json!("@@"), "9223372036854775808"),
            "/map/layers",
        ),
        invalid(
            "1e308 cell size",
            with(|v| v["map"]["cell_size_m"] = json!(1e308)),
            "/map/cell_size_m",
        ),
        invalid(
            "1e308 band spacing",
            with(|v| v["params"]["band_spacing_m"] = json!(1e308)),
            "/params/band_spacing_m",
        ),
        invalid(
            "1e308 vertex",
            with(|v| v["area"]["polygon"][2] = json!([1e308, 1e308])),
            "/area/polygon/2",
        ),
        invalid(
            "1e308 flight level",
            with(|v| v["params"]["flight_level_m"] = json!(1e308)),
            "/params/flight_level_m",
        ),
        invalid(
            "1e308 ground height (would overflow the layer index)",
            with(|v| v["map"]["elevation_m"][17] = json!(1e308)),
            "/map/elevation_m/17",
        ),
        invalid(
            "1e-300 cell size",
            with(|v| v["map"]["cell_size_m"] = json!(1e-300)),
            "/map/cell_size_m",
        ),
        invalid(
            "1e308 datum",
            with(|v| v["map"]["datum_m"] = json!(-1e308)),
            "/map/datum_m",
        ),
        // Grids.
        invalid(
            "empty grid",
            with(|v| {
                v["map"]["width"] = json!(0);
                v["map"]["height"] = json!(0);
                v["map"]["elevation_m"] = json!([]);
            }),
            "/map/width",
        ),
        invalid(
            "one-cell grid",
            with(|v| {
                v["map"]["width"] = json!(1);
                v["map"]["height"] = json!(1);
                v["map"]["layers"] = json!(1);
                v["map"]["elevation_m"] = json!([5.0]);
            }),
            "/map/width",
        ),
        invalid(
            "a row short (299 values for 20 × 15)",
            with(|v| v["map"]["elevation_m"] = json!(vec![5.0; 299])),
            "/map/elevation_m",
        ),
        invalid(
            "a row long (301 values for 20 × 15)",
            with(|v| v["map"]["elevation_m"] = json!(vec![5.0; 301])),
            "/map/elevation_m",
        ),
        invalid(
            "grid over the cell limit (declared, refused before the grid is read)",
            with(|v| {
                v["map"]["width"] = json!(400);
                v["map"]["height"] = json!(400);
                v["map"]["layers"] = json!(100);
            }),
            "/map",
        ),
        invalid(
            "grid over the column limit",
            with(|v| {
                v["map"]["width"] = json!(100_000);
                v["map"]["height"] = json!(100_000);
                v["map"]["layers"] = json!(2);
            }),
            "/map",
        ),
        invalid(
            "synthetic terrain over the cell limit",
            with(|v| {
                v["map"] = json!({"synthetic": {"seed": 1, "width": 5000, "height": 5000,
                    "layers": 400, "cell_size_m": 10}});
            }),
            "/map/synthetic",
        ),
        invalid(
            "two map sources",
            with(|v| {
                v["map"]["synthetic"] =
                    json!({"seed": 1, "width": 20, "height": 15, "layers": 10, "cell_size_m": 10})
            }),
            "/map",
        ),
        invalid("no map source", with(|v| v["map"] = json!({})), "/map"),
        invalid(
            "garbage ESRI grid",
            with(|v| v["map"] = json!({"esri_ascii": "ncols 3\nnrows x\n"})),
            "/map/esri_ascii",
        ),
        invalid(
            "ESRI grid declaring 999999 × 999999 cells (once aborted the process)",
            esri_grid("999999", "999999", "5"),
            "/map/esri_ascii",
        )
        .saying("size limit"),
        invalid(
            "ESRI grid of a billion columns",
            esri_grid("1000000000", "2", "1 2"),
            "/map/esri_ascii",
        )
        .saying("size limit"),
        invalid(
            "ESRI grid declaring more values than it holds",
            esri_grid("400", "400", "1 2 3"),
            "/map/esri_ascii",
        )
        .saying("the body holds 3 values"),
        invalid(
            "ESRI grid with a word for its first value",
            esri_grid("3", "2", "abc 2 3\n4 5 6\n"),
            "/map/esri_ascii",
        )
        .saying("row 0 from the top, column 0) is not a number"),
        invalid(
            "ESRI grid with an unknown header key",
            esri("ncols 3\nnrows 2\ncelsize 10\nxllcorner 0\nyllcorner 0\n1 2 3 4 5 6"),
            "/map/esri_ascii",
        )
        .saying("unknown key \"celsize\""),
        invalid(
            "ESRI grid with a header key given twice",
            esri_grid("3", "2", "ncols 4\n1 2 3 4 5 6"),
            "/map/esri_ascii",
        )
        .saying("ncols is given twice"),
        // Polygons.
        invalid("polygon of 0 points", polygon(json!([])), "/area/polygon"),
        invalid(
            "polygon of 1 point",
            polygon(json!([[40, 40]])),
            "/area/polygon",
        ),
        invalid(
            "polygon of 2 points",
            polygon(json!([[40, 40], [160, 40]])),
            "/area/polygon",
        ),
        invalid(
            "triangle closed on itself (2 distinct points)",
            polygon(json!([[40, 40], [160, 40], [40, 40]])),
            "/area/polygon",
        )
        .saying("at least 3 distinct vertices, got 2 (3 given)"),
        invalid(
            "three equal vertices",
            polygon(json!([[40, 40], [40, 40], [40, 40]])),
            "/area/polygon",
        )
        .saying("at least 3 distinct vertices, got 1 (3 given)"),
        invalid(
            "a vertex at 1e300",
            polygon(json!([[40, 40], [160, 40], [1e300, 1e300], [40, 110]])),
            "/area/polygon/2",
        )
        .saying("is out of range"),
        invalid(
            "a vertex at -1e300 closing the ring",
            polygon(json!([[-1e300, 40], [160, 40], [160, 110], [-1e300, 40]])),
            "/area/polygon/0",
        )
        .saying("is out of range"),
        invalid(
            "repeated point",
            polygon(json!([
                [40, 40],
                [160, 40],
                [160, 40],
                [160, 110],
                [40, 110]
            ])),
            "/area/polygon/2",
        ),
        invalid(
            "bow-tie",
            polygon(json!([[40, 40], [160, 110], [160, 40], [40, 110]])),
            "/area/polygon",
        ),
        invalid(
            "pentagram (self-intersecting star)",
            polygon(json!([
                [100, 140],
                [60, 20],
                [160, 100],
                [40, 100],
                [140, 20]
            ])),
            "/area/polygon",
        ),
        invalid(
            "spike folding back on its edge",
            polygon(json!([[40, 40], [160, 40], [100, 40], [100, 110]])),
            "/area/polygon",
        ),
        invalid(
            "zero area (collinear)",
            polygon(json!([[40, 40], [100, 40], [160, 40]])),
            "/area/polygon",
        ),
        invalid(
            "wholly outside the map",
            polygon(json!([[400, 400], [500, 400], [500, 500]])),
            "/area/polygon/0",
        ),
        invalid(
            "straddling the east edge",
            polygon(json!([[40, 40], [260, 40], [260, 110], [40, 110]])),
            "/area/polygon/1",
        ),
        invalid(
            "straddling the south-west corner",
            polygon(json!([[-10, -10], [160, 40], [160, 110], [40, 110]])),
            "/area/polygon/0",
        ),
        invalid(
            "a GeoJSON area without map.origin",
            with(|v| {
                v["area"] = json!({"type": "Polygon",
                    "coordinates": [[[0, 0], [0.001, 0], [0.001, 0.001], [0, 0]]]})
            }),
            "/map/origin",
        ),
        invalid(
            "origin at latitude 95",
            with(|v| v["map"]["origin"] = json!({"lat": 95.0, "lon": 0.0})),
            "/map/origin",
        ),
        invalid(
            "origin at latitude 89.95 (past the documented ±89.9)",
            with(|v| v["map"]["origin"] = json!({"lat": 89.95, "lon": 0.0})),
            "/map/origin",
        )
        .saying("±89.9"),
        // Missing required fields are pointed at themselves.
        invalid(
            "no map",
            with(|v| {
                v.as_object_mut().unwrap().remove("map");
            }),
            "/map",
        )
        .saying("missing field `map`"),
        invalid(
            "no area (pointed at itself)",
            with(|v| {
                v.as_object_mut().unwrap().remove("area");
            }),
            "/area",
        )
        .saying("missing field `area`"),
        invalid(
            "an origin without lat",
            with(|v| v["map"]["origin"] = json!({"lon": 0.0})),
            "/map/origin/lat",
        )
        .saying("missing field `lat`"),
        // Parameters.
        invalid(
            "band spacing 0",
            with(|v| v["params"]["band_spacing_m"] = json!(0)),
            "/params/band_spacing_m",
        ),
        invalid(
            "band spacing negative",
            with(|v| v["params"]["band_spacing_m"] = json!(-50)),
            "/params/band_spacing_m",
        ),
        invalid(
            "band spacing wider than the map",
            with(|v| v["params"]["band_spacing_m"] = json!(1000)),
            "/params/band_spacing_m",
        ),
        invalid(
            "p1 = 0",
            with(|v| v["params"]["p1"] = json!(0)),
            "/params/p1",
        ),
        invalid(
            "p2 negative",
            with(|v| v["params"]["p2"] = json!(-1.3)),
            "/params/p2",
        ),
        invalid(
            "flight level above the grid",
            with(|v| v["params"]["flight_level_m"] = json!(95)),
            "/params/flight_level_m",
        ),
        invalid(
            "flight level 0",
            with(|v| v["params"]["flight_level_m"] = json!(0)),
            "/params/flight_level_m",
        ),
        invalid(
            "corridor wider than half the spacing",
            with(|v| v["params"]["corridor_radius_m"] = json!(30)),
            "/params/corridor_radius_m",
        ),
        invalid(
            "climb bound of 90°",
            with(|v| v["params"]["max_climb_deg"] = json!(90)),
            "/params/max_climb_deg",
        )
        .saying("must be in (0, 90) degrees from the horizontal, got 90"),
        // The home and the transit height.
        invalid(
            "home outside the map",
            with(|v| v["params"]["home"] = json!([250, 20])),
            "/params/home",
        )
        .saying("lies outside the map"),
        invalid(
            "home in lon/lat without map.origin",
            with(|v| v["params"]["home"] = json!({"lon": -3.76, "lat": 40.33})),
            "/params/home",
        )
        .saying("needs map.origin"),
        invalid(
            "home in an obstacle",
            with(|v| {
                v["map"]["obstacles"] =
                    json!([{"polygon": [[0, 0], [30, 0], [30, 30], [0, 30]], "top_m": 60}]);
                v["params"]["home"] = json!([15, 15]);
            }),
            "/params/home",
        )
        .saying("obstacle"),
        invalid(
            "home of one number",
            with(|v| v["params"]["home"] = json!([15])),
            "/params/home",
        ),
        invalid(
            "home with an unknown key",
            with(|v| v["params"]["home"] = json!({"x": 15, "y": 15})),
            "/params/home",
        ),
        invalid(
            "home at latitude 95",
            with(|v| {
                v["map"]["origin"] = json!({"lat": 40.0, "lon": -3.0});
                v["params"]["home"] = json!({"lon": -3.0, "lat": 95});
            }),
            "/params/home",
        )
        .saying("lat in ±90"),
        invalid(
            "transit height of zero",
            with(|v| v["params"]["transit_agl_m"] = json!(0)),
            "/params/transit_agl_m",
        )
        .saying("must be a positive finite number"),
        invalid(
            "transit height over the top of the grid",
            with(|v| v["params"]["transit_agl_m"] = json!(95)),
            "/params/transit_agl_m",
        )
        .saying("reaches the top of the grid"),
        invalid(
            "transit height as NaN",
            with_literal(|v| v["params"]["transit_agl_m"] = json!("@@"), "NaN"),
            "/params/transit_agl_m",
        ),
        invalid(
            "corridor radius of D/2",
            with(|v| v["params"]["corridor_radius_m"] = json!(25)),
            "/params/corridor_radius_m",
        )
        .saying("25 m must be below D/2 (25 m)"),
        invalid(
            "w_max over 1",
            with(|v| v["params"]["w_max"] = json!(2)),
            "/params/w_max",
        )
        .saying("must be in (0, 1]"),
        invalid(
            "p1 over 10",
            with(|v| v["params"]["p1"] = json!(11)),
            "/params/p1",
        )
        .saying("must be in (0, 10]"),
        invalid(
            "p2 at 1e6",
            with(|v| v["params"]["p2"] = json!(1e6)),
            "/params/p2",
        )
        .saying("must be in (0, 10]"),
        invalid(
            "waypoint tolerance of a kilometre",
            with(|v| v["params"]["waypoint_tolerance_m"] = json!(1000)),
            "/params/waypoint_tolerance_m",
        )
        .saying("more than the larger of the flight level and 4 cells (40 m)"),
        invalid(
            "negative waypoint tolerance",
            with(|v| v["params"]["waypoint_tolerance_m"] = json!(-1)),
            "/params/waypoint_tolerance_m",
        ),
        invalid(
            "population 3",
            with(|v| v["params"]["de"]["population"] = json!(3)),
            "/params/de/population",
        ),
        invalid(
            "population 0",
            with(|v| v["params"]["de"]["population"] = json!(0)),
            "/params/de/population",
        ),
        invalid(
            "generations 0",
            with(|v| v["params"]["de"]["generations"] = json!(0)),
            "/params/de/generations",
        ),
        invalid(
            "DE evaluations over the limit",
            with(|v| v["params"]["de"] = json!({"population": 1000, "generations": 1000})),
            "/params/de",
        ),
        invalid(
            "F = 0",
            with(|v| v["params"]["de"]["f"] = json!(0)),
            "/params/de/f",
        ),
        invalid(
            "CR over 1",
            with(|v| v["params"]["de"]["cr"] = json!(1.5)),
            "/params/de/cr",
        ),
        invalid(
            "angle range reversed",
            with(|v| v["params"]["angle_range_deg"] = json!([89, 1])),
            "/params/angle_range_deg",
        ),
        invalid(
            "angle range empty",
            with(|v| v["params"]["angle_range_deg"] = json!([45, 45])),
            "/params/angle_range_deg",
        ),
        invalid(
            "angle range over a full turn",
            with(|v| v["params"]["angle_range_deg"] = json!([0, 720])),
            "/params/angle_range_deg",
        ),
        invalid(
            "angle range of three values",
            with(|v| v["params"]["angle_range_deg"] = json!([0, 90, 180])),
            "/params/angle_range_deg",
        ),
        // Wrong types and unknown fields: refused (serde's deny_unknown_fields).
        invalid(
            "width as a string",
            with(|v| v["map"]["width"] = json!("wide")),
            "/map/width",
        ),
        invalid(
            "polygon as a string",
            with(|v| v["area"]["polygon"] = json!("square")),
            "/area/polygon",
        ),
        invalid(
            "a vertex of three numbers",
            polygon(json!([[40, 40, 0], [160, 40], [160, 110]])),
            "/area/polygon/0",
        ),
        invalid(
            "params as an array",
            with(|v| v["params"] = json!([50])),
            "/params",
        ),
        invalid(
            "negative seed",
            with(|v| v["params"]["de"]["seed"] = json!(-1)),
            "/params/de/seed",
        ),
        invalid(
            "unknown top-level field",
            with(|v| v["priority"] = json!("high")),
            "/priority",
        ),
        invalid(
            "unknown parameter (a typo)",
            with(|v| v["params"]["band_spacing"] = json!(50)),
            "/params/band_spacing",
        ),
        invalid(
            "unknown map field",
            with(|v| v["map"]["resolution"] = json!(10)),
            "/map/resolution",
        ),
        invalid(
            "a 5 MB unknown field name (echoed cut short)",
            with(|v| v[&"k".repeat(5_000_000)] = json!(1)),
            format!("/{}…", "k".repeat(63)),
        ),
        invalid(
            "no area",
            with(|v| {
                v.as_object_mut().unwrap().remove("area");
            }),
            "/area",
        ),
        // The survey camera (issue 16).
        invalid(
            "an unknown camera",
            survey(json!({"camera": "Hasselblad X1D", "gsd_cm": 2})),
            "/params/camera",
        )
        .saying("known: Sony a6000 16mm"),
        invalid(
            "a camera with a zero sensor width",
            survey(
                json!({"camera": {"sensor_width_mm": 0, "sensor_height_mm": 15.6,
                "image_width_px": 6000, "image_height_px": 4000, "focal_length_mm": 16}, "gsd_cm": 1}),
            ),
            "/params/camera/sensor_width_mm",
        ),
        invalid(
            "a camera with a negative focal length",
            survey(
                json!({"camera": {"sensor_width_mm": 23.5, "sensor_height_mm": 15.6,
                "image_width_px": 6000, "image_height_px": 4000, "focal_length_mm": -16}, "gsd_cm": 1}),
            ),
            "/params/camera/focal_length_mm",
        ),
        invalid(
            "a camera with no image height",
            survey(
                json!({"camera": {"sensor_width_mm": 23.5, "sensor_height_mm": 15.6,
                "image_width_px": 6000, "focal_length_mm": 16}, "gsd_cm": 1}),
            ),
            "/params/camera/image_height_px",
        ),
        invalid(
            "a camera as a number",
            survey(json!({"camera": 6000, "gsd_cm": 1})),
            "/params/camera",
        ),
        invalid(
            "a side overlap of 0.95",
            survey(json!({"camera": "Sony a6000 16mm", "gsd_cm": 1, "side_overlap": 0.95})),
            "/params/side_overlap",
        ),
        invalid(
            "a negative front overlap",
            survey(json!({"camera": "Sony a6000 16mm", "gsd_cm": 1, "front_overlap": -0.1})),
            "/params/front_overlap",
        ),
        invalid(
            "a band spacing with a camera",
            survey(json!({"camera": "Sony a6000 16mm", "gsd_cm": 1, "band_spacing_m": 50})),
            "/params/band_spacing_m",
        )
        .saying("drop band_spacing_m"),
        invalid(
            "a GSD and a flight level both",
            survey(json!({"camera": "Sony a6000 16mm", "gsd_cm": 1, "flight_level_m": 40})),
            "/params/gsd_cm",
        ),
        invalid(
            "a GSD above the grid",
            survey(json!({"camera": "Sony a6000 16mm", "gsd_cm": 3})),
            "/params/gsd_cm",
        )
        .saying("top of the grid"),
        invalid(
            "a GSD under the terrain's clearance",
            survey(json!({"camera": "Sony a6000 16mm", "gsd_cm": 0.1})),
            "/params/gsd_cm",
        )
        .saying("cannot fly that low"),
        invalid(
            "an overlap without a camera",
            with(|v| v["params"]["side_overlap"] = json!(0.6)),
            "/params/side_overlap",
        ),
        invalid(
            "a zero speed",
            with(|v| v["params"]["speed_mps"] = json!(0)),
            "/params/speed_mps",
        ),
        invalid(
            "no mission items",
            with(|v| v["params"]["max_mission_items"] = json!(0)),
            "/params/max_mission_items",
        ),
        invalid("null body", Body::Text("null".into()), ""),
        invalid("an array body", Body::Text("[1, 2, 3]".into()), ""),
        // Not JSON at all.
        malformed("empty body", Body::Text(String::new())),
        malformed("cut short", Body::Text(r#"{"map": {"width": 20"#.into())),
        malformed(
            "trailing garbage",
            Body::Text(format!("{} trailing", base())),
        ),
        malformed(
            "single quotes",
            Body::Text("{'map': {}, 'area': {}}".into()),
        ),
        malformed(
            "invalid UTF-8",
            Body::Raw(b"{\"map\": \"\xff\xfe\"}".to_vec(), "application/json"),
        ),
        // Deep but valid JSON is read only as far as its first wrong type: serde stops
        // there, so nesting never reaches the recursion limit.
        invalid("100 000 nested arrays", Body::Text(nested_arrays), ""),
        invalid(
            "10 000 nested objects in a field",
            Body::Text(nested_origin),
            "/map/origin/a",
        ),
        malformed(
            "100 000 unclosed arrays",
            Body::Text(format!(r#"{{"map": {}"#, "[".repeat(100_000))),
        ),
        // Transport.
        Case {
            name: "50 MB body (over the 8 MiB limit)",
            body: Body::Text(fifty_mb),
            status: 413,
            kind: "payload-too-large",
            pointer: None,
            says: None,
        },
        Case {
            name: "text/plain body",
            body: Body::Raw(base().to_string().into_bytes(), "text/plain"),
            status: 415,
            kind: "unsupported-media-type",
            pointer: None,
            says: None,
        },
        Case {
            name: "form body",
            body: Body::Raw(
                b"map=1&area=2".to_vec(),
                "application/x-www-form-urlencoded",
            ),
            status: 415,
            kind: "unsupported-media-type",
            pointer: None,
            says: None,
        },
        Case {
            name: "gzip body (no coding is decoded)",
            body: Body::Encoded(base().to_string(), "gzip"),
            status: 415,
            kind: "unsupported-encoding",
            pointer: None,
            says: Some("Content-Encoding gzip"),
        },
        Case {
            name: "br body",
            body: Body::Encoded(base().to_string(), "identity, br"),
            status: 415,
            kind: "unsupported-encoding",
            pointer: None,
            says: Some("Content-Encoding br"),
        },
    ]
}

/// The body limit of the service under test: 8 MiB.
const CORPUS_BODY_LIMIT: usize = 8 * 1024 * 1024;

/// Every request of the corpus gets at most this long.
const TIMEOUT: Duration = Duration::from_secs(30);

async fn send(app: &TestApp, path: &str, body: &Body) -> reqwest::Response {
    let (bytes, content_type, encoding) = match body {
        Body::Json(v) => (v.to_string().into_bytes(), "application/json", None),
        Body::Text(t) => (t.clone().into_bytes(), "application/json", None),
        Body::Raw(b, t) => (b.clone(), *t, None),
        Body::Encoded(t, coding) => (t.clone().into_bytes(), "application/json", Some(*coding)),
    };
    let mut request = app
        .client
        .post(app.url(path))
        .header(CONTENT_TYPE, content_type)
        .body(bytes);
    if let Some(coding) = encoding {
        request = request.header(CONTENT_ENCODING, coding);
    }
    let request = request.send();
    tokio::time::timeout(TIMEOUT, request)
        .await
        .unwrap_or_else(|_| panic!("{path} did not answer within {TIMEOUT:?}"))
        .unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// A problem's status, type slug, first pointer and detail.
#[derive(Debug, Clone, PartialEq)]
struct Summary {
    status: u16,
    kind: String,
    pointer: Option<String>,
    detail: String,
}

impl Summary {
    /// Whether this answers `case` as it must.
    fn answers(&self, case: &Case) -> bool {
        self.status == case.status
            && self.kind == case.kind
            && self.pointer == case.pointer
            && case.says.is_none_or(|words| self.detail.contains(words))
    }
}

/// Most bytes of a problem document: names and values are echoed cut short.
const MAX_PROBLEM_BYTES: usize = 4096;

fn summary(p: &Value) -> Summary {
    let size = p.to_string().len();
    assert!(size < MAX_PROBLEM_BYTES, "a problem of {size} bytes");
    Summary {
        status: p["status"].as_u64().unwrap_or(0) as u16,
        kind: p["type"]
            .as_str()
            .unwrap_or("")
            .trim_start_matches("urn:fm2cover:problem:")
            .to_string(),
        pointer: p["errors"][0]["pointer"].as_str().map(str::to_string),
        detail: p["detail"].as_str().unwrap_or("").to_string(),
    }
}

/// A summary of an answer that is not a problem document.
fn not_a_problem(status: u16, what: String) -> Summary {
    Summary {
        status,
        kind: what,
        pointer: None,
        detail: String::new(),
    }
}

/// A body over the limit, sent on a raw connection: the service answers 413 before
/// reading it and closes, so the body is written on one thread (its write errors
/// ignored) while the answer is read on another.
async fn send_oversized(app: &TestApp, path: &str, body: &[u8]) -> (u16, Value) {
    use std::io::{Read, Write};
    let (addr, path, body) = (app.addr, path.to_string(), body.to_vec());
    let read = tokio::task::spawn_blocking(move || {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(TIMEOUT)).unwrap();
        let mut w = s.try_clone().unwrap();
        let writer = std::thread::spawn(move || {
            let head = format!(
                "POST {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
                body.len()
            );
            let _ = w
                .write_all(head.as_bytes())
                .and_then(|()| w.write_all(&body));
        });
        let mut answer = Vec::new();
        let _ = s.read_to_end(&mut answer);
        let _ = writer.join();
        String::from_utf8_lossy(&answer).to_string()
    });
    let text = tokio::time::timeout(TIMEOUT, read).await.unwrap().unwrap();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no status line: {text:?}"));
    let json = text.split("\r\n\r\n").nth(1).unwrap_or("");
    (status, serde_json::from_str(json).unwrap_or(Value::Null))
}

/// What a case's answer is, as a problem summary; a job accepted with 202 is
/// followed until it ends, and its `error` is the answer.
async fn answer(app: &TestApp, path: &str, case: &Case) -> Summary {
    if let Body::Text(t) = &case.body {
        if t.len() > CORPUS_BODY_LIMIT {
            let (status, p) = send_oversized(app, path, t.as_bytes()).await;
            assert_eq!(p["status"], status, "{}: {p}", case.name);
            return summary(&p);
        }
    }
    let r = send(app, path, &case.body).await;
    let status = r.status().as_u16();
    assert!(status < 500, "{}: {path} answered {status}", case.name);
    if status == 202 {
        let id = r.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string();
        let (done, _) = tokio::time::timeout(TIMEOUT, app.wait(&id))
            .await
            .unwrap_or_else(|_| panic!("{}: job {id} did not end", case.name));
        if done["status"] != "failed" {
            return not_a_problem(202, format!("(job {})", done["status"]));
        }
        return summary(&done["error"]);
    }
    let content_type = r.headers()[CONTENT_TYPE].to_str().unwrap().to_string();
    if content_type != "application/problem+json" {
        return not_a_problem(status, format!("(not a problem: {content_type})"));
    }
    let p: Value = r.json().await.unwrap();
    assert_eq!(p["status"], status, "{}: {p}", case.name);
    assert!(
        !p["detail"].as_str().unwrap_or("").is_empty(),
        "{}: {p}",
        case.name
    );
    summary(&p)
}

#[test]
fn the_corpus_has_at_least_forty_cases() {
    let n = cases().len();
    println!("corpus: {n} bad requests, each sent to 3 routes");
    assert!(n >= 40, "{n}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_bad_request_of_the_corpus_is_refused_with_its_status_and_pointer() {
    let app = spawn_app_with(Config {
        workers: Some(2),
        body_limit: CORPUS_BODY_LIMIT,
        max_cells: 4_000_000,
        max_columns: 200_000,
        max_de_evaluations: 100_000,
        job_time_limit: Duration::from_secs(20),
        ..Config::default()
    })
    .await;
    let mut wrong = Vec::new();
    for case in cases() {
        for path in ["/v1/plan", "/v1/zigzag", "/v1/jobs"] {
            let got = answer(&app, path, &case).await;
            if !got.answers(&case) {
                wrong.push(format!(
                    "{} on {path}: {got:?}, expected ({}, {}, {:?}) saying {:?}",
                    case.name, case.status, case.kind, case.pointer, case.says
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // The service is still well.
    let r = app.get("/healthz").await;
    assert_eq!(r.status(), 200);
    app.stop().await.unwrap();
}

/// A hostile request that is not about its body: its method, path and headers.
struct Exchange {
    name: &'static str,
    method: reqwest::Method,
    path: String,
    headers: Vec<(&'static str, Vec<u8>)>,
    status: u16,
    /// The problem type; `None` for an answer that is not a problem.
    kind: Option<&'static str>,
}

fn get(name: &'static str, path: String, status: u16, kind: Option<&'static str>) -> Exchange {
    Exchange {
        name,
        method: reqwest::Method::GET,
        path,
        headers: vec![],
        status,
        kind,
    }
}

/// `/healthz` with an `X-Request-Id` of `id`.
fn request_id(name: &'static str, id: Vec<u8>) -> Exchange {
    Exchange {
        headers: vec![("x-request-id", id)],
        ..get(name, "/healthz".into(), 200, None)
    }
}

fn exchanges() -> Vec<Exchange> {
    let long_id = "x".repeat(10_000);
    let uuid = uuid::Uuid::new_v4();
    vec![
        get(
            "a job id of 10 000 characters",
            format!("/v1/jobs/{long_id}"),
            404,
            Some("job-not-found"),
        ),
        get(
            "the result of a job id of 10 000 characters",
            format!("/v1/jobs/{long_id}/result"),
            404,
            Some("job-not-found"),
        ),
        Exchange {
            method: reqwest::Method::DELETE,
            ..get(
                "cancelling a job id of 10 000 characters",
                format!("/v1/jobs/{long_id}"),
                404,
                Some("job-not-found"),
            )
        },
        get(
            "a job id of bytes that are not UTF-8",
            "/v1/jobs/%FF%FE".into(),
            404,
            Some("job-not-found"),
        ),
        get(
            "a format name of 10 000 characters",
            format!("/v1/jobs/{uuid}/result?format={long_id}"),
            400,
            Some("invalid-parameter"),
        ),
        request_id(
            "an X-Request-Id of 10 000 characters",
            long_id.clone().into_bytes(),
        ),
        request_id("an X-Request-Id of 129 characters", vec![b'a'; 129]),
        request_id(
            "an X-Request-Id that is not ASCII",
            "trace-é".as_bytes().to_vec(),
        ),
        request_id("an X-Request-Id with a space", b"trace me".to_vec()),
        request_id("an X-Request-Id of 128 characters (kept)", vec![b'a'; 128]),
    ]
}

/// Whether a client's `X-Request-Id` is echoed: 1 to 128 visible ASCII characters.
fn usable_id(id: &[u8]) -> bool {
    (1..=128).contains(&id.len()) && id.iter().all(u8::is_ascii_graphic)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_paths_and_headers_are_answered_short_and_never_echoed_at_length() {
    let app = spawn_app_with(Config::default()).await;
    let mut wrong = Vec::new();
    for x in exchanges() {
        let mut request = app.client.request(x.method.clone(), app.url(&x.path));
        for (name, value) in &x.headers {
            let value = reqwest::header::HeaderValue::from_bytes(value).unwrap();
            request = request.header(*name, value);
        }
        let r = tokio::time::timeout(TIMEOUT, request.send())
            .await
            .unwrap()
            .unwrap();
        let status = r.status().as_u16();
        let id = r.headers()["x-request-id"].as_bytes().to_vec();
        let sent = x.headers.iter().find(|(n, _)| *n == "x-request-id");
        let id_ok = match sent {
            Some((_, s)) if usable_id(s) => id == *s,
            _ => uuid::Uuid::try_parse_ascii(&id).is_ok(),
        };
        let content_type = r.headers()[CONTENT_TYPE].to_str().unwrap().to_string();
        let text = r.text().await.unwrap();
        let kind = (content_type == "application/problem+json").then(|| {
            let p: Value = serde_json::from_str(&text).unwrap();
            summary(&p).kind
        });
        if status != x.status
            || kind.as_deref() != x.kind
            || !id_ok
            || text.len() >= MAX_PROBLEM_BYTES
        {
            wrong.push(format!(
                "{}: {status} {kind:?}, id {:?}, {} bytes; expected {} {:?}",
                x.name,
                String::from_utf8_lossy(&id),
                text.len(),
                x.status,
                x.kind
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    app.stop().await.unwrap();
}
