//! `fm2cover plan --dem FILE --area FILE [--params FILE]`: the request built from a
//! DEM file and a GeoJSON area, so the common case needs no JSON wrapping.

use std::path::Path;

use base64::Engine;
use serde_json::{json, Value};

use crate::request::{read_request, PlanRequest};

/// The plan request of a DEM file (GeoTIFF, or .hgt placed by its name), a GeoJSON
/// area and optional `params`; or why not.
pub fn request(dem: &Path, area: &Path, params: Option<&Path>) -> Result<PlanRequest, String> {
    let bytes = std::fs::read(dem).map_err(|e| format!("cannot read {}: {e}", dem.display()))?;
    let data = base64::engine::general_purpose::STANDARD.encode(&bytes);
    let name = dem
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let is_tiff = bytes.starts_with(b"II") || bytes.starts_with(b"MM");
    let map = if is_tiff {
        json!({ "geotiff": data })
    } else {
        json!({ "hgt": { "data": data, "name": name } })
    };
    let area = polygon_of(&read_json(area)?)
        .ok_or_else(|| format!("{}: no GeoJSON Polygon in it", area.display()))?;
    let params = match params {
        Some(p) => read_json(p)?,
        None => json!({}),
    };
    let body = json!({ "map": map, "area": area, "params": params });
    read_request(&serde_json::to_vec(&body).map_err(|e| e.to_string())?).map_err(|e| e.to_string())
}

fn read_json(path: &Path) -> Result<Value, String> {
    let text = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_slice(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The Polygon geometry of a GeoJSON Polygon, Feature or FeatureCollection (its
/// first polygon feature).
fn polygon_of(v: &Value) -> Option<Value> {
    match v.get("type")?.as_str()? {
        "Polygon" => Some(json!({"type": "Polygon", "coordinates": v.get("coordinates")?})),
        "Feature" => polygon_of(v.get("geometry")?),
        "FeatureCollection" => v.get("features")?.as_array()?.iter().find_map(polygon_of),
        _ => None,
    }
}
