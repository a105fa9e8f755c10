//! The plan request as it arrives (DESIGN §2), and its parsing into checked domain
//! values: past [`PlanRequest::parse`], code trusts its types.
//!
//! Every error names the offending field by a JSON Pointer (RFC 6901) into the
//! request, so the service can answer RFC 9457 problem documents and the command
//! line can print the field.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::terrain::{
    parse_esri_ascii, synthetic_elevation, GeoOrigin, Map, MapError, Obstacle, SyntheticTerrain,
};

/// One invalid value: where it is in the request and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct FieldError {
    /// JSON Pointer (RFC 6901) to the field, e.g. `/params/band_spacing_m`.
    pub pointer: String,
    /// What is wrong, in words.
    pub message: String,
}

impl FieldError {
    /// An error at `pointer`.
    pub fn new(pointer: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            pointer: pointer.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let at = if self.pointer.is_empty() {
            "(request)"
        } else {
            &self.pointer
        };
        write!(f, "{at}: {}", self.message)
    }
}

/// The request was read but some values are unusable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid request: {}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
pub struct InvalidRequest(pub Vec<FieldError>);

/// Limits a deployment puts on requests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest grid, in cells (width × height × layers). The map itself costs memory
    /// per column; FM² costs it per cell of the corridor's window (`max_fm2_cells`).
    pub max_cells: u64,
    /// Most columns (width × height): the terrain arrays hold ~24 bytes a column.
    pub max_columns: u64,
    /// Most cells FM² may solve on (the corridor's box times the usable layers),
    /// ~40 bytes a cell.
    pub max_fm2_cells: u64,
    /// Most vertices in the area polygon and in each obstacle.
    pub max_vertices: usize,
    /// Most obstacles.
    pub max_obstacles: usize,
    /// Most DE evaluations (population × generations).
    pub max_evaluations: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_cells: 1 << 28,
            max_columns: 1 << 22,
            max_fm2_cells: 16_000_000,
            max_vertices: 10_000,
            max_obstacles: 1_000,
            max_evaluations: 1_000_000,
        }
    }
}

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
        let pointer = pointer_of(e.path());
        (pointer, e.into_inner().to_string())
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
    let Ok(Outline {
        map:
            Some(MapOutline {
                width: Some(w),
                height: Some(h),
                layers: Some(l),
            }),
    }) = serde_json::from_slice::<Outline>(body)
    else {
        return Ok(());
    };
    let mut errors = Vec::new();
    let fits = (w as u128) * (h as u128) <= limits.max_columns as u128
        && (w as u128) * (h as u128) * (l as u128) <= limits.max_cells as u128;
    if fits || check_sizes(w, h, l, "/map", limits, &mut errors) {
        Ok(())
    } else {
        Err(errors)
    }
}

/// Finding the non-finite numbers of a body that is JSON but for them.
mod non_finite {
    use super::FieldError;

    /// Deeper nesting than serde_json's own limit is not worth reading.
    const MAX_DEPTH: usize = 256;

    /// The first `NaN`, `Infinity`, `-Infinity` or overflowing number literal in
    /// `body`, as an error at its pointer; `None` if there is none, or if the body
    /// would still not be JSON with all of them replaced by `null`.
    pub(super) fn first_non_finite(body: &[u8]) -> Option<FieldError> {
        let mut s = Scanner {
            b: body,
            i: 0,
            out: Vec::with_capacity(body.len()),
            path: Vec::new(),
            found: Vec::new(),
        };
        s.value(0)?;
        s.ws();
        if s.i != body.len() || s.found.is_empty() {
            return None;
        }
        // The scanner is lenient about details (escapes, number forms); serde_json
        // has the last word on whether the rest is JSON.
        serde_json::from_slice::<serde::de::IgnoredAny>(&s.out).ok()?;
        s.found.into_iter().next()
    }

