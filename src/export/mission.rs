//! What the mission files share: the altitude frame, the autopilot's settings, and
//! the waypoints in WGS84 with their altitudes in the chosen frame.
//!
//! Altitudes: the map's vertical datum is taken as mean sea level, so a path height z
//! is an altitude above mean sea level (AMSL). That holds when the elevations come
//! from a DEM referred to MSL (most national DEMs, SRTM, Copernicus: EGM96/EGM2008
//! geoid heights). Over a map of another datum (ellipsoidal heights, or heights
//! relative to a local point) absolute altitudes are off by that datum's offset, and
//! the relative frame is the safe choice: it only uses height differences.

use serde::{Deserialize, Serialize};

use super::waypoints::Waypoints;
use super::ExportError;
use crate::plan::PlanResult;
use crate::terrain::GeoOrigin;

/// What a mission file's notes say of a DEM file's heights.
pub fn dem_note(dem: &crate::terrain::dem::DemInfo) -> String {
    format!(
        "Ground from a {} DEM in {}, heights taken as {} (above the geoid, as SRTM and Copernicus give them); absolute altitudes are AMSL.",
        dem.format, dem.crs, dem.vertical_datum
    )
}

/// MAV_CMD_NAV_WAYPOINT.
pub const MAV_CMD_NAV_WAYPOINT: u16 = 16;
/// MAV_CMD_NAV_LAND: the mission with a home ends landing there.
pub const MAV_CMD_NAV_LAND: u16 = 21;
/// MAV_CMD_NAV_TAKEOFF: the mission with a home begins with it, over home.
pub const MAV_CMD_NAV_TAKEOFF: u16 = 22;

/// The altitude frame of mission items.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AltitudeFrame {
    /// Above mean sea level (the map's datum taken as MSL): MAV_FRAME_GLOBAL (0).
    #[default]
    Absolute,
    /// Above the home position, the ground under the first waypoint:
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT (3).
    Relative,
}

impl AltitudeFrame {
    /// The MAV_FRAME number.
    pub fn mav_frame(self) -> u8 {
        match self {
            Self::Absolute => 0,
            Self::Relative => 3,
        }
    }
}

/// The autopilot the mission is for (MAV_AUTOPILOT).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Firmware {
    /// PX4 (MAV_AUTOPILOT_PX4, 12).
    #[default]
    Px4,
    /// ArduPilot (MAV_AUTOPILOT_ARDUPILOTMEGA, 3).
    Ardupilot,
    /// Any autopilot (MAV_AUTOPILOT_GENERIC, 0).
    Generic,
}

impl Firmware {
    /// The MAV_AUTOPILOT number.
    pub fn mav_autopilot(self) -> u8 {
        match self {
            Self::Px4 => 12,
            Self::Ardupilot => 3,
            Self::Generic => 0,
        }
    }
}

/// Settings of the mission files.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MissionOptions {
    /// Altitude frame of the waypoints.
    pub altitude_frame: AltitudeFrame,
    /// The autopilot.
    pub firmware: Firmware,
    /// Cruise speed for fixed wings (m/s; QGroundControl's default 15).
    pub cruise_speed_mps: f64,
    /// Speed for multirotors (m/s; QGroundControl's default 5).
    pub hover_speed_mps: f64,
    /// Hold time at each waypoint (s, param 1).
    pub hold_s: f64,
    /// Acceptance radius (m, param 2); 0 leaves it to the autopilot's setting.
    pub acceptance_radius_m: f64,
    /// GeoJSON: each photo's footprint as a Polygon too (`?footprints=true`).
    pub footprints: bool,
    /// QGC `.plan`: the survey as QGroundControl's editable Survey item
    /// (`?survey=true`), its items fm2cover's own.
    pub survey: bool,
    /// A fleet plan's vehicle (1-based, `?vehicle=`): its sortie's mission file.
    pub vehicle: Option<usize>,
    /// The vehicle's sortie (1-based, `?sortie=`, default 1).
    pub sortie: Option<usize>,
}

impl Default for MissionOptions {
    fn default() -> Self {
        Self {
            altitude_frame: AltitudeFrame::Absolute,
            firmware: Firmware::Px4,
            cruise_speed_mps: 15.0,
            hover_speed_mps: 5.0,
            hold_s: 0.0,
            acceptance_radius_m: 0.0,
            footprints: false,
            survey: false,
            vehicle: None,
            sortie: None,
        }
    }
}

/// A position in WGS84 with its altitude in the mission's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoPoint {
    /// Latitude (degrees).
    pub lat: f64,
    /// Longitude (degrees).
    pub lon: f64,
    /// Altitude (m) in the mission's frame (for the home position: always AMSL).
    pub alt: f64,
}

