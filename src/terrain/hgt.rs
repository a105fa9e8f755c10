//! SRTM `.hgt` tiles: 1″ (3601 × 3601) or 3″ (1201 × 1201) big-endian int16
//! samples, row 0 the north edge, −32768 a void, placed by the name of the file
//! (`N46E007.hgt`: south-west corner 46° N, 7° E) or a corner given with it. The
//! samples are points on the whole-second lattice: the tile's edges are sampled, and
//! neighbouring tiles share their edge rows.

use super::crs::Crs;
use super::raster::{DemError, GeoRaster, Pixels, Window};

/// The void value of SRTM.
pub const VOID: i16 = -32768;

/// The integer south-west corner (lat, lon) in a tile name such as `N46E007.hgt`
/// or `s12w077` (any case, the extension and a leading path optional).
pub fn corner_of_name(name: &str) -> Result<(i32, i32), DemError> {
    let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
    let stem = base.split('.').next().unwrap_or(base).to_ascii_uppercase();
    let bad = || {
        DemError::Hgt(format!(
            "name {:?} is not an SRTM tile name like N46E007.hgt; give the south-west corner instead",
            base.chars().take(40).collect::<String>()
        ))
    };
    let b = stem.as_bytes();
    if b.len() != 7 || !matches!(b[0], b'N' | b'S') || !matches!(b[3], b'E' | b'W') {
        return Err(bad());
    }
    let lat: i32 = stem[1..3].parse().map_err(|_| bad())?;
    let lon: i32 = stem[4..7].parse().map_err(|_| bad())?;
    let lat = if b[0] == b'S' { -lat } else { lat };
    let lon = if b[3] == b'W' { -lon } else { lon };
    if !(-90..90).contains(&lat) || !(-180..180).contains(&lon) {
        return Err(bad());
    }
    Ok((lat, lon))
}

/// The raster of an .hgt tile of `bytes` whose south-west corner is (lat, lon).
pub fn parse_hgt(bytes: Vec<u8>, lat: f64, lon: f64) -> Result<GeoRaster, DemError> {
    let n = match bytes.len() {
        l if l == 3601 * 3601 * 2 => 3601,
        l if l == 1201 * 1201 * 2 => 1201,
        l => {
            return Err(DemError::Hgt(format!(
                "{l} bytes is not an SRTM tile: a 1″ tile holds 3601 × 3601 × 2 = {} bytes, a 3″ tile 1201 × 1201 × 2 = {}",
                3601 * 3601 * 2,
                1201 * 1201 * 2
            )))
        }
    };
    let step = 1.0 / (n - 1) as f64;
    Ok(GeoRaster {
        width: n,
        height: n,
        crs: Crs::from_epsg(4326)?,
        x0: lon,
        y0: lat + 1.0,
        dx: step,
        dy: -step,
        pixels: Pixels::Hgt(bytes),
        format: "hgt",
    })
}

/// The window's heights, voids as NaN.
pub fn read_window(bytes: &[u8], width: usize, w: Window) -> Vec<f32> {
    let mut out = Vec::with_capacity(w.cols * w.rows);
    for r in w.r0..w.r0 + w.rows {
        let row = &bytes[2 * (r * width + w.c0)..2 * (r * width + w.c0 + w.cols)];
        out.extend(row.chunks_exact(2).map(|b| {
            let v = i16::from_be_bytes([b[0], b[1]]);
            if v == VOID {
                f32::NAN
            } else {
                f32::from(v)
            }
        }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tile_names_give_the_south_west_corner() {
        assert_eq!(corner_of_name("N46E007.hgt").unwrap(), (46, 7));
        assert_eq!(corner_of_name("/tmp/s12w077.HGT").unwrap(), (-12, -77));
        assert_eq!(corner_of_name("N00W180").unwrap(), (0, -180));
        for bad in [
            "N46E07.hgt",
            "X46E007.hgt",
            "N91E007.hgt",
            "N46E180.hgt",
            "dem.tif",
        ] {
            assert!(corner_of_name(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_3_second_tile_is_read_big_endian_with_voids_as_nan() {
        let mut bytes = vec![0u8; 1201 * 1201 * 2];
        bytes[0..2].copy_from_slice(&1234i16.to_be_bytes());
        bytes[2..4].copy_from_slice(&VOID.to_be_bytes());
        let last = 1201 * 1201 * 2 - 2;
        bytes[last..].copy_from_slice(&(-5i16).to_be_bytes());
        let r = parse_hgt(bytes, 46.0, 7.0).unwrap();
        assert_eq!((r.width, r.x0, r.y0), (1201, 7.0, 47.0));
        assert!((r.dx - 3.0 / 3600.0).abs() < 1e-15);
        let w = Window {
            c0: 0,
            r0: 0,
            cols: 2,
            rows: 1,
        };
        let v = r.read(w, 10).unwrap();
        assert_eq!(v[0], 1234.0);
        assert!(v[1].is_nan());
        let corner = Window {
            c0: 1200,
            r0: 1200,
            cols: 1,
            rows: 1,
        };
        assert_eq!(r.read(corner, 10).unwrap(), [-5.0]);
        // The south-east corner sample sits at 46° N, 8° E.
        assert_eq!(r.crs_of(1200.0, 1200.0), [8.0, 46.0]);
    }

    #[test]
    fn a_file_of_another_size_is_refused_with_both_sizes() {
        let e = parse_hgt(vec![0; 1000], 0.0, 0.0).unwrap_err().to_string();
        assert!(
            e.contains("1000 bytes") && e.contains("25934402") && e.contains("2884802"),
            "{e}"
        );
    }
}
