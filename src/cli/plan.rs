//! `fm2cover plan`: one mission planned offline, on the service's code path.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::io::{bad_input, read_with, report, write_out};
use crate::control::Control;
use crate::export::format::Layout;
use crate::export::mission::MissionOptions;
use crate::export::{self, Format};
use crate::plan::{self, PlanResult};
use crate::request::{read_request, Limits, PlanRequest};

/// What to plan: a request body, or a DEM file with an area and settings.
pub enum Input {
    /// `--request FILE`.
    Request(PathBuf),
    /// `--dem FILE --area FILE [--params FILE]`.
    Dem {
        /// The GeoTIFF or .hgt.
        dem: PathBuf,
        /// The GeoJSON area.
        area: PathBuf,
        /// The `params` object.
        params: Option<PathBuf>,
    },
}

/// Plan the input (a request at a path, `-`: standard input, or a DEM and an area)
/// and write the result in `format` to `out` or standard output.
pub fn run(
    input: &Input,
    format: Format,
    mission: &MissionOptions,
    out: Option<&Path>,
) -> ExitCode {
    let request = match input {
        Input::Request(path) => read_with(path, read_request),
        Input::Dem { dem, area, params } => super::dem::request(dem, area, params.as_deref()),
    };
    let request = match request {
        Ok(r) => r,
        Err(e) => return bad_input(e),
    };
    let result = match plan_request(&request) {
        Ok(r) => r,
        Err(e) => return report(&e),
    };
    tracing::info!(
        alpha_deg = result.alpha_deg,
        cost_m = result.cost_m,
        path_points = result.path.len(),
        total_ms = result.timings_ms.total,
        "planned"
    );
    match export::render(&result, format, mission, Layout::Pretty, &Control::new()) {
        Ok(rendered) => write_out(rendered.bytes, out),
        Err(e) => bad_input(e),
    }
}

/// The plan of `request` under the default limits, its progress logged at debug.
fn plan_request(request: &PlanRequest) -> Result<PlanResult, plan::PlanError> {
    let control = Control::new().with_progress(|stage, fraction| {
        tracing::debug!(?stage, fraction, "progress");
    });
    plan::plan_request(request, &Limits::default(), &control)
}
