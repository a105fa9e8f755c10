//! The plan a replan starts from: what a held job keeps for its replans, and the
//! check that a request replans that plan and not another.

use std::sync::Arc;
use std::time::Instant;

use super::along::Along;
use super::request::ReplanRequest;
use super::{ms, ARC_STEP_M};
use crate::control::{Cancelled, Control};
use crate::coverage;
use crate::plan::PlanResult;
use crate::request::{FieldError, Mission, ParamsSpec, PlanRequest};

/// A finished plan kept for replanning: besides its result, what a replan of it
/// reuses instead of recomputing (the parsed map, the zigzag, where the old path
/// runs along it, and the footprints of the old path's chunks). Built when a job
/// ends, before it shows as succeeded, if its [`estimate`](Self::estimate) fits.
#[derive(Debug)]
pub struct HeldPlan {
    pub(super) request: PlanRequest,
    pub(super) mission: Mission,
    pub(super) result: Arc<PlanResult>,
    pub(super) zigzag: coverage::Zigzag,
    /// The zigzag's flown polyline.
    pub(super) line: Vec<[f64; 2]>,
    /// Arc length along `line` of each point of the result's path.
    pub(super) params: Vec<f64>,
    pub(super) footprints: coverage::SuffixFootprints,
    build_ms: f64,
}

/// A held plan before its footprints: the cheap part (the zigzag, where the path runs
/// along it), enough to [`estimate`](Self::estimate) what the whole will hold.
#[derive(Debug)]
pub struct UnbuiltHeldPlan {
    request: PlanRequest,
    mission: Mission,
    result: Arc<PlanResult>,
    zigzag: coverage::Zigzag,
    line: Vec<[f64; 2]>,
    params: Vec<f64>,
    /// The path in the plane, what the footprints are measured from.
    xy: Vec<[f64; 2]>,
    started: Instant,
}

impl UnbuiltHeldPlan {
    /// The most [`HeldPlan::bytes`] the built plan can hold: what is built so far,
    /// and the footprints' bound ([`coverage::SuffixFootprints::estimate`]).
    pub fn estimate(&self) -> usize {
        let half_width = self.mission.params.band_spacing_m / 2.0;
        let footprints = coverage::SuffixFootprints::estimate(
            self.mission.area.vertices(),
            &self.xy,
            half_width,
        );
        fixed_bytes(&self.request, &self.mission)
            + 16 * self.line.len()
            + 8 * self.params.len()
            + 16 * footprints
    }

    /// Build the footprints (the long part), with a checkpoint of `control` at
    /// every chunk.
    pub fn build(self, control: &Control) -> Result<HeldPlan, Cancelled> {
        let p = &self.mission.params;
        let footprints = coverage::SuffixFootprints::new(
            self.mission.area.vertices(),
            &self.xy,
            p.band_spacing_m / 2.0,
            control,
        )?;
        Ok(HeldPlan {
            build_ms: ms(self.started),
            request: self.request,
            mission: self.mission,
            result: self.result,
            zigzag: self.zigzag,
            line: self.line,
            params: self.params,
            footprints,
        })
    }
}

impl HeldPlan {
    /// The cheap part of keeping `result`, planned from `request` (already parsed
    /// into `mission`): [`UnbuiltHeldPlan::estimate`] then says whether to
    /// [`build`](UnbuiltHeldPlan::build) the rest.
    pub fn prepare(
        request: PlanRequest,
        mission: Mission,
        result: Arc<PlanResult>,
    ) -> UnbuiltHeldPlan {
        let started = Instant::now();
        let p = &mission.params;
        let (zigzag, _) = crate::plan::transit::flown_zigzag(
            mission.area.vertices(),
            result.alpha_deg,
            p.band_spacing_m,
            p.home,
        );
        let line = zigzag.polyline(ARC_STEP_M);
        let params = Along::new(&line).project_path(&result.path);
        let xy = result.path.iter().map(|q| [q[0], q[1]]).collect();
        UnbuiltHeldPlan {
            request,
            mission,
            result,
            zigzag,
            line,
            params,
            xy,
            started,
        }
    }

