//! The take-off and landing point of a mission (`params.home`) and the transit legs'
//! height above the ground (`params.transit_agl_m`), checked against the map.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::terrain::Map;

use super::limits::MAX_COORDINATE_M;
use super::FieldError;

/// Where the UAV takes off and lands: `[x, y]` in the local frame (metres), or
/// `{lon, lat}` in WGS84 (needs `map.origin`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(untagged)]
pub enum HomeSpec {
    /// [x, y] in metres from the map's south-west corner.
    Local([f64; 2]),
    /// Longitude and latitude in degrees.
    Geo(LonLat),
}

/// A WGS84 position in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LonLat {
    /// Longitude, −180 … 180 (east positive).
    pub lon: f64,
    /// Latitude, −90 … 90 (north positive).
    pub lat: f64,
}

/// The checked home in the local frame, `None` when not given or invalid (the error
/// then pushed at `/params/home`). Without a map (it was invalid) only what needs no
/// map is checked.
pub(super) fn parse_home(
    spec: Option<&HomeSpec>,
    map: Option<&Map>,
    errors: &mut Vec<FieldError>,
) -> Option<[f64; 2]> {
    parse_home_at(spec, map, "/params/home", errors)
}

/// [`parse_home`] for a home given at `pointer` (a fleet's vehicles have their own).
pub(super) fn parse_home_at(
    spec: Option<&HomeSpec>,
    map: Option<&Map>,
    pointer: &str,
    errors: &mut Vec<FieldError>,
) -> Option<[f64; 2]> {
    let mut fail = |message: String| {
        errors.push(FieldError::new(pointer, message));
        None
    };
    let local = match spec? {
        HomeSpec::Local(p) => {
            if !p
                .iter()
                .all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE_M)
            {
                return fail(format!(
                    "[x, y] must be finite metres within ±{MAX_COORDINATE_M:e}"
                ));
            }
            *p
        }
        HomeSpec::Geo(LonLat { lon, lat }) => {
            let ok = lon.is_finite() && lat.is_finite() && lon.abs() <= 180.0 && lat.abs() <= 90.0;
            if !ok {
                return fail(format!(
                    "{{lon, lat}} needs lon in ±180 and lat in ±90 degrees, got {{{lon}, {lat}}}"
                ));
            }
            let origin = map?.origin();
            let Some(origin) = origin else {
                return fail("a home in lon/lat needs map.origin".into());
            };
            // + 0.0: the origin itself comes back as −0.0 along an axis.
            let [x, y] = origin.to_local(*lon, *lat);
            [x + 0.0, y + 0.0]
        }
    };
    let map = map?;
    let [ex, ey] = map.extent();
    if !((0.0..ex).contains(&local[0]) && (0.0..ey).contains(&local[1])) {
        return fail(format!(
            "({:.1}, {:.1}) m lies outside the map [0, {ex}) × [0, {ey})",
            local[0], local[1]
        ));
    }
    let c = map.cell_size();
    let (i, j) = ((local[0] / c) as usize, (local[1] / c) as usize);
    if map.under_obstacle(i, j) {
        return fail(format!(
            "({:.1}, {:.1}) m lies in an obstacle's cells: take off from free ground",
            local[0], local[1]
        ));
    }
    Some(local)
}

/// The transit height above the ground: positive, and with the highest ground below
/// the top of the grid, as the flight level must be. Defaults to `level` (already
/// checked with its own pointer).
pub(super) fn parse_transit_agl(
    given: Option<f64>,
    level: f64,
    map: Option<&Map>,
    errors: &mut Vec<FieldError>,
) -> f64 {
    let Some(v) = given else { return level };
    if !(v.is_finite() && v > 0.0) {
        errors.push(FieldError::new(
            "/params/transit_agl_m",
            format!("must be a positive finite number, got {v}"),
        ));
        return v;
    }
    if let Some(map) = map {
        if map.max_elevation() + v >= map.ceiling() {
            errors.push(FieldError::new(
                "/params/transit_agl_m",
                format!(
                    "the highest ground ({:.1} m) plus the transit height ({v} m) reaches the top of the grid ({:.1} m): add layers or fly the transit lower",
                    map.max_elevation(),
                    map.ceiling()
                ),
            ));
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use crate::request::{errors_of, flat, from_json, Limits, PlanRequest};

    fn parsed(v: serde_json::Value) -> crate::request::Params {
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        req.parse(&Limits::default()).unwrap().params
    }

    #[test]
    fn a_home_in_metres_or_lon_lat_is_read_and_the_transit_defaults_to_the_flight_level() {
        let mut v = flat();
        v["params"]["home"] = serde_json::json!([15, 25]);
        let p = parsed(v.clone());
        assert_eq!((p.home, p.transit_agl_m), (Some([15.0, 25.0]), 10.0));
        let o = crate::terrain::GeoOrigin {
            lat: 40.0,
            lon: -3.0,
        };
        let [lon, lat] = o.to_lon_lat(15.0, 25.0);
        v["map"]["origin"] = serde_json::json!({"lat": 40.0, "lon": -3.0});
        v["params"]["home"] = serde_json::json!({"lon": lon, "lat": lat});
        v["params"]["transit_agl_m"] = serde_json::json!(30);
        let p = parsed(v);
        let h = p.home.unwrap();
        assert!(
            (h[0] - 15.0).abs() < 1e-6 && (h[1] - 25.0).abs() < 1e-6,
            "{h:?}"
        );
        assert_eq!(p.transit_agl_m, 30.0);
        assert_eq!(parsed(flat()).home, None);
    }

    #[test]
    fn every_bad_home_and_transit_height_is_refused_at_its_pointer_at_once() {
        let cases = [
            (serde_json::json!([-1, 25]), 10.0, "outside the map"),
            (serde_json::json!([15, 150]), 10.0, "outside the map"),
            (
                serde_json::json!({"lon": -3.0, "lat": 40.0}),
                10.0,
                "needs map.origin",
            ),
            (
                serde_json::json!({"lon": 200.0, "lat": 40.0}),
                10.0,
                "lon in ±180",
            ),
            (serde_json::json!([1e300, 0]), 10.0, "finite metres"),
        ];
        for (home, _, words) in cases {
            let mut v = flat();
            v["params"]["home"] = home.clone();
            v["params"]["transit_agl_m"] = serde_json::json!(-2);
            v["params"]["p1"] = serde_json::json!(0);
            let e = errors_of(v);
            let pointers: Vec<&str> = e.iter().map(|e| e.pointer.as_str()).collect();
            assert_eq!(
                pointers,
                ["/params/p1", "/params/home", "/params/transit_agl_m"],
                "{home}: {e:?}"
            );
            assert!(e[1].message.contains(words), "{home}: {}", e[1].message);
        }
        // Inside an obstacle's cells, and a transit height over the top of the grid.
        let mut v = flat();
        v["map"]["obstacles"] =
            serde_json::json!([{"polygon": [[10, 10], [30, 10], [30, 30], [10, 30]], "top_m": 50}]);
        v["params"]["home"] = serde_json::json!([15, 25]);
        v["params"]["transit_agl_m"] = serde_json::json!(95);
        let e = errors_of(v);
        assert_eq!(e.len(), 2, "{e:?}");
        assert!(e[0].pointer == "/params/home" && e[0].message.contains("obstacle"));
        assert!(
            e[1].pointer == "/params/transit_agl_m" && e[1].message.contains("top of the grid")
        );
    }
}
