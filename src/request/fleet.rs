//! A fleet (`fleet`, `reserve_fraction`, `min_separation_m` at the request's top
//! level): the vehicles that share the area, each with its home, speed and battery,
//! checked against the map and the area.
//!
//! `fleet` is either a list of vehicles or `{count, home, speed_mps, ...}`: `count`
//! vehicles alike, from one shared home.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::home::{parse_home_at, HomeSpec};
use super::survey::MAX_SPEED_MPS;
use super::wire::CameraSpec;
use super::{AreaPolygon, FieldError, Params, PlanRequest};
use crate::terrain::Map;

/// Most vehicles a fleet may have.
pub const MAX_VEHICLES: usize = 64;

/// The reserve kept back of each battery when `reserve_fraction` is not given.
pub const DEFAULT_RESERVE_FRACTION: f64 = 0.2;

/// The largest reserve (excluded): past it a battery is mostly reserve.
pub const MAX_RESERVE_FRACTION: f64 = 0.9;

/// The vehicles as they arrive: a list, or a count of vehicles alike.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum FleetSpec {
    /// One entry per vehicle.
    Vehicles(Vec<VehicleSpec>),
    /// `count` vehicles alike.
    Count(FleetCount),
}

/// One vehicle.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// Take-off and landing point, `[x, y]` or `{lon, lat}` (default `params.home`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub home: Option<HomeSpec>,
    /// Ground speed (m/s, in (0, 100]; default `params.speed_mps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mps: Option<f64>,
    /// One battery's flight distance (m); give this or `max_flight_s`, or neither
    /// (one sortie, however long).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_flight_m: Option<f64>,
    /// One battery's flight time (s), at `speed_mps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_flight_s: Option<f64>,
    /// The vehicle's camera: the bands are shared, so it must be `params.camera`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraSpec>,
}

/// `count` vehicles alike, from one home.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FleetCount {
    /// How many vehicles (1 … 64).
    pub count: u64,
    /// The shared take-off and landing point (default `params.home`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub home: Option<HomeSpec>,
    /// Ground speed (m/s; default `params.speed_mps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mps: Option<f64>,
    /// One battery's flight distance (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_flight_m: Option<f64>,
    /// One battery's flight time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_flight_s: Option<f64>,
    /// The vehicles' camera (must be `params.camera`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraSpec>,
}

/// A checked vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    /// Home in the local frame.
    pub home: [f64; 2],
    /// Ground speed (m/s).
    pub speed_mps: f64,
    /// One battery's flight distance (m), when bounded.
    pub max_flight_m: Option<f64>,
    /// Where the vehicle is in the request (`/fleet/1`, or `/fleet` for a count).
    pub pointer: String,
}

impl Vehicle {
    /// What one sortie may fly (m): the battery less its reserve; unbounded without
    /// a battery.
    pub fn usable_m(&self, reserve_fraction: f64) -> f64 {
        self.max_flight_m
            .map_or(f64::INFINITY, |m| m * (1.0 - reserve_fraction))
    }
}

/// A checked fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct Fleet {
    /// The vehicles, in the request's order.
    pub vehicles: Vec<Vehicle>,
    /// Fraction of each battery kept back, in [0, 0.9).
    pub reserve_fraction: f64,
    /// Least horizontal distance between vehicles in the air at once (m), when asked.
    pub min_separation_m: Option<f64>,
}

/// The request's fleet, checked; `None` without one or when invalid (the errors
/// pushed). `params`, the map and the area are those already checked (`None` when
/// invalid: the checks against them are then skipped).
pub(super) fn parse_fleet(
    req: &PlanRequest,
    map: Option<&Map>,
    area: Option<&AreaPolygon>,
    params: Option<&Params>,
    errors: &mut Vec<FieldError>,
) -> Option<Fleet> {
    let before = errors.len();
    let reserve_fraction = reserve(req.reserve_fraction, errors);
    if let Some(v) = req
        .min_separation_m
        .filter(|v| !(v.is_finite() && *v > 0.0))
    {
        errors.push(FieldError::new(
            "/min_separation_m",
            format!("must be a positive finite number of metres, got {v}"),
        ));
    }
    let Some(spec) = &req.fleet else {
        for (given, name) in [
            (req.reserve_fraction.is_some(), "/reserve_fraction"),
            (req.min_separation_m.is_some(), "/min_separation_m"),
        ] {
            if given {
                errors.push(FieldError::new(name, "needs a fleet"));
            }
        }
        return None;
    };
    let specs = vehicle_specs(spec, errors);
    let ctx = Context {
        req,
        map,
        area,
        params,
        reserve_fraction,
    };
    let vehicles: Vec<Vehicle> = specs
        .iter()
        .filter_map(|(pointer, v)| ctx.vehicle(pointer, v, errors))
        .collect();
    if let (Some(area), Some(p)) = (area, params) {
        let most = most_bands(area.vertices(), p);
        if specs.len() > most {
            errors.push(FieldError::new(
                "/fleet",
                format!(
                    "{} vehicles but at most {most} bands at any angle: give fewer vehicles or narrower bands",
                    specs.len()
                ),
            ));
        }
    }
    (errors.len() == before).then_some(Fleet {
        vehicles,
        reserve_fraction,
        min_separation_m: req.min_separation_m,
    })
}

