//! DEM files in: GeoTIFFs written here by the `tiff` crate's encoder (an
//! independent writer of the format; GDAL-written files are checked by
//! scripts/dem-check.py) and SRTM tiles, planned over and compared with the same
//! terrain given as heights; and every bad file a clear 422 at its pointer.

use std::io::Cursor;

use base64::Engine;
use fm2cover::control::Control;
use fm2cover::plan::{plan_request, PlanResult};
use fm2cover::request::{from_json, FieldError, Limits, PlanRequest};
use fm2cover::terrain::crs::Crs;
use fm2cover::terrain::GeoOrigin;
use serde_json::{json, Value};
use tiff::encoder::{colortype, Compression, DeflateLevel, TiffEncoder};
use tiff::tags::{Predictor, Tag};

/// How a test GeoTIFF is georeferenced.
#[derive(Clone)]
pub struct Geo {
    /// EPSG code (as GeographicType for 4326, ProjectedCSType otherwise); 0 for none.
    pub epsg: u16,
    /// ModelTiepoint's (X, Y) for raster (0, 0), and ModelPixelScale (sx, sy); None
    /// writes no georeferencing tags.
    pub grid: Option<[f64; 4]>,
    /// A ModelTransformation instead of the tie point and scale.
    pub matrix: Option<[f64; 16]>,
    /// RasterPixelIsPoint instead of PixelIsArea.
    pub point: bool,
    /// GDAL_NODATA.
    pub nodata: Option<String>,
}

/// The GeoKey directory of `g`.
fn geokeys(g: &Geo) -> Vec<u16> {
    let geographic = g.epsg == 4326 || g.epsg == 4258;
    let mut keys = vec![
        (1024, if geographic { 2 } else { 1 }),
        (1025, if g.point { 2 } else { 1 }),
    ];
    if g.epsg != 0 {
        keys.push((if geographic { 2048 } else { 3072 }, g.epsg));
    }
    let mut dir = vec![1, 1, 0, keys.len() as u16];
    for (k, v) in keys {
        dir.extend([k, 0, 1, v]);
    }
    dir
}

/// A float32 GeoTIFF of `w × h` values (row 0 north), one strip per `rows` rows.
pub fn geotiff_f32(w: u32, h: u32, values: &[f32], g: &Geo, compression: Compression) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out)
        .unwrap()
        .with_compression(compression);
    let mut img = enc.new_image::<colortype::Gray32Float>(w, h).unwrap();
    write_geo(img.encoder(), g);
    img.write_data(values).unwrap();
    out.into_inner()
}

/// An int16 GeoTIFF, LZW with the horizontal predictor.
pub fn geotiff_i16(w: u32, h: u32, values: &[i16], g: &Geo) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out)
        .unwrap()
        .with_compression(Compression::Lzw)
        .with_predictor(Predictor::Horizontal);
    let mut img = enc.new_image::<colortype::GrayI16>(w, h).unwrap();
    write_geo(img.encoder(), g);
    img.write_data(values).unwrap();
    out.into_inner()
}

pub fn write_geo<W: std::io::Write + std::io::Seek, K: tiff::encoder::TiffKind>(
    e: &mut tiff::encoder::DirectoryEncoder<'_, W, K>,
    g: &Geo,
) {
    if let Some([x, y, sx, sy]) = g.grid {
        e.write_tag(Tag::ModelPixelScaleTag, &[sx, sy, 0.0][..])
            .unwrap();
        e.write_tag(Tag::ModelTiepointTag, &[0.0, 0.0, 0.0, x, y, 0.0][..])
            .unwrap();
    }
    if let Some(m) = g.matrix {
        e.write_tag(Tag::ModelTransformationTag, &m[..]).unwrap();
    }
    e.write_tag(Tag::GeoKeyDirectoryTag, &geokeys(g)[..])
        .unwrap();
    if let Some(nd) = &g.nodata {
        e.write_tag(Tag::GdalNodata, nd.as_str()).unwrap();
    }
}

