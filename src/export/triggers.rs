//! A survey's camera in the mission files: the items in flight order, waypoints and
//! camera commands as QGroundControl writes a survey (SURVEY.md §c3,
//! `TransectStyleComplexItem::_buildAndAppendMissionItems`), and the photos as
//! GeoJSON features.
//!
//! - Distance triggering: at each band's entry waypoint, MAV_CMD_DO_SET_CAM_TRIGG_DIST
//!   (206) with the trigger distance and "trigger once now"; at each exit waypoint 206
//!   with 0 (stop, one last shot). With `trigger_in_turns` only the last exit stops
//!   it; each entry still re-arms it, so a resumed mission triggers.
//! - Hover and capture: at each photo a waypoint held for the camera's interval (at
//!   least a second), then MAV_CMD_IMAGE_START_CAPTURE (2000) for one image.

use ::geojson::{Feature, GeometryValue};
use serde_json::json;

use super::waypoints::Waypoints;
use crate::plan::survey::{footprint, SurveyReport};
use crate::terrain::GeoOrigin;

/// MAV_CMD_DO_SET_CAM_TRIGG_DIST.
pub const MAV_CMD_DO_SET_CAM_TRIGG_DIST: u16 = 206;
/// MAV_CMD_IMAGE_START_CAPTURE.
pub const MAV_CMD_IMAGE_START_CAPTURE: u16 = 2000;
/// The shortest hold at a hover-and-capture photo (s).
const MIN_HOLD_S: f64 = 1.0;

/// One mission item in the local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// MAV_CMD_NAV_WAYPOINT at [x, y, z], held `hold_s` (None: the mission's hold).
    Waypoint {
        /// Where (m, local frame).
        at: [f64; 3],
        /// Hold time (s), for a hover-and-capture photo.
        hold_s: Option<f64>,
    },
    /// 206 with this distance (0 stops triggering) and "trigger once now".
    TriggerDistance(f64),
    /// 2000: one image, the n-th (1-based) of the mission.
    Capture(u32),
}

impl Step {
    /// The MAV_CMD number.
    pub fn command(self) -> u16 {
        match self {
            Self::Waypoint { .. } => super::mission::MAV_CMD_NAV_WAYPOINT,
            Self::TriggerDistance(_) => MAV_CMD_DO_SET_CAM_TRIGG_DIST,
            Self::Capture(_) => MAV_CMD_IMAGE_START_CAPTURE,
        }
    }

    /// Params 1–4 of a command item (a waypoint's come from the mission's options).
    pub fn command_params(self) -> [f64; 4] {
        match self {
            Self::Waypoint { .. } => [0.0; 4],
            Self::TriggerDistance(d) => [d, 0.0, 1.0, 0.0],
            Self::Capture(n) => [0.0, 0.0, 1.0, f64::from(n)],
        }
    }
}

/// The items of a mission of `waypoints`, with `survey`'s camera commands.
pub fn steps(waypoints: &Waypoints, survey: Option<&SurveyReport>) -> Vec<Step> {
    let plain = |i: usize| Step::Waypoint {
        at: waypoints.points[i],
        hold_s: None,
    };
    let Some(s) = survey else {
        return (0..waypoints.points.len()).map(plain).collect();
    };
    let mut out = Vec::new();
    if s.settings.hover_and_capture {
        let hold = s.settings.camera.min_trigger_interval_s.max(MIN_HOLD_S);
        let mut photos = s.photos.iter().peekable();
        let mut n = 0;
        let mut shoot = |out: &mut Vec<Step>, at: [f64; 3]| {
            n += 1;
            out.push(Step::Waypoint {
                at,
                hold_s: Some(hold),
            });
            out.push(Step::Capture(n));
        };
        for (i, &k) in waypoints.path_indices.iter().enumerate() {
            while let Some(p) = photos.next_if(|p| p.at.index < k) {
                shoot(&mut out, p.position);
            }
            // A photo at this waypoint (band entries and exits are) holds it.
            let mut held = false;
            while photos
                .next_if(|p| p.at.index == k && p.at.t == 0.0)
                .is_some()
            {
                if !held {
                    shoot(&mut out, waypoints.points[i]);
                    held = true;
                }
            }
            if !held {
                out.push(plain(i));
            }
        }
        for p in photos {
            shoot(&mut out, p.position);
        }
        return out;
    }
    let last = s.bands.len().saturating_sub(1);
    for (i, &k) in waypoints.path_indices.iter().enumerate() {
        out.push(plain(i));
        for (b, span) in s.bands.iter().enumerate() {
            if span.entry.index == k {
                out.push(Step::TriggerDistance(s.settings.trigger_distance_m));
            }
            if span.exit.index == k && (b == last || !s.settings.trigger_in_turns) {
                out.push(Step::TriggerDistance(0.0));
            }
        }
    }
    out
}

/// How many items the mission of `waypoints` holds (home not counted).
pub fn item_count(waypoints: &Waypoints, survey: Option<&SurveyReport>) -> usize {
    steps(waypoints, survey).len()
}

/// The photos as Points of [lon, lat, altitude m] (role `photo`) and, with
/// `footprints`, their footprints as Polygons (role `footprint`).
pub fn photo_features(origin: &GeoOrigin, s: &SurveyReport, footprints: bool) -> Vec<Feature> {
    let mut out = Vec::with_capacity(s.photos.len() * (1 + usize::from(footprints)));
    for (k, p) in s.photos.iter().enumerate() {
        let [lon, lat] = origin.to_lon_lat(p.position[0], p.position[1]);
        let props = json!({
            "index": k,
            "band": p.band,
            "gsd_cm": p.gsd_cm,
            "ground_m": p.ground_m,
            "height_above_ground_m": p.position[2] - p.ground_m,
            "heading_deg": p.heading_deg,
        });
        out.push(super::geojson::feature(
            GeometryValue::new_point([lon, lat, p.position[2]]),
            "photo",
            props,
        ));
        if footprints {
            let corners = footprint(p, &s.settings);
            let mut ring: Vec<Vec<f64>> = corners
                .iter()
                .map(|c| origin.to_lon_lat(c[0], c[1]).to_vec())
                .collect();
            ring.push(ring[0].clone());
            out.push(super::geojson::feature(
                GeometryValue::new_polygon([ring]),
                "footprint",
                json!({ "index": k }),
            ));
        }
    }
    out
}

/// `waypoints` with the positions of the navigation items of `steps` in their order
/// (hover-and-capture adds the photos): what the mission files convert to WGS84.
pub fn nav_waypoints(waypoints: &Waypoints, steps: &[Step]) -> Waypoints {
    Waypoints {
        points: steps
            .iter()
            .filter_map(|s| match s {
                Step::Waypoint { at, .. } => Some(*at),
                _ => None,
            })
            .collect(),
        ..waypoints.clone()
    }
}