/// `reserve_fraction` in [0, 0.9), [`DEFAULT_RESERVE_FRACTION`] when not given.
fn reserve(given: Option<f64>, errors: &mut Vec<FieldError>) -> f64 {
    let v = given.unwrap_or(DEFAULT_RESERVE_FRACTION);
    if !(v.is_finite() && (0.0..MAX_RESERVE_FRACTION).contains(&v)) {
        errors.push(FieldError::new(
            "/reserve_fraction",
            format!("must be in [0, {MAX_RESERVE_FRACTION}), got {v}"),
        ));
    }
    v
}

/// Each vehicle's spec with its pointer; a count repeats one spec under `/fleet`.
fn vehicle_specs(spec: &FleetSpec, errors: &mut Vec<FieldError>) -> Vec<(String, VehicleSpec)> {
    let too_many = |n: usize, errors: &mut Vec<FieldError>| {
        errors.push(FieldError::new(
            "/fleet",
            format!("{n} vehicles, more than the {MAX_VEHICLES} a fleet may have"),
        ));
    };
    match spec {
        FleetSpec::Vehicles(list) => {
            if list.is_empty() {
                errors.push(FieldError::new("/fleet", "an empty fleet: give a vehicle"));
            } else if list.len() > MAX_VEHICLES {
                too_many(list.len(), errors);
                return Vec::new();
            }
            list.iter()
                .enumerate()
                .map(|(i, v)| (format!("/fleet/{i}"), v.clone()))
                .collect()
        }
        FleetSpec::Count(c) => {
            let n = usize::try_from(c.count).unwrap_or(usize::MAX);
            if n == 0 {
                errors.push(FieldError::new(
                    "/fleet/count",
                    "an empty fleet: count must be at least 1",
                ));
            } else if n > MAX_VEHICLES {
                too_many(n, errors);
                return Vec::new();
            }
            let one = VehicleSpec {
                home: c.home,
                speed_mps: c.speed_mps,
                max_flight_m: c.max_flight_m,
                max_flight_s: c.max_flight_s,
                camera: c.camera.clone(),
            };
            // One spec: its errors are reported once, under `/fleet`.
            (0..n.min(1))
                .map(|_| ("/fleet".to_string(), one.clone()))
                .chain((1..n).map(|_| (String::new(), one.clone())))
                .collect()
        }
    }
}

/// What a vehicle is checked against.
struct Context<'a> {
    req: &'a PlanRequest,
    map: Option<&'a Map>,
    area: Option<&'a AreaPolygon>,
    params: Option<&'a Params>,
    reserve_fraction: f64,
}

