//! A map from the built-in terrain generator: its sizes and cell come with it.

use crate::terrain::SyntheticTerrain;

use super::super::limits::{cell_size_ok, CELL_SIZE_RANGE};
use super::super::wire::MapSpec;
use super::super::FieldError;
use super::{Grid, Ground};

/// The grid of `synthetic`; the map's own sizes and cell size must not be given.
pub(super) fn grid<'a>(
    spec: &MapSpec,
    terrain: &'a SyntheticTerrain,
    errors: &mut Vec<FieldError>,
) -> Option<Grid<'a>> {
    for (name, given) in [
        ("width", spec.width),
        ("height", spec.height),
        ("layers", spec.layers),
    ] {
        if given.is_some() {
            errors.push(FieldError::new(
                format!("/map/{name}"),
                "with synthetic, give the sizes inside synthetic",
            ));
        }
    }
    if spec.cell_size_m.is_some() {
        errors.push(FieldError::new(
            "/map/cell_size_m",
            "with synthetic, give the cell size inside synthetic",
        ));
    }
    if !cell_size_ok(terrain.cell_size_m) {
        errors.push(FieldError::new(
            "/map/synthetic/cell_size_m",
            CELL_SIZE_RANGE,
        ));
    }
    Some(Grid {
        at: "/map/synthetic",
        width: terrain.width as u64,
        height: terrain.height as u64,
        layers: terrain.layers as u64,
        cell_size_m: terrain.cell_size_m,
        datum_m: spec.datum_m.unwrap_or(0.0),
        ground: Ground::Synthetic(terrain),
        origin: None,
        dem: None,
    })
}
