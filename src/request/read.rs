//! Reading a request body: JSON to the wire types, with every error at a JSON
//! Pointer, and the cheap size check that runs before the body is read whole.

use serde::Deserialize;

use super::limits::Limits;
use super::map::check_sizes;
use super::wire::{object, PlanRequest};
use super::{non_finite, pointer_token, FieldError};

/// Read a request body: [`ReadError::Syntax`] exactly when the body is not JSON
/// (trailing characters included); any other error — a wrong type, an unknown
/// field, an array of the wrong length — is [`ReadError::Type`] with the pointer of
/// the field where reading stopped.
///
/// JSON has no NaN or infinity, but some writers emit them anyway (Python's
/// `json.dumps` writes `NaN`, `Infinity`, `-Infinity`), and a literal such as `1e999`
/// overflows an f64. Such a body is otherwise well-formed, so it is reported as an
/// invalid value ([`ReadError::Type`]) at the pointer of the first such number, not
/// as malformed JSON.
///
/// ```
/// use fm2cover::request::{from_json, ReadError};
/// let err = from_json::<serde_json::Value>(br#"{"map": {"elevation_m": [1, NaN]}}"#);
/// match err {
///     Err(ReadError::Type(e)) => assert_eq!(e.pointer, "/map/elevation_m/1"),
///     other => panic!("{other:?}"),
/// }
/// ```
pub fn from_json<T: serde::de::DeserializeOwned>(body: &[u8]) -> Result<T, ReadError> {
    let mut de = serde_json::Deserializer::from_slice(body);
    let read = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let mut pointer = pointer_of(e.path());
        let message = e.into_inner().to_string();
        // serde reports a missing field at the object that lacks it: point at the
        // field itself, as for every other field error.
        if let Some(field) = missing_field(&message) {
            pointer.push('/');
            pointer.push_str(&pointer_token(field));
        }
        (pointer, message)
    });
    // serde_json::from_slice would refuse trailing characters; reading through
    // serde_path_to_error must ask for that check itself.
    let read = read.and_then(|v| {
        de.end()
            .map(|()| v)
            .map_err(|e| (String::new(), e.to_string()))
    });
    read.map_err(|(pointer, message)| {
        // 400 exactly when the body is not JSON: an error in a body that is JSON
        // (a wrong type, an unknown field, an array of the wrong length) is a value
        // error at its pointer, whichever error serde met first.
        // (serde_json skips the strings it ignores without checking their UTF-8.)
        if let Err(e) = std::str::from_utf8(body) {
            return ReadError::Syntax(format!("the body is not UTF-8: {e}"));
        }
        match serde_json::from_slice::<serde::de::IgnoredAny>(body) {
            // (It also passes numbers such as 1e999 that overflow an f64.)
            Ok(_) => ReadError::Type(
                non_finite::first_non_finite(body)
                    .unwrap_or_else(|| FieldError::new(pointer, message)),
            ),
            Err(syntax) => match non_finite::first_non_finite(body) {
                Some(bad) => ReadError::Type(bad),
                None => ReadError::Syntax(syntax.to_string()),
            },
        }
    })
}