/// Base64 of `bytes`.
pub fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// The test terrain: two hills and a slope over lon/lat near 46.5° N, 7.5° E.
pub fn ground(lon: f64, lat: f64) -> f64 {
    let (x, y) = ((lon - 7.5) * 76_600.0, (lat - 46.5) * 111_200.0);
    let hill = |cx: f64, cy: f64, r: f64, h: f64| {
        h * (-((x - cx).powi(2) + (y - cy).powi(2)) / (r * r)).exp()
    };
    800.0 + 0.02 * x + hill(300.0, 200.0, 350.0, 90.0) + hill(-400.0, -300.0, 500.0, 60.0)
}

/// The area: a quadrilateral of about 1.2 × 0.9 km around (7.5° E, 46.5° N), as GeoJSON.
pub fn area() -> Value {
    json!({"type": "Polygon", "coordinates": [[
        [7.4925, 46.4960], [7.5075, 46.4965], [7.5060, 46.5040], [7.4935, 46.5035], [7.4925, 46.4960]
    ]]})
}

/// A GeoTIFF in EPSG:4326 of 1″ pixels around the area, float32, Deflate.
pub fn tiff_4326() -> Vec<u8> {
    let (w, h, step) = (200u32, 160u32, 1.0 / 3600.0);
    let (lon0, lat0) = (7.5 - 100.0 * step, 46.5 + 80.0 * step);
    let values: Vec<f32> = (0..w * h)
        .map(|k| {
            let (c, r) = ((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
            ground(lon0 + c * step, lat0 - r * step) as f32
        })
        .collect();
    let geo = Geo {
        epsg: 4326,
        grid: Some([lon0, lat0, step, step]),
        matrix: None,
        point: false,
        nodata: None,
    };
    geotiff_f32(
        w,
        h,
        &values,
        &geo,
        Compression::Deflate(DeflateLevel::Fast),
    )
}

/// A GeoTIFF in UTM 32N of 20 m pixels around the area, int16 decimetres… no: int16
/// metres would lose the slope; float32 in a ModelTransformation, uncompressed.
fn tiff_utm() -> Vec<u8> {
    let utm = Crs::from_epsg(32632).unwrap();
    let [e, n] = utm.from_lon_lat(7.5, 46.5);
    let (w, h, step) = (160u32, 140u32, 20.0);
    let (e0, n0) = (
        (e / 20.0).round() * 20.0 - 1600.0,
        (n / 20.0).round() * 20.0 + 1400.0,
    );
    let values: Vec<f32> = (0..w * h)
        .map(|k| {
            // PixelIsPoint: pixel (c, r) is the point (e0 + c·step, n0 − r·step).
            let (c, r) = ((k % w) as f64, (k / w) as f64);
            let [lon, lat] = utm.to_lon_lat(e0 + c * step, n0 - r * step);
            ground(lon, lat) as f32
        })
        .collect();
    let mut m = [0.0; 16];
    (m[0], m[3], m[5], m[7], m[15]) = (step, e0, -step, n0, 1.0);
    let geo = Geo {
        epsg: 32632,
        grid: None,
        matrix: Some(m),
        point: true,
        nodata: None,
    };
    geotiff_f32(w, h, &values, &geo, Compression::Uncompressed)
}

/// A plan request over `map` and the test area, 80 m bands, a small DE.
pub fn request(map: Value) -> Value {
    json!({
        "map": map,
        "area": area(),
        "params": {"band_spacing_m": 80, "de": {"population": 10, "generations": 8, "seed": 3}}
    })
}

fn parse(v: &Value) -> PlanRequest {
    from_json(&serde_json::to_vec(v).unwrap()).expect("reads")
}

fn plan(v: &Value) -> PlanResult {
    plan_request(&parse(v), &Limits::default(), &Control::new()).expect("plans")
}

/// The errors of a request that must read but not parse.
pub fn errors(v: &Value) -> Vec<FieldError> {
    parse(v).parse(&Limits::default()).expect_err("invalid").0
}

/// The same terrain given as heights at the cell centres, computed here through the
/// map's own frame: what the DEM's map must equal.
fn heights_map(r: &PlanResult) -> Value {
    let g = &r.grid;
    let o = r.origin.unwrap();
    let z: Vec<f64> = (0..g.width * g.height)
        .map(|n| {
            let x = ((n % g.width) as f64 + 0.5) * g.cell_size_m;
            let y = ((n / g.width) as f64 + 0.5) * g.cell_size_m;
            let [lon, lat] = o.to_lon_lat(x, y);
            ground(lon, lat)
        })
        .collect();
    json!({"width": g.width, "height": g.height, "layers": g.layers, "cell_size_m": g.cell_size_m,
           "datum_m": g.datum_m, "elevation_m": z, "origin": {"lat": o.lat, "lon": o.lon}})
}

/// The largest distance from a point of `a` to the polyline `b` (x–y, m).
fn farthest(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .map(|p| fm2cover::geometry::distance_to_polyline([p[0], p[1], 0.0], &flat(b)))
        .fold(0.0, f64::max)
}

fn flat(p: &[[f64; 3]]) -> Vec<[f64; 3]> {
    p.iter().map(|q| [q[0], q[1], 0.0]).collect()
}

#[test]
fn the_same_terrain_as_geotiff_in_4326_in_utm_and_as_heights_plans_the_same() {
    let geo = plan(&request(json!({"geotiff": b64(&tiff_4326())})));
    let dem = geo.grid.dem.as_ref().expect("reports the DEM");
    assert_eq!(
        (dem.format.as_str(), dem.crs.as_str()),
        ("geotiff", "EPSG:4326")
    );
    assert_eq!(dem.vertical_datum, "orthometric");
    assert_eq!(geo.grid.cell_size_m, 10.0);
    // The same frame for the UTM file and the heights.
    let o = geo.origin.unwrap();
    let origin = json!({"lat": o.lat, "lon": o.lon});
    let utm = plan(&request(
        json!({"geotiff": b64(&tiff_utm()), "origin": origin}),
    ));
    assert_eq!(utm.grid.dem.as_ref().unwrap().crs, "EPSG:32632");
    let direct = plan(&request(heights_map(&geo)));
    assert_eq!(
        (utm.grid.width, utm.grid.height),
        (geo.grid.width, geo.grid.height)
    );
    for (name, r) in [("UTM", &utm), ("heights", &direct)] {
        let cost = (r.cost_m - geo.cost_m).abs() / geo.cost_m;
        assert!(
            cost < 1e-3,
            "{name}: cost {} against {}",
            r.cost_m,
            geo.cost_m
        );
        let apart = farthest(&r.path, &geo.path).max(farthest(&geo.path, &r.path));
        assert!(
            apart <= geo.grid.cell_size_m,
            "{name}: paths {apart:.2} m apart"
        );
        let dz = r
            .path
            .iter()
            .zip(&geo.path)
            .map(|(a, b)| (a[2] - b[2]).abs())
            .fold(0.0, f64::max);
        assert!(
            r.path.len() != geo.path.len() || dz < geo.grid.cell_size_m,
            "{name}: heights {dz:.2} m apart"
        );
    }
}

#[test]
fn the_ground_resampled_from_a_geotiff_is_the_terrain_at_each_cell_centre() {
    let v = request(json!({"geotiff": b64(&tiff_4326())}));
    let mission = parse(&v).parse(&Limits::default()).unwrap();
    let map = &mission.map;
    let o = map.origin().copied().unwrap();
    let c = map.cell_size();
    let mut worst: f64 = 0.0;
    for j in 0..map.height() {
        for i in 0..map.width() {
            let [lon, lat] = o.to_lon_lat((i as f64 + 0.5) * c, (j as f64 + 0.5) * c);
            worst = worst.max((map.elevation_at(i, j) - ground(lon, lat)).abs());
        }
    }
    // Bilinear between 1″ pixels (~21 × 31 m) of a surface curving by at most
    // ~1.5e-3 m/m² on the hills: h²·|f''|/8 ≈ 0.2 m.
    assert!(worst < 0.25, "worst {worst:.3} m");
    // The default origin: the area's south-west corner grown by the margin (2·D + 2 cells).
    let margin = 2.0 * 80.0 + 2.0 * c;
    let sw = GeoOrigin {
        lat: 46.4960,
        lon: 7.4925,
    }
    .to_local(o.lon, o.lat);
    assert!(
        (sw[0] + margin).abs() < 1.0 && (sw[1] + margin).abs() < 1.0,
        "{sw:?}"
    );
}

#[test]
fn an_int16_lzw_geotiff_with_the_predictor_reads_exactly() {
    let (w, h) = (300u32, 250u32);
    let values: Vec<i16> = (0..w * h)
        .map(|k| (500 + (k % w) as i32 - (k / w) as i32) as i16)
        .collect();
    let step = 1.0 / 3600.0;
    let geo = Geo {
        epsg: 4326,
        grid: Some([7.45, 46.53, step, step]),
        matrix: None,
        point: false,
        nodata: Some("-32768".into()),
    };
    let tiff = geotiff_i16(w, h, &values, &geo);
    let raster = fm2cover::terrain::geotiff::parse_geotiff(tiff).unwrap();
    let win = fm2cover::terrain::raster::Window {
        c0: 17,
        r0: 33,
        cols: 200,
        rows: 150,
    };
    let got = raster.read(win, 1 << 20).unwrap();
    for (k, v) in got.iter().enumerate() {
        let (c, r) = (17 + k % 200, 33 + k / 200);
        assert_eq!(*v, (500 + c as i32 - r as i32) as f32);
    }
    // PixelIsArea: pixel (0, 0)'s centre is half a pixel in from the tie point.
    assert!((raster.x0 - (7.45 + step / 2.0)).abs() < 1e-12);
    assert!((raster.y0 - (46.53 - step / 2.0)).abs() < 1e-12);
}

#[test]
fn an_srtm_tile_by_name_plans_and_reports_itself() {
    // A 3″ tile N46E007 whose heights follow the test terrain.
    let n = 1201usize;
    let mut bytes = Vec::with_capacity(n * n * 2);
    for r in 0..n {
        for c in 0..n {
            let (lon, lat) = (7.0 + c as f64 / 1200.0, 47.0 - r as f64 / 1200.0);
            bytes.extend((ground(lon, lat).round() as i16).to_be_bytes());
        }
    }
    let r = plan(&request(
        json!({"hgt": {"data": b64(&bytes), "name": "N46E007.hgt"}}),
    ));
    let dem = r.grid.dem.unwrap();
    assert_eq!((dem.format.as_str(), dem.size), ("hgt", [1201, 1201]));
    assert!(r.flight_level.min_clearance_m > 0.0);
    let e = errors(&request(
        json!({"hgt": {"data": b64(&bytes), "name": "N45E007.hgt"}}),
    ));
    assert_eq!(e[0].pointer, "/map/hgt", "{e:?}");
    assert!(
        e[0].message.contains("does not cover") && e[0].message.contains("on the north"),
        "{e:?}"
    );
}

/// A request over a GeoTIFF of `bytes`, and its first error.
fn first_error(bytes: &[u8]) -> FieldError {
    errors(&request(json!({"geotiff": b64(bytes)}))).remove(0)
}

#[test]
fn every_bad_geotiff_is_a_clear_error_at_its_pointer() {
    let good = tiff_4326();
    let step = 1.0 / 3600.0;
    let geo = |epsg| Geo {
        epsg,
        grid: Some([7.47, 46.53, step, step]),
        matrix: None,
        point: false,
        nodata: None,
    };
    let small = |g: &Geo| geotiff_f32(300, 300, &vec![900.0; 90_000], g, Compression::Uncompressed);
    let mut rotated = [0.0; 16];
    (
        rotated[0], rotated[1], rotated[3], rotated[4], rotated[5], rotated[7],
    ) = (step, step / 10.0, 7.47, step / 10.0, -step, 46.53);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "not a TIFF",
            b"GIF89a not a tiff at all".to_vec(),
            "not a TIFF",
        ),
        ("truncated", good[..good.len() / 2].to_vec(), "truncated"),
        (
            "no georeferencing",
            small(&Geo {
                grid: None,
                ..geo(4326)
            }),
            "no georeferencing",
        ),
        (
            "rotated",
            small(&Geo {
                grid: None,
                matrix: Some(rotated),
                ..geo(4326)
            }),
            "rotated",
        ),
        (
            "Web Mercator",
            small(&geo(3857)),
            "EPSG:3857 is not supported",
        ),
        ("no CRS", small(&geo(0)), "name no CRS"),
        (
            "all NoData",
            geotiff_f32(
                300,
                300,
                &vec![-9999.0; 90_000],
                &Geo {
                    nodata: Some("-9999".into()),
                    ..geo(4326)
                },
                Compression::Uncompressed,
            ),
            "only NoData",
        ),
        (
            "1 × 1",
            geotiff_f32(1, 1, &[5.0], &geo(4326), Compression::Uncompressed),
            "1 × 1 pixels",
        ),
        (
            "elsewhere",
            geotiff_f32(
                300,
                300,
                &vec![5.0; 90_000],
                &Geo {
                    grid: Some([10.0, 46.53, step, step]),
                    ..geo(4326)
                },
                Compression::Uncompressed,
            ),
            "falls short by",
        ),
    ];
    for (name, bytes, words) in cases {
        let all = errors(&request(json!({"geotiff": b64(&bytes)})));
        let e = &all[0];
        assert_eq!(e.pointer, "/map/geotiff", "{name}: {e}");
        assert!(e.message.contains(words), "{name}: {e}");
        // The file's error alone: the GeoJSON area is not also refused for want of
        // the origin the DEM would have set.
        assert_eq!(all.len(), 1, "{name}: {all:?}");
    }
}

