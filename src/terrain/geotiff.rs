//! GeoTIFF DEMs: the `tiff` crate decodes the chunks (strips or tiles,
//! uncompressed, Deflate or LZW, with or without a predictor); the georeferencing
//! is decoded here from its tags (GeoTIFF 1.1, OGC 19-008r4): ModelPixelScale (33550)
//! with ModelTiepoint (33922), or ModelTransformation (34264); the GeoKey directory
//! (34735) for GTModelType (1024), GTRasterType (1025, PixelIsArea or PixelIsPoint),
//! GeographicType (2048) and ProjectedCSType (3072); GDAL's NoData (42113).
//!
//! Only the chunks that a window needs are decoded, in parallel, each batch of
//! them with its own decoder over the same bytes.

use std::io::Cursor;

use rayon::prelude::*;
use tiff::decoder::{ChunkType, Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::TiffError;

use super::crs::Crs;
use super::raster::{DemError, GeoRaster, Pixels, Window};

/// GeoKey ids (GeoTIFF 1.1 §7).
const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GEOGRAPHIC_TYPE: u16 = 2048;
const PROJECTED_CS_TYPE: u16 = 3072;
/// RasterPixelIsPoint (GTRasterType): raster coordinate (0, 0) is the centre of
/// pixel (0, 0), not its corner.
const PIXEL_IS_POINT: u16 = 2;
/// A user-defined CRS (GeoKey value 32767): described by parameters, not a code.
const USER_DEFINED: u16 = 32767;

/// How the pixels of a TIFF are stored: what [`read_window`] needs.
#[derive(Debug, Clone, PartialEq)]
pub struct TiffLayout {
    /// Tiles, or strips of whole rows.
    pub tiled: bool,
    /// A chunk's width and height in pixels (a strip: the image width, rows per strip).
    pub chunk: (u32, u32),
    /// Chunks across the image.
    pub across: u32,
    /// The image's width in pixels.
    pub width: u32,
    /// GDAL's NoData value, if any.
    pub nodata: Option<f64>,
}

/// Read a GeoTIFF's header: sizes, samples, georeferencing and CRS, and the layout
/// of its chunks. No pixel is decoded.
pub fn parse_geotiff(bytes: Vec<u8>) -> Result<GeoRaster, DemError> {
    let magic = bytes.get(..4).unwrap_or(&bytes);
    if !matches!(magic, [b'I', b'I', 42 | 43, 0] | [b'M', b'M', 0, 42 | 43]) {
        return Err(DemError::NotTiff(format!(
            "it starts with {magic:02x?}, a TIFF with II*\\0 or MM\\0*"
        )));
    }
    let mut d = decoder(&bytes)?;
    let (w, h) = d.dimensions().map_err(corrupt)?;
    let (width, height) = (w as usize, h as usize);
    check_samples(&mut d)?;
    if width < 2 || height < 2 {
        return Err(DemError::TooSmall { width, height });
    }
    let keys = geokeys(&mut d)?;
    let crs = crs_of(&keys)?;
    let is_point = keys
        .iter()
        .any(|&(k, v)| k == GT_RASTER_TYPE && v == PIXEL_IS_POINT);
    let [x0, y0, dx, dy] = pixel_grid(&mut d, is_point)?;
    let nodata =
        match d.find_tag(Tag::GdalNodata).map_err(corrupt)? {
            Some(v) => {
                let text = v.into_string().map_err(corrupt)?;
                let text = text.trim_matches(|c: char| c == '\0' || c.is_whitespace());
                Some(text.parse::<f64>().map_err(|_| {
                    DemError::Corrupt(format!("GDAL_NODATA {text:?} is not a number"))
                })?)
            }
            None => None,
        };
    let corner = |c: f64, r: f64| crs.to_lon_lat(x0 + c * dx, y0 + r * dy);
    let (wf, hf) = (width as f64, height as f64);
    for [lon, lat] in [corner(-0.5, -0.5), corner(wf, hf)] {
        if !(lon.abs() <= 360.0 && lat.abs() <= 90.0) {
            return Err(DemError::Corrupt(format!(
                "the raster's corners lie outside EPSG:{} (lon {lon}, lat {lat})",
                crs.epsg()
            )));
        }
    }
    let chunk = d.chunk_dimensions();
    if chunk.0 == 0 || chunk.1 == 0 {
        return Err(DemError::Corrupt("a chunk of zero size".into()));
    }
    let layout = TiffLayout {
        tiled: d.get_chunk_type() == ChunkType::Tile,
        chunk,
        across: w.div_ceil(chunk.0),
        width: w,
        nodata,
    };
    Ok(GeoRaster {
        width,
        height,
        crs,
        x0,
        y0,
        dx,
        dy,
        pixels: Pixels::Tiff(bytes, layout),
        format: "geotiff",
    })
}

/// A decoder over `bytes` whose buffers are bounded by the chunk checks of
/// [`read_window`] rather than the crate's defaults.
fn decoder(bytes: &[u8]) -> Result<Decoder<Cursor<&[u8]>>, DemError> {
    let mut limits = Limits::default();
    limits.decoding_buffer_size = 1 << 31;
    limits.intermediate_buffer_size = 1 << 31;
    limits.ifd_value_size = 64 << 20;
    Decoder::new(Cursor::new(bytes))
        .map(|d| d.with_limits(limits))
        .map_err(corrupt)
}

fn corrupt(e: TiffError) -> DemError {
    match e {
        TiffError::UnsupportedError(u) => DemError::Unsupported(u.to_string()),
        other => DemError::Corrupt(other.to_string()),
    }
}

/// One band of a sample type the reader converts.
fn check_samples(d: &mut Decoder<Cursor<&[u8]>>) -> Result<(), DemError> {
    let get = |d: &mut Decoder<Cursor<&[u8]>>, tag, default: u16| -> Result<Vec<u16>, DemError> {
        Ok(d.find_tag_unsigned_vec::<u16>(tag)
            .map_err(corrupt)?
            .unwrap_or_else(|| vec![default]))
    };
    let spp = get(d, Tag::SamplesPerPixel, 1)?[0];
    if spp != 1 {
        return Err(DemError::SampleType(format!("{spp} samples per pixel")));
    }
    let bits = get(d, Tag::BitsPerSample, 1)?[0];
    let format = get(d, Tag::SampleFormat, 1)?[0];
    let name = match format {
        1 => "uint",
        2 => "int",
        3 => "float",
        _ => "complex or undefined",
    };
    match (format, bits) {
        (1 | 2, 8 | 16 | 32) | (3, 32 | 64) => Ok(()),
        _ => Err(DemError::SampleType(format!("{name}{bits}"))),
    }
}

/// The GeoKeys whose values are held in the directory itself, as (id, value).
fn geokeys(d: &mut Decoder<Cursor<&[u8]>>) -> Result<Vec<(u16, u16)>, DemError> {
    let Some(dir) = d.find_tag(Tag::GeoKeyDirectoryTag).map_err(corrupt)? else {
        return Ok(Vec::new());
    };
    let dir = dir.into_u16_vec().map_err(corrupt)?;
    let count = usize::from(*dir.get(3).unwrap_or(&0));
    let entries = dir.get(4..).unwrap_or(&[]);
    if entries.len() < 4 * count {
        return Err(DemError::Corrupt(format!(
            "the GeoKey directory lists {count} keys but holds {}",
            entries.len() / 4
        )));
    }
    Ok(entries
        .chunks_exact(4)
        .take(count)
        .filter(|e| e[1] == 0)
        .map(|e| (e[0], e[3]))
        .collect())
}

/// The CRS the GeoKeys name: ProjectedCSType for a projected model, else
/// GeographicType.
fn crs_of(keys: &[(u16, u16)]) -> Result<Crs, DemError> {
    let get = |id| keys.iter().find(|(k, _)| *k == id).map(|&(_, v)| v);
    let code = match get(GT_MODEL_TYPE) {
        Some(1) => get(PROJECTED_CS_TYPE),
        Some(2) => get(GEOGRAPHIC_TYPE),
        _ => get(PROJECTED_CS_TYPE).or(get(GEOGRAPHIC_TYPE)),
    };
    match code {
        Some(USER_DEFINED) => Err(DemError::Crs(
            "the GeoKeys describe a user-defined CRS (32767), not an EPSG code: reproject the DEM to EPSG:4326 or a UTM zone, e.g. with gdalwarp -t_srs EPSG:4326".into(),
        )),
        Some(code) => Ok(Crs::from_epsg(u32::from(code))?),
        None => Err(DemError::Crs(
            "the GeoKeys name no CRS (ProjectedCSTypeGeoKey or GeographicTypeGeoKey): assign one, e.g. with gdal_edit -a_srs EPSG:4326".into(),
        )),
    }
}

/// [x0, y0, dx, dy]: the centre of pixel (0, 0) and the steps between centres.
fn pixel_grid(d: &mut Decoder<Cursor<&[u8]>>, is_point: bool) -> Result<[f64; 4], DemError> {
    let mut f64s = |tag| -> Result<Option<Vec<f64>>, DemError> {
        d.find_tag(tag)
            .map_err(corrupt)?
            .map(|v| v.into_f64_vec().map_err(corrupt))
            .transpose()
    };
    let scale = f64s(Tag::ModelPixelScaleTag)?;
    let tie = f64s(Tag::ModelTiepointTag)?;
    let matrix = f64s(Tag::ModelTransformationTag)?;
    // Raster coordinates of pixel (0, 0)'s centre.
    let c = if is_point { 0.0 } else { 0.5 };
    let grid = match (scale, tie, matrix) {
        (Some(s), Some(t), _) if s.len() >= 2 && t.len() >= 6 => {
            let (sx, sy) = (s[0], s[1]);
            [t[3] + (c - t[0]) * sx, t[4] - (c - t[1]) * sy, sx, -sy]
        }
        (_, _, Some(m)) if m.len() >= 8 => {
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err(DemError::Rotated(format!(
                    "x = {}·i + {}·j + {}, y = {}·i + {}·j + {}",
                    m[0], m[1], m[3], m[4], m[5], m[7]
                )));
            }
            [m[3] + c * m[0], m[7] + c * m[5], m[0], m[5]]
        }
        _ => return Err(DemError::NoGeoref),
    };
    if !grid.iter().all(|v| v.is_finite()) || grid[2] <= 0.0 || grid[3] == 0.0 {
        return Err(DemError::Corrupt(format!(
            "the pixel grid (origin {}, {}; steps {}, {}) is not usable: steps must be finite, x's positive, y's non-zero",
            grid[0], grid[1], grid[2], grid[3]
        )));
    }
    Ok(grid)
}