/// A mission item other than a survey waypoint: its MAV_CMD and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionItem {
    /// MAV_CMD: [`MAV_CMD_NAV_TAKEOFF`], [`MAV_CMD_NAV_WAYPOINT`] (transit) or
    /// [`MAV_CMD_NAV_LAND`].
    pub command: u16,
    /// Where, altitude in the mission's frame.
    pub at: GeoPoint,
}

/// The home position and the waypoints of a mission, in WGS84.
#[derive(Debug, Clone, PartialEq)]
pub struct GeoMission {
    /// `params.home` on the ground, or else the ground under the first waypoint;
    /// altitude AMSL.
    pub home: GeoPoint,
    /// The survey's waypoints, altitudes in `frame`.
    pub waypoints: Vec<GeoPoint>,
    /// The frame of the waypoints' altitudes.
    pub frame: AltitudeFrame,
    /// Items before the survey's waypoints: with a home, the take-off over it and the
    /// transit leg's waypoints; empty without.
    pub before: Vec<MissionItem>,
    /// Items after them: with a home, the transit leg back and the landing at home.
    pub after: Vec<MissionItem>,
}

/// The waypoints of `result` in WGS84, altitudes in `frame`: z in the absolute
/// frame, z − home ground in the relative frame.
pub fn geo_mission(
    result: &PlanResult,
    waypoints: &Waypoints,
    frame: AltitudeFrame,
) -> Result<GeoMission, ExportError> {
    let origin = result.origin.as_ref().ok_or(ExportError::NoOrigin)?;
    let mut mission = geo_mission_at(origin, waypoints, frame)?;
    if let Some(t) = &result.transit {
        with_transit(&mut mission, origin, t);
    }
    Ok(mission)
}

/// Home moved to `params.home`, relative altitudes referred to its ground, and the
/// take-off, the transit legs' waypoints and the landing around the survey's. The
/// legs' ends shared with the take-off and the survey are not repeated.
fn with_transit(mission: &mut GeoMission, origin: &GeoOrigin, t: &crate::plan::TransitReport) {
    let ground = t.home[2];
    let reference = match mission.frame {
        AltitudeFrame::Absolute => 0.0,
        AltitudeFrame::Relative => ground,
    };
    if mission.frame == AltitudeFrame::Relative {
        let shift = mission.home.alt - ground;
        for w in &mut mission.waypoints {
            w.alt += shift;
        }
    }
    let at = |p: [f64; 3]| {
        let [lon, lat] = origin.to_lon_lat(p[0], p[1]);
        GeoPoint {
            lat,
            lon,
            alt: p[2] - reference,
        }
    };
    let item = |command, p| MissionItem { command, at: at(p) };
    let home = [t.home[0], t.home[1], ground];
    mission.home = GeoPoint {
        alt: ground,
        ..at(home)
    };
    let over_home = [t.home[0], t.home[1], ground + t.agl_m];
    let out = t.out_waypoints.iter().skip(1);
    let out = out.take(t.out_waypoints.len().saturating_sub(2));
    mission.before = std::iter::once(item(MAV_CMD_NAV_TAKEOFF, over_home))
        .chain(out.map(|p| item(MAV_CMD_NAV_WAYPOINT, *p)))
        .collect();
    mission.after = t
        .back_waypoints
        .iter()
        .skip(1)
        .map(|p| item(MAV_CMD_NAV_WAYPOINT, *p))
        .chain(std::iter::once(item(MAV_CMD_NAV_LAND, home)))
        .collect();
}

/// [`geo_mission`] for any georeference (a replan, a zigzag-only answer).
pub fn geo_mission_at(
    origin: &GeoOrigin,
    waypoints: &Waypoints,
    frame: AltitudeFrame,
) -> Result<GeoMission, ExportError> {
    let (Some(first), Some(home_ground)) = (waypoints.points.first(), waypoints.home_ground_m)
    else {
        return Err(ExportError::NoPath);
    };
    let reference = match frame {
        AltitudeFrame::Absolute => 0.0,
        AltitudeFrame::Relative => home_ground,
    };
    let at = |p: &[f64; 3], alt: f64| {
        let [lon, lat] = origin.to_lon_lat(p[0], p[1]);
        GeoPoint { lat, lon, alt }
    };
    Ok(GeoMission {
        home: at(first, home_ground),
        waypoints: waypoints
            .points
            .iter()
            .map(|p| at(p, p[2] - reference))
            .collect(),
        frame,
        before: Vec::new(),
        after: Vec::new(),
    })
}