    struct Scanner<'a> {
        b: &'a [u8],
        i: usize,
        out: Vec<u8>,
        path: Vec<String>,
        found: Vec<FieldError>,
    }

    impl Scanner<'_> {
        fn peek(&self) -> Option<u8> {
            self.b.get(self.i).copied()
        }

        fn ws(&mut self) {
            while let Some(c @ (b' ' | b'\t' | b'\n' | b'\r')) = self.peek() {
                self.out.push(c);
                self.i += 1;
            }
        }

        fn eat(&mut self, c: u8) -> Option<()> {
            (self.peek()? == c).then(|| {
                self.out.push(c);
                self.i += 1;
            })
        }

        fn literal(&mut self, word: &[u8]) -> bool {
            self.b[self.i..].starts_with(word)
        }

        fn pointer(&self) -> String {
            self.path
                .iter()
                .map(|k| format!("/{}", k.replace('~', "~0").replace('/', "~1")))
                .collect()
        }

        fn bad(&mut self, len: usize, what: String) {
            self.found.push(FieldError::new(
                self.pointer(),
                format!("not a finite number ({what}); JSON numbers must be finite"),
            ));
            self.i += len;
            self.out.extend_from_slice(b"null");
        }

        fn value(&mut self, depth: usize) -> Option<()> {
            if depth > MAX_DEPTH {
                return None;
            }
            self.ws();
            match self.peek()? {
                b'{' => self.object(depth),
                b'[' => self.array(depth),
                b'"' => self.string().map(|_| ()),
                _ if self.literal(b"NaN") => {
                    self.bad(3, "NaN".into());
                    Some(())
                }
                _ if self.literal(b"Infinity") => {
                    self.bad(8, "Infinity".into());
                    Some(())
                }
                _ if self.literal(b"-Infinity") => {
                    self.bad(9, "-Infinity".into());
                    Some(())
                }
                _ if self.literal(b"true") || self.literal(b"null") => {
                    self.out.extend_from_slice(&self.b[self.i..self.i + 4]);
                    self.i += 4;
                    Some(())
                }
                _ if self.literal(b"false") => {
                    self.out.extend_from_slice(b"false");
                    self.i += 5;
                    Some(())
                }
                b'-' | b'0'..=b'9' => self.number(),
                _ => None,
            }
        }

        fn number(&mut self) -> Option<()> {
            let start = self.i;
            while matches!(
                self.peek(),
                Some(b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E')
            ) {
                self.i += 1;
            }
            let token = std::str::from_utf8(&self.b[start..self.i]).ok()?;
            let value: f64 = token.parse().ok()?;
            if value.is_finite() {
                self.out.extend_from_slice(token.as_bytes());
            } else {
                let token = token.to_string();
                self.i = start;
                self.bad(token.len(), format!("{token} overflows a 64-bit float"));
            }
            Some(())
        }

        /// A string, copied; returns its raw text including the quotes.
        fn string(&mut self) -> Option<&[u8]> {
            let start = self.i;
            self.eat(b'"')?;
            loop {
                let c = self.peek()?;
                self.out.push(c);
                self.i += 1;
                match c {
                    b'"' => return Some(&self.b[start..self.i]),
                    b'\\' => {
                        self.out.push(self.peek()?);
                        self.i += 1;
                    }
                    _ => {}
                }
            }
        }

        fn object(&mut self, depth: usize) -> Option<()> {
            self.eat(b'{')?;
            self.ws();
            if self.eat(b'}').is_some() {
                return Some(());
            }
            loop {
                self.ws();
                let raw = self.string()?;
                let key = serde_json::from_slice::<String>(raw)
                    .unwrap_or_else(|_| String::from_utf8_lossy(&raw[1..raw.len() - 1]).into());
                self.ws();
                self.eat(b':')?;
                self.path.push(key);
                self.value(depth + 1)?;
                self.path.pop();
                self.ws();
                if self.eat(b',').is_none() {
                    return self.eat(b'}');
                }
            }
        }

        fn array(&mut self, depth: usize) -> Option<()> {
            self.eat(b'[')?;
            self.ws();
            if self.eat(b']').is_some() {
                return Some(());
            }
            let mut index = 0usize;
            loop {
                self.path.push(index.to_string());
                self.value(depth + 1)?;
                self.path.pop();
                self.ws();
                if self.eat(b',').is_none() {
                    return self.eat(b']');
                }
                index += 1;
            }
        }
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

fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("/{index}")),
            Segment::Map { key } => {
                out.push('/');
                out.push_str(&key.replace('~', "~0").replace('/', "~1"));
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
    pub synthetic: Option<SyntheticTerrain>,
    /// A DEM as the text of an ESRI ASCII grid (cell size in metres) instead of a grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub esri_ascii: Option<String>,
    /// WGS84 position of the south-west corner (x = 0, y = 0); needed for GeoJSON and missions.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "object::optional_object"
    )]
    pub origin: Option<GeoOrigin>,
    /// Polygons extruded from the ground to an absolute height `top_m`.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "object::objects"
    )]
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
    /// GeoJSON rings of [lon, lat]; only the exterior ring is allowed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coordinates: Option<Vec<Vec<Vec<f64>>>>,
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
    /// Exponent on the flight layer (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p1: Option<f64>,
    /// Exponent elsewhere (default 1.3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p2: Option<f64>,
    /// Half width of the corridor W0 around the zigzag (default D/4; below D/2 minus a cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corridor_radius_m: Option<f64>,
    /// Largest speed of the velocity map W (default 0.5).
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
    /// Tolerance of the waypoint simplification for mission files (default a
    /// quarter of a cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoint_tolerance_m: Option<f64>,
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

/// A simple polygon in the local frame, checked: ≥ 3 distinct vertices, finite,
/// no self-intersection, non-zero area, no closing duplicate.
#[derive(Debug, Clone, PartialEq)]
pub struct AreaPolygon(Vec<[f64; 2]>);