/// The chunks covering window `w`, in order.
fn chunks_of(layout: &TiffLayout, w: Window) -> Vec<u32> {
    let (cw, ch) = (layout.chunk.0 as usize, layout.chunk.1 as usize);
    let rows = w.r0 / ch..=(w.r0 + w.rows - 1) / ch;
    if layout.tiled {
        let cols = w.c0 / cw..=(w.c0 + w.cols - 1) / cw;
        rows.flat_map(|tr| {
            cols.clone()
                .map(move |tc| (tr * layout.across as usize + tc) as u32)
        })
        .collect()
    } else {
        rows.map(|r| r as u32).collect()
    }
}

/// The heights of window `w`, row-major from its north row, NoData as NaN. The
/// pixels of the chunks it needs are counted before any is decoded: more than
/// `limit` is refused.
pub fn read_window(
    bytes: &[u8],
    layout: &TiffLayout,
    w: Window,
    limit: u64,
) -> Result<Vec<f32>, DemError> {
    let chunks = chunks_of(layout, w);
    let per_chunk = u128::from(layout.chunk.0) * u128::from(layout.chunk.1);
    let pixels = per_chunk * chunks.len() as u128;
    if pixels > u128::from(limit) {
        return Err(DemError::TooLarge {
            what: format!(
                "the {} {} under the area ({} × {} pixels each)",
                chunks.len(),
                if layout.tiled { "tiles" } else { "strips" },
                layout.chunk.0,
                layout.chunk.1
            ),
            pixels,
            limit,
        });
    }
    let batch = chunks
        .len()
        .div_ceil(4 * rayon::current_num_threads())
        .max(1);
    let decoded: Vec<Vec<(u32, Vec<f32>)>> = chunks
        .par_chunks(batch)
        .map(|batch| {
            let mut d = decoder(bytes)?;
            batch
                .iter()
                .map(|&i| Ok((i, to_f32(d.read_chunk(i).map_err(corrupt)?, layout.nodata))))
                .collect::<Result<Vec<_>, DemError>>()
        })
        .collect::<Result<_, _>>()?;
    let mut out = vec![f32::NAN; w.cols * w.rows];
    for (i, values) in decoded.into_iter().flatten() {
        place(layout, w, i, &values, &mut out)?;
    }
    Ok(out)
}

