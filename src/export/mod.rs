//! Results in the formats other tools read: GeoJSON (RFC 7946), QGroundControl
//! `.plan`, `QGC WPL 110` and KML, and the waypoints the mission files carry.

pub mod geojson;
pub mod kml;
pub mod mission;
pub mod qgc;
pub mod waypoints;
pub mod wpl;

pub use self::geojson::{plan_geojson, zigzag_geojson, ExportError};
