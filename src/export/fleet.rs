//! A fleet plan's exports: one sortie as a plan of its own (for `.plan`, WPL and
//! KML: `?vehicle=1&sortie=2`), every sortie's mission files in one zip, and the
//! vehicles' flights in the GeoJSON, one colour each.

use std::io::Write;

use ::geojson::{Feature, GeometryValue};
use serde_json::json;

use super::format::{render, Format, Layout};
use super::geojson::feature;
use super::mission::MissionOptions;
use super::ExportError;
use crate::control::Control;
use crate::plan::PlanResult;
use crate::terrain::GeoOrigin;

/// The vehicles' colours in the GeoJSON (`stroke`, as simplestyle reads it), in turn.
pub const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// Sortie `sortie` of vehicle `vehicle` (both 1-based) of a fleet plan as a plan of
/// its own: its survey path, waypoints, legs and photos, the rest the fleet's.
pub fn sortie_result(
    r: &PlanResult,
    vehicle: usize,
    sortie: usize,
) -> Result<PlanResult, ExportError> {
    let f = r.fleet.as_ref().ok_or_else(|| {
        ExportError::NoSortie("vehicle= and sortie= need a plan made with a fleet".into())
    })?;
    let v = vehicle
        .checked_sub(1)
        .and_then(|i| f.vehicles.get(i))
        .ok_or_else(|| {
            ExportError::NoSortie(format!(
                "vehicle {vehicle}: the fleet has vehicles 1 to {}",
                f.vehicles.len()
            ))
        })?;
    let s = sortie
        .checked_sub(1)
        .and_then(|i| v.sorties.get(i))
        .ok_or_else(|| {
            ExportError::NoSortie(format!(
                "sortie {sortie}: vehicle {vehicle} flies sorties 1 to {}",
                v.sorties.len()
            ))
        })?;
    Ok(PlanResult {
        path: s.path.clone(),
        path_length_m: s.path_length_m,
        waypoints: s.waypoints.clone(),
        transit: Some(s.transit.clone()),
        mission_length_m: Some(s.length_m),
        flight_level: s.flight_level,
        coverage: s.coverage,
        survey: s.survey.clone(),
        fleet: None,
        ..r.clone()
    })
}

/// Every sortie's `.plan`, WPL and KML in one zip: `vehicle1/sortie1.plan`, …; a
/// plan without a fleet as `fm2cover.plan`, `fm2cover.waypoints`, `fm2cover.kml`.
pub fn zip(
    r: &PlanResult,
    mission: &MissionOptions,
    control: &Control,
) -> Result<Vec<u8>, ExportError> {
    let mut plans: Vec<(String, PlanResult)> = Vec::new();
    match &r.fleet {
        Some(f) => {
            for (i, v) in f.vehicles.iter().enumerate() {
                for j in 0..v.sorties.len() {
                    let name = format!("vehicle{}/sortie{}", i + 1, j + 1);
                    plans.push((name, sortie_result(r, i + 1, j + 1)?));
                }
            }
        }
        None => plans.push(("fm2cover".into(), r.clone())),
    }
    let failed = |e: &dyn std::fmt::Display| ExportError::NoSortie(format!("writing the zip: {e}"));
    let mission = &MissionOptions {
        vehicle: None,
        sortie: None,
        ..*mission
    };
    let mut out = ::zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = ::zip::write::SimpleFileOptions::default()
        .compression_method(::zip::CompressionMethod::Deflated);
    for (name, one) in &plans {
        for (format, ext) in [
            (Format::Qgc, "plan"),
            (Format::Wpl, "waypoints"),
            (Format::Kml, "kml"),
        ] {
            let bytes = match render(one, format, mission, Layout::Pretty, control) {
                Ok(x) => x.bytes,
                Err(super::format::RenderError::Export(e)) => return Err(e),
                Err(e) => return Err(failed(&e)),
            };
            out.start_file(format!("{name}.{ext}"), options)
                .map_err(|e| failed(&e))?;
            out.write_all(&bytes).map_err(|e| failed(&e))?;
        }
    }
    Ok(out.finish().map_err(|e| failed(&e))?.into_inner())
}

/// Each vehicle's home (role `fleet_home`) and each sortie's whole flight, legs
/// included (role `sortie`), coloured by vehicle.
pub fn fleet_features(origin: &GeoOrigin, r: &PlanResult) -> Vec<Feature> {
    let Some(f) = &r.fleet else { return Vec::new() };
    let ll = |p: &[f64; 3]| {
        let [lon, lat] = origin.to_lon_lat(p[0], p[1]);
        vec![lon, lat, p[2]]
    };
    let mut out = Vec::new();
    for (i, v) in f.vehicles.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let [lon, lat] = origin.to_lon_lat(v.home[0], v.home[1]);
        out.push(feature(
            GeometryValue::new_point(vec![lon, lat]),
            "fleet_home",
            json!({"vehicle": i + 1, "marker-color": colour}),
        ));
        for (j, s) in v.sorties.iter().enumerate() {
            let line: Vec<Vec<f64>> = s
                .transit
                .out
                .iter()
                .chain(&s.path)
                .chain(&s.transit.back)
                .map(ll)
                .collect();
            out.push(feature(
                GeometryValue::new_line_string(line),
                "sortie",
                json!({
                    "vehicle": i + 1,
                    "sortie": j + 1,
                    "stroke": colour,
                    "bands": s.bands,
                    "length_m": s.length_m,
                    "time_s": s.time_s,
                    "start_s": s.start_s,
                }),
            ));
        }
    }
    out
}
