//! `params.camera` as it arrives: a built-in camera's name, or a camera's figures.

use std::fmt;

use serde::de::{value::MapAccessDeserializer, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use utoipa::ToSchema;

/// A survey camera: the name of a built-in one (see `GET /v1/cameras`), or its
/// figures.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum CameraSpec {
    /// A built-in camera's name (case ignored).
    Name(String),
    /// A camera given by its figures.
    Fields(CameraFields),
}

/// A camera's figures; the first five are needed.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CameraFields {
    /// Sensor width (mm), along the image's width.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_width_mm: Option<f64>,
    /// Sensor height (mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_height_mm: Option<f64>,
    /// Image width (px).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_width_px: Option<f64>,
    /// Image height (px).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_height_px: Option<f64>,
    /// Focal length (mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focal_length_mm: Option<f64>,
    /// The image's width across the track (default true); false: portrait.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub landscape: Option<bool>,
    /// Shortest time between two photos (s; default 0, not known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_trigger_interval_s: Option<f64>,
}

/// A string is a name, an object the figures; anything else is a type error here
/// (an untagged enum would say only that no variant matched, and lose the pointer
/// into the object).
impl<'de> Deserialize<'de> for CameraSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct NameOrFields;
        impl<'de> Visitor<'de> for NameOrFields {
            type Value = CameraSpec;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a camera's name or an object of its figures")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<CameraSpec, E> {
                Ok(CameraSpec::Name(v.to_string()))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<CameraSpec, A::Error> {
                CameraFields::deserialize(MapAccessDeserializer::new(map)).map(CameraSpec::Fields)
            }
        }
        d.deserialize_any(NameOrFields)
    }
}