#[test]
fn a_compression_bomb_is_refused_from_its_header() {
    // 6000 × 6000 zeros in one Deflate strip: a file of ~50 kB that decodes to 36 M
    // pixels, past the limit of 4 × the column limit (16.8 M).
    let (w, h) = (6000u32, 6000u32);
    let mut out = Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out)
        .unwrap()
        .with_compression(Compression::Deflate(DeflateLevel::Best));
    let mut img = enc.new_image::<colortype::Gray32Float>(w, h).unwrap();
    img.rows_per_strip(h).unwrap();
    let step = 1.0 / 3600.0;
    write_geo(
        img.encoder(),
        &Geo {
            epsg: 4326,
            grid: Some([7.0, 47.0, step, step]),
            matrix: None,
            point: false,
            nodata: None,
        },
    );
    img.write_data(&vec![0.0f32; (w * h) as usize]).unwrap();
    let bytes = out.into_inner();
    assert!(bytes.len() < 1 << 20, "{} bytes", bytes.len());
    let e = first_error(&bytes);
    assert_eq!(e.pointer, "/map/geotiff");
    assert!(
        e.message.contains("36000000 pixels, more than the limit"),
        "{e}"
    );
}

#[test]
fn nodata_under_the_area_is_refused_and_nodata_beside_it_is_filled_and_counted() {
    let step = 1.0 / 3600.0;
    let (w, h) = (200u32, 160u32);
    let (lon0, lat0) = (7.5 - 100.0 * step, 46.5 + 80.0 * step);
    let make = |hole: &dyn Fn(u32, u32) -> bool| {
        let values: Vec<f32> = (0..w * h)
            .map(|k| if hole(k % w, k / w) { -9999.0 } else { 900.0 })
            .collect();
        let g = Geo {
            epsg: 4326,
            grid: Some([lon0, lat0, step, step]),
            matrix: None,
            point: false,
            nodata: Some("-9999".into()),
        };
        geotiff_f32(w, h, &values, &g, Compression::Uncompressed)
    };
    // A void in the middle of the area.
    let e = first_error(&make(&|c, r| {
        (95..105).contains(&c) && (75..85).contains(&r)
    }));
    assert!(
        e.message
            .contains("inside the area lie over the DEM's NoData"),
        "{e}"
    );
    // A void west of the area (which starts at column 73), in its margin.
    let v = request(json!({"geotiff": b64(&make(&|c, _| c < 68))}));
    let m = parse(&v).parse(&Limits::default()).unwrap();
    let dem = m.map.dem().unwrap();
    assert!(
        dem.nodata_cells_filled > 0 && dem.nodata_cells_partial > 0,
        "{dem:?}"
    );
    assert!(m.map.elevation().iter().all(|z| (z - 900.0).abs() < 1e-9));
}

