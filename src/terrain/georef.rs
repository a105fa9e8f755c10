//! Local metres ↔ WGS84 through the azimuthal equidistant projection centred on the
//! map's south-west corner.
//!
//! The projection is exact along geodesics from the centre (GeographicLib's
//! definition: x = s·sin(azimuth), y = s·cos(azimuth)); its scale error across them
//! is about (s/R)²/6, 1.6 × 10⁻⁶ at 20 km, i.e. 3 cm: well inside the 0.5 m that
//! DESIGN §1.1 asks for.

use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};

/// The origin's latitude lies strictly within ±this (degrees); the request's schema
/// of the origin (`request::wire`) says the same.
pub const MAX_ABS_LATITUDE_DEG: f64 = 89.9;

/// WGS84 position of the map's south-west corner (x = 0, y = 0).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeoOrigin {
    /// Latitude in degrees, strictly between −89.9 and 89.9 (north positive; the
    /// poles, where east and north are undefined, are excluded).
    pub lat: f64,
    /// Longitude in degrees, −180 … 180 (east positive).
    pub lon: f64,
}

impl GeoOrigin {
    /// Whether the coordinates are finite and in range (the poles excluded, where
    /// east and north are undefined).
    pub fn is_valid(&self) -> bool {
        self.lat.is_finite()
            && self.lon.is_finite()
            && self.lat.abs() < MAX_ABS_LATITUDE_DEG
            && self.lon.abs() <= 180.0
    }

    /// Longitude and latitude (degrees) of the local point (x east, y north, metres).
    pub fn to_lon_lat(&self, x: f64, y: f64) -> [f64; 2] {
        let s = x.hypot(y);
        if s == 0.0 {
            return [self.lon, self.lat];
        }
        let azimuth = x.atan2(y).to_degrees();
        let (lat, lon) = Geodesic::wgs84().direct(self.lat, self.lon, azimuth, s);
        [normalise_lon(lon), lat]
    }

    /// Local metres (x east, y north) of a longitude and latitude in degrees.
    pub fn to_local(&self, lon: f64, lat: f64) -> [f64; 2] {
        let (s, azimuth, _, _): (f64, f64, f64, f64) =
            Geodesic::wgs84().inverse(self.lat, self.lon, lat, lon);
        let a = azimuth.to_radians();
        [s * a.sin(), s * a.cos()]
    }
}

fn normalise_lon(lon: f64) -> f64 {
    let mut l = lon;
    while l > 180.0 {
        l -= 360.0;
    }
    while l < -180.0 {
        l += 360.0;
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `is_valid` refuses the latitudes the request's schema excludes.
    #[test]
    fn the_latitude_range_excludes_the_poles() {
        let at = |lat| GeoOrigin { lat, lon: 0.0 }.is_valid();
        assert!(at(89.89) && at(-89.89) && !at(MAX_ABS_LATITUDE_DEG) && !at(-90.0));
    }

    /// An independent check: the local tangent plane (east, north) through ECEF, whose
    /// horizontal error against the azimuthal equidistant projection is below a few
    /// centimetres within 20 km.
    fn enu(origin: &GeoOrigin, lon: f64, lat: f64) -> [f64; 2] {
        let (a, f) = (6_378_137.0, 1.0 / 298.257_223_563);
        let e2 = f * (2.0 - f);
        let ecef = |lon: f64, lat: f64| {
            let (p, l) = (lat.to_radians(), lon.to_radians());
            let n = a / (1.0 - e2 * p.sin().powi(2)).sqrt();
            [
                n * p.cos() * l.cos(),
                n * p.cos() * l.sin(),
                n * (1.0 - e2) * p.sin(),
            ]
        };
        let (o, q) = (ecef(origin.lon, origin.lat), ecef(lon, lat));
        let d = [q[0] - o[0], q[1] - o[1], q[2] - o[2]];
        let (p, l) = (origin.lat.to_radians(), origin.lon.to_radians());
        let east = -l.sin() * d[0] + l.cos() * d[1];
        let north = -p.sin() * l.cos() * d[0] - p.sin() * l.sin() * d[1] + p.cos() * d[2];
        [east, north]
    }

    #[test]
    fn round_trip_and_tangent_plane_agree_within_half_a_metre_over_20_km() {
        let origin = GeoOrigin {
            lat: 40.3325,
            lon: -3.7654,
        };
        for &(x, y) in &[
            (0.0, 0.0),
            (1180.0, 870.0),
            (20_000.0, 0.0),
            (0.0, 20_000.0),
            (14_142.0, 14_142.0),
            (-5000.0, 12_000.0),
        ] {
            let [lon, lat] = origin.to_lon_lat(x, y);
            let back = origin.to_local(lon, lat);
            assert!(
                (back[0] - x).abs() < 1e-6 && (back[1] - y).abs() < 1e-6,
                "{x},{y} → {back:?}"
            );
            let plane = enu(&origin, lon, lat);
            let dist = (x * x + y * y).sqrt();
            // Tangent-plane horizontal coordinates shrink by ~d³/(6R²) against arc length.
            let err = (plane[0] - x).hypot(plane[1] - y);
            assert!(
                err < 0.5,
                "{x},{y}: tangent plane off by {err} m at {dist} m"
            );
        }
    }

    #[test]
    fn one_degree_of_latitude_is_about_111_km() {
        let origin = GeoOrigin {
            lat: 0.0,
            lon: 10.0,
        };
        let [_, y] = origin.to_local(10.0, 1.0);
        assert!((y - 110_574.0).abs() < 2.0, "{y}");
    }
}
