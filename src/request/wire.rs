//! The request as it arrives on the wire (DESIGN §2): serde and OpenAPI types whose
//! values are all unchecked; [`PlanRequest::parse`](super::PlanRequest::parse) turns
//! them into a [`Mission`](super::Mission).

mod camera;
mod dem;
mod schema;

pub use camera::{CameraFields, CameraSpec};
pub use dem::{HgtCorner, HgtSpec};

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::terrain::{GeoOrigin, Obstacle, SyntheticTerrain};

/// A plan request: the terrain, the area and the planner's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    /// The terrain grid and obstacles.
    #[serde(deserialize_with = "object::object")]
    pub map: MapSpec,
    /// The area to cover.
    #[serde(deserialize_with = "object::object")]
    pub area: AreaSpec,
    /// Planner settings; every field optional, defaults are the paper's.
    #[serde(default, deserialize_with = "object::object")]
    pub params: ParamsSpec,
    /// Zones never entered at any height: polygons in metres or GeoJSON, each with
    /// a margin (default one planning cell).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "object::objects"
    )]
    pub no_fly: Vec<super::NoFlySpec>,
    /// Vehicles sharing the area: a list, or `{count, home, ...}` of vehicles alike.
    /// Without it one vehicle flies the whole area, as `params` says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fleet: Option<super::fleet::FleetSpec>,
    /// With `fleet`: the fraction of each battery kept back, in [0, 0.9) (default 0.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reserve_fraction: Option<f64>,
    /// With `fleet`: the least horizontal distance (m) between vehicles in the air at
    /// once; start times are offset to keep it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_separation_m: Option<f64>,
}

/// The map: exactly one of `elevation_m` (with its sizes), `synthetic` or
/// `esri_ascii`, plus an optional georeference and obstacles.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// Cells along x (east); with `elevation_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<u64>,
    /// Cells along y (north); with `elevation_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<u64>,
    /// Layers along z; with `elevation_m`, optional with `esri_ascii`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layers: Option<u64>,
    /// Cell edge in metres (cells are cubes); with `elevation_m`; overrides the DEM's `cellsize`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell_size_m: Option<f64>,
    /// Height of the bottom of layer 0 (default 0; for a DEM, its lowest value rounded down to a cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub datum_m: Option<f64>,
    /// Ground height at each cell centre, row-major, `width × height` values, row 0 southmost.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elevation_m: Option<Vec<f64>>,
    /// The built-in terrain generator instead of a grid.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "object::optional_object"
    )]
    #[schema(value_type = Option<schema::SyntheticTerrain>)]
    pub synthetic: Option<SyntheticTerrain>,
    /// A DEM as the text of an ESRI ASCII grid (cell size in metres) instead of a grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub esri_ascii: Option<String>,
    /// A DEM as the base64 of a GeoTIFF file (EPSG:4326 or a UTM zone), resampled into
    /// the local frame at `origin` (default: the south-west corner of the area's
    /// bounding box grown by `margin_m`) at `cell_size_m` (default D/8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geotiff: Option<String>,
    /// A DEM as an SRTM `.hgt` tile (base64, with its name or corner), resampled as `geotiff` is.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "object::optional_object"
    )]
    pub hgt: Option<HgtSpec>,
    /// With `geotiff` or `hgt`: ground kept around the area's bounding box (m; default
    /// 2·D plus two cells, room for the turns and the corridor).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_m: Option<f64>,
    /// WGS84 position of the south-west corner (x = 0, y = 0); needed for GeoJSON and missions.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "object::optional_object"
    )]
    #[schema(value_type = Option<schema::GeoOrigin>)]
    pub origin: Option<GeoOrigin>,
    /// Polygons extruded from the ground to an absolute height `top_m`.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "object::objects"
    )]
    #[schema(value_type = Vec<schema::Obstacle>)]
    pub obstacles: Vec<Obstacle>,
}

/// The area to cover: `polygon` in the local frame (metres), or a GeoJSON Polygon
/// (`type` and `coordinates`, lon/lat, needs `map.origin`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AreaSpec {
    /// Vertices [x, y] in metres, clockwise or counter-clockwise, closing vertex optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// `"Polygon"` for a GeoJSON geometry.
    #[serde(default, rename = "type", skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// GeoJSON rings of [lon, lat]: the exterior ring, then holes (parts not to cover).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coordinates: Option<Vec<Vec<Vec<f64>>>>,
    /// With `polygon`: rings [[x, y], …] in metres inside it, parts not to cover
    /// (they may be flown over). They may touch the outer ring and each other, not cross.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holes: Option<Vec<Vec<[f64; 2]>>>,
}