#[test]
fn bad_hgt_files_and_names_are_refused_at_their_pointers() {
    let e = errors(&request(
        json!({"hgt": {"data": b64(&[0u8; 5000]), "name": "N46E007.hgt"}}),
    ));
    assert_eq!(e[0].pointer, "/map/hgt/data");
    assert!(
        e[0].message.contains("5000 bytes is not an SRTM tile"),
        "{e:?}"
    );
    let e = errors(&request(
        json!({"hgt": {"data": "AAAA", "name": "dem.tif"}}),
    ));
    assert_eq!(e[0].pointer, "/map/hgt/name");
    let e = errors(&request(
        json!({"hgt": {"data": "AAAA", "corner": {"lat": 46.5, "lon": 7}}}),
    ));
    assert_eq!(e[0].pointer, "/map/hgt/corner");
    let e = errors(&request(json!({"hgt": {"data": "AAAA"}})));
    assert_eq!(e[0].pointer, "/map/hgt");
    let e = errors(&request(json!({"geotiff": "not base64 !"})));
    assert!(
        e[0].pointer == "/map/geotiff" && e[0].message.contains("base64"),
        "{e:?}"
    );
    let e = errors(&request(
        json!({"geotiff": b64(&tiff_4326()), "hgt": {"data": "AAAA", "name": "N46E007"}}),
    ));
    assert_eq!(e[0].pointer, "/map");
}