impl AreaPolygon {
    /// Check a ring; `pointer` names it in errors.
    pub fn parse(
        points: &[[f64; 2]],
        pointer: &str,
        max_vertices: usize,
    ) -> Result<Self, FieldError> {
        let mut ring: Vec<[f64; 2]> = points.to_vec();
        if ring.len() > max_vertices {
            return Err(FieldError::new(
                pointer,
                format!(
                    "{} vertices, more than the limit of {max_vertices}",
                    ring.len()
                ),
            ));
        }
        if let Some(n) = ring
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(FieldError::new(
                format!("{pointer}/{n}"),
                "coordinates must be finite numbers",
            ));
        }
        if ring.len() > 1 && ring.first() == ring.last() {
            ring.pop();
        }
        if ring.len() < 3 {
            return Err(FieldError::new(
                pointer,
                format!("a polygon needs at least 3 vertices, got {}", ring.len()),
            ));
        }
        let n = ring.len();
        for k in 0..n {
            if ring[k] == ring[(k + 1) % n] {
                return Err(FieldError::new(
                    format!("{pointer}/{}", (k + 1) % n),
                    format!("vertex {} repeats vertex {k}", (k + 1) % n),
                ));
            }
        }
        if let Some((a, b)) = self_intersection(&ring) {
            return Err(FieldError::new(
                pointer,
                format!(
                    "the polygon intersects itself: edge {a}–{} crosses edge {b}–{}",
                    (a + 1) % n,
                    (b + 1) % n
                ),
            ));
        }
        let area = signed_area(&ring);
        let (lo, hi) = crate::terrain::map::bbox(&ring);
        let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if area.abs() <= 1e-9 * size * size {
            return Err(FieldError::new(pointer, "the polygon has zero area"));
        }
        Ok(Self(ring))
    }

    /// The vertices (no closing duplicate), in the given order.
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.0
    }

    /// Unsigned area in m².
    pub fn area(&self) -> f64 {
        signed_area(&self.0).abs()
    }
}

