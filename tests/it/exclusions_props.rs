//! Property tests of holes and no-fly zones on random areas, checked with `geo`
//! (its buffers, boolean operations and distances), not with the planner's own
//! cell decomposition or grown rings:
//! - no segment of the path or of the waypoints comes closer to a zone than its
//!   margin (exact segment–polygon distance);
//! - at least 99 % of area − holes − zones lies within D/2 of a band (the union of
//!   the bands' round-capped buffers) when the zones are grown by their margins and
//!   the grid's share (one planning cell and a map cell's diagonal: band ends lie
//!   in free columns, and columns touching a zone grown by margin and planning cell
//!   are blocked); at least 95 % with the zones grown by their margins alone;
//! - no band runs over a hole wider than a band except within D/2 of something to
//!   cover (a band over a wide hole is there for the rest of its strip).

use fm2cover::control::Control;
use fm2cover::coverage::Band;
use fm2cover::plan::{plan_request, PlanResult};
use fm2cover::request::{Limits, PlanRequest};
use geo::{
    Area, BooleanOps, Buffer, Distance, Euclidean, Length, Line, LineString, MultiLineString,
    MultiPolygon, Polygon,
};
use proptest::prelude::*;
use serde_json::{json, Value};

/// A ring as a `geo` polygon.
pub fn ring(points: &[[f64; 2]]) -> Polygon {
    Polygon::new(
        LineString::from(points.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
        vec![],
    )
}

/// The least distance from a segment of `line` to `zone` (0 inside or across).
pub fn closest(line: &[[f64; 2]], zone: &Polygon) -> f64 {
    match line {
        [p] => Euclidean.distance(&geo::Point::new(p[0], p[1]), zone),
        _ => line
            .windows(2)
            .map(|w| Euclidean.distance(&Line::new((w[0][0], w[0][1]), (w[1][0], w[1][1])), zone))
            .fold(f64::INFINITY, f64::min),
    }
}

/// Area − holes − zones grown by their margins (`geo`'s buffer).
pub fn target(
    area: &[[f64; 2]],
    holes: &[Vec<[f64; 2]>],
    zones: &[(Vec<[f64; 2]>, f64)],
) -> MultiPolygon {
    let mut out: Vec<Polygon> = holes.iter().map(|h| ring(h)).collect();
    for (z, margin) in zones {
        let p = ring(z);
        if *margin > 0.0 {
            out.extend(p.buffer(*margin).0);
        } else {
            out.push(p);
        }
    }
    let area = MultiPolygon::new(vec![ring(area)]);
    if out.is_empty() {
        area
    } else {
        area.difference(&geo::unary_union(&out))
    }
}

/// The union of the bands' buffers of radius `r` (round caps).
pub fn band_footprint(bands: &[Band], r: f64) -> MultiPolygon {
    let parts: Vec<Polygon> = bands
        .iter()
        .flat_map(|b| {
            LineString::from(vec![(b.start[0], b.start[1]), (b.end[0], b.end[1])])
                .buffer(r)
                .0
        })
        .collect();
    geo::unary_union(&parts)
}

/// The part of `target` within `r` of a band, as a fraction.
pub fn band_coverage(target: &MultiPolygon, bands: &[Band], r: f64) -> f64 {
    target
        .intersection(&band_footprint(bands, r))
        .unsigned_area()
        / target.unsigned_area()
}

/// The length of the bands over `hole` farther than `r` (+1 mm) from `target`.
pub fn useless_over(hole: &Polygon, target: &MultiPolygon, bands: &[Band], r: f64) -> f64 {
    let reach = target.buffer(r + 1e-3);
    let hole = MultiPolygon::new(vec![hole.clone()]);
    bands
        .iter()
        .map(|b| {
            let seg = MultiLineString::new(vec![LineString::from(vec![
                (b.start[0], b.start[1]),
                (b.end[0], b.end[1]),
            ])]);
            let inside = hole.clip(&seg, false);
            let away = reach.clip(&inside, true);
            away.0.iter().map(|l| Euclidean.length(l)).sum::<f64>()
        })
        .sum()
}

/// Whether a hole holds a disc of diameter `d` (wider than a band).
pub fn wide(hole: &Polygon, d: f64) -> bool {
    hole.buffer(-d / 2.0).unsigned_area() > 0.0
}

fn xy(points: &[[f64; 3]]) -> Vec<[f64; 2]> {
    points.iter().map(|p| [p[0], p[1]]).collect()
}

/// A random scene: a heptagon of radii 230–280 m around (350, 300) on a flat
/// 70 × 60 map of 10 m cells; up to three holes, one per quadrant slot of the
/// inner 280 m square (so they neither cross each other nor the outer ring); up to
/// two rectangular zones anywhere, margins 5–25 m.
#[derive(Debug, Clone)]
struct Scene {
    area: Vec<[f64; 2]>,
    holes: Vec<Vec<[f64; 2]>>,
    zones: Vec<(Vec<[f64; 2]>, f64)>,
}

fn rect(x: f64, y: f64, w: f64, h: f64) -> Vec<[f64; 2]> {
    vec![[x, y], [x + w, y], [x + w, y + h], [x, y + h]]
}

fn scene() -> impl Strategy<Value = Scene> {
    let radii = prop::collection::vec(230.0..280.0f64, 7);
    let hole = (
        0usize..4,
        0.0..1.0f64,
        0.0..1.0f64,
        10.0..120.0f64,
        10.0..120.0f64,
        any::<bool>(),
    );
    let holes = prop::collection::vec(hole, 0..=3);
    let zone = (
        40.0..560.0f64,
        40.0..460.0f64,
        20.0..200.0f64,
        20.0..120.0f64,
        5.0..25.0f64,
    );
    let zones = prop::collection::vec(zone, 0..=2);
    (radii, holes, zones).prop_map(|(radii, holes, zones)| {
        let area = radii
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let t = std::f64::consts::TAU * k as f64 / 7.0;
                [350.0 + r * t.cos(), 300.0 + r * t.sin()]
            })
            .collect();
        let mut slots = [false; 4];
        let holes = holes
            .into_iter()
            .filter(|h| !std::mem::replace(&mut slots[h.0], true))
            .map(|(slot, u, v, w, h, triangle)| {
                let (x0, y0) = (
                    210.0 + 140.0 * (slot % 2) as f64,
                    160.0 + 140.0 * (slot / 2) as f64,
                );
                let (x, y) = (
                    x0 + u * (139.0 - w.min(139.0)),
                    y0 + v * (139.0 - h.min(139.0)),
                );
                let (w, h) = (w.min(139.0), h.min(139.0));
                if triangle {
                    vec![[x, y], [x + w, y], [x + w / 3.0, y + h]]
                } else {
                    rect(x, y, w, h)
                }
            })
            .collect();
        let zones = zones
            .into_iter()
            .map(|(x, y, w, h, m)| (rect(x, y, w, h), m))
            .collect();
        Scene { area, holes, zones }
    })
}

