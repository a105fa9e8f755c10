//! The `QGC WPL 110` waypoint text that Mission Planner, QGroundControl and MAVProxy
//! read: a header line, then one tab-separated line per item, home first.
//!
//! Columns: INDEX, CURRENT_WP, COORD_FRAME, COMMAND, PARAM1…PARAM4, LATITUDE,
//! LONGITUDE, ALTITUDE, AUTOCONTINUE. Item 0 is home (current 1, frame 0, altitude
//! AMSL, as Mission Planner writes it); the waypoints follow (command 16) in the
//! chosen altitude frame. With `params.home`, item 0 is that home, the take-off over
//! it (22) and the transit leg's waypoints come before the survey's, and the leg back
//! and the landing at home (21) after.

use std::fmt::Write;

use super::mission::{geo_mission, GeoPoint, MissionItem, MissionOptions, MAV_CMD_NAV_WAYPOINT};
use super::qgc::MAV_FRAME_MISSION;
use super::triggers::{self, Step};
use super::waypoints::Waypoints;
use super::ExportError;
use crate::control::Control;
use crate::plan::PlanResult;

/// The first line of the format.
pub const WPL_HEADER: &str = "QGC WPL 110";

/// The WPL text of `result`'s waypoints, lines ending in `\n`.
///
/// Latitudes and longitudes carry 8 decimals (about a millimetre), altitudes and
/// parameters 6. Fails with [`ExportError::NoOrigin`] without a georeference and
/// [`ExportError::NoPath`] without waypoints, and with [`ExportError::Cancelled`]
/// once `control` is (polled every [`super::POLL_EVERY`] waypoints).
pub fn wpl(
    result: &PlanResult,
    waypoints: &Waypoints,
    options: &MissionOptions,
    control: &Control,
) -> Result<String, ExportError> {
    let steps = triggers::steps(waypoints, result.survey.as_ref());
    let nav = triggers::nav_waypoints(waypoints, &steps);
    let mission = geo_mission(result, &nav, options.altitude_frame)?;
    let mut out = String::new();
    out.push_str(WPL_HEADER);
    out.push('\n');
    line(
        &mut out,
        0,
        true,
        0,
        MAV_CMD_NAV_WAYPOINT,
        [0.0; 4],
        &mission.home,
    );
    let frame = options.altitude_frame.mav_frame();
    // Yaw (param 4) 0, as Mission Planner writes it: ArduPilot ignores the yaw of
    // NAV_WAYPOINT. PX4 would read it as north; the .plan carries null (unchanged).
    let params = [options.hold_s, options.acceptance_radius_m, 0.0, 0.0];
    let mut geo = mission.waypoints.iter();
    let nowhere = GeoPoint {
        lat: 0.0,
        lon: 0.0,
        alt: 0.0,
    };
    // Take-off and transit first, the survey's waypoints and camera commands, then
    // transit and landing.
    let mut index = 0;
    let mut next = || {
        if index % super::POLL_EVERY == 0 {
            control.checkpoint().map_err(|_| ExportError::Cancelled)?;
        }
        index += 1;
        Ok(index)
    };
    // Take-off and landing carry no parameters here; transit waypoints a survey's.
    let transit = |out: &mut String, k: usize, i: &MissionItem| {
        let p = match i.command {
            MAV_CMD_NAV_WAYPOINT => params,
            _ => [0.0; 4],
        };
        line(out, k, false, frame, i.command, p, &i.at);
    };
    for i in &mission.before {
        transit(&mut out, next()?, i);
    }
    for step in &steps {
        let k = next()?;
        match step {
            Step::Waypoint { hold_s, .. } => {
                let w = geo.next().unwrap_or(&nowhere);
                let p = [hold_s.unwrap_or(params[0]), params[1], params[2], params[3]];
                line(&mut out, k, false, frame, MAV_CMD_NAV_WAYPOINT, p, w);
            }
            _ => line(
                &mut out,
                k,
                false,
                MAV_FRAME_MISSION,
                step.command(),
                step.command_params(),
                &nowhere,
            ),
        }
    }
    for i in &mission.after {
        transit(&mut out, next()?, i);
    }
    Ok(out)
}

fn line(
    out: &mut String,
    index: usize,
    current: bool,
    frame: u8,
    command: u16,
    p: [f64; 4],
    at: &GeoPoint,
) {
    // Writing to a String cannot fail.
    let _ = writeln!(
        out,
        "{index}\t{}\t{frame}\t{command}\t{:.6}\t{:.6}\t{:.6}\t{:.6}\t{:.8}\t{:.8}\t{:.6}\t1",
        u8::from(current),
        p[0],
        p[1],
        p[2],
        p[3],
        at.lat,
        at.lon,
        at.alt,
    );
}
