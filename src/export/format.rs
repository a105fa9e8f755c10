//! The formats a result is written in, and writing a result in one of them: the one
//! list behind the command line's `--format` and the API's `?format=`.

use serde::Serialize;

use super::mission::MissionOptions;
use super::{kml, qgc, wpl, ExportError, POLL_EVERY};
use crate::control::Control;
use crate::plan::{PlanResult, ZigzagResult};
use crate::replan::ReplanResult;

/// A format a result can be written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// The result body of DESIGN §2 (`application/json`).
    Json,
    /// An RFC 7946 FeatureCollection (`application/geo+json`; needs `map.origin`).
    GeoJson,
    /// A QGroundControl mission (`.plan`, JSON; needs `map.origin`).
    Qgc,
    /// `QGC WPL 110` text, as Mission Planner reads it (`.waypoints`; needs `map.origin`).
    Wpl,
    /// KML 2.2 for Google Earth (needs `map.origin`).
    Kml,
    /// A fleet plan's `.plan`, WPL and KML of every sortie in one zip.
    Zip,
}

/// The media type of GeoJSON (RFC 7946 §12).
pub const GEO_JSON: &str = "application/geo+json";

impl Format {
    /// Every format, in the order of [`Format::NAMES`].
    pub const ALL: [Self; 6] = [
        Self::Json,
        Self::GeoJson,
        Self::Qgc,
        Self::Wpl,
        Self::Kml,
        Self::Zip,
    ];

    /// The formats' names, as `--format` and `?format=` take them.
    pub const NAMES: &'static [&'static str] = &["json", "geojson", "qgc", "wpl", "kml", "zip"];

    /// The format's name (`json`, `geojson`, `qgc`, `wpl`, `kml`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Json => "json",
            Self::GeoJson => "geojson",
            Self::Qgc => "qgc",
            Self::Wpl => "wpl",
            Self::Kml => "kml",
            Self::Zip => "zip",
        }
    }

    /// The format called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// What the format is, in a few words (the command line's help).
    pub fn describe(self) -> &'static str {
        match self {
            Self::Json => "The result body of DESIGN §2",
            Self::GeoJson => "RFC 7946 FeatureCollection (needs map.origin)",
            Self::Qgc => "QGroundControl .plan (needs map.origin)",
            Self::Wpl => "QGC WPL 110 text, as Mission Planner reads it (needs map.origin)",
            Self::Kml => "KML 2.2 (needs map.origin)",
            Self::Zip => "A fleet plan's mission files, every sortie's (needs map.origin)",
        }
    }

    /// The media type of the written result.
    pub fn media_type(self) -> &'static str {
        match self {
            Self::Json | Self::Qgc => "application/json",
            Self::GeoJson => GEO_JSON,
            Self::Wpl => "text/plain; charset=utf-8",
            Self::Kml => "application/vnd.google-earth.kml+xml",
            Self::Zip => "application/zip",
        }
    }

    /// The format a media type asks for: the formats whose media type is theirs alone
    /// (`application/json` is the result body, not a QGC file; plain text is no WPL).
    pub fn from_media_type(media: &str) -> Option<Self> {
        match media {
            "application/json" => Some(Self::Json),
            GEO_JSON => Some(Self::GeoJson),
            "application/vnd.google-earth.kml+xml" => Some(Self::Kml),
            _ => None,
        }
    }

    /// The name a mission file is offered under as a download; `None` for the
    /// result body and GeoJSON, which are answered inline.
    pub fn file_name(self) -> Option<&'static str> {
        match self {
            Self::Json | Self::GeoJson => None,
            Self::Qgc => Some("fm2cover.plan"),
            Self::Wpl => Some("fm2cover.waypoints"),
            Self::Kml => Some("fm2cover.kml"),
            Self::Zip => Some("fm2cover-fleet.zip"),
        }
    }
}

/// How the JSON formats (the result body and GeoJSON) are laid out: compact on the
/// wire, indented for a person reading a file. A QGC `.plan` is always indented.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// No whitespace.
    Compact,
    /// Two-space indentation.
    Pretty,
}

/// A result written in a format.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rendered {
    /// The text.
    pub bytes: Vec<u8>,
    /// Its media type.
    pub media_type: &'static str,
    /// The name to offer it under as a download, for mission files.
    pub file_name: Option<&'static str>,
}

/// Why a result could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The format does not fit the result (no origin, no path).
    #[error(transparent)]
    Export(#[from] ExportError),
    /// JSON serialisation failed (a bug: the result types serialise).
    #[error("{what} serialisation: {source}")]
    Serialise {
        /// What was being written.
        what: &'static str,
        /// The serialiser's error.
        source: serde_json::Error,
    },
}

/// A result that can be written in every [`Format`]: a plan, a zigzag or a replan.
pub trait Exportable: Serialize {
    /// As an RFC 7946 FeatureCollection.
    fn geojson(&self) -> Result<::geojson::FeatureCollection, ExportError>;
    /// The plan with a path, for mission files; `None` for a zigzag-only answer.
    fn with_path(&self) -> Option<&PlanResult>;
}

impl Exportable for PlanResult {
    fn geojson(&self) -> Result<::geojson::FeatureCollection, ExportError> {
        super::plan_geojson(self)
    }
    fn with_path(&self) -> Option<&PlanResult> {
        Some(self)
    }
}

impl Exportable for ZigzagResult {
    fn geojson(&self) -> Result<::geojson::FeatureCollection, ExportError> {
        super::zigzag_geojson(self)
    }
    fn with_path(&self) -> Option<&PlanResult> {
        None
    }
}

