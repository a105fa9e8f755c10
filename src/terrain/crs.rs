//! The coordinate reference systems a DEM may come in: geographic WGS84 (EPSG:4326)
//! and the UTM zones on WGS84 (EPSG:326xx north, 327xx south), plus ETRS89 and its
//! UTM zones (EPSG:4258, 258xx), which agree with WGS84 to within a metre.
//!
//! UTM is the transverse Mercator projection with Krüger's series in the third
//! flattening n, to the third order (Karney, "Transverse Mercator with an accuracy
//! of a few nanometers", J. Geodesy 85 (2011), eqs. 35–36 truncated; the same series
//! as the UTM article of the NGA, DMA TM 8358.2): well under a millimetre within the
//! ±3° of a zone and a few millimetres at 10° from its central meridian.

/// WGS84 semi-major axis (m).
const A: f64 = 6_378_137.0;
/// WGS84 flattening.
const F: f64 = 1.0 / 298.257_223_563;
/// UTM scale on the central meridian.
const K0: f64 = 0.9996;
/// UTM false easting (m).
const E0: f64 = 500_000.0;
/// UTM false northing in the southern hemisphere (m).
const N0_SOUTH: f64 = 10_000_000.0;

/// A horizontal coordinate reference system fm2cover can place a DEM in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Crs {
    /// Longitude and latitude in degrees (x = lon, y = lat), by EPSG code
    /// (4326 WGS84, 4258 ETRS89).
    Geographic {
        /// The EPSG code.
        epsg: u16,
    },
    /// A UTM zone: x = easting, y = northing, metres.
    Utm {
        /// The EPSG code (326xx, 327xx, 258xx).
        epsg: u16,
        /// Zone 1–60.
        zone: u8,
        /// Northern hemisphere (no false northing).
        north: bool,
    },
}

/// The EPSG code of a CRS this module does not cover.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("EPSG:{0} is not supported: give the DEM in EPSG:4326 (WGS84 lon/lat), a WGS84 UTM zone (EPSG:32601–32660, 32701–32760), EPSG:4258 or an ETRS89 UTM zone (EPSG:25828–25838); reproject it, e.g. with gdalwarp -t_srs EPSG:4326")]
pub struct UnsupportedCrs(pub u32);

impl Crs {
    /// The CRS of an EPSG code.
    pub fn from_epsg(code: u32) -> Result<Self, UnsupportedCrs> {
        let utm = |zone: u32, north: bool| Self::Utm {
            epsg: code as u16,
            zone: zone as u8,
            north,
        };
        match code {
            4326 | 4258 => Ok(Self::Geographic { epsg: code as u16 }),
            32601..=32660 => Ok(utm(code - 32600, true)),
            32701..=32760 => Ok(utm(code - 32700, false)),
            25828..=25838 => Ok(utm(code - 25800, true)),
            _ => Err(UnsupportedCrs(code)),
        }
    }

    /// The EPSG code.
    pub fn epsg(&self) -> u32 {
        match *self {
            Self::Geographic { epsg } | Self::Utm { epsg, .. } => u32::from(epsg),
        }
    }

    /// Whether coordinates are degrees (else metres).
    pub fn is_geographic(&self) -> bool {
        matches!(self, Self::Geographic { .. })
    }

    /// The CRS coordinates (x, y) of a longitude and latitude in degrees.
    pub fn from_lon_lat(&self, lon: f64, lat: f64) -> [f64; 2] {
        match *self {
            Self::Geographic { .. } => [lon, lat],
            Self::Utm { zone, north, .. } => {
                let [e, n] = tm_forward(lon - central_meridian(zone), lat);
                [E0 + e, if north { n } else { n + N0_SOUTH }]
            }
        }
    }

    /// Longitude and latitude in degrees of CRS coordinates (x, y).
    pub fn to_lon_lat(&self, x: f64, y: f64) -> [f64; 2] {
        match *self {
            Self::Geographic { .. } => [x, y],
            Self::Utm { zone, north, .. } => {
                let n = if north { y } else { y - N0_SOUTH };
                let [dlon, lat] = tm_inverse(x - E0, n);
                [dlon + central_meridian(zone), lat]
            }
        }
    }

    /// Metres on the ground per unit of x and of y near latitude `lat_deg`: for
    /// degrees, a degree of longitude and of latitude there; for UTM, 1 (the scale
    /// factor, within 0.1 % of 1 in a zone, is left out).
    pub fn metres_per_unit(&self, lat_deg: f64) -> [f64; 2] {
        match self {
            Self::Geographic { .. } => {
                let p = lat_deg.to_radians();
                let e2 = F * (2.0 - F);
                let w = (1.0 - e2 * p.sin().powi(2)).sqrt();
                let deg = std::f64::consts::PI / 180.0;
                // The radii of curvature in the prime vertical and the meridian.
                [A / w * p.cos() * deg, A * (1.0 - e2) / w.powi(3) * deg]
            }
            Self::Utm { .. } => [1.0, 1.0],
        }
    }
}

/// Longitude of zone `zone`'s central meridian (degrees).
fn central_meridian(zone: u8) -> f64 {
    -183.0 + 6.0 * f64::from(zone)
}

/// Krüger's series coefficients: α (forward), β (inverse), δ (conformal to
/// geodetic latitude), each to n³, and the rectifying radius A.
struct Series {
    alpha: [f64; 3],
    beta: [f64; 3],
    delta: [f64; 3],
    rect: f64,
    n: f64,
}