/// Copy the part of chunk `i` (its data, without padding) that lies in window `w`.
fn place(
    layout: &TiffLayout,
    w: Window,
    i: u32,
    values: &[f32],
    out: &mut [f32],
) -> Result<(), DemError> {
    let (cw, ch) = (layout.chunk.0 as usize, layout.chunk.1 as usize);
    let i = i as usize;
    let (tr, tc) = if layout.tiled {
        (i / layout.across as usize, i % layout.across as usize)
    } else {
        (i, 0)
    };
    let (x0, y0) = (tc * cw, tr * ch);
    // The data of an edge tile stops at the image's edge; a strip spans the width.
    let data_w = cw.min(layout.width as usize - x0);
    let data_h = values.len() / data_w.max(1);
    if data_h * data_w != values.len() {
        return Err(DemError::Corrupt(format!(
            "chunk {i} holds {} samples, not whole rows of {data_w}",
            values.len()
        )));
    }
    for r in y0.max(w.r0)..(y0 + data_h).min(w.r0 + w.rows) {
        let c_lo = x0.max(w.c0);
        let c_hi = (x0 + data_w).min(w.c0 + w.cols);
        if c_lo >= c_hi {
            continue;
        }
        let src = &values[(r - y0) * data_w + (c_lo - x0)..(r - y0) * data_w + (c_hi - x0)];
        let at = (r - w.r0) * w.cols + (c_lo - w.c0);
        out[at..at + src.len()].copy_from_slice(src);
    }
    Ok(())
}

/// The samples as heights: NoData and non-finite values become NaN.
fn to_f32(result: DecodingResult, nodata: Option<f64>) -> Vec<f32> {
    let nd = nodata.unwrap_or(f64::NAN);
    let nd32 = nd as f32;
    macro_rules! conv {
        ($v:expr) => {
            $v.into_iter()
                .map(|s| {
                    let x = s as f64;
                    let y = x as f32;
                    if x == nd || y == nd32 || !y.is_finite() {
                        f32::NAN
                    } else {
                        y
                    }
                })
                .collect()
        };
    }
    match result {
        DecodingResult::U8(v) => conv!(v),
        DecodingResult::U16(v) => conv!(v),
        DecodingResult::U32(v) => conv!(v),
        DecodingResult::I8(v) => conv!(v),
        DecodingResult::I16(v) => conv!(v),
        DecodingResult::I32(v) => conv!(v),
        DecodingResult::F32(v) => conv!(v),
        DecodingResult::F64(v) => conv!(v),
        // Refused by the header's check of the sample type.
        _ => Vec::new(),
    }
}
