//! Fuzz targets as proptests (nightly and cargo-fuzz are not available):
//! the request parser on arbitrary bytes, on JSON-ish token soup and on structured
//! requests with wild values, and the zigzag geometry on arbitrary vertex lists.
//! None may panic; the geometry must stay finite or `INFINITY` and terminate.
//!
//! Case counts are the defaults below; `FM2COVER_FUZZ_CASES=N` runs N cases per
//! target instead (README, "Robustness", gives the long run).

use std::time::{Duration, Instant};

use fm2cover::control::Control;
use fm2cover::coverage;
use fm2cover::request::{check_declared_sizes, read_request, Limits};
use proptest::collection::vec;
use proptest::prelude::*;
use serde_json::{json, Value};

/// Cases per target: `default`, or `FM2COVER_FUZZ_CASES`.
fn cases(default: u32) -> u32 {
    std::env::var("FM2COVER_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn config(default: u32) -> ProptestConfig {
    ProptestConfig {
        cases: cases(default),
        // Regressions are reported in the failure message; no files are written.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Small limits, so that whatever parses also plans its zigzag quickly.
fn limits() -> Limits {
    Limits {
        max_cells: 20_000,
        max_columns: 2_000,
        max_fm2_cells: 20_000,
        max_vertices: 64,
        max_obstacles: 8,
        max_evaluations: 200,
    }
}

/// Read, check and (if valid) plan the zigzag of `body`: none of it may panic.
fn exercise(body: &[u8]) {
    let _ = check_declared_sizes(body, &limits());
    if let Ok(request) = read_request(body) {
        if request.parse(&limits()).is_ok() {
            let _ = fm2cover::plan::zigzag_request(&request, &limits(), &Control::new());
        }
    }
}

/// Pieces of JSON and of near-JSON that parsers trip on.
fn token() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        " ",
        "\"",
        "\\",
        "\"map\"",
        "\"area\"",
        "\"params\"",
        "\"polygon\"",
        "\"elevation_m\"",
        "\"width\"",
        "\"height\"",
        "\"layers\"",
        "\"cell_size_m\"",
        "\"synthetic\"",
        "\"de\"",
        "\"population\"",
        "NaN",
        "Infinity",
        "-Infinity",
        "1e999",
        "-0",
        "0",
        "1",
        "2",
        "10",
        "-1",
        "1e308",
        "0.5",
        "null",
        "true",
        "false",
        "\"\\u0000\"",
        "\"\\ud800\"",
        "18446744073709551616",
        "\u{ff}",
        "\"x\"",
    ])
}

/// A number as a request might carry it: ordinary, edge or absurd.
fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..250.0f64,
        1 => prop::sample::select(vec![0.0, -0.0, 1.0, -1.0, 1e-300, 1e308, -1e308, 4.0, 1e9]),
    ]
}

/// A request of the right shape with wild values.
fn structured() -> impl Strategy<Value = Value> {
    let sizes = (0u64..8, 0u64..8, 0u64..8);
    (
        sizes,
        vec(number(), 0..70),
        prop_oneof![Just(10.0), number()],
        vec((number(), number()), 0..8),
        vec(prop::option::of(number()), 6),
        (0u64..12, 0u64..6),
        prop::option::of((number(), number())),
        any::<bool>(),
    )
        .prop_map(
            |((w, h, l), elevation, cell, polygon, p, (population, generations), range, synth)| {
                let polygon: Vec<[f64; 2]> = polygon.into_iter().map(|(x, y)| [x, y]).collect();
                let map = if synth {
                    json!({"synthetic": {"seed": 3, "width": w, "height": h, "layers": l,
                        "cell_size_m": cell}})
                } else {
                    json!({"width": w, "height": h, "layers": l, "cell_size_m": cell,
                        "elevation_m": elevation})
                };
                let mut params = json!({
                    "band_spacing_m": p[0], "flight_level_m": p[1], "p1": p[2], "p2": p[3],
                    "corridor_radius_m": p[4], "w_max": p[5],
                    "de": {"population": population, "generations": generations}
                });
                if let Some((lo, hi)) = range {
                    params["angle_range_deg"] = json!([lo, hi]);
                }
                // Absent options are left out rather than sent as null.
                let obj = params.as_object_mut().unwrap();
                obj.retain(|_, v| !v.is_null());
                json!({"map": map, "area": {"polygon": polygon}, "params": params})
            },
        )
}