fn series() -> Series {
    let n = F / (2.0 - F);
    let (n2, n3) = (n * n, n * n * n);
    Series {
        alpha: [
            n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0,
            13.0 * n2 / 48.0 - 3.0 * n3 / 5.0,
            61.0 * n3 / 240.0,
        ],
        beta: [
            n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0,
            n2 / 48.0 + n3 / 15.0,
            17.0 * n3 / 480.0,
        ],
        delta: [
            2.0 * n - 2.0 * n2 / 3.0 - 2.0 * n3,
            7.0 * n2 / 3.0 - 8.0 * n3 / 5.0,
            56.0 * n3 / 15.0,
        ],
        rect: A / (1.0 + n) * (1.0 + n2 / 4.0 + n2 * n2 / 64.0),
        n,
    }
}

/// Transverse Mercator (scale K0 on the central meridian): easting and northing
/// (m, no false origin) of a point `dlon` degrees from the central meridian.
fn tm_forward(dlon: f64, lat: f64) -> [f64; 2] {
    let s = series();
    let (phi, lambda) = (lat.to_radians(), dlon.to_radians());
    let c = 2.0 * s.n.sqrt() / (1.0 + s.n);
    let t = (phi.sin().atanh() - c * (c * phi.sin()).atanh()).sinh();
    let xi1 = (t / lambda.cos()).atan();
    let eta1 = (lambda.sin() / (1.0 + t * t).sqrt()).atanh();
    let (mut e, mut n) = (eta1, xi1);
    for (j, a) in s.alpha.iter().enumerate() {
        let k = 2.0 * (j + 1) as f64;
        e += a * (k * xi1).cos() * (k * eta1).sinh();
        n += a * (k * xi1).sin() * (k * eta1).cosh();
    }
    [K0 * s.rect * e, K0 * s.rect * n]
}

/// The inverse of [`tm_forward`]: degrees from the central meridian and latitude.
fn tm_inverse(e: f64, n: f64) -> [f64; 2] {
    let s = series();
    let (xi, eta) = (n / (K0 * s.rect), e / (K0 * s.rect));
    let (mut xi1, mut eta1) = (xi, eta);
    for (j, b) in s.beta.iter().enumerate() {
        let k = 2.0 * (j + 1) as f64;
        xi1 -= b * (k * xi).sin() * (k * eta).cosh();
        eta1 -= b * (k * xi).cos() * (k * eta).sinh();
    }
    let chi = (xi1.sin() / eta1.cosh()).asin();
    let mut phi = chi;
    for (j, d) in s.delta.iter().enumerate() {
        phi += d * (2.0 * (j + 1) as f64 * chi).sin();
    }
    let lambda = eta1.sinh().atan2(xi1.cos());
    [lambda.to_degrees(), phi.to_degrees()]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values from PROJ 9 (PROJ 9.5.1 through pyproj 3.7.2, `Transformer.from_crs(4326, code, always_xy=True)`),
    /// an independent implementation (Poder/Engsager's 6th-order series).
    #[test]
    fn utm_matches_proj_to_a_millimetre() {
        let cases = [
            // (EPSG, lon, lat, easting, northing)
            (32632, 7.5, 46.5, 384_902.837_4, 5_150_696.346_2),
            (32630, -3.7654, 40.3325, 434_983.362_1, 4_464_943.607_7),
            (32610, -123.0, 49.0, 500_000.0, 5_427_455.781_2),
            (32733, 18.4, -33.9, 814_420.331_0, 6_243_724.840_1),
            (32631, 0.5, 0.0, 221_723.683_2, 0.0),
        ];
        for (code, lon, lat, e, n) in cases {
            let crs = Crs::from_epsg(code).unwrap();
            let [x, y] = crs.from_lon_lat(lon, lat);
            assert!(
                (x - e).abs() < 2e-3 && (y - n).abs() < 2e-3,
                "EPSG:{code} ({lon}, {lat}): ({x:.4}, {y:.4}) against ({e}, {n})"
            );
            // The inverse series to n³ comes back within 1e-8° (1 mm).
            let [lo, la] = crs.to_lon_lat(x, y);
            assert!(
                (lo - lon).abs() < 1e-8 && (la - lat).abs() < 1e-8,
                "{lo} {la}"
            );
        }
    }

    #[test]
    fn the_codes_outside_the_list_are_named() {
        assert_eq!(Crs::from_epsg(3857), Err(UnsupportedCrs(3857)));
        assert!(UnsupportedCrs(2056).to_string().contains("EPSG:2056"));
        assert!(Crs::from_epsg(32661).is_err() && Crs::from_epsg(32600).is_err());
        assert_eq!(
            Crs::from_epsg(32733),
            Ok(Crs::Utm {
                epsg: 32733,
                zone: 33,
                north: false
            })
        );
    }

    #[test]
    fn a_degree_of_latitude_is_111_km_and_of_longitude_shrinks_with_the_cosine() {
        let g = Crs::from_epsg(4326).unwrap();
        let [dx, dy] = g.metres_per_unit(0.0);
        assert!((dy - 110_574.3).abs() < 1.0 && (dx - 111_319.5).abs() < 1.0);
        let [dx, dy] = g.metres_per_unit(60.0);
        assert!(
            (dy - 111_412.3).abs() < 1.0 && (dx - 55_799.98).abs() < 1.0,
            "{dx} {dy}"
        );
    }
}