fn request(s: &Scene, d: f64) -> Value {
    let (w, h) = (70, 60);
    json!({
        "map": {"width": w, "height": h, "layers": 12, "cell_size_m": 10.0,
                "elevation_m": vec![20.0; w * h]},
        "area": {"polygon": s.area, "holes": s.holes},
        "no_fly": s.zones.iter().map(|(z, m)| json!({"polygon": z, "margin_m": m})).collect::<Vec<_>>(),
        "params": {"band_spacing_m": d, "flight_level_m": 15.0,
                   "de": {"population": 8, "generations": 4, "seed": 3}}
    })
}

fn plan(v: &Value) -> Result<PlanResult, String> {
    let req: PlanRequest = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
    plan_request(&req, &Limits::default(), &Control::new()).map_err(|e| e.to_string())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(18), ..ProptestConfig::default() })]

    #[test]
    fn random_holes_and_zones_are_kept_out_of_and_the_rest_covered(s in scene(), d in 50.0..90.0f64) {
        let v = request(&s, d);
        let t = target(&s.area, &s.holes, &s.zones);
        let r = match plan(&v) {
            Ok(r) => r,
            // Refused only when nothing is left to cover.
            Err(e) => {
                prop_assert!(e.contains("nothing of the area"), "{e}");
                prop_assert!(t.unsigned_area() < 0.05 * ring(&s.area).unsigned_area(), "{e}");
                return Ok(());
            }
        };
        for (z, margin) in &s.zones {
            let zone = ring(z);
            for (what, line) in [("path", xy(&r.path)), ("waypoints", xy(&r.waypoints.points))] {
                let gap = closest(&line, &zone);
                prop_assert!(gap >= margin - 1e-6, "the {} comes {:.3} m from a zone (margin {:.1})", what, gap, margin);
            }
        }
        let covered = band_coverage(&t, &r.bands, d / 2.0);
        prop_assert!(covered >= 0.95, "bands cover {:.4} of area − holes − zones", covered);
        let grid = 10.0 + 10.0 * std::f64::consts::SQRT_2;
        let wider: Vec<_> = s.zones.iter().map(|(z, m)| (z.clone(), m + grid)).collect();
        let reach = target(&s.area, &s.holes, &wider);
        let reached = band_coverage(&reach, &r.bands, d / 2.0);
        prop_assert!(reached >= 0.99, "bands cover {:.4} of what the free columns reach", reached);
        for h in &s.holes {
            let hole = ring(h);
            if wide(&hole, d) {
                let away = useless_over(&hole, &t, &r.bands, d / 2.0);
                prop_assert!(away < 1e-3, "bands run {:.3} m over a wide hole with nothing to cover", away);
            }
        }
    }
}
