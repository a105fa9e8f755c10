//! QGroundControl's `.plan` file (JSON, `fileType` "Plan", version 1), laid out as
//! QGroundControl writes it: the mission of SimpleItem waypoints, and empty geofence
//! and rally point sections. With `params.home` the items begin with a take-off over
//! home and the leg out, and end with the leg back and a landing at home.
//!
//! Field names and key order follow QGroundControl's own files (it writes keys in
//! alphabetical order); `AltitudeMode` and `globalPlanAltitudeMode` take its AltMode
//! values (1 relative, 2 absolute), `frame` the MAV_FRAME of the same choice.

use serde::{Deserialize, Serialize};

use super::mission::{
    geo_mission, AltitudeFrame, GeoPoint, MissionItem, MissionOptions, MAV_CMD_NAV_WAYPOINT,
};
use super::triggers::{self, Step};
use super::waypoints::Waypoints;
use super::ExportError;
use crate::plan::PlanResult;

/// MAV_FRAME_MISSION: the frame of commands without a position.
pub const MAV_FRAME_MISSION: u8 = 2;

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
    /// Only set by QGroundControl for terrain-calculated altitudes: null for a
    /// waypoint here; absent from a command without a position (as QGroundControl
    /// writes only a position's altitude keys).
    #[serde(
        rename = "AMSLAltAboveTerrain",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub amsl_alt_above_terrain: Option<Option<f64>>,
    /// The altitude in the item's frame (m), as in `params[6]`; waypoints only.
    #[serde(rename = "Altitude", default, skip_serializing_if = "Option::is_none")]
    pub altitude: Option<f64>,
    /// QGroundControl's AltMode: 1 relative, 2 absolute; waypoints only.
    #[serde(
        rename = "AltitudeMode",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub altitude_mode: Option<u8>,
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
fn item_params(
    command: u16,
    hold_s: f64,
    options: &MissionOptions,
    w: &GeoPoint,
) -> [Option<f64>; 7] {
    let (p1, p2) = match command {
        MAV_CMD_NAV_WAYPOINT => (hold_s, options.acceptance_radius_m),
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
    let items = mission_items(result, waypoints, options, 1)?;
    let home = items.home;
    let items = items
        .before
        .into_iter()
        .chain(items.survey)
        .chain(items.after);
    let items = items.collect();
    Ok(QgcPlan {
        file_type: "Plan".into(),
        geo_fence: geo_fence(result)?,
        ground_station: "QGroundControl".into(),
        mission: Mission {
            cruise_speed: options.cruise_speed_mps,
            firmware_type: options.firmware.mav_autopilot(),
            global_plan_altitude_mode: qgc_alt_mode(frame),
            hover_speed: options.hover_speed_mps,
            items,
            planned_home_position: home,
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

/// The geofence: with holes or no-fly zones, the inclusion fence
/// ([`super::fences::inclusion_ring`]) and each zone grown by its margin as an
/// exclusion fence, laid out as QGroundControl's `QGCFencePolygon::saveToJson` writes
/// them (`inclusion`, `polygon` of [latitude, longitude], `version` 1); empty without.
fn geo_fence(result: &PlanResult) -> Result<GeoFence, ExportError> {
    let origin = result.origin.as_ref().ok_or(ExportError::NoOrigin)?;
    let fence = |inclusion: bool, ring: &[[f64; 2]]| {
        let polygon: Vec<[f64; 2]> = ring
            .iter()
            .map(|p| {
                let [lon, lat] = origin.to_lon_lat(p[0], p[1]);
                [lat, lon]
            })
            .collect();
        serde_json::json!({"inclusion": inclusion, "polygon": polygon, "version": 1})
    };
    let inclusion = super::fences::inclusion_ring(result);
    let polygons = inclusion
        .iter()
        .map(|r| fence(true, r))
        .chain(
            super::fences::exclusion_rings(result)
                .iter()
                .map(|r| fence(false, r)),
        )
        .collect();
    Ok(GeoFence {
        circles: Vec::new(),
        polygons,
        version: 2,
    })
}

/// A mission's items in three runs, numbered on from one to the next.
#[derive(Debug, Clone)]
pub struct MissionItems {
    /// With a home, the take-off over it and the leg out's waypoints; else empty.
    pub before: Vec<SimpleItem>,
    /// The survey's waypoints and `result`'s camera commands.
    pub survey: Vec<SimpleItem>,
    /// With a home, the leg back's waypoints and the landing at home; else empty.
    pub after: Vec<SimpleItem>,
    /// Home as [latitude, longitude, altitude AMSL].
    pub home: [f64; 3],
}

/// The mission's items, numbered from `first_id`: take-off and transit (with a
/// home), the waypoints and `result`'s camera commands, then transit and landing.
pub fn mission_items(
    result: &PlanResult,
    waypoints: &Waypoints,
    options: &MissionOptions,
    first_id: u32,
) -> Result<MissionItems, ExportError> {
    let frame = options.altitude_frame;
    let steps = triggers::steps(waypoints, result.survey.as_ref());
    let mission = geo_mission(result, &triggers::nav_waypoints(waypoints, &steps), frame)?;
    let simple = |command: u16, w: &GeoPoint, do_jump_id: u32, hold_s: f64| SimpleItem {
        amsl_alt_above_terrain: Some(None),
        altitude: Some(w.alt),
        altitude_mode: Some(qgc_alt_mode(frame)),
        auto_continue: true,
        command,
        do_jump_id,
        frame: frame.mav_frame(),
        params: item_params(command, hold_s, options, w),
        item_type: "SimpleItem".into(),
    };
    let mut id = first_id;
    let mut next = || {
        id += 1;
        id - 1
    };
    let transit = |run: &[MissionItem], next: &mut dyn FnMut() -> u32| -> Vec<SimpleItem> {
        run.iter()
            .map(|i| simple(i.command, &i.at, next(), options.hold_s))
            .collect()
    };
    let before = transit(&mission.before, &mut next);
    let mut geo = mission.waypoints.iter();
    let mut survey = Vec::with_capacity(steps.len());
    for step in &steps {
        let do_jump_id = next();
        let at = match step {
            Step::Waypoint { .. } => geo.next(),
            _ => None,
        };
        let item = match (step, at) {
            (Step::Waypoint { hold_s, .. }, Some(w)) => simple(
                MAV_CMD_NAV_WAYPOINT,
                w,
                do_jump_id,
                hold_s.unwrap_or(options.hold_s),
            ),
            _ => {
                let p = step.command_params();
                SimpleItem {
                    amsl_alt_above_terrain: None,
                    altitude: None,
                    altitude_mode: None,
                    auto_continue: true,
                    command: step.command(),
                    do_jump_id,
                    frame: MAV_FRAME_MISSION,
                    params: [p[0], p[1], p[2], p[3], 0.0, 0.0, 0.0].map(Some),
                    item_type: "SimpleItem".into(),
                }
            }
        };
        survey.push(item);
    }
    let after = transit(&mission.after, &mut next);
    let home = [mission.home.lat, mission.home.lon, mission.home.alt];
    Ok(MissionItems {
        before,
        survey,
        after,
        home,
    })
}
