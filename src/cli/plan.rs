//! `fm2cover plan`: one mission planned offline, on the service's code path.

use std::path::Path;
use std::process::ExitCode;

use super::io::{bad_input, read_with, report, write_out};
use crate::control::Control;
use crate::export::format::Layout;
use crate::export::mission::MissionOptions;
use crate::export::{self, Format};
use crate::plan::{self, PlanResult};
use crate::request::{read_request, Limits, PlanRequest};

/// Plan the request at `path` (`-`: standard input) and write the result in
/// `format` to `out` or standard output.
pub fn run(path: &Path, format: Format, mission: &MissionOptions, out: Option<&Path>) -> ExitCode {
    let request = match read_with(path, read_request) {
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