/// Shoelace area, positive for counter-clockwise rings.
fn signed_area(ring: &[[f64; 2]]) -> f64 {
    let n = ring.len();
    0.5 * (0..n)
        .map(|k| {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// The first pair of non-adjacent edges that touch or cross, if any. Quadratic,
/// which is fine for the vertex limit; a sweep would pay off only far beyond it.
fn self_intersection(ring: &[[f64; 2]]) -> Option<(usize, usize)> {
    use geo::{Intersects, Line};
    let n = ring.len();
    let edge = |k: usize| {
        Line::new(
            (ring[k][0], ring[k][1]),
            (ring[(k + 1) % n][0], ring[(k + 1) % n][1]),
        )
    };
    let boxes: Vec<_> = (0..n)
        .map(|k| crate::terrain::map::bbox(&[ring[k], ring[(k + 1) % n]]))
        .collect();
    for a in 0..n {
        for b in a + 1..n {
            let adjacent = b == a + 1 || (a == 0 && b == n - 1);
            let (la, ha) = boxes[a];
            let (lb, hb) = boxes[b];
            if la[0] > hb[0] || lb[0] > ha[0] || la[1] > hb[1] || lb[1] > ha[1] {
                continue;
            }
            if adjacent {
                // Adjacent edges share a vertex; they must not overlap beyond it.
                let (shared, p, q) = if b == a + 1 {
                    (ring[b], ring[a], ring[(b + 1) % n])
                } else {
                    (ring[a], ring[(a + 1) % n], ring[b])
                };
                let (u, v) = (
                    [p[0] - shared[0], p[1] - shared[1]],
                    [q[0] - shared[0], q[1] - shared[1]],
                );
                let cross = u[0] * v[1] - u[1] * v[0];
                let dot = u[0] * v[0] + u[1] * v[1];
                if cross.abs() <= 1e-12 * (u[0].hypot(u[1]) * v[0].hypot(v[1])) && dot > 0.0 {
                    return Some((a, b));
                }
            } else if edge(a).intersects(&edge(b)) {
                return Some((a, b));
            }
        }
    }
    None
}

/// Checked planner settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Band spacing D (m).
    pub band_spacing_m: f64,
    /// Flight level L_w (m).
    pub flight_level_m: f64,
    /// Exponent on the flight layer.
    pub p1: f64,
    /// Exponent elsewhere.
    pub p2: f64,
    /// Corridor half width (m).
    pub corridor_radius_m: f64,
    /// Largest speed of W.
    pub w_max: f64,
    /// Range of α (degrees), lo < hi, hi − lo ≤ 360.
    pub angle_range_deg: [f64; 2],
    /// DE settings.
    pub de: crate::optimize::DeSettings,
    /// Waypoint simplification tolerance (m).
    pub waypoint_tolerance_m: f64,
}

/// A checked request: what the pipeline runs on.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The grid with terrain and obstacles blocked.
    pub map: Map,
    /// The area, in the local frame.
    pub area: AreaPolygon,
    /// The settings.
    pub params: Params,
}

impl PlanRequest {
    /// Check every value and build the map: all errors found, each with its pointer.
    pub fn parse(&self, limits: &Limits) -> Result<Problem, InvalidRequest> {
        let mut errors = Vec::new();
        let map = parse_map(&self.map, limits, &mut errors);
        let area = parse_area(&self.area, self.map.origin.as_ref(), limits, &mut errors);
        let params = map
            .as_ref()
            .and_then(|m| parse_params(&self.params, m, limits, &mut errors));
        if let (Some(map), Some(area)) = (&map, &area) {
            let [ex, ey] = map.extent();
            for (n, p) in area.vertices().iter().enumerate() {
                if !(0.0..=ex).contains(&p[0]) || !(0.0..=ey).contains(&p[1]) {
                    errors.push(FieldError::new(
                        area_pointer(&self.area, n),
                        format!(
                            "vertex ({:.1}, {:.1}) lies outside the map [0, {ex}] × [0, {ey}]",
                            p[0], p[1]
                        ),
                    ));
                    break;
                }
            }
            if let Some(p) = &params {
                let (lo, hi) = crate::terrain::map::bbox(area.vertices());
                let widest = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
                if p.band_spacing_m > ex.max(ey) {
                    errors.push(FieldError::new(
                        "/params/band_spacing_m",
                        format!(
                            "{} m is wider than the map ({ex} × {ey} m)",
                            p.band_spacing_m
                        ),
                    ));
                } else if p.band_spacing_m > 4.0 * widest {
                    errors.push(FieldError::new(
                        "/params/band_spacing_m",
                        format!(
                            "{} m is more than 4 × the area's diameter ({widest:.1} m)",
                            p.band_spacing_m
                        ),
                    ));
                }
            }
        }
        match (map, area, params) {
            (Some(map), Some(area), Some(params)) if errors.is_empty() => {
                Ok(Problem { map, area, params })
            }
            _ => Err(InvalidRequest(errors)),
        }
    }
}

impl MapSpec {
    /// Check the map alone and build it, as [`PlanRequest::parse`] does (errors point
    /// under `/map`): for showing a request's terrain before its area and settings
    /// are complete.
    pub fn parse(&self, limits: &Limits) -> Result<Map, InvalidRequest> {
        let mut errors = Vec::new();
        match parse_map(self, limits, &mut errors) {
            Some(map) if errors.is_empty() => Ok(map),
            _ if errors.is_empty() => Err(InvalidRequest(vec![FieldError::new(
                "/map",
                "the map cannot be built",
            )])),
            _ => Err(InvalidRequest(errors)),
        }
    }
}

fn area_pointer(area: &AreaSpec, n: usize) -> String {
    if area.polygon.is_some() {
        format!("/area/polygon/{n}")
    } else {
        format!("/area/coordinates/0/{n}")
    }
}

/// Heights (ground, datum) beyond ±100 km are no terrain, and would overflow the
/// layer arithmetic of the map (a layer index is `height / cell` as an integer).
pub const MAX_HEIGHT_M: f64 = 100_000.0;

/// Cell sizes from a centimetre to 10 km.
const CELL_SIZE_RANGE: &str = "must be a number of metres from 0.01 to 10000";

fn cell_size_ok(c: f64) -> bool {
    c.is_finite() && (0.01..=10_000.0).contains(&c)
}

fn height_ok(z: f64) -> bool {
    z.is_finite() && z.abs() <= MAX_HEIGHT_M
}

fn parse_map(spec: &MapSpec, limits: &Limits, errors: &mut Vec<FieldError>) -> Option<Map> {
    let sources = [
        spec.elevation_m.is_some(),
        spec.synthetic.is_some(),
        spec.esri_ascii.is_some(),
    ];
    if sources.iter().filter(|s| **s).count() != 1 {
        errors.push(FieldError::new(
            "/map",
            "give exactly one of elevation_m (with width, height, layers, cell_size_m), synthetic, or esri_ascii",
        ));
        return None;
    }
    let before = errors.len();
    if let Some(o) = &spec.origin {
        if !o.is_valid() {
            errors.push(FieldError::new(
                "/map/origin",
                "lat must be within ±89.9° and lon within ±180°",
            ));
        }
    }
    if let Some(d) = spec.datum_m {
        if !(d.is_finite() && d.abs() <= MAX_HEIGHT_M) {
            errors.push(FieldError::new(
                "/map/datum_m",
                format!("must be a finite height within ±{MAX_HEIGHT_M} m"),
            ));
        }
    }
    let cell_field = |errors: &mut Vec<FieldError>| -> Option<f64> {
        match spec.cell_size_m {
            Some(c) if cell_size_ok(c) => Some(c),
            Some(_) => {
                errors.push(FieldError::new("/map/cell_size_m", CELL_SIZE_RANGE));
                None
            }
            None => None,
        }
    };
    let (width, height, layers, cell, datum, elevation) = if let Some(elevation) = &spec.elevation_m
    {
        let mut need = |v: Option<u64>, name: &str| {
            if v.is_none() {
                errors.push(FieldError::new(
                    format!("/map/{name}"),
                    format!("{name} is required with elevation_m"),
                ));
            }
            v
        };
        let (w, h, l) = (
            need(spec.width, "width"),
            need(spec.height, "height"),
            need(spec.layers, "layers"),
        );
        let cell = cell_field(errors);
        if spec.cell_size_m.is_none() {
            errors.push(FieldError::new(
                "/map/cell_size_m",
                "cell_size_m is required with elevation_m",
            ));
        }
        let (w, h, l, cell) = (w?, h?, l?, cell?);
        if let Some(n) = elevation.iter().position(|z| !height_ok(*z)) {
            errors.push(FieldError::new(
                format!("/map/elevation_m/{n}"),
                format!("must be a finite height within ±{MAX_HEIGHT_M} m"),
            ));
        }
        (
            w,
            h,
            l,
            cell,
            spec.datum_m.unwrap_or(0.0),
            elevation.clone(),
        )
    } else if let Some(t) = &spec.synthetic {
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
        if !cell_size_ok(t.cell_size_m) {
            errors.push(FieldError::new(
                "/map/synthetic/cell_size_m",
                CELL_SIZE_RANGE,
            ));
        }
        if errors.len() > before
            || !check_sizes(
                t.width as u64,
                t.height as u64,
                t.layers as u64,
                "/map/synthetic",
                limits,
                errors,
            )
        {
            return None;
        }
        let elevation = synthetic_elevation(t);
        (
            t.width as u64,
            t.height as u64,
            t.layers as u64,
            t.cell_size_m,
            spec.datum_m.unwrap_or(0.0),
            elevation,
        )
    } else {
        let text = spec.esri_ascii.as_deref().unwrap_or_default();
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
        let grid = match parse_esri_ascii(text, max_columns) {
            Ok(g) => g,
            Err(e) => {
                errors.push(FieldError::new("/map/esri_ascii", e.to_string()));
                return None;
            }
        };
        if spec.cell_size_m.is_none() && !cell_size_ok(grid.cellsize) {
            errors.push(FieldError::new(
                "/map/esri_ascii",
                format!("cellsize {}: {CELL_SIZE_RANGE}", grid.cellsize),
            ));
            return None;
        }
        if let Some(n) = grid.values.iter().position(|z| !height_ok(*z)) {
            errors.push(FieldError::new(
                "/map/esri_ascii",
                format!(
                    "value {n} (row {} from the south, column {}) is {}: heights must be within ±{MAX_HEIGHT_M} m",
                    n / grid.ncols.max(1),
                    n % grid.ncols.max(1),
                    grid.values[n]
                ),
            ));
            return None;
        }
        let cell = cell_field(errors).unwrap_or(grid.cellsize);
        let lo = grid.values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = grid
            .values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let datum = spec.datum_m.unwrap_or((lo / cell).floor() * cell);
        // Room above the highest ground for a flight level and a margin.
        let auto_layers = ((hi - datum) / cell).ceil().max(0.0) as u64 + 8;
        (
            grid.ncols as u64,
            grid.nrows as u64,
            spec.layers.unwrap_or(auto_layers),
            cell,
            datum,
            grid.values,
        )
    };
    if errors.len() > before || !check_sizes(width, height, layers, "/map", limits, errors) {
        return None;
    }
    match Map::new(
        width as usize,
        height as usize,
        layers as usize,
        cell,
        datum,
        elevation,
    ) {
        Ok(map) => {
            let mut map = map.with_origin(spec.origin);
            parse_obstacles(&spec.obstacles, &mut map, limits, errors);
            (errors.len() == before).then_some(map)
        }
        Err(e) => {
            let pointer = match &e {
                MapError::ElevationCount { .. } => "/map/elevation_m".to_string(),
                MapError::NonFinite { index } => format!("/map/elevation_m/{index}"),
                MapError::BadSize { .. } => "/map".to_string(),
            };
            errors.push(FieldError::new(pointer, e.to_string()));
            None
        }
    }
}

fn check_sizes(
    w: u64,
    h: u64,
    l: u64,
    at: &str,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> bool {
    let mut ok = true;
    for (name, v) in [("width", w), ("height", h), ("layers", l)] {
        if v < 2 {
            errors.push(FieldError::new(
                format!("{at}/{name}"),
                format!("{name} must be at least 2, got {v}"),
            ));
            ok = false;
        }
    }
    let cells = (w as u128) * (h as u128) * (l as u128);
    if ok && (w as u128) * (h as u128) > limits.max_columns as u128 {
        errors.push(FieldError::new(
            at,
            format!(
                "{w} × {h} = {} columns, more than the limit of {}",
                (w as u128) * (h as u128),
                limits.max_columns
            ),
        ));
        ok = false;
    }
    if ok && cells > limits.max_cells as u128 {
        errors.push(FieldError::new(
            at,
            format!(
                "{w} × {h} × {l} = {cells} cells, more than the limit of {}",
                limits.max_cells
            ),
        ));
        ok = false;
    }
    ok
}

fn parse_obstacles(
    obstacles: &[Obstacle],
    map: &mut Map,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) {
    if obstacles.len() > limits.max_obstacles {
        errors.push(FieldError::new(
            "/map/obstacles",
            format!(
                "{} obstacles, more than the limit of {}",
                obstacles.len(),
                limits.max_obstacles
            ),
        ));
        return;
    }
    for (n, o) in obstacles.iter().enumerate() {
        let at = format!("/map/obstacles/{n}");
        if !o.top_m.is_finite() {
            errors.push(FieldError::new(
                format!("{at}/top_m"),
                "must be a finite number",
            ));
            continue;
        }
        match AreaPolygon::parse(&o.polygon, &format!("{at}/polygon"), limits.max_vertices) {
            Ok(p) => map.add_obstacle(Obstacle {
                polygon: p.vertices().to_vec(),
                top_m: o.top_m,
            }),
            Err(e) => errors.push(e),
        }
    }
}

fn parse_area(
    spec: &AreaSpec,
    origin: Option<&GeoOrigin>,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> Option<AreaPolygon> {
    match (&spec.polygon, &spec.kind, &spec.coordinates) {
        (Some(points), None, None) => {
            match AreaPolygon::parse(points, "/area/polygon", limits.max_vertices) {
                Ok(p) => Some(p),
                Err(e) => {
                    errors.push(e);
                    None
                }
            }
        }
        (None, Some(kind), Some(rings)) => {
            if kind != "Polygon" {
                errors.push(FieldError::new(
                    "/area/type",
                    format!("expected \"Polygon\", got {kind:?}"),
                ));
                return None;
            }
            let Some(origin) = origin else {
                errors.push(FieldError::new(
                    "/map/origin",
                    "a GeoJSON area (lon/lat) needs map.origin",
                ));
                return None;
            };
            if rings.len() != 1 {
                errors.push(FieldError::new(
                    "/area/coordinates",
                    format!(
                        "exactly one ring (the exterior) is supported, got {}",
                        rings.len()
                    ),
                ));
                return None;
            }
            let mut local = Vec::with_capacity(rings[0].len());
            for (n, pos) in rings[0].iter().enumerate() {
                let ok = pos.len() >= 2
                    && pos.iter().all(|v| v.is_finite())
                    && pos[0].abs() <= 180.0
                    && pos[1].abs() <= 90.0;
                if !ok {
                    errors.push(FieldError::new(
                        format!("/area/coordinates/0/{n}"),
                        "a position is [lon, lat] with lon in ±180 and lat in ±90",
                    ));
                    return None;
                }
                local.push(origin.to_local(pos[0], pos[1]));
            }
            match AreaPolygon::parse(&local, "/area/coordinates/0", limits.max_vertices) {
                Ok(p) => Some(p),
                Err(e) => {
                    errors.push(e);
                    None
                }
            }
        }
        _ => {
            errors.push(FieldError::new(
                "/area",
                "give either polygon ([[x, y], …] in metres) or a GeoJSON Polygon (type and coordinates)",
            ));
            None
        }
    }
}

fn parse_params(
    spec: &ParamsSpec,
    map: &Map,
    limits: &Limits,
    errors: &mut Vec<FieldError>,
) -> Option<Params> {
    let before = errors.len();
    let c = map.cell_size();
    let mut positive = |v: Option<f64>, default: f64, name: &str| -> f64 {
        let v = v.unwrap_or(default);
        if !(v.is_finite() && v > 0.0) {
            errors.push(FieldError::new(
                format!("/params/{name}"),
                format!("must be a positive finite number, got {v}"),
            ));
        }
        v
    };
    let d = positive(spec.band_spacing_m, 80.0, "band_spacing_m");
    let level = positive(spec.flight_level_m, 10.0, "flight_level_m");
    let p1 = positive(spec.p1, 0.5, "p1");
    let p2 = positive(spec.p2, 1.3, "p2");
    let w_max = positive(spec.w_max, 0.5, "w_max");
    let radius = positive(spec.corridor_radius_m, d / 4.0, "corridor_radius_m");
    if errors.len() > before {
        return None;
    }
    if w_max > 1.0 {
        errors.push(FieldError::new(
            "/params/w_max",
            format!("must be at most 1, got {w_max}"),
        ));
    }
    if d <= 4.0 * c {
        errors.push(FieldError::new(
            "/params/band_spacing_m",
            format!(
                "{d} m is too narrow for {c} m cells: it must exceed 4 cells ({} m) so that a corridor of at least one cell fits between bands",
                4.0 * c
            ),
        ));
    } else if radius < c || radius >= d / 2.0 - c {
        errors.push(FieldError::new(
            "/params/corridor_radius_m",
            format!(
                "{radius} m must be at least one cell ({c} m) and below D/2 minus a cell ({} m), or neighbouring bands' corridors touch",
                d / 2.0 - c
            ),
        ));
    }
    let top = map.max_elevation() + level;
    if top >= map.ceiling() {
        errors.push(FieldError::new(
            "/params/flight_level_m",
            format!(
                "the highest ground ({:.1} m) plus the flight level ({level} m) reaches the top of the grid ({:.1} m): add layers or lower the flight level",
                map.max_elevation(),
                map.ceiling()
            ),
        ));
    }
    let range = spec.angle_range_deg.unwrap_or([0.0, 360.0]);
    if !(range[0].is_finite() && range[1].is_finite())
        || range[0] >= range[1]
        || range[1] - range[0] > 360.0
    {
        errors.push(FieldError::new(
            "/params/angle_range_deg",
            format!(
                "must be [lo, hi] with lo < hi and hi − lo ≤ 360, got [{}, {}]",
                range[0], range[1]
            ),
        ));
    }
    let waypoint_tolerance_m = spec
        .waypoint_tolerance_m
        .unwrap_or_else(|| crate::export::waypoints::default_tolerance(c));
    if !(waypoint_tolerance_m.is_finite() && waypoint_tolerance_m >= 0.0) {
        errors.push(FieldError::new(
            "/params/waypoint_tolerance_m",
            format!("must be a non-negative number of metres, got {waypoint_tolerance_m}"),
        ));
    }
    let de_spec = spec.de.clone().unwrap_or_default();
    let population = de_spec.population.unwrap_or(20);
    let generations = de_spec.generations.unwrap_or(30);
    let f = de_spec.f.unwrap_or(0.8);
    let cr = de_spec.cr.unwrap_or(0.9);
    if population < 4 {
        errors.push(FieldError::new(
            "/params/de/population",
            format!("must be at least 4, got {population}"),
        ));
    }
    if generations < 1 {
        errors.push(FieldError::new(
            "/params/de/generations",
            "must be at least 1",
        ));
    }
    if (population as u128) * (generations as u128) > limits.max_evaluations as u128 {
        errors.push(FieldError::new(
            "/params/de",
            format!(
                "population × generations exceeds the limit of {} evaluations",
                limits.max_evaluations
            ),
        ));
    }
    if !(f.is_finite() && f > 0.0 && f <= 2.0) {
        errors.push(FieldError::new(
            "/params/de/f",
            format!("must be in (0, 2], got {f}"),
        ));
    }
    if !(cr.is_finite() && (0.0..=1.0).contains(&cr)) {
        errors.push(FieldError::new(
            "/params/de/cr",
            format!("must be in [0, 1], got {cr}"),
        ));
    }
    (errors.len() == before).then(|| Params {
        band_spacing_m: d,
        flight_level_m: level,
        p1,
        p2,
        corridor_radius_m: radius,
        w_max,
        angle_range_deg: range,
        de: crate::optimize::DeSettings {
            population: population as usize,
            generations: generations as usize,
            f,
            cr,
            seed: de_spec.seed.unwrap_or(1),
        },
        waypoint_tolerance_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat() -> serde_json::Value {
        serde_json::json!({
            "map": {"width": 20, "height": 15, "layers": 10, "cell_size_m": 10.0, "elevation_m": vec![5.0; 300]},
            "area": {"polygon": [[40, 40], [160, 40], [160, 110], [40, 110]]},
            "params": {"band_spacing_m": 50}
        })
    }

    fn errors_of(v: serde_json::Value) -> Vec<FieldError> {
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).expect("reads");
        req.parse(&Limits::default()).expect_err("invalid").0
    }

    fn pointer_of(v: serde_json::Value) -> String {
        errors_of(v)[0].pointer.clone()
    }

    #[test]
    fn a_valid_request_parses_with_the_papers_defaults() {
        let req: PlanRequest = from_json(&serde_json::to_vec(&flat()).unwrap()).unwrap();
        let p = req.parse(&Limits::default()).unwrap();
        assert_eq!(p.params.flight_level_m, 10.0);
        assert_eq!((p.params.p1, p.params.p2, p.params.w_max), (0.5, 1.3, 0.5));
        assert_eq!(p.params.corridor_radius_m, 12.5);
        assert_eq!(p.params.de.population, 20);
        assert_eq!(p.params.angle_range_deg, [0.0, 360.0]);
        assert_eq!(p.area.area(), 120.0 * 70.0);
    }

    #[test]
    fn each_bad_value_is_named_by_its_pointer() {
        let mut v = flat();
        v["map"]["elevation_m"] = serde_json::json!(vec![5.0; 299]);
        assert_eq!(pointer_of(v), "/map/elevation_m");
        let mut v = flat();
        v["area"]["polygon"] = serde_json::json!([[40, 40], [160, 40]]);
        assert_eq!(pointer_of(v), "/area/polygon");
        let mut v = flat();
        v["area"]["polygon"] = serde_json::json!([[40, 40], [160, 110], [160, 40], [40, 110]]);
        let e = &errors_of(v)[0];
        assert!(
            e.pointer == "/area/polygon" && e.message.contains("intersects itself"),
            "{e}"
        );
        let mut v = flat();
        v["area"]["polygon"][2] = serde_json::json!([260, 110]);
        assert_eq!(pointer_of(v), "/area/polygon/2");
        let mut v = flat();
        v["area"]["polygon"][1] = serde_json::json!([40, 40]);
        assert_eq!(pointer_of(v), "/area/polygon/1");
        let mut v = flat();
        v["params"]["band_spacing_m"] = serde_json::json!(0);
        assert_eq!(pointer_of(v), "/params/band_spacing_m");
        let mut v = flat();
        v["params"]["p2"] = serde_json::json!(-1);
        assert_eq!(pointer_of(v), "/params/p2");
        let mut v = flat();
        v["params"]["flight_level_m"] = serde_json::json!(95);
        assert_eq!(pointer_of(v), "/params/flight_level_m");
        let mut v = flat();
        v["params"]["corridor_radius_m"] = serde_json::json!(20);
        assert_eq!(pointer_of(v), "/params/corridor_radius_m");
        let mut v = flat();
        v["params"]["angle_range_deg"] = serde_json::json!([89, 1]);
        assert_eq!(pointer_of(v), "/params/angle_range_deg");
        let mut v = flat();
        v["params"]["de"] = serde_json::json!({"population": 3});
        assert_eq!(pointer_of(v), "/params/de/population");
        let mut v = flat();
        v["map"]["width"] = serde_json::json!(3000);
        v["map"]["height"] = serde_json::json!(3000);
        assert_eq!(pointer_of(v), "/map");
        let mut v = flat();
        v["area"] = serde_json::json!({"type": "Polygon", "coordinates": [[[0, 0], [0.001, 0], [0.001, 0.001], [0, 0]]]});
        assert_eq!(pointer_of(v), "/map/origin");
    }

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

    fn non_finite_at(body: &str) -> FieldError {
        match from_json::<PlanRequest>(body.as_bytes()) {
            Err(ReadError::Type(e)) => e,
            other => panic!("{body}: {other:?}"),
        }
    }

    #[test]
    fn nan_and_infinite_numbers_are_invalid_values_at_their_pointer() {
        // What Python's json.dumps writes for float('nan') and float('inf').
        let mut text = serde_json::to_string(&flat()).unwrap();
        text = text.replacen("5.0,5.0,5.0", "5.0,NaN,5.0", 1);
        let e = non_finite_at(&text);
        assert_eq!(e.pointer, "/map/elevation_m/1");
        assert!(
            e.message.contains("not a finite number (NaN)"),
            "{}",
            e.message
        );

        let e = non_finite_at(r#"{"map": {}, "area": {}, "params": {"p1": Infinity}}"#);
        assert_eq!(e.pointer, "/params/p1");
        assert!(e.message.contains("(Infinity)"), "{}", e.message);
        let e = non_finite_at(r#"{"map": {}, "area": {"polygon": [[0, 0], [1, -Infinity]]}}"#);
        assert_eq!(e.pointer, "/area/polygon/1/1");
        // 1e999 is valid JSON text but no f64: the same class of error.
        let e = non_finite_at(r#"{"map": {"cell_size_m": 1e999}, "area": {}}"#);
        assert_eq!(e.pointer, "/map/cell_size_m");
        assert!(e.message.contains("1e999 overflows"), "{}", e.message);
        // Keys with escapes and pointer characters are escaped per RFC 6901.
        let e = non_finite_at(r#"{"map": {}, "a\/b~c": NaN}"#);
        assert_eq!(e.pointer, "/a~1b~0c");
        // The first of several.
        let e = non_finite_at(r#"{"map": {"datum_m": -Infinity}, "area": {"x": NaN}}"#);
        assert_eq!(e.pointer, "/map/datum_m");
    }

    #[test]
    fn nan_inside_strings_or_in_broken_json_is_not_a_number_error() {
        // "NaN" as a string is an ordinary type error at its field.
        let e = non_finite_at(r#"{"map": {"cell_size_m": "NaN"}, "area": {}}"#);
        assert_eq!(e.pointer, "/map/cell_size_m");
        assert!(e.message.contains("invalid type"), "{}", e.message);
        // Otherwise malformed bodies stay malformed, whatever they contain.
        for body in [
            r#"{"map": NaN"#,
            r#"{"map": NaN,, "area": {}}"#,
            r#"{"map": Nonsense}"#,
            r#"{"map": NaNa}"#,
            r#"[NaN] trailing"#,
        ] {
            assert!(
                matches!(
                    from_json::<PlanRequest>(body.as_bytes()),
                    Err(ReadError::Syntax(_))
                ),
                "{body}"
            );
        }
        // Deep nesting is refused without exhausting the stack.
        let deep = format!("{}NaN{}", "[".repeat(100_000), "]".repeat(100_000));
        assert!(matches!(
            from_json::<serde_json::Value>(deep.as_bytes()),
            Err(ReadError::Syntax(_))
        ));
    }

    #[test]
    fn a_geojson_area_is_converted_with_the_origin() {
        let mut v = flat();
        v["map"]["origin"] = serde_json::json!({"lat": 40.0, "lon": -3.0});
        let o = GeoOrigin {
            lat: 40.0,
            lon: -3.0,
        };
        let ring: Vec<Vec<f64>> = [
            [40.0, 40.0],
            [160.0, 40.0],
            [160.0, 110.0],
            [40.0, 110.0],
            [40.0, 40.0],
        ]
        .iter()
        .map(|p| o.to_lon_lat(p[0], p[1]).to_vec())
        .collect();
        v["area"] = serde_json::json!({"type": "Polygon", "coordinates": [ring]});
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        let p = req.parse(&Limits::default()).unwrap();
        assert!((p.area.area() - 8400.0).abs() < 1e-3, "{}", p.area.area());
    }
}
