//! The plan request as it arrives (DESIGN §2), and its parsing into a checked
//! [`Mission`]: past [`PlanRequest::parse`], code trusts its types.
//!
//! Every error names the offending field by a JSON Pointer (RFC 6901) into the
//! request, so the service can answer RFC 9457 problem documents and the command
//! line can print the field. A request's errors are reported all at once.

mod area;
pub mod camera;
pub mod fleet;
mod holes;
mod home;
pub mod limits;
mod map;
pub mod no_fly;
mod non_finite;
mod obstacles;
mod params;
mod read;
mod ring;
mod survey;
mod wire;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::terrain::Map;

pub use area::AreaPolygon;
pub use home::{HomeSpec, LonLat};
pub use limits::{Limits, MAX_HEIGHT_M};
pub use no_fly::{check_clear_of, parse_no_fly, NoFlySpec, NoFlyZone};
pub use obstacles::{check_obstacles, ObstacleSpec};
pub use params::Params;
pub use read::{check_declared_sizes, from_json, read_request, ReadError};
pub use wire::{
    object, AreaSpec, CameraFields, CameraSpec, DeSpec, HgtCorner, HgtSpec, MapSpec, ParamsSpec,
    PlanRequest,
};

/// One invalid value: where it is in the request and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct FieldError {
    /// JSON Pointer (RFC 6901) to the field, e.g. `/params/band_spacing_m`.
    pub pointer: String,
    /// What is wrong, in words.
    pub message: String,
}

impl FieldError {
    /// An error at `pointer`.
    pub fn new(pointer: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            pointer: pointer.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let at = if self.pointer.is_empty() {
            "(request)"
        } else {
            &self.pointer
        };
        write!(f, "{at}: {}", self.message)
    }
}

