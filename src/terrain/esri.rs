//! ESRI ASCII Grid (`.asc`) reader: the DEM format GIS tools export.

/// A DEM read from an ESRI ASCII grid, rows reordered so that row 0 is southmost.
#[derive(Debug, Clone, PartialEq)]
pub struct EsriGrid {
    /// Columns (cells along x).
    pub ncols: usize,
    /// Rows (cells along y).
    pub nrows: usize,
    /// Cell edge, in the grid's (projected, metric) units.
    pub cellsize: f64,
    /// x of the lower-left corner.
    pub xllcorner: f64,
    /// y of the lower-left corner.
    pub yllcorner: f64,
    /// Row-major values, row 0 southmost.
    pub values: Vec<f64>,
}

/// Why a text is not a usable ESRI ASCII grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EsriError {
    /// A header key is missing or its value is not a number.
    #[error("header: {0}")]
    Header(String),
    /// A value in the body is not a number.
    #[error("value {index} (row {row} from the top, column {col}) is not a number: {text:?}")]
    Value {
        /// Index in file order.
        index: usize,
        /// Row counted from the top (north) of the file.
        row: usize,
        /// Column from the west.
        col: usize,
        /// The offending text.
        text: String,
    },
    /// The body does not hold `ncols × nrows` values.
    #[error("the body holds {got} values, ncols × nrows is {expected}")]
    Count {
        /// Values read.
        got: usize,
        /// Values expected.
        expected: usize,
    },
    /// A cell holds NODATA: the planner needs the ground everywhere.
    #[error("row {row} from the top, column {col} is NODATA: fill or crop the DEM so that every cell has a height")]
    NoData {
        /// Row counted from the top (north) of the file.
        row: usize,
        /// Column from the west.
        col: usize,
    },
}

/// Read an ESRI ASCII grid: a header of `ncols`, `nrows`, `xllcorner` (or
/// `xllcenter`), `yllcorner` (or `yllcenter`), `cellsize` and an optional
/// `NODATA_value`, keys in any case and order, then `nrows` rows of `ncols` values
/// from north to south.
pub fn parse_esri_ascii(text: &str) -> Result<EsriGrid, EsriError> {
    let mut tokens = text.split_whitespace().peekable();
    let mut header = std::collections::HashMap::new();
    while let Some(&tok) = tokens.peek() {
        if tok.starts_with(|c: char| c.is_ascii_alphabetic()) && !is_number(tok) {
            tokens.next();
            let value = tokens
                .next()
                .ok_or_else(|| EsriError::Header(format!("{tok} has no value")))?;
            let value: f64 = value
                .parse()
                .map_err(|_| EsriError::Header(format!("{tok} = {value:?} is not a number")))?;
            header.insert(tok.to_ascii_lowercase(), value);
        } else {
            break;
        }
    }
    let get = |key: &str| header.get(key).copied();
    let count = |key: &str| -> Result<usize, EsriError> {
        match get(key) {
            Some(v) if v >= 1.0 && v.fract() == 0.0 && v <= 1e7 => Ok(v as usize),
            Some(v) => Err(EsriError::Header(format!(
                "{key} = {v} is not a positive whole number"
            ))),
            None => Err(EsriError::Header(format!("{key} is missing"))),
        }
    };
    let ncols = count("ncols")?;
    let nrows = count("nrows")?;
    let cellsize = get("cellsize")
        .filter(|c| c.is_finite() && *c > 0.0)
        .ok_or_else(|| EsriError::Header("cellsize is missing or not positive".into()))?;
    let corner = |corner: &str, center: &str| -> Result<f64, EsriError> {
        match (get(corner), get(center)) {
            (Some(v), _) => Ok(v),
            (None, Some(v)) => Ok(v - 0.5 * cellsize),
            _ => Err(EsriError::Header(format!(
                "{corner} (or {center}) is missing"
            ))),
        }
    };
    let xllcorner = corner("xllcorner", "xllcenter")?;
    let yllcorner = corner("yllcorner", "yllcenter")?;
    let nodata = get("nodata_value");

    let expected = ncols * nrows;
    let mut file_order = Vec::with_capacity(expected);
    for (index, tok) in tokens.enumerate() {
        let (row, col) = (index / ncols, index % ncols);
        let v: f64 = tok.parse().map_err(|_| EsriError::Value {
            index,
            row,
            col,
            text: tok.chars().take(32).collect(),
        })?;
        if !v.is_finite() || nodata == Some(v) {
            return Err(EsriError::NoData { row, col });
        }
        if index >= expected {
            return Err(EsriError::Count {
                got: index + 1,
                expected,
            });
        }
        file_order.push(v);
    }
    if file_order.len() != expected {
        return Err(EsriError::Count {
            got: file_order.len(),
            expected,
        });
    }
    let values = (0..nrows)
        .rev()
        .flat_map(|r| file_order[r * ncols..(r + 1) * ncols].iter().copied())
        .collect();
    Ok(EsriGrid {
        ncols,
        nrows,
        cellsize,
        xllcorner,
        yllcorner,
        values,
    })
}

fn is_number(tok: &str) -> bool {
    tok.parse::<f64>().is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str =
        "ncols 3\nNROWS 2\nxllcenter 105\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n\
                         1 2 3\n4 5 6\n";

    #[test]
    fn rows_are_flipped_so_row_zero_is_south() {
        let g = parse_esri_ascii(SMALL).unwrap();
        assert_eq!((g.ncols, g.nrows, g.cellsize), (3, 2, 10.0));
        assert_eq!((g.xllcorner, g.yllcorner), (100.0, 200.0));
        assert_eq!(g.values, vec![4.0, 5.0, 6.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn nodata_short_bodies_and_bad_headers_are_errors() {
        let nodata = SMALL.replace("5 6", "-9999 6");
        assert_eq!(
            parse_esri_ascii(&nodata).unwrap_err(),
            EsriError::NoData { row: 1, col: 1 }
        );
        let short = SMALL.replace(" 6\n", "\n");
        assert!(matches!(
            parse_esri_ascii(&short),
            Err(EsriError::Count {
                got: 5,
                expected: 6
            })
        ));
        let long = format!("{SMALL} 7");
        assert!(matches!(
            parse_esri_ascii(&long),
            Err(EsriError::Count { .. })
        ));
        assert!(matches!(
            parse_esri_ascii("ncols 3\nnrows 2\n1 2 3 4 5 6"),
            Err(EsriError::Header(_))
        ));
        let text = SMALL.replace("5 6", "5 x6");
        assert!(matches!(
            parse_esri_ascii(&text),
            Err(EsriError::Value { index: 5, .. })
        ));
    }
}
