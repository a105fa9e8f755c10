//! QGroundControl's `.plan` file (JSON, `fileType` "Plan", version 1), laid out as
//! QGroundControl writes it: the mission of SimpleItem waypoints, and empty geofence
//! and rally point sections. With `params.home` the items begin with a take-off over
//! home and the leg out, and end with the leg back and a landing at home.
//!
//! Field names and key order follow QGroundControl's own files (it writes keys in
//! alphabetical order); `AltitudeMode` and `globalPlanAltitudeMode` take its AltMode
//! values (1 relative, 2 absolute), `frame` the MAV_FRAME of the same choice.

use serde::{Deserialize, Serialize};

use super::mission::{geo_mission, AltitudeFrame, GeoPoint, MissionOptions, MAV_CMD_NAV_WAYPOINT};
use super::waypoints::Waypoints;
use super::ExportError;
use crate::plan::PlanResult;

/// MAV_TYPE_QUADROTOR: QGroundControl's multirotor.
const VEHICLE_MULTIROTOR: u8 = 2;

/// A whole `.plan` file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct QgcPlan {
    /// Always "Plan".
    pub file_type: String,
    /// The geofence (empty).
    pub geo_fence: GeoFence,
    /// "QGroundControl": the writer QGroundControl expects.
    pub ground_station: String,
    /// The mission.
    pub mission: Mission,
    /// Rally points (empty).
    pub rally_points: RallyPoints,
    /// File format version: 1.
    pub version: u32,
}

/// The `geoFence` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeoFence {
    /// Circular fences.
    pub circles: Vec<serde_json::Value>,
    /// Polygon fences.
    pub polygons: Vec<serde_json::Value>,
    /// Section version: 2.
    pub version: u32,
}

/// The `rallyPoints` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RallyPoints {
    /// Rally points.
    pub points: Vec<serde_json::Value>,
    /// Section version: 2.
    pub version: u32,
}

/// The `mission` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Mission {
    /// Fixed-wing speed (m/s).
    pub cruise_speed: f64,
    /// MAV_AUTOPILOT of the firmware.
    pub firmware_type: u8,
    /// QGroundControl's AltMode for new items: 1 relative, 2 absolute.
    pub global_plan_altitude_mode: u8,
    /// Multirotor speed (m/s).
    pub hover_speed: f64,
    /// The waypoints.
    pub items: Vec<SimpleItem>,
    /// [latitude, longitude, altitude AMSL] of home.
    pub planned_home_position: [f64; 3],
    /// MAV_TYPE: 2, multirotor.
    pub vehicle_type: u8,
    /// Section version: 2.
    pub version: u32,
}

/// One mission item of type "SimpleItem".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimpleItem {
    /// Only set by QGroundControl for terrain-calculated altitudes: null here.
    #[serde(rename = "AMSLAltAboveTerrain")]
    pub amsl_alt_above_terrain: Option<f64>,
    /// The altitude in the item's frame (m), as in `params[6]`.
    #[serde(rename = "Altitude")]
    pub altitude: f64,
    /// QGroundControl's AltMode: 1 relative, 2 absolute.
    #[serde(rename = "AltitudeMode")]
    pub altitude_mode: u8,
    /// Go on to the next item when reached.
    #[serde(rename = "autoContinue")]
    pub auto_continue: bool,
    /// MAV_CMD: 16 MAV_CMD_NAV_WAYPOINT; with a home, 22 MAV_CMD_NAV_TAKEOFF first and
    /// 21 MAV_CMD_NAV_LAND last.
    pub command: u16,
    /// 1-based position in the mission.
    #[serde(rename = "doJumpId")]
    pub do_jump_id: u32,
    /// MAV_FRAME: 0 global (AMSL), 3 relative to home.
    pub frame: u8,
    /// [hold s, acceptance radius m, pass radius m, yaw (null: unchanged), latitude,
    /// longitude, altitude].
    pub params: [Option<f64>; 7],
    /// Always "SimpleItem".
    #[serde(rename = "type")]
    pub item_type: String,
}

/// QGroundControl's AltMode for a frame.
fn qgc_alt_mode(frame: AltitudeFrame) -> u8 {
    match frame {
        AltitudeFrame::Relative => 1,
        AltitudeFrame::Absolute => 2,
    }
}

/// A SimpleItem's params: a waypoint's hold and acceptance radius; 0 for the
/// take-off's pitch and the landing's abort altitude; yaw unchanged (null).
fn item_params(command: u16, options: &MissionOptions, w: &GeoPoint) -> [Option<f64>; 7] {
    let (p1, p2) = match command {
        MAV_CMD_NAV_WAYPOINT => (options.hold_s, options.acceptance_radius_m),
        _ => (0.0, 0.0),
    };
    [
        Some(p1),
        Some(p2),
        Some(0.0),
        None,
        Some(w.lat),
        Some(w.lon),
        Some(w.alt),
    ]
}

/// The `.plan` file of `result`'s waypoints; serialise it with `serde_json`.
///
/// Fails with [`ExportError::NoOrigin`] without a georeference and
/// [`ExportError::NoPath`] without waypoints.
pub fn qgc_plan(
    result: &PlanResult,
    waypoints: &Waypoints,
    options: &MissionOptions,
) -> Result<QgcPlan, ExportError> {
    let frame = options.altitude_frame;
    let mission = geo_mission(result, waypoints, frame)?;
    // Take-off and transit first, the survey's waypoints, then transit and landing.
    let survey = mission.waypoints.iter().map(|w| (MAV_CMD_NAV_WAYPOINT, w));
    let items = (mission.before.iter().map(|i| (i.command, &i.at)))
        .chain(survey)
        .chain(mission.after.iter().map(|i| (i.command, &i.at)))
        .enumerate()
        .map(|(k, (command, w))| SimpleItem {
            amsl_alt_above_terrain: None,
            altitude: w.alt,
            altitude_mode: qgc_alt_mode(frame),
            auto_continue: true,
            command,
            do_jump_id: k as u32 + 1,
            frame: frame.mav_frame(),
            params: item_params(command, options, w),
            item_type: "SimpleItem".into(),
        })
        .collect();
    Ok(QgcPlan {
        file_type: "Plan".into(),
        geo_fence: GeoFence {
            circles: Vec::new(),
            polygons: Vec::new(),
            version: 2,
        },
        ground_station: "QGroundControl".into(),
        mission: Mission {
            cruise_speed: options.cruise_speed_mps,
            firmware_type: options.firmware.mav_autopilot(),
            global_plan_altitude_mode: qgc_alt_mode(frame),
            hover_speed: options.hover_speed_mps,
            items,
            planned_home_position: [mission.home.lat, mission.home.lon, mission.home.alt],
            vehicle_type: VEHICLE_MULTIROTOR,
            version: 2,
        },
        rally_points: RallyPoints {
            points: Vec::new(),
            version: 2,
        },
        version: 1,
    })
}
