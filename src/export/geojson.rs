//! GeoJSON (RFC 7946): the area, the zigzag and the FM² path as a FeatureCollection
//! in WGS84 longitude/latitude, altitudes in metres; with a home, the home and the
//! transit legs too.

use ::geojson::{Feature, FeatureCollection, Geometry, GeometryValue, JsonObject};
use serde_json::json;

use crate::plan::{PlanResult, ZigzagResult};
use crate::terrain::GeoOrigin;

/// Why a result cannot be exported.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExportError {
    /// Geographic formats need the map's georeference.
    #[error("this format needs map.origin (the WGS84 position of the map's south-west corner) in the request")]
    NoOrigin,
    /// Mission files need at least one waypoint.
    #[error("the plan has no path to turn into waypoints")]
    NoPath,
    /// QGroundControl's Survey item needs a survey: a plan with `params.camera`.
    #[error("survey=true needs a plan made with params.camera")]
    NoSurvey,
    /// The request's control was cancelled while writing (time limit, client gone).
    #[error("writing the result was cancelled")]
    Cancelled,
    /// A fleet plan's sortie asked for that it does not have, or mission files of a
    /// fleet plan without the sortie.
    #[error("{0}")]
    NoSortie(String),
}

/// A plan as a FeatureCollection: the area (Polygon), the zigzag (LineString) and
/// the path (LineString of [lon, lat, altitude m]), with the plan's figures as
/// properties.
pub fn plan_geojson(r: &PlanResult) -> Result<FeatureCollection, ExportError> {
    plan_geojson_with(r, false)
}

/// [`plan_geojson`], with a survey's photos as Points of [lon, lat, altitude m]
/// (role `photo`) and, with `footprints`, each photo's footprint as a Polygon (role
/// `footprint`).
pub fn plan_geojson_with(
    r: &PlanResult,
    footprints: bool,
) -> Result<FeatureCollection, ExportError> {
    let origin = r.origin.as_ref().ok_or(ExportError::NoOrigin)?;
    let mut summary = props(json!({
        "alpha_deg": r.alpha_deg,
        "cost_m": r.cost_m,
        "path_length_m": r.path_length_m,
        "band_spacing_m": r.band_spacing_m,
        "flight_level": r.flight_level,
        "coverage": r.coverage,
    }));
    if let Some(m) = r.mission_length_m {
        summary.insert("mission_length_m".into(), json!(m));
    }
    if let Some(dem) = &r.grid.dem {
        summary.insert("dem".into(), json!(dem));
        summary.insert("notes".into(), json!(crate::export::mission::dem_note(dem)));
    }
    let path: Vec<Vec<f64>> = r
        .path
        .iter()
        .map(|p| {
            let [lon, lat] = origin.to_lon_lat(p[0], p[1]);
            vec![lon, lat, p[2]]
        })
        .collect();
    let mut features = base_features(origin, &r.area, &r.zigzag, &summary);
    features.push(feature(
        GeometryValue::new_line_string(path),
        "path",
        json!({ "length_m": r.path_length_m, "flight_level": r.flight_level }),
    ));
    if let Some(t) = &r.transit {
        features.extend(transit_features(origin, t));
    }
    if let Some(s) = &r.survey {
        features.extend(super::triggers::photo_features(origin, s, footprints));
    }
    features.extend(super::fleet::fleet_features(origin, r));
    features.extend(super::fences::geojson_features(origin, r));
    Ok(collection(features, summary))
}

/// With a home: the home (Point, role `home`) and each transit leg (LineString of
/// [lon, lat, altitude m], role `transit`, `leg` "out" or "back").
fn transit_features(origin: &GeoOrigin, t: &crate::plan::TransitReport) -> Vec<Feature> {
    let ll = |p: &[f64; 3]| {
        let [lon, lat] = origin.to_lon_lat(p[0], p[1]);
        vec![lon, lat, p[2]]
    };
    let leg = |points: &[[f64; 3]], name: &str, length_m: f64| {
        feature(
            GeometryValue::new_line_string(points.iter().map(ll).collect::<Vec<_>>()),
            "transit",
            json!({ "leg": name, "length_m": length_m, "agl_m": t.agl_m }),
        )
    };
    vec![
        feature(
            GeometryValue::new_point(ll(&t.home)),
            "home",
            json!({ "ground_m": t.home[2] }),
        ),
        leg(&t.out, "out", t.out_m),
        leg(&t.back, "back", t.back_m),
    ]
}

/// A zigzag-only answer as a FeatureCollection of the area and the zigzag.
pub fn zigzag_geojson(r: &ZigzagResult) -> Result<FeatureCollection, ExportError> {
    let origin = r.origin.as_ref().ok_or(ExportError::NoOrigin)?;
    let summary = props(json!({
        "alpha_deg": r.alpha_deg,
        "cost_m": r.cost_m,
        "band_spacing_m": r.band_spacing_m,
        "coverage": r.coverage,
    }));
    Ok(collection(
        base_features(origin, &r.area, &r.zigzag, &summary),
        summary,
    ))
}

fn base_features(
    origin: &GeoOrigin,
    area: &[[f64; 2]],
    zigzag: &[[f64; 2]],
    summary: &JsonObject,
) -> Vec<Feature> {
    // RFC 7946 §3.1.6: exterior rings are counter-clockwise and closed.
    let mut ring: Vec<[f64; 2]> = area.to_vec();
    let signed: f64 = (0..ring.len())
        .map(|k| {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    if signed < 0.0 {
        ring.reverse();
    }
    if let Some(&first) = ring.first() {
        ring.push(first);
    }
    let lon_lat = |p: &[f64; 2]| origin.to_lon_lat(p[0], p[1]).to_vec();
    let area_ll: Vec<Vec<f64>> = ring.iter().map(lon_lat).collect();
    let zigzag_ll: Vec<Vec<f64>> = zigzag.iter().map(lon_lat).collect();
    vec![
        feature(GeometryValue::new_polygon([area_ll]), "area", json!({})),
        feature(
            GeometryValue::new_line_string(zigzag_ll),
            "zigzag",
            json!({ "cost_m": summary.get("cost_m"), "alpha_deg": summary.get("alpha_deg") }),
        ),
    ]
}

fn props(v: serde_json::Value) -> JsonObject {
    match v {
        serde_json::Value::Object(m) => m,
        _ => JsonObject::new(),
    }
}

pub(super) fn feature(geometry: GeometryValue, role: &str, extra: serde_json::Value) -> Feature {
    let mut properties = props(extra);
    properties.insert("role".into(), json!(role));
    Feature {
        geometry: Some(Geometry::new(geometry)),
        properties: Some(properties),
        ..Feature::default()
    }
}

fn collection(features: Vec<Feature>, summary: JsonObject) -> FeatureCollection {
    let mut foreign = JsonObject::new();
    foreign.insert("properties".into(), serde_json::Value::Object(summary));
    FeatureCollection {
        bbox: None,
        features,
        foreign_members: Some(foreign),
    }
}