impl Exportable for ReplanResult {
    fn geojson(&self) -> Result<::geojson::FeatureCollection, ExportError> {
        super::plan_geojson(&self.plan)
    }
    fn with_path(&self) -> Option<&PlanResult> {
        Some(&self.plan)
    }
}

/// `result` in `format`; mission files (qgc, wpl) take `mission`'s altitude frame
/// and autopilot.
pub fn render<R: Exportable>(
    result: &R,
    format: Format,
    mission: &MissionOptions,
    layout: Layout,
    control: &Control,
) -> Result<Rendered, RenderError> {
    control.checkpoint().map_err(|_| ExportError::Cancelled)?;
    let with_path = || result.with_path().ok_or(ExportError::NoPath);
    if let Some(one) = fleet_sortie(result.with_path(), format, mission)? {
        let plain = MissionOptions {
            vehicle: None,
            sortie: None,
            ..*mission
        };
        return render(&one, format, &plain, layout, control);
    }
    let bytes = match format {
        Format::Json => json(result, layout, "result", control)?,
        Format::GeoJson => match result.with_path() {
            Some(r) if mission.footprints => json(
                &super::geojson::plan_geojson_with(r, true)?,
                layout,
                "GeoJSON",
                control,
            )?,
            _ => json(&result.geojson()?, layout, "GeoJSON", control)?,
        },
        Format::Qgc if mission.survey => {
            let r = with_path()?;
            json(
                &super::qgc_survey::qgc_survey_plan(r, &r.waypoints, mission)?,
                Layout::Pretty,
                ".plan",
                control,
            )?
        }
        Format::Qgc => {
            let r = with_path()?;
            json(
                &qgc::qgc_plan(r, &r.waypoints, mission)?,
                Layout::Pretty,
                ".plan",
                control,
            )?
        }
        Format::Wpl => {
            let r = with_path()?;
            wpl::wpl(r, &r.waypoints, mission, control)?.into_bytes()
        }
        Format::Kml => kml::kml(with_path()?, control)?.into_bytes(),
        Format::Zip => super::fleet::zip(with_path()?, mission, control)?,
    };
    Ok(Rendered {
        bytes,
        media_type: format.media_type(),
        file_name: format.file_name(),
    })
}

/// With `?vehicle=` a fleet plan's sortie as a plan of its own; a fleet plan's
/// mission files need one (the joined survey paths are no mission).
fn fleet_sortie(
    plan: Option<&PlanResult>,
    format: Format,
    mission: &MissionOptions,
) -> Result<Option<PlanResult>, ExportError> {
    let Some(plan) = plan else { return Ok(None) };
    match mission.vehicle {
        Some(v) => super::fleet::sortie_result(plan, v, mission.sortie.unwrap_or(1)).map(Some),
        None if plan.fleet.is_some() && matches!(format, Format::Qgc | Format::Wpl | Format::Kml) => {
            Err(ExportError::NoSortie(
                "a fleet plan's mission files are per sortie: add vehicle= and sortie=, or ask for format=zip".into(),
            ))
        }
        None => Ok(None),
    }
}

/// `value` as JSON, polling `control` every [`POLL_EVERY`] KiB written.
fn json<T: Serialize + ?Sized>(
    value: &T,
    layout: Layout,
    what: &'static str,
    control: &Control,
) -> Result<Vec<u8>, RenderError> {
    let mut out = Polled {
        bytes: Vec::new(),
        control,
        unpolled: 0,
    };
    let written = match layout {
        Layout::Compact => serde_json::to_writer(&mut out, value),
        Layout::Pretty => serde_json::to_writer_pretty(&mut out, value),
    };
    match written {
        Ok(()) => Ok(out.bytes),
        Err(_) if control.is_cancelled() => Err(ExportError::Cancelled.into()),
        Err(source) => Err(RenderError::Serialise { what, source }),
    }
}

/// A byte buffer that fails its writes once `control` is cancelled, so that the
/// serialiser stops within [`POLL_EVERY`] KiB.
struct Polled<'a> {
    bytes: Vec<u8>,
    control: &'a Control,
    unpolled: usize,
}

impl std::io::Write for Polled<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.unpolled += buf.len();
        if self.unpolled >= POLL_EVERY << 10 {
            self.unpolled = 0;
            if self.control.checkpoint().is_err() {
                return Err(std::io::Error::other("cancelled"));
            }
        }
        self.bytes.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_stops_within_its_poll_interval_once_cancelled() {
        // About 20 MB of JSON: past the first poll, the cancelled control stops it.
        let big: Vec<f64> = (0..1_000_000).map(|i| f64::from(i) * 1.000_000_1).collect();
        let cancelled = Control::new();
        cancelled.cancel();
        let stopped = json(&big, Layout::Compact, "test", &cancelled);
        assert!(matches!(
            stopped,
            Err(RenderError::Export(ExportError::Cancelled))
        ));
        let whole = json(&big, Layout::Compact, "test", &Control::new()).unwrap();
        assert!(whole.len() > 2 * (POLL_EVERY << 10), "{}", whole.len());
        assert!(
            whole == serde_json::to_vec(&big).unwrap(),
            "not serde_json's own bytes"
        );
    }

    #[test]
    fn names_and_media_types_go_both_ways() {
        assert_eq!(Format::ALL.map(Format::name).as_slice(), Format::NAMES);
        for f in Format::ALL {
            assert_eq!(Format::from_name(f.name()), Some(f));
        }
        assert_eq!(Format::from_name("plan"), None);
        for f in [Format::Json, Format::GeoJson, Format::Kml] {
            assert_eq!(Format::from_media_type(f.media_type()), Some(f));
        }
        assert_eq!(Format::from_media_type("text/plain"), None);
    }
}
