//! What a fleet plan answers: the vehicles, their sorties and the separation.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::coverage::FlightOrder;
use crate::plan::survey::SurveyReport;
use crate::plan::{CoverageReport, FlightLevelReport, TransitReport};

/// The fleet's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FleetReport {
    /// The vehicles, in the request's order.
    pub vehicles: Vec<VehicleReport>,
    /// What the angle search minimised at α: the longest vehicle's mission time with
    /// straight legs, one sortie each (s).
    pub longest_estimate_s: f64,
    /// A time no split of the bands at α beats (s): every band, the turns within
    /// groups and each vehicle's round trip to its nearest band end, over the sum of
    /// the speeds; or the least time to fly the band farthest from every home, out
    /// and back, when longer.
    pub lower_bound_s: f64,
    /// `longest_estimate_s` over `lower_bound_s` (≥ 1).
    pub bound_ratio: f64,
    /// A time no split of the bands at α into contiguous groups of whole bands beats,
    /// whichever vehicle flies which group (s): each group's bands (the shorter of
    /// their two entries), its turns and the legs to the nearest end of its first
    /// and last band, at best over the vehicles; the least longest over every split.
    #[serde(default)]
    pub whole_band_bound_s: f64,
    /// `longest_estimate_s` over `whole_band_bound_s` (≥ 1): how far the split is
    /// from the best whole bands allow.
    #[serde(default)]
    pub whole_band_ratio: f64,
    /// The longest vehicle's planned flight, every sortie with its legs in 3D (s).
    pub longest_mission_s: f64,
    /// Fraction of each battery kept back.
    pub reserve_fraction: f64,
    /// The separation asked for (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_separation_m: Option<f64>,
    /// The closest approach of two vehicles in the air together, all started at once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closest_together: Option<Approach>,
    /// The closest approach with the start offsets (`start_offset_s`) applied.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closest_approach: Option<Approach>,
}

/// Two vehicles at their closest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Approach {
    /// Horizontal distance (m).
    pub distance_m: f64,
    /// When (s from the fleet's start).
    pub time_s: f64,
    /// The two vehicles (1-based).
    pub vehicles: [usize; 2],
}

/// One vehicle's share and sorties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct VehicleReport {
    /// Home, [x, y] in metres.
    #[schema(value_type = Vec<f64>)]
    pub home: [f64; 2],
    /// Ground speed (m/s).
    pub speed_mps: f64,
    /// One battery's flight distance (m), when bounded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_flight_m: Option<f64>,
    /// What one sortie may fly: the battery less the reserve (m), when bounded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub usable_m: Option<f64>,
    /// Its first and last band (1-based, numbered as the result's `bands`).
    #[schema(value_type = Vec<usize>)]
    pub bands: [usize; 2],
    /// The order it flies its bands in.
    #[schema(value_type = Object)]
    pub order: FlightOrder,
    /// Its mission in one sortie with straight legs, as the split saw it (m).
    pub estimate_m: f64,
    /// Its planned flight: every sortie, legs included, in 3D (m).
    pub mission_m: f64,
    /// `mission_m` at its speed (s).
    pub mission_s: f64,
    /// When it takes off after the fleet's start (s), for the separation.
    pub start_offset_s: f64,
    /// Its sorties in flight order.
    pub sorties: Vec<SortieReport>,
}

/// One sortie: a complete mission from home and back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SortieReport {
    /// Its first and last band (1-based, as the result's `bands`), flown whole or in part.
    #[schema(value_type = Vec<usize>)]
    pub bands: [usize; 2],
    /// Length: legs and survey path, 3D (m); at most the vehicle's `usable_m`.
    pub length_m: f64,
    /// Flight time at the vehicle's speed (s).
    pub time_s: f64,
    /// Take-off, in seconds after the fleet's start (no time is counted between
    /// sorties for a battery change).
    pub start_s: f64,
    /// Where the next sortie resumes, [x, y] (m), when this one ends mid-band.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Vec<f64>>)]
    pub resume_at: Option<[f64; 2]>,
    /// Photos taken, with a camera.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photos: Option<usize>,
    /// The survey path, [x, y, z] in metres.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub path: Vec<[f64; 3]>,
    /// Length of `path` (m).
    pub path_length_m: f64,
    /// The survey path's waypoints.
    #[schema(value_type = crate::plan::result_schema::Waypoints)]
    pub waypoints: crate::export::waypoints::Waypoints,
    /// The legs from home and back.
    pub transit: TransitReport,
    /// Flight-level adherence of `path`.
    pub flight_level: FlightLevelReport,
    /// Coverage of the whole area by this sortie's footprint.
    pub coverage: CoverageReport,
    /// The sortie's photos, with a camera.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub survey: Option<SurveyReport>,
}
