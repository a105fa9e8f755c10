//! Results in the formats other tools read: GeoJSON (RFC 7946), QGroundControl
//! `.plan`, `QGC WPL 110` and KML, the waypoints the mission files carry, and the
//! one list of formats with the function that writes a result in any of them.

pub mod fences;
pub mod fleet;
pub mod format;
pub mod geojson;
pub mod kml;
pub mod mission;
pub mod qgc;
pub mod qgc_survey;
pub mod triggers;
pub mod waypoints;
pub mod wpl;

pub use self::format::{render, Format};

/// Items (points, waypoints, bytes in KiB) written between two polls of the
/// request's control: frequent enough to stop within milliseconds, rare enough to
/// cost nothing.
pub const POLL_EVERY: usize = 4096;
pub use self::geojson::{plan_geojson, zigzag_geojson, ExportError};