#[test]
fn a_dem_without_an_area_is_the_map_of_its_whole_extent() {
    let spec: fm2cover::request::MapSpec =
        serde_json::from_value(json!({"geotiff": b64(&tiff_4326())})).unwrap();
    let map = spec.parse(&Limits::default()).expect("the whole DEM");
    // 200 × 160 pixels of 1″ at 46.5° N: about 4265 × 4940 m, at 10 m cells.
    assert_eq!(map.cell_size(), 10.0);
    assert!((425..=432).contains(&map.width()), "{}", map.width());
    assert!((493..=497).contains(&map.height()), "{}", map.height());
    let dem = map.dem().unwrap();
    assert_eq!(dem.window, [0, 0, 200, 160]);
}

#[test]
fn absurd_areas_and_origins_over_a_dem_are_refused_without_a_panic() {
    let tiff = b64(&tiff_4326());
    let mut v = request(json!({"geotiff": tiff, "origin": {"lat": 95.0, "lon": 7.5}}));
    assert_eq!(errors(&v)[0].pointer, "/map/origin");
    v["map"] = json!({"geotiff": tiff});
    v["area"] = json!({"polygon": [[0, 0], [1e300, 0], [1e300, 1e300]]});
    assert!(!errors(&v).is_empty());
    v["area"] = json!({"polygon": [[0, 0], [1e6, 0], [1e6, 1e6]]});
    let e = errors(&v);
    assert!(
        e[0].pointer == "/map/geotiff" || e[0].pointer == "/map",
        "{e:?}"
    );
    v["area"] =
        json!({"type": "Polygon", "coordinates": [[[170, 80], [171, 80], [171, 81], [170, 80]]]});
    let e = errors(&v);
    assert!(e[0].message.contains("falls short by"), "{e:?}");
    v["map"]["cell_size_m"] = json!(0.01);
    assert!(!errors(&v).is_empty());
}

#[test]
fn a_raster_placed_beyond_its_crs_is_refused() {
    let g = Geo {
        epsg: 32632,
        grid: Some([1e300, 1e300, 1.0, 1.0]),
        matrix: None,
        point: false,
        nodata: None,
    };
    let bytes = geotiff_f32(10, 10, &[1.0; 100], &g, Compression::Uncompressed);
    let e = first_error(&bytes);
    assert!(e.message.contains("outside EPSG:32632"), "{e}");
}
