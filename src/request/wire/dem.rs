//! The wire form of a map's DEM file: an SRTM tile with its placement (a GeoTIFF
//! needs none: it carries its own).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// An SRTM `.hgt` tile: its bytes, and its name (`N46E007.hgt`) or its south-west
/// corner.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HgtSpec {
    /// The file, base64 (RFC 4648, standard alphabet, padding optional).
    pub data: String,
    /// The tile's file name, which gives its south-west corner (`N46E007.hgt`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The tile's south-west corner (whole degrees), instead of a name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corner: Option<HgtCorner>,
}

/// A tile's south-west corner, in whole degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HgtCorner {
    /// Latitude (degrees, −90 … 89).
    pub lat: f64,
    /// Longitude (degrees, −180 … 179).
    pub lon: f64,
}