    /// Keep `result` whatever it costs ([`prepare`](Self::prepare), then build).
    pub fn new(
        request: PlanRequest,
        mission: Mission,
        result: Arc<PlanResult>,
        control: &Control,
    ) -> Result<Self, Cancelled> {
        Self::prepare(request, mission, result).build(control)
    }

    /// Time it took to build what a replan reuses (ms).
    pub fn build_ms(&self) -> f64 {
        self.build_ms
    }

    /// Memory held beyond the result (bytes, estimated): the map's columns (~24 bytes
    /// each, as in the limits), the request's own grid, the zigzag, the arc lengths
    /// and the footprints.
    pub fn bytes(&self) -> usize {
        fixed_bytes(&self.request, &self.mission)
            + 16 * self.line.len()
            + 8 * self.params.len()
            + 16 * self.footprints.vertices()
    }
}

/// What a held plan holds whatever its path: the map's columns, the request's grid,
/// and a kilobyte for the rest.
fn fixed_bytes(request: &PlanRequest, mission: &Mission) -> usize {
    let map = &mission.map;
    let spec = &request.map;
    let request_grid = spec.elevation_m.as_ref().map_or(0, |e| 8 * e.len())
        + spec.esri_ascii.as_ref().map_or(0, String::len);
    24 * map.width() * map.height() + request_grid + 1024
}

/// The old plan a replan starts from.
#[derive(Debug, Clone, Copy)]
pub(super) enum Held<'a> {
    /// Nothing held: the old path is an FM² of the rest of the zigzag on the old map.
    Nothing,
    /// Only a plan's result (the command line's `--plan`): its path is reused.
    Result(&'a PlanResult),
    /// A held job: its path and everything in [`HeldPlan`] are reused.
    Plan(&'a HeldPlan),
}

impl<'a> Held<'a> {
    /// The held plan's result, if any.
    pub fn result(self) -> Option<&'a PlanResult> {
        match self {
            Held::Nothing => None,
            Held::Result(r) => Some(r),
            Held::Plan(h) => Some(&h.result),
        }
    }
}

/// How far the request's α may be from the held plan's (degrees): a decimal
/// rendering of it, not another angle.
const ALPHA_MATCH_DEG: f64 = 1e-9;

/// The request's map, area and parameters against the held job's, and its α
/// against the held plan's (when α is a number at all: `alpha_ok`), pushing an error
/// for each that differs: a replan of another plan would splice two paths that do not
/// meet. A held plan without a path is an error too.
pub(super) fn check_held(
    req: &ReplanRequest,
    held: Held<'_>,
    alpha_ok: bool,
    errors: &mut Vec<FieldError>,
) {
    if req.old_path.is_some() && req.plan_id.is_some() {
        errors.push(FieldError::new(
            "/old_path",
            "give plan_id or old_path, not both",
        ));
    }
    let Some(result) = held.result() else {
        return;
    };
    if let Held::Plan(h) = held {
        let r = &h.request;
        // allow_overfly is the replan's own: the plan ignores it.
        let same_params = ParamsSpec {
            allow_overfly: None,
            ..r.params.clone()
        } == ParamsSpec {
            allow_overfly: None,
            ..req.params.clone()
        };
        for (pointer, same) in [
            ("/map", r.map == req.map),
            ("/area", r.area == req.area),
            ("/params", same_params),
        ] {
            if !same {
                errors.push(FieldError::new(
                    pointer,
                    "differs from the held plan's (plan_id): send the request the plan was made from",
                ));
            }
        }
    }
    if alpha_ok && (result.alpha_deg - req.alpha_deg).abs() > ALPHA_MATCH_DEG {
        errors.push(FieldError::new(
            "/alpha_deg",
            format!(
                "{}° is not the held plan's α ({}°)",
                req.alpha_deg, result.alpha_deg
            ),
        ));
    }
    if result.path.is_empty() {
        errors.push(no_held_path());
    }
}

/// The error for a held plan that has no path to replan.
pub(super) fn no_held_path() -> FieldError {
    FieldError::new("/plan_id", "the held plan has no path")
}
