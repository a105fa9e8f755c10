//! A map given as an array of ground heights with its sizes.

use std::borrow::Cow;

use super::super::limits::{cell_size_ok, height_ok, CELL_SIZE_RANGE, MAX_HEIGHT_M};
use super::super::wire::MapSpec;
use super::super::FieldError;
use super::{Grid, Ground};

/// The grid of `elevation_m`: width, height, layers and cell size are required.
pub(super) fn grid<'a>(
    spec: &MapSpec,
    heights: &'a [f64],
    errors: &mut Vec<FieldError>,
) -> Option<Grid<'a>> {
    let mut need = |v: Option<u64>, name: &str| {
        if v.is_none() {
            errors.push(FieldError::new(
                format!("/map/{name}"),
                format!("{name} is required with elevation_m"),
            ));
        }
        v
    };
    let (width, height, layers) = (
        need(spec.width, "width"),
        need(spec.height, "height"),
        need(spec.layers, "layers"),
    );
    let cell_size_m = match spec.cell_size_m {
        Some(c) if cell_size_ok(c) => Some(c),
        Some(_) => {
            errors.push(FieldError::new("/map/cell_size_m", CELL_SIZE_RANGE));
            None
        }
        None => {
            errors.push(FieldError::new(
                "/map/cell_size_m",
                "cell_size_m is required with elevation_m",
            ));
            None
        }
    };
    if let Some(n) = heights.iter().position(|z| !height_ok(*z)) {
        errors.push(FieldError::new(
            format!("/map/elevation_m/{n}"),
            format!("must be a finite height within ±{MAX_HEIGHT_M} m"),
        ));
    }
    Some(Grid {
        at: "/map",
        width: width?,
        height: height?,
        layers: layers?,
        cell_size_m: cell_size_m?,
        datum_m: spec.datum_m.unwrap_or(0.0),
        ground: Ground::Heights(Cow::Borrowed(heights)),
        origin: None,
        dem: None,
    })
}
