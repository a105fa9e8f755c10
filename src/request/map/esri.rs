//! A map from the text of an ESRI ASCII grid: sizes, cell and heights from the file,
//! the datum and layers fitted to its heights unless given.

use std::borrow::Cow;

use crate::terrain::parse_esri_ascii;

use super::super::limits::{cell_size_ok, height_ok, Limits, CELL_SIZE_RANGE, MAX_HEIGHT_M};
use super::super::wire::MapSpec;
use super::super::FieldError;
use super::{Grid, Ground};

/// Layers kept above the highest ground when the request gives none: room for a
/// flight level and a margin.
const LAYERS_ABOVE_GROUND: u64 = 8;

/// The grid of `esri_ascii`; `cell_size_m`, `datum_m` and `layers` override the file's.
pub(super) fn grid(
    spec: &MapSpec,
    text: &str,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> Option<Grid<'static>> {
    for (name, given) in [("width", spec.width), ("height", spec.height)] {
        if given.is_some() {
            errors.push(FieldError::new(
                format!("/map/{name}"),
                "with esri_ascii, the sizes come from the file",
            ));
        }
    }
    // The file's ncols × nrows are the map's columns: refused from the header.
    let max_columns = usize::try_from(limits.max_columns).unwrap_or(usize::MAX);
    let file = parse_esri_ascii(text, max_columns)
        .map_err(|e| errors.push(FieldError::new("/map/esri_ascii", e.to_string())))
        .ok()?;
    if spec.cell_size_m.is_none() && !cell_size_ok(file.cellsize) {
        errors.push(FieldError::new(
            "/map/esri_ascii",
            format!("cellsize {}: {CELL_SIZE_RANGE}", file.cellsize),
        ));
        return None;
    }
    if let Some(n) = file.values.iter().position(|z| !height_ok(*z)) {
        errors.push(FieldError::new(
            "/map/esri_ascii",
            format!(
                "value {n} (row {} from the south, column {}) is {}: heights must be within ±{MAX_HEIGHT_M} m",
                n / file.ncols.max(1),
                n % file.ncols.max(1),
                file.values[n]
            ),
        ));
        return None;
    }
    let cell = match spec.cell_size_m {
        Some(c) if cell_size_ok(c) => c,
        Some(_) => {
            errors.push(FieldError::new("/map/cell_size_m", CELL_SIZE_RANGE));
            file.cellsize
        }
        None => file.cellsize,
    };
    let lo = file.values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = file
        .values
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let datum = spec.datum_m.unwrap_or((lo / cell).floor() * cell);
    let fitted_layers =
        (((hi - datum) / cell).ceil().max(0.0) as u64).saturating_add(LAYERS_ABOVE_GROUND);
    Some(Grid {
        at: "/map",
        width: file.ncols as u64,
        height: file.nrows as u64,
        layers: spec.layers.unwrap_or(fitted_layers),
        cell_size_m: cell,
        datum_m: datum,
        ground: Ground::Heights(Cow::Owned(file.values)),
        origin: None,
        dem: None,
    })
}
