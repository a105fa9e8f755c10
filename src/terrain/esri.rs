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
    /// A header key is missing, unknown, repeated, or its value is not a number.
    #[error("header: {0}")]
    Header(String),
    /// The header declares more cells than the caller allows: a size limit, not a
    /// fault of the file.
    #[error("ncols × nrows = {cells} cells, more than the limit of {limit}: a size limit of this service, not a fault of the file; crop or resample the DEM")]
    TooLarge {
        /// `ncols × nrows` as declared.
        cells: u128,
        /// The most cells allowed.
        limit: usize,
    },
    /// A value in the body is not a number.
    #[error("value {index} (row {row} from the top, column {col}) is not a number: {text:?}")]
    Value {
        /// Index in file order.
        index: usize,
        /// Row counted from the top (north) of the file.
        row: usize,
        /// Column from the west.
        col: usize,
        /// The offending text (its first 32 characters).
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

/// The header keys, lower case, in the order the format lists them.
const KEYS: [&str; 8] = [
    "ncols",
    "nrows",
    "xllcorner",
    "xllcenter",
    "yllcorner",
    "yllcenter",
    "cellsize",
    "nodata_value",
];

/// Read an ESRI ASCII grid: a header of `ncols`, `nrows`, `xllcorner` (or
/// `xllcenter`), `yllcorner` (or `yllcenter`), `cellsize` and an optional
/// `NODATA_value`, keys in any case and order, each once, then `nrows` rows of
/// `ncols` values from north to south.
///
/// A grid of more than `max_cells` cells (`ncols × nrows`) is refused from its
/// header ([`EsriError::TooLarge`]), before any value is read; the values' buffer
/// grows from what the text holds, never from the declared size alone.
///
/// ```
/// use fm2cover::terrain::parse_esri_ascii;
/// let text = "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 2\n3 4\n";
/// assert_eq!(parse_esri_ascii(text, 100).unwrap().values, [3.0, 4.0, 1.0, 2.0]);
/// let huge = "ncols 999999\nnrows 999999\nxllcorner 0\nyllcorner 0\ncellsize 1\n5";
/// assert!(parse_esri_ascii(huge, 1 << 22).unwrap_err().to_string().contains("limit"));
/// ```
pub fn parse_esri_ascii(text: &str, max_cells: usize) -> Result<EsriGrid, EsriError> {
    let (header, body) = read_header(text)?;
    let get = |key: &str| header.iter().find(|(k, _)| *k == key).map(|&(_, v)| v);
    let count = |key: &str| -> Result<u64, EsriError> {
        match get(key) {
            // Saturates for absurd sizes, which the cell limit then refuses.
            Some(v) if v >= 1.0 && v.fract() == 0.0 => Ok(v as u64),
            Some(v) => Err(EsriError::Header(format!(
                "{key} = {v} is not a positive whole number"
            ))),
            None => Err(EsriError::Header(format!("{key} is missing"))),
        }
    };
    let (ncols, nrows) = (count("ncols")?, count("nrows")?);
    let cells = u128::from(ncols) * u128::from(nrows);
    if cells > max_cells as u128 {
        return Err(EsriError::TooLarge {
            cells,
            limit: max_cells,
        });
    }
    // Both fit in usize now: their product is at most `max_cells`.
    let (ncols, nrows, expected) = (ncols as usize, nrows as usize, cells as usize);
    let cellsize = get("cellsize")
        .filter(|c| c.is_finite() && *c > 0.0)
        .ok_or_else(|| EsriError::Header("cellsize is missing or not positive".into()))?;
    let corner = |corner: &str, center: &str| -> Result<f64, EsriError> {
        match (get(corner), get(center)) {
            (Some(_), Some(_)) => Err(EsriError::Header(format!(
                "give {corner} or {center}, not both"
            ))),
            (Some(v), None) => Ok(v),
            (None, Some(v)) => Ok(v - 0.5 * cellsize),
            _ => Err(EsriError::Header(format!(
                "{corner} (or {center}) is missing"
            ))),
        }
    };
    let xllcorner = corner("xllcorner", "xllcenter")?;
    let yllcorner = corner("yllcorner", "yllcenter")?;
    let nodata = get("nodata_value");

    let mut values = read_values(body, ncols, expected, nodata)?;
    flip_rows(&mut values, ncols);
    Ok(EsriGrid {
        ncols,
        nrows,
        cellsize,
        xllcorner,
        yllcorner,
        values,
    })
}

/// A header's `(key, value)` pairs, each key once, in [`KEYS`]' spelling.
type Header = Vec<(&'static str, f64)>;

/// The header's `(key, value)` pairs, keys lower case, and the text after it.
///
/// The header ends at the first token that is a number, or at a word that is not
/// a key once every required key is given (then it is the first value, and
/// [`read_values`] says it is not a number). A word that is not a key before
/// that is an unknown key; a key given twice is refused.
fn read_header(text: &str) -> Result<(Header, &str), EsriError> {
    let mut header = Header::new();
    let mut rest = text;
    loop {
        let (tok, after) = next_token(rest);
        let Some(tok) = tok else { break };
        if !tok.starts_with(|c: char| c.is_ascii_alphabetic()) || is_number(tok) {
            break;
        }
        let lower = tok.to_ascii_lowercase();
        let Some(&key) = KEYS.iter().find(|k| **k == lower) else {
            if header_complete(&header) {
                break;
            }
            return Err(EsriError::Header(format!(
                "unknown key {:?}; the keys are {}",
                clip(tok),
                KEYS.join(", ")
            )));
        };
        if header.iter().any(|(k, _)| *k == key) {
            return Err(EsriError::Header(format!("{key} is given twice")));
        }
        let (value, after) = next_token(after);
        let value = value.ok_or_else(|| EsriError::Header(format!("{key} has no value")))?;
        let value: f64 = value
            .parse()
            .map_err(|_| EsriError::Header(format!("{key} = {:?} is not a number", clip(value))))?;
        header.push((key, value));
        rest = after;
    }
    Ok((header, rest))
}

/// Every key a grid needs is in `header`.
fn header_complete(header: &[(&str, f64)]) -> bool {
    let has = |k: &str| header.iter().any(|(key, _)| *key == k);
    has("ncols")
        && has("nrows")
        && has("cellsize")
        && (has("xllcorner") || has("xllcenter"))
        && (has("yllcorner") || has("yllcenter"))
}

/// The first whitespace-separated token of `text` and the text after it.
fn next_token(text: &str) -> (Option<&str>, &str) {
    let text = text.trim_start();
    if text.is_empty() {
        return (None, text);
    }
    let end = text.find(char::is_whitespace).unwrap_or(text.len());
    (Some(&text[..end]), &text[end..])
}

/// The `expected` values of `body` in file order (north row first).
fn read_values(
    body: &str,
    ncols: usize,
    expected: usize,
    nodata: Option<f64>,
) -> Result<Vec<f64>, EsriError> {
    // A value and its separator take at least two bytes: never reserve for more
    // values than the text can hold, whatever the header says.
    let mut values = Vec::with_capacity(expected.min(body.len() / 2 + 1));
    for (index, tok) in body.split_whitespace().enumerate() {
        let (row, col) = (index / ncols, index % ncols);
        let v: f64 = tok.parse().map_err(|_| EsriError::Value {
            index,
            row,
            col,
            text: clip(tok),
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
        values.push(v);
    }
    if values.len() != expected {
        return Err(EsriError::Count {
            got: values.len(),
            expected,
        });
    }
    Ok(values)
}

/// Reverse the order of the rows of `ncols` values, in place: the file lists the
/// north row first, the grid has row 0 south.
fn flip_rows(values: &mut [f64], ncols: usize) {
    let nrows = values.len() / ncols.max(1);
    for r in 0..nrows / 2 {
        let (north, south) = values.split_at_mut((nrows - 1 - r) * ncols);
        north[r * ncols..(r + 1) * ncols].swap_with_slice(&mut south[..ncols]);
    }
}

/// The first 32 characters of an echoed token.
fn clip(tok: &str) -> String {
    tok.chars().take(32).collect()
}

fn is_number(tok: &str) -> bool {
    tok.parse::<f64>().is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cell limit far above the small grids here.
    const LIMIT: usize = 1 << 22;

    const SMALL: &str =
        "ncols 3\nNROWS 2\nxllcenter 105\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n\
                         1 2 3\n4 5 6\n";

    #[test]
    fn rows_are_flipped_so_row_zero_is_south() {
        let g = parse_esri_ascii(SMALL, LIMIT).unwrap();
        assert_eq!((g.ncols, g.nrows, g.cellsize), (3, 2, 10.0));
        assert_eq!((g.xllcorner, g.yllcorner), (100.0, 200.0));
        assert_eq!(g.values, vec![4.0, 5.0, 6.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn nodata_short_bodies_and_bad_headers_are_errors() {
        let nodata = SMALL.replace("5 6", "-9999 6");
        assert_eq!(
            parse_esri_ascii(&nodata, LIMIT).unwrap_err(),
            EsriError::NoData { row: 1, col: 1 }
        );
        let short = SMALL.replace(" 6\n", "\n");
        assert!(matches!(
            parse_esri_ascii(&short, LIMIT),
            Err(EsriError::Count {
                got: 5,
                expected: 6
            })
        ));
        let long = format!("{SMALL} 7");
        assert!(matches!(
            parse_esri_ascii(&long, LIMIT),
            Err(EsriError::Count { .. })
        ));
        assert!(matches!(
            parse_esri_ascii("ncols 3\nnrows 2\n1 2 3 4 5 6", LIMIT),
            Err(EsriError::Header(_))
        ));
        let text = SMALL.replace("5 6", "5 x6");
        assert!(matches!(
            parse_esri_ascii(&text, LIMIT),
            Err(EsriError::Value { index: 5, .. })
        ));
    }

    /// A header with `ncols` and `nrows` as given and the other keys valid.
    fn header(ncols: &str, nrows: &str) -> String {
        format!("ncols {ncols}\nnrows {nrows}\nxllcorner 0\nyllcorner 0\ncellsize 1\n")
    }

    #[test]
    fn a_huge_declared_grid_is_a_size_limit_refused_before_any_allocation() {
        // 999999² values would be 8 TB: refused from the header alone.
        let text = header("999999", "999999") + "5";
        let e = parse_esri_ascii(&text, LIMIT).unwrap_err();
        assert_eq!(
            e,
            EsriError::TooLarge {
                cells: 999_999 * 999_999,
                limit: LIMIT
            }
        );
        let message = e.to_string();
        assert!(message.contains("size limit"), "{message}");
        assert!(message.contains("999998000001"), "{message}");
    }

    #[test]
    fn a_billion_columns_is_a_size_limit_not_a_bad_number() {
        let e = parse_esri_ascii(&(header("1000000000", "2") + "1 2"), LIMIT).unwrap_err();
        assert!(matches!(e, EsriError::TooLarge { .. }), "{e}");
        assert!(!e.to_string().contains("whole number"), "{e}");
        // Absurd sizes saturate instead of wrapping and are refused the same way.
        let e = parse_esri_ascii(&(header("1e300", "1e300") + "1"), LIMIT).unwrap_err();
        assert!(matches!(e, EsriError::TooLarge { .. }), "{e}");
        // A fraction or a negative number is still a bad number.
        let e = parse_esri_ascii(&(header("2.5", "2") + "1 2"), LIMIT).unwrap_err();
        assert!(e.to_string().contains("positive whole number"), "{e}");
    }

    #[test]
    fn the_buffer_grows_from_the_text_not_from_the_header() {
        // Within the limit but far more than the text holds: a count error, at once.
        let e = parse_esri_ascii(&(header("2048", "2048") + "1 2 3"), LIMIT).unwrap_err();
        assert_eq!(
            e,
            EsriError::Count {
                got: 3,
                expected: 2048 * 2048
            }
        );
    }

    #[test]
    fn a_word_after_a_complete_header_is_a_bad_value_at_its_place() {
        let text = header("3", "2") + "abc 2 3\n4 5 6\n";
        assert_eq!(
            parse_esri_ascii(&text, LIMIT).unwrap_err(),
            EsriError::Value {
                index: 0,
                row: 0,
                col: 0,
                text: "abc".into()
            }
        );
        let text = header("3", "2") + "1 2 3\n4 five 6\n";
        let e = parse_esri_ascii(&text, LIMIT).unwrap_err();
        assert!(
            matches!(e, EsriError::Value { row: 1, col: 1, .. }),
            "{e:?}"
        );
    }

    #[test]
    fn an_unknown_header_key_is_named() {
        let text = "ncols 3\nnrows 2\ncelsize 10\nxllcorner 0\nyllcorner 0\n1 2 3 4 5 6";
        let e = parse_esri_ascii(text, LIMIT).unwrap_err();
        assert!(matches!(e, EsriError::Header(_)), "{e:?}");
        assert!(e.to_string().contains("unknown key \"celsize\""), "{e}");
    }

    #[test]
    fn a_header_key_given_twice_is_refused_by_name() {
        let text = header("3", "2") + "NCOLS 4\n1 2 3 4 5 6";
        let e = parse_esri_ascii(&text, LIMIT).unwrap_err();
        assert_eq!(e, EsriError::Header("ncols is given twice".into()));
        let text =
            header("3", "2").replace("xllcorner 0", "xllcorner 0\nxllcenter 0.5") + "1 2 3 4 5 6";
        let e = parse_esri_ascii(&text, LIMIT).unwrap_err();
        assert!(e.to_string().contains("not both"), "{e}");
    }

    #[test]
    fn echoed_tokens_are_cut_short() {
        let long = "x".repeat(10_000);
        let e = parse_esri_ascii(&(header("3", "2") + &long), LIMIT).unwrap_err();
        assert!(e.to_string().len() < 200, "{e}");
        let e = parse_esri_ascii(&format!("{long} 1\n"), LIMIT).unwrap_err();
        assert!(e.to_string().len() < 300, "{e}");
    }

    #[test]
    fn an_odd_number_of_rows_flips_around_its_middle_row() {
        let g = parse_esri_ascii(&(header("2", "3") + "1 2\n3 4\n5 6\n"), LIMIT).unwrap();
        assert_eq!(g.values, [5.0, 6.0, 3.0, 4.0, 1.0, 2.0]);
    }
}
