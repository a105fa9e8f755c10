//! The OpenAPI schemas of the terrain types a request carries, kept at the wire so
//! the terrain module stays free of the API's derives.
//!
//! Each type mirrors the terrain type of the same name (fields, serde attributes and
//! doc comments, which give the schema its descriptions); the tests below check that
//! both read and write the same JSON.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::terrain;

/// Parameters of a synthetic terrain; the default is the paper's grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticTerrain {
    /// Seed of the generator: equal seeds give equal terrain.
    pub seed: u64,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Layers along z.
    pub layers: usize,
    /// Cell edge in metres.
    pub cell_size_m: f64,
}

/// The terrain type's defaults, so the schema's `default`s are the generator's.
impl Default for SyntheticTerrain {
    fn default() -> Self {
        let terrain::SyntheticTerrain {
            seed,
            width,
            height,
            layers,
            cell_size_m,
        } = terrain::SyntheticTerrain::default();
        Self {
            seed,
            width,
            height,
            layers,
            cell_size_m,
        }
    }
}

/// WGS84 position of the map's south-west corner (x = 0, y = 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GeoOrigin {
    /// Latitude in degrees, strictly between −89.9 and 89.9 (north positive; the
    /// poles, where east and north are undefined, are excluded).
    pub lat: f64,
    /// Longitude in degrees, −180 … 180 (east positive).
    pub lon: f64,
}

/// A polygon extruded from the ground up to the absolute height `top_m`
/// (the same vertical datum as the elevations): a building, a mast, a no-fly volume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Obstacle {
    /// Vertices in the local frame (metres), ring without the closing duplicate.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub polygon: Vec<[f64; 2]>,
    /// Absolute height of the top (metres, same datum as `elevation_m`).
    pub top_m: f64,
}

#[cfg(test)]
mod tests {
    use serde::de::DeserializeOwned;
    use serde::Serialize;

    use super::*;

    /// The JSON of `core` reads into the mirror `M` and writes back unchanged.
    fn same_json<M: Serialize + DeserializeOwned>(core: impl Serialize) {
        let json = serde_json::to_value(core).unwrap();
        let mirror: M = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(serde_json::to_value(mirror).unwrap(), json);
    }

    #[test]
    fn synthetic_terrain_schema_has_the_terrain_json() {
        same_json::<SyntheticTerrain>(terrain::SyntheticTerrain {
            seed: 3,
            width: 20,
            height: 30,
            layers: 12,
            cell_size_m: 2.5,
        });
        same_json::<SyntheticTerrain>(terrain::SyntheticTerrain::default());
        let empty: terrain::SyntheticTerrain = serde_json::from_str("{}").unwrap();
        let mirror: SyntheticTerrain = serde_json::from_str("{}").unwrap();
        assert_eq!(
            serde_json::to_value(mirror).unwrap(),
            serde_json::to_value(empty).unwrap()
        );
    }

    /// The OpenAPI description of the latitude states the range the core checks. It
    /// is not a schema bound: `POST /v1/jobs` checks values in the job, and a bound
    /// only the job enforces would make the document promise a 422 it answers later.
    #[test]
    fn the_latitude_description_is_the_range_checked() {
        use utoipa::PartialSchema;
        let schema = serde_json::to_value(GeoOrigin::schema()).unwrap();
        let lat = &schema["properties"]["lat"];
        let max = crate::terrain::georef::MAX_ABS_LATITUDE_DEG;
        let text = lat["description"].as_str().unwrap_or_default();
        assert!(text.contains(&format!("{max}")), "{lat}");
        assert!(lat.get("exclusiveMaximum").is_none(), "{lat}");
    }

    #[test]
    fn geo_origin_schema_has_the_terrain_json() {
        same_json::<GeoOrigin>(terrain::GeoOrigin {
            lat: 46.5,
            lon: -7.25,
        });
    }

    #[test]
    fn obstacle_schema_has_the_terrain_json() {
        same_json::<Obstacle>(terrain::Obstacle {
            polygon: vec![[1.0, 2.0], [3.0, 2.0], [3.0, 4.5]],
            top_m: 120.0,
        });
    }
}
