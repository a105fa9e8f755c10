//! A georeferenced DEM raster as read from a file's header (GeoTIFF, SRTM .hgt):
//! its size, CRS and pixel grid, with the pixels read only for the window asked.

use super::crs::{Crs, UnsupportedCrs};
use super::geotiff::TiffLayout;

/// Why a DEM file cannot be used. Each message says what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemError {
    /// The bytes are not a TIFF file.
    #[error("not a TIFF file: {0}")]
    NotTiff(String),
    /// The file ends early or a chunk does not decode.
    #[error("the file is truncated or corrupt: {0}")]
    Corrupt(String),
    /// No ModelTiepoint + ModelPixelScale nor ModelTransformation.
    #[error("the TIFF has no georeferencing (ModelTiepoint and ModelPixelScale, or ModelTransformation): write it as a GeoTIFF, e.g. with gdal_translate -a_srs and -a_ullr")]
    NoGeoref,
    /// A ModelTransformation with rotation or shear terms.
    #[error("the ModelTransformation is rotated or sheared ({0}): only north-up rasters are read; warp it north-up, e.g. with gdalwarp")]
    Rotated(String),
    /// No usable CRS in the GeoKeys.
    #[error("{0}")]
    Crs(String),
    /// The sample type or layout is not one of those read.
    #[error("unsupported samples: {0}; give one band of int16, int32, float32 or float64 (uint8/uint16/uint32 also read)")]
    SampleType(String),
    /// A TIFF feature the reader does not have (a compression, a bit depth).
    #[error("unsupported TIFF: {0}; GeoTIFFs uncompressed or with Deflate or LZW (any predictor) are read")]
    Unsupported(String),
    /// Fewer than 2 pixels along an axis: nothing to interpolate between.
    #[error("the raster is {width} × {height} pixels: at least 2 × 2 are needed")]
    TooSmall {
        /// Pixels along x.
        width: usize,
        /// Pixels along y.
        height: usize,
    },
    /// What would be decoded exceeds the pixel limit (a compression bomb, or a
    /// window too large for the service).
    #[error("decoding {what} would produce {pixels} pixels, more than the limit of {limit}: a size limit of this service; crop the DEM or re-tile it (GDAL: -co TILED=YES)")]
    TooLarge {
        /// What would be decoded.
        what: String,
        /// Pixels it would produce.
        pixels: u128,
        /// The limit.
        limit: u64,
    },
    /// An .hgt whose size is not a 1″ or 3″ tile's.
    #[error("{0}")]
    Hgt(String),
}

impl From<UnsupportedCrs> for DemError {
    fn from(e: UnsupportedCrs) -> Self {
        Self::Crs(e.to_string())
    }
}

/// Where the pixels come from.
#[derive(Debug, Clone)]
pub enum Pixels {
    /// An SRTM tile: big-endian i16, row 0 north, −32768 void.
    Hgt(Vec<u8>),
    /// A GeoTIFF's bytes and how its chunks are laid out.
    Tiff(Vec<u8>, TiffLayout),
}

/// A north-up raster: pixel (c, r) has its centre at
/// (x0 + c·dx, y0 + r·dy) in `crs` (dy < 0 when row 0 is north).
#[derive(Debug, Clone)]
pub struct GeoRaster {
    /// Pixels along x.
    pub width: usize,
    /// Pixels along y.
    pub height: usize,
    /// The horizontal CRS.
    pub crs: Crs,
    /// CRS coordinates of the centre of pixel (0, 0).
    pub x0: f64,
    /// See `x0`.
    pub y0: f64,
    /// Step between pixel centres along a row (CRS units).
    pub dx: f64,
    /// Step between pixel centres down a column (CRS units; negative north-up).
    pub dy: f64,
    /// Where the pixels are.
    pub pixels: Pixels,
    /// The file's format, for the report: `geotiff` or `hgt`.
    pub format: &'static str,
}

/// A rectangle of pixels: columns `c0 .. c0 + cols`, rows `r0 .. r0 + rows`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First column.
    pub c0: usize,
    /// First row.
    pub r0: usize,
    /// Columns.
    pub cols: usize,
    /// Rows.
    pub rows: usize,
}

impl GeoRaster {
    /// Fractional pixel coordinates (column, row) of CRS coordinates (x, y).
    pub fn pixel_of(&self, x: f64, y: f64) -> [f64; 2] {
        [(x - self.x0) / self.dx, (y - self.y0) / self.dy]
    }

    /// CRS coordinates of fractional pixel coordinates.
    pub fn crs_of(&self, c: f64, r: f64) -> [f64; 2] {
        [self.x0 + c * self.dx, self.y0 + r * self.dy]
    }

    /// The window's heights, row-major from its first (north) row; NoData is NaN.
    /// At most `limit` pixels are decoded, counted from the header before any is.
    pub fn read(&self, w: Window, limit: u64) -> Result<Vec<f32>, DemError> {
        match &self.pixels {
            Pixels::Hgt(bytes) => Ok(super::hgt::read_window(bytes, self.width, w)),
            Pixels::Tiff(bytes, layout) => super::geotiff::read_window(bytes, layout, w, limit),
        }
    }

    /// Metres per pixel along x and y near latitude `lat`.
    pub fn pixel_size_m(&self, lat: f64) -> [f64; 2] {
        let [mx, my] = self.crs.metres_per_unit(lat);
        [(self.dx * mx).abs(), (self.dy * my).abs()]
    }
}