/// Check the grid sizes a body declares (`map.width`, `height`, `layers`) against
/// `limits` before the body is read whole: a grid over the cell or column limit is
/// refused (at `/map`) without allocating its elevation array.
///
/// The pass reads only those three numbers and skips everything else without
/// building it. A body that it cannot read (malformed, or sizes of the wrong
/// type) passes: [`from_json`] and [`PlanRequest::parse`] then give the precise error.
///
/// ```
/// use fm2cover::request::{check_declared_sizes, Limits};
/// let body = br#"{"map": {"width": 100000, "height": 100000, "layers": 40, "elevation_m": []}}"#;
/// let errors = check_declared_sizes(body, &Limits::default()).unwrap_err();
/// assert_eq!(errors[0].pointer, "/map");
/// ```
pub fn check_declared_sizes(body: &[u8], limits: &Limits) -> Result<(), Vec<FieldError>> {
    #[derive(Deserialize)]
    struct Outline {
        map: Option<MapOutline>,
    }
    #[derive(Deserialize)]
    struct MapOutline {
        width: Option<u64>,
        height: Option<u64>,
        layers: Option<u64>,
    }
    let Ok(Outline { map: Some(map) }) = serde_json::from_slice::<Outline>(body) else {
        return Ok(());
    };
    // One axis alone past the cell limit is refused whatever the others are (every
    // axis has at least two cells), so a job is not queued for it either.
    let mut errors = Vec::new();
    for (name, v) in [
        ("width", map.width),
        ("height", map.height),
        ("layers", map.layers),
    ] {
        if let Some(v) = v.filter(|&v| v > limits.max_cells) {
            errors.push(FieldError::new(
                format!("/map/{name}"),
                format!(
                    "{name} {v} is more than the limit of {} cells",
                    limits.max_cells
                ),
            ));
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let (Some(w), Some(h), Some(l)) = (map.width, map.height, map.layers) else {
        return Ok(());
    };
    let fits = (w as u128) * (h as u128) <= limits.max_columns as u128
        && (w as u128) * (h as u128) * (l as u128) <= limits.max_cells as u128;
    if fits || check_sizes(w, h, l, "/map", limits, &mut errors) {
        Ok(())
    } else {
        Err(errors)
    }
}

/// Why a body could not be read as a request.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReadError {
    /// Not JSON (or cut short).
    #[error("malformed JSON: {0}")]
    Syntax(String),
    /// JSON, but a field has the wrong type, is unknown or is missing.
    #[error("{0}")]
    Type(FieldError),
}

/// The field named by serde's "missing field `name`" message, if it is one.
fn missing_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("missing field `")?;
    rest.split_once('`').map(|(name, _)| name)
}

fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("/{index}")),
            Segment::Map { key } => {
                out.push('/');
                out.push_str(&pointer_token(key));
            }
            Segment::Enum { .. } | Segment::Unknown => {}
        }
    }
    out
}

/// Read a plan request body: [`from_json`], with the request itself also taken only
/// as a JSON object (see [`object`]). Every entry point (the API, the command line)
/// reads requests with this.
pub fn read_request(body: &[u8]) -> Result<PlanRequest, ReadError> {
    from_json::<object::Object<PlanRequest>>(body).map(|o| o.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::request::flat;

    #[test]
    fn type_errors_and_unknown_fields_have_pointers_and_syntax_errors_do_not() {
        let body = br#"{"map": {"width": "wide"}, "area": {}}"#;
        match from_json::<PlanRequest>(body) {
            Err(ReadError::Type(e)) => assert_eq!(e.pointer, "/map/width"),
            other => panic!("{other:?}"),
        }
        let mut v = flat();
        v["params"]["band_spacing"] = serde_json::json!(50);
        match from_json::<PlanRequest>(&serde_json::to_vec(&v).unwrap()) {
            Err(ReadError::Type(e)) => {
                assert_eq!(e.pointer, "/params/band_spacing");
                assert!(e.message.contains("unknown field"), "{}", e.message);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            from_json::<PlanRequest>(b"{\"map\": "),
            Err(ReadError::Syntax(_))
        ));
    }

    #[test]
    fn a_missing_field_is_pointed_at_itself() {
        let mut v = flat();
        v.as_object_mut().unwrap().remove("map");
        match read_request(&serde_json::to_vec(&v).unwrap()) {
            Err(ReadError::Type(e)) => {
                assert_eq!(e.pointer, "/map");
                assert!(e.message.contains("missing field `map`"), "{}", e.message);
            }
            other => panic!("{other:?}"),
        }
        let mut v = flat();
        v["map"]["origin"] = serde_json::json!({"lon": 3.0});
        match read_request(&serde_json::to_vec(&v).unwrap()) {
            Err(ReadError::Type(e)) => assert_eq!(e.pointer, "/map/origin/lat"),
            other => panic!("{other:?}"),
        }
        assert_eq!(missing_field("missing field `a~b` at line 1"), Some("a~b"));
        assert_eq!(missing_field("unknown field `a`"), None);
    }
}
