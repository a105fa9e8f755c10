//! Results in the formats other tools read: GeoJSON (RFC 7946) so far.

pub mod geojson;

pub use self::geojson::{plan_geojson, zigzag_geojson, ExportError};