/// An object key as a JSON Pointer token: `~` and `/` escaped (RFC 6901 §3).
fn pointer_token(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

/// The request was read but some values are unusable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid request: {}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
pub struct InvalidRequest(pub Vec<FieldError>);

/// A checked request: what the pipeline runs on.
#[derive(Debug, Clone)]
pub struct Mission {
    /// The grid with terrain and obstacles blocked.
    pub map: Map,
    /// The area, in the local frame.
    pub area: AreaPolygon,
    /// The settings.
    pub params: Params,
    /// Parts of the area not to cover (they may be flown over), inside it.
    pub holes: Vec<AreaPolygon>,
    /// Zones never entered at any height, in the request's order (`no_fly`).
    pub no_fly: Vec<NoFlyZone>,
    /// The vehicles sharing the area, when the request has a fleet.
    pub fleet: Option<fleet::Fleet>,
}

impl PlanRequest {
    /// Check every value and build the map: all errors found, each with its pointer.
    pub fn parse(&self, limits: &Limits) -> Result<Mission, InvalidRequest> {
        let mut errors = Vec::new();
        let hint = map::AreaHint {
            area: &self.area,
            band_spacing_m: self.params.band_spacing_m,
        };
        let map = map::parse_map(&self.map, Some(hint), limits, &mut errors);
        // A DEM file's map sets its own origin when the request gives none. When it
        // could not be built, its errors say why: the area is checked around its own
        // first vertex rather than refused for want of an origin.
        let dem = self.map.geotiff.is_some() || self.map.hgt.is_some();
        let origin = self
            .map
            .origin
            .or_else(|| map.as_ref().and_then(|m| m.origin().copied()))
            .or_else(|| dem.then(|| area::first_vertex(&self.area)).flatten());
        let area = area::parse_area(
            &self.area,
            origin.as_ref(),
            limits.max_vertices,
            &mut errors,
        );
        let holes = holes::parse_holes(
            &self.area,
            area.as_ref(),
            origin.as_ref(),
            limits.max_vertices,
            &mut errors,
        );
        let params = params::parse_params(&self.params, map.as_ref(), limits, &mut errors);
        if let (Some(map), Some(area)) = (&map, &area) {
            self.check_fit(map, area, params.as_ref(), &mut errors);
        }
        let fleet = fleet::parse_fleet(
            self,
            map.as_ref(),
            area.as_ref(),
            params.as_ref(),
            &mut errors,
        );
        survey::repoint(&mut errors, &self.params);
        let no_fly = self.parse_no_fly(
            map.as_ref(),
            params.as_ref(),
            origin.as_ref(),
            limits,
            &mut errors,
        );
        if let (Some(zones), Some(fleet)) = (&no_fly, &fleet) {
            for v in &fleet.vehicles {
                if let Some(n) = zones.iter().position(|z| z.contains(v.home)) {
                    errors.push(FieldError::new(
                        format!("{}/home", v.pointer),
                        format!("the home lies in no-fly zone {n} (with its margin)"),
                    ));
                }
            }
        }
        let excluded = |z: &Option<Vec<NoFlyZone>>| z.as_ref().is_some_and(|z| !z.is_empty());
        if fleet.is_some() && (excluded(&no_fly) || holes.as_ref().is_some_and(|h| !h.is_empty())) {
            // The fleet's shares are split on the whole area's bands: not yet on cells.
            errors.push(FieldError::new(
                "/fleet",
                "a fleet is planned over the whole area: it cannot be combined with area holes or no_fly zones yet",
            ));
        }
        match (map, area, params, no_fly, holes) {
            (Some(map), Some(area), Some(params), Some(no_fly), Some(holes))
                if errors.is_empty() =>
            {
                Ok(Mission {
                    map,
                    area,
                    holes,
                    params,
                    no_fly,
                    fleet,
                })
            }
            _ => Err(InvalidRequest(errors)),
        }
    }

    /// The no-fly zones, their margin one planning cell unless given, none over home.
    fn parse_no_fly(
        &self,
        map: Option<&Map>,
        params: Option<&Params>,
        origin: Option<&crate::terrain::GeoOrigin>,
        limits: &Limits,
        errors: &mut Vec<FieldError>,
    ) -> Option<Vec<NoFlyZone>> {
        let cell = map.map_or(0.0, |m| {
            m.cell_size() / params.map_or(1, |p| p.refine.max(1)) as f64
        });
        let zones = parse_no_fly(
            &self.no_fly,
            origin,
            "/no_fly",
            cell,
            limits.max_vertices,
            errors,
        )?;
        if let Some(home) = params.and_then(|p| p.home) {
            check_clear_of(&zones, home, "/no_fly", "params.home", errors);
        }
        Some(zones)
    }

    /// The area inside the map, and bands no wider than the map and the area allow.
    fn check_fit(
        &self,
        map: &Map,
        area: &AreaPolygon,
        params: Option<&Params>,
        errors: &mut Vec<FieldError>,
    ) {
        let [ex, ey] = map.extent();
        let outside = area
            .vertices()
            .iter()
            .position(|p| !(0.0..=ex).contains(&p[0]) || !(0.0..=ey).contains(&p[1]));
        if let Some(n) = outside {
            let p = area.vertices()[n];
            errors.push(FieldError::new(
                area::vertex_pointer(&self.area, n),
                format!(
                    "vertex ({:.1}, {:.1}) lies outside the map [0, {ex}] × [0, {ey}]",
                    p[0], p[1]
                ),
            ));
        }
        let Some(p) = params else { return };
        let (lo, hi) = crate::terrain::map::bbox(area.vertices());
        let widest = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        if p.band_spacing_m > ex.max(ey) {
            errors.push(FieldError::new(
                "/params/band_spacing_m",
                format!(
                    "{} m is wider than the map ({ex} × {ey} m)",
                    p.band_spacing_m
                ),
            ));
        } else if p.band_spacing_m > 4.0 * widest {
            errors.push(FieldError::new(
                "/params/band_spacing_m",
                format!(
                    "{} m is more than 4 × the area's diameter ({widest:.1} m)",
                    p.band_spacing_m
                ),
            ));
        }
    }
}

/// The small valid request the unit tests start from: a 20 × 15 × 10 flat grid of
/// 10 m cells, a rectangle well inside it, 50 m bands.
#[cfg(test)]
fn flat() -> serde_json::Value {
    serde_json::json!({
        "map": {"width": 20, "height": 15, "layers": 10, "cell_size_m": 10.0, "elevation_m": vec![5.0; 300]},
        "area": {"polygon": [[40, 40], [160, 40], [160, 110], [40, 110]]},
        "params": {"band_spacing_m": 50}
    })
}

/// The errors of request `v`, which must read but not parse.
#[cfg(test)]
fn errors_of(v: serde_json::Value) -> Vec<FieldError> {
    let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).expect("reads");
    req.parse(&Limits::default()).expect_err("invalid").0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pointer_of(v: serde_json::Value) -> String {
        errors_of(v)[0].pointer.clone()
    }

    #[test]
    fn a_valid_request_parses_with_the_papers_defaults() {
        let req: PlanRequest = from_json(&serde_json::to_vec(&flat()).unwrap()).unwrap();
        let p = req.parse(&Limits::default()).unwrap();
        assert_eq!(p.params.flight_level_m, 10.0);
        assert_eq!((p.params.p1, p.params.p2, p.params.w_max), (0.5, 1.3, 0.5));
        assert_eq!(p.params.corridor_radius_m, 12.5);
        assert_eq!(p.params.de.population, 20);
        assert_eq!(p.params.angle_range_deg, [0.0, 360.0]);
        assert_eq!(p.area.area(), 120.0 * 70.0);
    }

    #[test]
    fn a_spacing_of_four_cells_plans_on_finer_cells_and_one_past_the_cell_limit_is_refused() {
        let mut v = flat();
        v["params"]["band_spacing_m"] = serde_json::json!(40);
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        let p = req.parse(&Limits::default()).unwrap();
        assert_eq!((p.params.refine, p.params.corridor_radius_m), (3, 10.0));
        let mut v = flat();
        v["params"]["band_spacing_m"] = serde_json::json!(0.01);
        let e = errors_of(v);
        assert_eq!(e.len(), 1, "{e:?}");
        assert_eq!(e[0].pointer, "/params/band_spacing_m");
        assert!(
            e[0].message
                .contains("FM² cell limit of 16000000 (--max-fm2-cells)"),
            "{e:?}"
        );
    }

    #[test]
    fn each_bad_value_is_named_by_its_pointer() {
        let mut v = flat();
        v["map"]["elevation_m"] = serde_json::json!(vec![5.0; 299]);
        assert_eq!(pointer_of(v), "/map/elevation_m");
        let mut v = flat();
        v["area"]["polygon"] = serde_json::json!([[40, 40], [160, 40]]);
        assert_eq!(pointer_of(v), "/area/polygon");
        let mut v = flat();
        v["area"]["polygon"] = serde_json::json!([[40, 40], [160, 110], [160, 40], [40, 110]]);
        let e = &errors_of(v)[0];
        assert!(
            e.pointer == "/area/polygon" && e.message.contains("intersects itself"),
            "{e}"
        );
        let mut v = flat();
        v["area"]["polygon"][2] = serde_json::json!([260, 110]);
        assert_eq!(pointer_of(v), "/area/polygon/2");
        let mut v = flat();
        v["area"]["polygon"][1] = serde_json::json!([40, 40]);
        assert_eq!(pointer_of(v), "/area/polygon/1");
        let mut v = flat();
        v["params"]["band_spacing_m"] = serde_json::json!(0);
        assert_eq!(pointer_of(v), "/params/band_spacing_m");
        let mut v = flat();
        v["params"]["p2"] = serde_json::json!(-1);
        assert_eq!(pointer_of(v), "/params/p2");
        let mut v = flat();
        v["params"]["flight_level_m"] = serde_json::json!(95);
        assert_eq!(pointer_of(v), "/params/flight_level_m");
        let mut v = flat();
        v["params"]["corridor_radius_m"] = serde_json::json!(25);
        assert_eq!(pointer_of(v), "/params/corridor_radius_m");
        for bad in [0.0, 90.0, -5.0] {
            let mut v = flat();
            v["params"]["max_climb_deg"] = serde_json::json!(bad);
            assert_eq!(pointer_of(v), "/params/max_climb_deg");
        }
        let mut v = flat();
        v["params"]["angle_range_deg"] = serde_json::json!([89, 1]);
        assert_eq!(pointer_of(v), "/params/angle_range_deg");
        let mut v = flat();
        v["params"]["de"] = serde_json::json!({"population": 3});
        assert_eq!(pointer_of(v), "/params/de/population");
        let mut v = flat();
        v["map"]["width"] = serde_json::json!(3000);
        v["map"]["height"] = serde_json::json!(3000);
        assert_eq!(pointer_of(v), "/map");
        let mut v = flat();
        v["area"] = serde_json::json!({"type": "Polygon", "coordinates": [[[0, 0], [0.001, 0], [0.001, 0.001], [0, 0]]]});
        assert_eq!(pointer_of(v), "/map/origin");
    }

    #[test]
    fn values_past_their_documented_bounds_are_refused_and_the_bounds_themselves_pass() {
        let message_of = |f: &dyn Fn(&mut serde_json::Value)| {
            let mut v = flat();
            f(&mut v);
            let e = errors_of(v).remove(0);
            format!("{}: {}", e.pointer, e.message)
        };
        let m = message_of(&|v| {
            v["area"]["polygon"] = serde_json::json!([[40, 40], [40, 40], [40, 40]])
        });
        assert!(
            m.contains(
                "/area/polygon: a polygon needs at least 3 distinct vertices, got 1 (3 given)"
            ),
            "{m}"
        );
        let m = message_of(&|v| v["area"]["polygon"][1] = serde_json::json!([1e300, 40]));
        assert!(
            m.starts_with("/area/polygon/1: vertex (1e300, 40) is out of range"),
            "{m}"
        );
        let m = message_of(&|v| v["params"]["p1"] = serde_json::json!(10.5));
        assert!(m.starts_with("/params/p1: must be in (0, 10]"), "{m}");
        let m = message_of(&|v| v["params"]["w_max"] = serde_json::json!(1.01));
        assert!(m.starts_with("/params/w_max: must be in (0, 1]"), "{m}");
        let m = message_of(&|v| v["params"]["waypoint_tolerance_m"] = serde_json::json!(40.5));
        assert!(
            m.starts_with("/params/waypoint_tolerance_m: 40.5 m is more than"),
            "{m}"
        );

        let mut v = flat();
        v["params"]["p1"] = serde_json::json!(10);
        v["params"]["p2"] = serde_json::json!(10);
        v["params"]["w_max"] = serde_json::json!(1);
        v["params"]["waypoint_tolerance_m"] = serde_json::json!(40);
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        req.parse(&Limits::default()).unwrap();
    }

    #[test]
    fn every_error_of_a_request_is_reported_at_once() {
        let mut v = flat();
        v["map"]["width"] = serde_json::json!(1);
        v["map"]["obstacles"] = serde_json::json!([{"polygon": [[0, 0], [1, 1]], "top_m": 50}]);
        v["area"]["polygon"] = serde_json::json!([[40, 40], [160, 40]]);
        v["params"]["p1"] = serde_json::json!(-1);
        v["params"]["angle_range_deg"] = serde_json::json!([10, 5]);
        v["params"]["de"] = serde_json::json!({"population": 2, "cr": 3});
        let pointers: Vec<String> = errors_of(v).into_iter().map(|e| e.pointer).collect();
        assert_eq!(
            pointers,
            [
                "/map/width",
                "/map/obstacles/0/polygon",
                "/area/polygon",
                "/params/p1",
                "/params/angle_range_deg",
                "/params/de/population",
                "/params/de/cr",
            ]
        );
    }
}
