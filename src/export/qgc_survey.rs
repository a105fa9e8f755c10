//! The `.plan` with QGroundControl's editable Survey (`?format=qgc&survey=true`):
//! one `ComplexItem` of type `survey` whose `TransectStyleComplexItem` carries the
//! camera (`CameraCalc`), the overlaps and the distance to the surface in
//! QGroundControl's terms, and whose `Items` are fm2cover's own 3D waypoints and
//! camera commands.
//!
//! The layout follows QGroundControl's writers (SURVEY.md §c4):
//! `SurveyComplexItem::_saveCommon` (version 5), `TransectStyleComplexItem::_save`
//! (version 2) and `CameraCalc::save` (version 2). QGroundControl uploads `Items` as
//! they are and regenerates them only if the pilot edits the pattern, so the
//! vehicle flies fm2cover's path while the pilot sees a survey.
//!
//! - `DistanceMode` 3, "calculated above terrain": each item carries its own AMSL
//!   altitude (frame 0), as fm2cover's constant height above the ground does; that
//!   mode needs the terrain adjustment keys, written with fm2cover's own figures
//!   (the waypoint tolerance, the path's steepest climb at the speed).
//! - `CameraName` "Custom Camera" with the figures, so any QGroundControl version
//!   reads it without its own camera list.
//! - `angle` is QGroundControl's transect heading, degrees clockwise from north:
//!   90° − α.

use serde_json::{json, Value};

use super::mission::{AltitudeFrame, MissionOptions};
use super::qgc::{mission_items, qgc_plan};
use super::waypoints::Waypoints;
use super::ExportError;
use crate::plan::photos::point_at;
use crate::plan::PlanResult;

/// QGroundControl's AltMode "calculated above terrain".
const DISTANCE_MODE_ABOVE_TERRAIN: u8 = 3;
/// QGroundControl's AltMode "relative to home".
const DISTANCE_MODE_RELATIVE: u8 = 1;

/// The `.plan` of `result` with its survey as one QGroundControl Survey item.
pub fn qgc_survey_plan(
    result: &PlanResult,
    waypoints: &Waypoints,
    options: &MissionOptions,
) -> Result<Value, ExportError> {
    let survey = result.survey.as_ref().ok_or(ExportError::NoSurvey)?;
    let origin = result.origin.as_ref().ok_or(ExportError::NoOrigin)?;
    let plan = qgc_plan(result, waypoints, options)?;
    let items = mission_items(result, waypoints, options, 1)?;
    let s = &survey.settings;
    let c = &s.camera;
    let lat_lon = |x: f64, y: f64| {
        let [lon, lat] = origin.to_lon_lat(x, y);
        json!([lat, lon])
    };
    let polygon: Vec<Value> = result.area.iter().map(|p| lat_lon(p[0], p[1])).collect();
    let transects: Vec<Value> = survey
        .bands
        .iter()
        .flat_map(|b| [b.entry, b.exit])
        .map(|at| {
            let p = point_at(&result.path, at);
            lat_lon(p[0], p[1])
        })
        .collect();
    let mode = match options.altitude_frame {
        AltitudeFrame::Absolute => DISTANCE_MODE_ABOVE_TERRAIN,
        AltitudeFrame::Relative => DISTANCE_MODE_RELATIVE,
    };
    let speed = options.hover_speed_mps;
    let climb_rate = speed * result.flight_level.max_climb_deg.to_radians().tan();
    let mut transect = json!({
        "version": 2,
        "TurnAroundDistance": 0.0,
        "CameraTriggerInTurnAround": s.trigger_in_turns,
        "HoverAndCapture": s.hover_and_capture,
        "Refly90Degrees": false,
        "CameraShots": survey.photo_count,
        "CameraCalc": {
            "version": 2,
            "CameraName": "Custom Camera",
            "DistanceToSurface": s.height_m,
            "DistanceMode": mode,
            "AdjustedFootprintSide": s.band_spacing_m,
            "AdjustedFootprintFrontal": s.trigger_distance_m,
            "ValueSetIsDistance": false,
            "ImageDensity": s.gsd_cm,
            "FrontalOverlap": 100.0 * s.front_overlap,
            "SideOverlap": 100.0 * s.side_overlap,
            "SensorWidth": c.sensor_width_mm,
            "SensorHeight": c.sensor_height_mm,
            "ImageWidth": c.image_width_px,
            "ImageHeight": c.image_height_px,
            "FocalLength": c.focal_length_mm,
            "Landscape": c.landscape,
            "FixedOrientation": false,
            "MinTriggerInterval": c.min_trigger_interval_s,
        },
        "VisualTransectPoints": transects,
        "Items": items.survey,
    });
    if mode == DISTANCE_MODE_ABOVE_TERRAIN {
        transect["TerrainAdjustTolerance"] = json!(waypoints.tolerance_m);
        transect["TerrainAdjustMaxClimbRate"] = json!(climb_rate);
        transect["TerrainAdjustMaxDescentRate"] = json!(climb_rate);
        transect["TerrainFlightSpeed"] = json!(speed);
    }
    let survey_item = json!({
        "type": "ComplexItem",
        "complexItemType": "survey",
        "version": 5,
        "angle": (90.0 - result.alpha_deg).rem_euclid(360.0),
        "entryLocation": 0,
        "flyAlternateTransects": false,
        "splitConcavePolygons": false,
        "polygon": polygon,
        "TransectStyleComplexItem": transect,
    });
    // The plan's types serialise to JSON without fail.
    let mut v = serde_json::to_value(plan).unwrap_or_default();
    let mut all: Vec<Value> = items.before.iter().map(|i| json!(i)).collect();
    all.push(survey_item);
    all.extend(items.after.iter().map(|i| json!(i)));
    v["mission"]["items"] = json!(all);
    Ok(v)
}
