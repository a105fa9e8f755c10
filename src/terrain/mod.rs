//! The grid map: indexing, DEM readers (ESRI ASCII, GeoTIFF, SRTM .hgt) and their
//! CRSs, synthetic terrain, obstacles, georeferencing.

pub mod crs;
pub mod dem;
pub mod esri;
pub mod georef;
pub mod geotiff;
pub mod hgt;
pub mod map;
pub mod raster;
pub mod synthetic;

pub use esri::{parse_esri_ascii, EsriGrid};
pub use georef::GeoOrigin;
pub use map::{Map, MapError, Obstacle};
pub use synthetic::{synthetic_elevation, SyntheticTerrain};
