//! `fm2cover replan`: a new path from the UAV's position around new obstacles.

use std::path::Path;
use std::process::ExitCode;

use super::io::{bad_input, read_json, report, write_out};
use crate::control::Control;
use crate::export::format::Layout;
use crate::export::mission::MissionOptions;
use crate::export::{self, Format};
use crate::plan::PlanResult;
use crate::replan::{replan, ReplanRequest};
use crate::request::Limits;

/// Replan the request at `path` (`-`: standard input), reusing the path of the
/// result at `plan_file` when given, and write the result in `format` to `out` or
/// standard output.
pub fn run(path: &Path, plan_file: Option<&Path>, format: Format, out: Option<&Path>) -> ExitCode {
    let request: ReplanRequest = match read_json(path) {
        Ok(r) => r,
        Err(e) => return bad_input(e),
    };
    let held: Option<PlanResult> = match plan_file.map(read_json) {
        None => None,
        Some(Ok(r)) => Some(r),
        Some(Err(e)) => return bad_input(format!("--plan: {e}")),
    };
    let result = match replan(&request, &Limits::default(), &Control::new(), held.as_ref()) {
        Ok(r) => r,
        Err(e) => return report(&e),
    };
    tracing::info!(
        added_length_m = result.changes.added_length_m,
        total_ms = result.plan.timings_ms.total,
        "replanned"
    );
    match export::render(
        &result,
        format,
        &MissionOptions::default(),
        Layout::Pretty,
        &Control::new(),
    ) {
        Ok(rendered) => write_out(rendered.bytes, out),
        Err(e) => bad_input(e),
    }
}
