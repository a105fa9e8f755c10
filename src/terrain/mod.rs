//! The grid map: indexing, DEM readers, synthetic terrain, obstacles, georeferencing.

pub mod esri;
pub mod georef;
pub mod map;
pub mod synthetic;

pub use esri::{parse_esri_ascii, EsriGrid};
pub use georef::GeoOrigin;
pub use map::{Map, MapError, Obstacle};
pub use synthetic::{synthetic_elevation, SyntheticTerrain};
