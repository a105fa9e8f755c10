//! Replanning in flight (the paper's fourth contribution): a new path from where the
//! UAV is, around obstacles that appeared, along the rest of the zigzag.
//!
//! No DE runs: the band angle is the plan's. The old path is kept where nothing
//! changed; FM² runs only on the stretch of corridor between a point of the old path
//! a margin before the first column the new obstacles change (or the UAV, when that
//! is nearer) and one a margin past the last (the rejoin point), with the wave
//! stopped as soon as it reaches the start. A job held by the service also keeps its
//! parsed map and what else a replan needs ([`HeldPlan`]), so that a replan naming
//! it recomputes nothing else.
//!
//! The steps, in order, one module each: `request` checks every field into an input
//! (the map with the new obstacles, where the UAV is along the zigzag); `old_path`
//! finds the old path from the UAV on; `span` finds the columns the obstacles change
//! and the stretch of the old path around them; `local` runs FM² on that stretch;
//! `splice` joins the old path's ends to the new stretch; `report` builds the answer.

mod along;
mod around;
mod detour;
mod held;
mod infeasible;
mod local;
mod missed;
mod near;
mod no_fly;
mod obstacles;
mod old_path;
mod report;
mod request;
mod span;
mod splice;

use std::time::Instant;

use crate::control::{Control, Stage};
use crate::plan::{self, PlanError, PlanResult};
use crate::request::{FieldError, InvalidRequest, Limits};
use held::Held;

pub use around::DetourWindow;
pub use detour::{DetourStretch, Way};
pub use held::{HeldPlan, UnbuiltHeldPlan};
pub use missed::DetourReport;
pub use report::{ReplanChanges, ReplanResult};
pub use request::{NewObstacle, PositionSpec, ReplanRequest};

/// The zigzag's arcs are drawn with points this many metres apart, as the plan
/// draws them, so that the held plan's path follows the same polyline.
const ARC_STEP_M: f64 = 2.0;

/// Replan. `held` is the held job's result when `plan_id` named one (see
/// [`replan_held`] for a job held with its [`HeldPlan`]).
pub fn replan(
    req: &ReplanRequest,
    limits: &Limits,
    control: &Control,
    held: Option<&PlanResult>,
) -> Result<ReplanResult, PlanError> {
    replan_with(
        req,
        limits,
        control,
        held.map_or(Held::Nothing, Held::Result),
    )
}

/// Replan against a held job: the request's map, area, parameters and α must be
/// the job's.
pub fn replan_held(
    req: &ReplanRequest,
    limits: &Limits,
    control: &Control,
    held: &HeldPlan,
) -> Result<ReplanResult, PlanError> {
    replan_with(req, limits, control, Held::Plan(held))
}

/// Every invalid field of `req`, as a replan of no held plan finds them (none when
/// all are valid): for reporting them together with a `plan_id` that is no job id.
pub fn invalid_fields(req: &ReplanRequest, limits: &Limits) -> Vec<FieldError> {
    match request::parse(req, limits, Held::Nothing) {
        Ok(_) => Vec::new(),
        Err(InvalidRequest(errors)) => errors,
    }
}

/// The steps of a replan, in order.
fn replan_with(
    req: &ReplanRequest,
    limits: &Limits,
    control: &Control,
    held: Held<'_>,
) -> Result<ReplanResult, PlanError> {
    let start = Instant::now();
    control.report(Stage::Validate, 0.0);
    let input = request::parse(req, limits, held)?;
    let validate = ms(start);
    control.checkpoint()?;
    let settings = plan::fm2_settings(&input.mission.params, limits);

    let t = Instant::now();
    let old = old_path::find(&input, held, &settings, control)?;
    let old_path = ms(t);
    control.checkpoint()?;

    let changed = span::changed_columns(&input);
    let t = Instant::now();
    control.report(Stage::Arrival, 0.0);
    let new = match changed {
        None => splice::unchanged(&input, &old),
        Some(changed) if input.overfly.is_none() && input.no_fly.is_empty() => {
            // Without allow_overfly, the corridor's FM² as before wherever it finds a
            // way; the detours where it finds none.
            let span = span::find(&input, &old, &changed);
            match local::solve(&input, &span, &changed, &settings, control) {
                Ok(head) => splice::join(&input, &old, &span, head),
                Err(e @ PlanError::Infeasible(_)) => {
                    let tried = Some((span, Err(e)));
                    detour::plan(&input, &old, &changed, &settings, control, tried)?
                }
                Err(e) => return Err(e),
            }
        }
        Some(changed) => detour::plan(&input, &old, &changed, &settings, control, None)?,
    };
    let mut new = new;
    let detour = missed::account(&input, &old, &mut new, control)?;
    // Never inside a no-fly zone, checked exactly on the path flown.
    no_fly::check_path(&input.no_fly, &new.points, around::reach_limit(&input))?;
    let clock = report::Clock {
        start,
        validate,
        old_path,
        fm2: ms(t),
    };
    Ok(report::build(
        &input, held, &old, new, detour, clock, control,
    )?)
}

use crate::control::elapsed_ms as ms;