impl Context<'_> {
    /// One vehicle checked; `pointer` empty for a count's repeats, whose errors the
    /// first one reported (they are then checked with a scratch list).
    fn vehicle(
        &self,
        pointer: &str,
        v: &VehicleSpec,
        errors: &mut Vec<FieldError>,
    ) -> Option<Vehicle> {
        let mut scratch = Vec::new();
        let errors = if pointer.is_empty() {
            &mut scratch
        } else {
            errors
        };
        let before = errors.len();
        let at = |field: &str| format!("{pointer}/{field}");
        let home_spec = v.home.as_ref().or(self.req.params.home.as_ref());
        if home_spec.is_none() {
            errors.push(FieldError::new(at("home"), "a vehicle needs a home"));
        }
        let home = parse_home_at(home_spec, self.map, &at("home"), errors);
        let speed = v.speed_mps.or(self.req.params.speed_mps);
        match speed {
            None => errors.push(FieldError::new(at("speed_mps"), "a vehicle needs a speed")),
            Some(s) if !(s.is_finite() && s > 0.0 && s <= MAX_SPEED_MPS) => {
                errors.push(FieldError::new(
                    at("speed_mps"),
                    format!("must be in (0, {MAX_SPEED_MPS}] m/s, got {s}"),
                ))
            }
            Some(_) => {}
        }
        let battery = self.battery(v, speed, &at, errors);
        if v.camera.is_some() && v.camera != self.req.params.camera {
            errors.push(FieldError::new(
                at("camera"),
                "the vehicles fly the same bands: the camera must be params.camera",
            ));
        }
        if let (Some(home), Some(map), Some(p)) = (home, self.map, self.params) {
            if crate::fm2::flight_point(map, home, p.transit_agl_m).is_none() {
                errors.push(FieldError::new(
                    at("home"),
                    format!(
                        "({:.1}, {:.1}) m: no free cell {} m over the ground there (terrain or an obstacle)",
                        home[0], home[1], p.transit_agl_m
                    ),
                ));
            }
        }
        if let (Some(home), Some(area), Some(m)) = (home, self.area, battery) {
            let usable = m * (1.0 - self.reserve_fraction);
            let round = 2.0 * distance_to_area(area.vertices(), home);
            if round >= usable {
                let field = if v.max_flight_s.is_some() {
                    "max_flight_s"
                } else {
                    "max_flight_m"
                };
                errors.push(FieldError::new(
                    at(field),
                    format!(
                        "the round trip to the area alone is {round:.1} m, and the battery less its reserve flies {usable:.1} m"
                    ),
                ));
            }
        }
        (errors.len() == before).then(|| Vehicle {
            home: home.unwrap_or_default(),
            speed_mps: speed.unwrap_or_default(),
            max_flight_m: battery,
            pointer: if pointer.is_empty() {
                "/fleet".into()
            } else {
                pointer.into()
            },
        })
    }

    /// The battery's flight distance (m) from `max_flight_m` or `max_flight_s`.
    fn battery(
        &self,
        v: &VehicleSpec,
        speed: Option<f64>,
        at: &dyn Fn(&str) -> String,
        errors: &mut Vec<FieldError>,
    ) -> Option<f64> {
        let positive = |x: f64, field: &str, errors: &mut Vec<FieldError>| {
            let ok = x.is_finite() && x > 0.0;
            if !ok {
                errors.push(FieldError::new(
                    at(field),
                    format!("must be a positive finite number, got {x}"),
                ));
            }
            ok.then_some(x)
        };
        match (v.max_flight_m, v.max_flight_s) {
            (Some(_), Some(_)) => {
                errors.push(FieldError::new(
                    at("max_flight_s"),
                    "give max_flight_m or max_flight_s, not both",
                ));
                None
            }
            (Some(m), None) => positive(m, "max_flight_m", errors),
            (None, Some(s)) => Some(positive(s, "max_flight_s", errors)? * speed?),
            (None, None) => None,
        }
    }
}

/// The distance from `p` to the polygon (0 inside).
pub fn distance_to_area(polygon: &[[f64; 2]], p: [f64; 2]) -> f64 {
    if crate::geometry::inside_ring(polygon, p) {
        return 0.0;
    }
    let n = polygon.len();
    (0..n)
        .map(|i| {
            let (a, b) = (polygon[i], polygon[(i + 1) % n]);
            let q = |v: [f64; 2]| [v[0], v[1], 0.0];
            crate::geometry::distance_to_segment(q(p), q(a), q(b))
        })
        .fold(f64::INFINITY, f64::min)
}

/// The most bands the area has at any angle of the range, sampled every degree.
fn most_bands(polygon: &[[f64; 2]], p: &Params) -> usize {
    let [lo, hi] = p.angle_range_deg;
    let steps = (hi - lo).ceil().max(1.0) as usize;
    (0..=steps)
        .map(|i| lo + (hi - lo) * i as f64 / steps as f64)
        .map(|a| {
            crate::coverage::zigzag(polygon, a, p.band_spacing_m)
                .bands
                .len()
        })
        .max()
        .unwrap_or(0)
}

#[cfg(test)]
mod tests;