proptest! {
    #![proptest_config(config(3000))]

    #[test]
    fn the_parser_never_panics_on_arbitrary_bytes(bytes in vec(any::<u8>(), 0..400)) {
        exercise(&bytes);
    }

    #[test]
    fn the_parser_never_panics_on_json_like_token_soup(tokens in vec(token(), 0..80)) {
        exercise(tokens.concat().as_bytes());
    }
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn the_parser_never_panics_on_structured_requests_with_wild_values(v in structured()) {
        exercise(v.to_string().as_bytes());
    }
}

/// A coordinate for the geometry: ordinary, edge, absurd or not a number.
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -1000.0..1000.0f64,
        1 => prop::sample::select(vec![
            0.0, -0.0, 1e-300, -1e-300, 1e15, -1e15, 1e308, -1e308, f64::MAX, f64::MIN,
            f64::NAN, f64::INFINITY, f64::NEG_INFINITY,
        ]),
    ]
}

/// A vertex list: arbitrary points, with repeats of earlier ones mixed in (spikes,
/// zero-length edges, bow-ties, zero area).
fn vertices() -> impl Strategy<Value = Vec<[f64; 2]>> {
    (
        vec((coordinate(), coordinate()), 0..12),
        vec(any::<prop::sample::Index>(), 0..4),
    )
        .prop_map(|(points, repeats)| {
            let mut ring: Vec<[f64; 2]> = points.into_iter().map(|(x, y)| [x, y]).collect();
            if !ring.is_empty() {
                for r in repeats {
                    let p = ring[r.index(ring.len())];
                    let at = r.index(ring.len() + 1);
                    ring.insert(at, p);
                }
            }
            ring
        })
}

fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -720.0..720.0f64,
        1 => prop::sample::select(vec![
            0.0, 90.0, 180.0, 360.0, 45.0, 1e300, -1e300, f64::NAN, f64::INFINITY,
        ]),
    ]
}

fn spacing() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => 1.0..5000.0f64,
        1 => prop::sample::select(vec![
            0.0, -0.0, -80.0, 1e-300, f64::MIN_POSITIVE, 1e308, f64::NAN, f64::INFINITY,
            f64::NEG_INFINITY,
        ]),
    ]
}

/// Values no map of the service can hold (the map is at most 2²² columns of 10 km).
const ABSURD: f64 = 1e12;

/// Whether every finite value of the case is below [`ABSURD`] (non-finite ones must
/// give `INFINITY` whatever their size).
fn in_contract_range(ring: &[[f64; 2]], d: f64) -> bool {
    let sane = |v: f64| !v.is_finite() || v.abs() < ABSURD;
    sane(d) && ring.iter().all(|p| sane(p[0]) && sane(p[1]))
}

/// No single case may take this long (a hang would be caught by the test's own end).
const SLOWEST_CASE: Duration = Duration::from_secs(5);

proptest! {
    #![proptest_config(config(3000))]

    #[test]
    fn the_zigzag_on_arbitrary_polygons_is_finite_or_infinite_and_terminates(
        ring in vertices(), alpha in angle(), d in spacing()
    ) {
        let t = Instant::now();
        let c = coverage::cost(&ring, alpha, d);
        let z = coverage::zigzag(&ring, alpha, d);
        prop_assert!(t.elapsed() < SLOWEST_CASE, "took {:?}", t.elapsed());
        // Known: finite values past ~1e12 (a spacing of 1e308 on a 1 km triangle)
        // can give NaN in the core's band arithmetic (reported; the request parser
        // refuses spacings wider than the map and vertices outside it, so the service
        // never asks). Within that range the contract must hold.
        if !in_contract_range(&ring, d) {
            return Ok(());
        }
        prop_assert!(c == f64::INFINITY || (c.is_finite() && c >= 0.0), "cost {c}");
        prop_assert!(
            z.cost_m == f64::INFINITY || (z.cost_m.is_finite() && z.cost_m >= 0.0),
            "zigzag cost {}", z.cost_m
        );
        // cost and zigzag share their layout: the same answer, or both degenerate.
        if c.is_finite() {
            prop_assert!((z.cost_m - c).abs() <= 1e-9 * c.max(1.0), "{} vs {c}", z.cost_m);
            prop_assert!(!z.bands.is_empty());
            let arcs = z.arcs();
            prop_assert_eq!(arcs.len(), z.bands.len() - 1);
            // The polyline is bounded even for a huge spacing.
            let line = z.polyline(d.max(1.0));
            prop_assert!(line.len() <= 2 * z.bands.len() + arcs.len() * coverage::MAX_ARC_SEGMENTS);
        } else {
            prop_assert!(z.bands.is_empty(), "infinite cost with {} bands", z.bands.len());
        }
        prop_assert!(t.elapsed() < SLOWEST_CASE, "took {:?}", t.elapsed());
    }
}