/// Planner settings (all optional).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ParamsSpec {
    /// Distance D between bands, the camera's footprint width (default 80 m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band_spacing_m: Option<f64>,
    /// Flight level L_w above the ground (default 10 m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flight_level_m: Option<f64>,
    /// Exponent on the flight layer, in (0, 10] (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p1: Option<f64>,
    /// Exponent elsewhere, in (0, 10] (default 1.3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p2: Option<f64>,
    /// Half width of the corridor W0 around the zigzag (default D/4; below D/2). Where
    /// the corridor does not fit the DEM's cells (at least a cell wide, below D/2 minus
    /// a cell), FM² plans on finer cells resampled from the DEM; `grid.planning_cell_size_m`
    /// in the result says which.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corridor_radius_m: Option<f64>,
    /// Largest speed of the velocity map W, in (0, 1] (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub w_max: Option<f64>,
    /// Range of α in degrees (default [0, 360]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_range_deg: Option<[f64; 2]>,
    /// Differential Evolution settings.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "object::optional_object"
    )]
    pub de: Option<DeSpec>,
    /// Tolerance of the waypoint simplification for mission files, in metres from 0
    /// to the larger of the flight level and 4 cells (default a quarter of a cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoint_tolerance_m: Option<f64>,
    /// Steepest climb or descent of the path, in degrees from the horizontal, in
    /// (0, 90) (default: unbounded but for terrain following's own 70°). The path is
    /// only ever raised to meet it; `flight_level.max_climb_deg` reports the steepest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_climb_deg: Option<f64>,
    /// Take-off and landing point: `[x, y]` in metres, or `{lon, lat}` (needs
    /// `map.origin`); inside the map and off obstacles. With it the mission flies home →
    /// zigzag → home, the transit legs planned in 3D through the same map, and the
    /// angle and the zigzag's flight order minimise the whole mission.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub home: Option<super::home::HomeSpec>,
    /// Height of the transit legs above the ground (m, default the flight level).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transit_agl_m: Option<f64>,
    /// Ground speed over the bands (m/s, in (0, 100]); with a camera, a speed whose
    /// photo interval is below the camera's shortest is warned of in `survey.warnings`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mps: Option<f64>,
    /// The survey camera: a built-in name or its figures. With it the band spacing
    /// and the distance between photos follow from `gsd_cm` or `flight_level_m`
    /// (give one) and the overlaps, and the result and missions carry the photos.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraSpec>,
    /// Ground sampling distance (cm/px), with a camera: sets the flight level.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gsd_cm: Option<f64>,
    /// Overlap of neighbouring bands' photos, in [0, 0.95) (default 0.7); with a camera.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub side_overlap: Option<f64>,
    /// Overlap of consecutive photos, in [0, 0.95) (default 0.7); with a camera.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front_overlap: Option<f64>,
    /// Keep the camera triggering through the turns between bands (default false:
    /// on at each band's entry, off at its exit); with a camera.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger_in_turns: Option<bool>,
    /// Stop at each photo position and capture one image (multirotors) instead of
    /// triggering by distance (default false); with a camera.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hover_and_capture: Option<bool>,
    /// Most items a mission file may hold (waypoints and camera commands; home
    /// not counted): waypoints are simplified further until the mission fits, and
    /// `waypoints.tolerance_m` reports the tolerance that made it fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_mission_items: Option<u64>,
    /// `/v1/replan` only: whether a detour may climb over a new obstacle that has a
    /// top (default true). Climbing over and going around are then both tried and the
    /// shorter is flown; with false the new obstacles are walls up to the grid's top.
    /// A plan ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub allow_overfly: Option<bool>,
}

/// Differential Evolution settings (all optional; defaults are the paper's).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DeSpec {
    /// Individuals per generation (default 20, at least 4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population: Option<u64>,
    /// Generations, the initial one included (default 30).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generations: Option<u64>,
    /// Differential weight F (default 0.8), in (0, 2].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f: Option<f64>,
    /// Crossover rate CR (default 0.9), in [0, 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cr: Option<f64>,
    /// Seed of the random generator (default 1): equal seeds give equal plans.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// Structs of the request are read from JSON objects only. serde's derive would also
/// take an array of the fields in declaration order (`"params": [50]` as
/// `band_spacing_m = 50`), which no client means and which would silently change
/// meaning when a field is added: such an array is a type error at its pointer.
pub mod object {
    use std::fmt;
    use std::marker::PhantomData;

    use serde::de::{value::MapAccessDeserializer, MapAccess, Visitor};
    use serde::{Deserialize, Deserializer};

    /// A `T` read from a JSON object only.
    pub struct Object<T>(pub T);

    impl<'de, T: Deserialize<'de>> Deserialize<'de> for Object<T> {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct OnlyMaps<T>(PhantomData<T>);
            impl<'de, T: Deserialize<'de>> Visitor<'de> for OnlyMaps<T> {
                type Value = T;
                fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                    f.write_str("a JSON object")
                }
                fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
                    T::deserialize(MapAccessDeserializer::new(map))
                }
            }
            d.deserialize_map(OnlyMaps(PhantomData)).map(Object)
        }
    }

    /// For `deserialize_with` on a struct field.
    pub fn object<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<T, D::Error> {
        Object::deserialize(d).map(|o| o.0)
    }

    /// For `deserialize_with` on an optional struct field (`null` is `None`).
    pub fn optional_object<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        d: D,
    ) -> Result<Option<T>, D::Error> {
        Option::<Object<T>>::deserialize(d).map(|o| o.map(|o| o.0))
    }

    /// For `deserialize_with` on a list of structs.
    pub fn objects<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        d: D,
    ) -> Result<Vec<T>, D::Error> {
        Vec::<Object<T>>::deserialize(d).map(|v| v.into_iter().map(|o| o.0).collect())
    }
}
