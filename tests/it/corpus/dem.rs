//! The corpus's bad DEM files (`map.geotiff`, `map.hgt`): each a 422 at its pointer.

use serde_json::json;
use tiff::encoder::{colortype, Compression, DeflateLevel, TiffEncoder};

use super::{invalid, with, Case};
use crate::dem::{b64, geotiff_f32, Geo};

/// 1″ pixels from 7.47° E, 46.53° N: a raster of 300 × 300 covers the corpus's area
/// (metres from the raster's south-west corner).
fn geo() -> Geo {
    let step = 1.0 / 3600.0;
    Geo {
        epsg: 4326,
        grid: Some([7.47, 46.53, step, step]),
        matrix: None,
        point: false,
        nodata: None,
    }
}

fn tiff(g: &Geo) -> Vec<u8> {
    geotiff_f32(300, 300, &vec![900.0; 90_000], g, Compression::Uncompressed)
}

/// The corpus's base request on a GeoTIFF of `bytes`.
fn on(bytes: &[u8]) -> super::Body {
    let text = b64(bytes);
    with(move |v| v["map"] = json!({ "geotiff": text }))
}

/// 2000 × 2000 zeros in one Deflate strip: ~20 kB decoding to 4 M pixels.
fn bomb() -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out)
        .unwrap()
        .with_compression(Compression::Deflate(DeflateLevel::Best));
    let mut img = enc.new_image::<colortype::Gray32Float>(2000, 2000).unwrap();
    img.rows_per_strip(2000).unwrap();
    crate::dem::write_geo(img.encoder(), &geo());
    img.write_data(&vec![0.0f32; 4_000_000]).unwrap();
    out.into_inner()
}

pub(super) fn cases() -> Vec<Case> {
    let good = tiff(&geo());
    let mut rotated = [0.0; 16];
    let step = 1.0 / 3600.0;
    (
        rotated[0], rotated[1], rotated[3], rotated[4], rotated[5], rotated[7],
    ) = (step, step / 10.0, 7.47, step / 10.0, -step, 46.53);
    let nodata = Geo {
        nodata: Some("-9999".into()),
        ..geo()
    };
    vec![
        invalid(
            "a GeoTIFF that is not a TIFF",
            on(b"GIF89a"),
            "/map/geotiff",
        )
        .saying("not a TIFF"),
        invalid(
            "a truncated GeoTIFF",
            on(&good[..good.len() / 3]),
            "/map/geotiff",
        )
        .saying("truncated"),
        invalid(
            "a TIFF without georeferencing",
            on(&tiff(&Geo {
                grid: None,
                ..geo()
            })),
            "/map/geotiff",
        )
        .saying("no georeferencing"),
        invalid(
            "a rotated ModelTransformation",
            on(&tiff(&Geo {
                grid: None,
                matrix: Some(rotated),
                ..geo()
            })),
            "/map/geotiff",
        )
        .saying("rotated"),
        invalid(
            "a GeoTIFF in Web Mercator",
            on(&tiff(&Geo {
                epsg: 3857,
                ..geo()
            })),
            "/map/geotiff",
        )
        .saying("EPSG:3857"),
        invalid(
            "a uint64 GeoTIFF",
            on(&{
                let mut out = std::io::Cursor::new(Vec::new());
                let mut enc = TiffEncoder::new(&mut out).unwrap();
                let mut img = enc.new_image::<colortype::Gray64>(300, 300).unwrap();
                crate::dem::write_geo(img.encoder(), &geo());
                img.write_data(&vec![900u64; 90_000]).unwrap();
                out.into_inner()
            }),
            "/map/geotiff",
        )
        .saying("uint64"),
        invalid("a GeoTIFF compression bomb", on(&bomb()), "/map/geotiff")
            .saying("more than the limit"),
        invalid(
            "a GeoTIFF of NoData only",
            on(&geotiff_f32(
                300,
                300,
                &vec![-9999.0; 90_000],
                &nodata,
                Compression::Uncompressed,
            )),
            "/map/geotiff",
        )
        .saying("only NoData"),
        invalid(
            "a 1 × 1 GeoTIFF",
            on(&geotiff_f32(
                1,
                1,
                &[5.0],
                &geo(),
                Compression::Uncompressed,
            )),
            "/map/geotiff",
        )
        .saying("1 × 1"),
        invalid(
            "a GeoTIFF that does not cover the area",
            {
                let text = b64(&good);
                with(move |v| {
                    v["map"] = json!({ "geotiff": text, "origin": {"lat": 46.5, "lon": 7.6} })
                })
            },
            "/map/geotiff",
        )
        .saying("falls short by"),
        invalid(
            "an .hgt of the wrong size",
            with(|v| v["map"] = json!({"hgt": {"data": b64(&[0u8; 4096]), "name": "N46E007.hgt"}})),
            "/map/hgt/data",
        )
        .saying("not an SRTM tile"),
        invalid(
            "an .hgt with a name that is not a tile's",
            with(|v| v["map"] = json!({"hgt": {"data": "AAAA", "name": "dem.bin"}})),
            "/map/hgt/name",
        ),
    ]
}
