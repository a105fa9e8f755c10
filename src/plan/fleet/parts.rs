//! A fleet plan in parts, for a job store that runs each vehicle's share as a job
//! of its own on any replica: [`split`] (the fleet's angle search and the split of
//! its bands), [`plan_part`] (one vehicle's share as sorties) and [`assemble`] (the
//! separation and the fleet's result). Run one after another in one process they
//! give [`super::plan_fleet`]'s result, value for value; a part and its outcome are
//! data (serde), so they can cross replicas.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::control::Control;
use crate::request::fleet::Fleet;
use crate::request::{Limits, Mission};

use super::super::{angle, CoverageReport, PlanError, PlanResult, Timings, ZigzagResult};
use super::sorties::{self, PlannedSortie, ShareBands};
use super::split::{self, Layout, Share, Split};

/// The fleet's angle and split, before any share is planned.
#[derive(Debug, Clone)]
pub struct FleetSplit {
    /// The fleet's angle search and zigzag at α (copied into each sortie's plan).
    pub base: ZigzagResult,
    /// The shares at α.
    pub split: Split,
    /// Each share's bands in flight order, in `split.shares`' order.
    pub bands: Vec<ShareBands>,
    /// When the plan began, for `timings_ms.total`.
    pub started: Instant,
}

/// One vehicle's share, as a job of its own plans it: data only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// The vehicle (index into the fleet).
    pub vehicle: usize,
    /// Its bands in flight order, each flown from start to end.
    pub bands: Vec<crate::coverage::Band>,
    /// Its first band's direction of flight.
    pub heading: [f64; 2],
    /// The order of the fleet zigzag's bands it flies in.
    pub order: crate::coverage::FlightOrder,
    /// The fleet's angle search, copied into each sortie's plan.
    pub base: ZigzagResult,
}

/// A planned sortie as data (see [`PlannedSortie`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartSortie {
    /// The complete mission.
    pub plan: PlanResult,
    /// Its length (m).
    pub length_m: f64,
    /// Where the next sortie resumes, when this one ends mid-band.
    pub resume_at: Option<[f64; 2]>,
    /// The share's bands (0-based) it flies.
    pub bands: [usize; 2],
}

/// What a part's job gives: the vehicle's sorties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartResult {
    /// The vehicle (index into the fleet).
    pub vehicle: usize,
    /// Its sorties in flight order.
    pub sorties: Vec<PartSortie>,
}

impl PartResult {
    fn new(vehicle: usize, sorties: Vec<PlannedSortie>) -> Self {
        let sorties = sorties
            .into_iter()
            .map(|s| PartSortie {
                plan: s.plan,
                length_m: s.length_m,
                resume_at: s.resume_at,
                bands: s.bands,
            })
            .collect();
        Self { vehicle, sorties }
    }

    fn planned(self) -> Vec<PlannedSortie> {
        self.sorties
            .into_iter()
            .map(|s| PlannedSortie {
                plan: s.plan,
                length_m: s.length_m,
                resume_at: s.resume_at,
                bands: s.bands,
            })
            .collect()
    }
}

impl FleetSplit {
    /// The parts to plan, one per share, in band order.
    pub fn parts(&self) -> Vec<Part> {
        self.split
            .shares
            .iter()
            .zip(&self.bands)
            .map(|(share, b)| Part {
                vehicle: share.vehicle,
                bands: b.bands.clone(),
                heading: b.heading,
                order: b.order,
                base: self.base.clone(),
            })
            .collect()
    }
}

/// The fleet's angle (DE and the scan on the longest vehicle's mission) and the
/// split of its bands, as [`super::plan_fleet`] finds them.
pub fn split(mission: &Mission, fleet: &Fleet, control: &Control) -> Result<FleetSplit, PlanError> {
    let started = Instant::now();
    let p = &mission.params;
    let (polygon, d) = (mission.area.vertices(), p.band_spacing_m);
    let vehicles = &fleet.vehicles;
    let objective = |a: f64| split::longest_s(polygon, a, d, vehicles);
    let breaks = crate::coverage::breakpoints(polygon, d);
    let budget = angle::scan_budget(polygon.len());
    let found = angle::search_with(objective, &breaks, budget, p, control)?;
    let layout = Layout::new(polygon, found.alpha_deg, d);
    let split = layout.as_ref().and_then(|l| split::split(l, vehicles));
    let (Some(layout), Some(split)) = (layout, split) else {
        return Err(PlanError::from(crate::fm2::Fm2Error::EmptyZigzag));
    };
    let whole = &layout.zigzags[0];
    let base = ZigzagResult {
        alpha_deg: found.alpha_deg,
        cost_m: whole.cost_m,
        zigzag: whole.polyline(super::super::ARC_STEP_M),
        bands: whole.bands.clone(),
        band_spacing_m: d,
        de: found.de.clone(),
        optimum: found.optimum,
        coverage: CoverageReport {
            area_m2: mission.area.area(),
            covered_fraction: 0.0,
            zigzag_outside_m: 0.0,
        },
        area: polygon.to_vec(),
        origin: mission.map.origin().copied(),
        flight_order: None,
        mission_estimate_m: None,
        timings_ms: Timings {
            de: found.de_ms,
            optimum: found.optimum_ms,
            ..Timings::default()
        },
    };
    let bands = split
        .shares
        .iter()
        .map(|s: &Share| {
            let (bands, heading) = layout.flown(s.first, s.last, s.order);
            ShareBands {
                bands,
                heading,
                order: s.order,
            }
        })
        .collect();
    Ok(FleetSplit {
        base,
        split,
        bands,
        started,
    })
}

/// One vehicle's share planned as sorties ([`sorties::plan_share`]).
pub fn plan_part(
    mission: &Mission,
    fleet: &Fleet,
    part: &Part,
    limits: &Limits,
    control: &Control,
) -> Result<PartResult, PlanError> {
    let vehicle = fleet.vehicles.get(part.vehicle).ok_or_else(|| {
        PlanError::Invalid(crate::request::InvalidRequest(vec![
            crate::request::FieldError::new(
                "/fleet",
                format!("no vehicle {} in the fleet", part.vehicle + 1),
            ),
        ]))
    })?;
    let bands = ShareBands {
        bands: part.bands.clone(),
        heading: part.heading,
        order: part.order,
    };
    let planned = sorties::plan_share(
        mission,
        vehicle,
        fleet.reserve_fraction,
        &bands,
        &part.base,
        limits,
        control,
    )?;
    Ok(PartResult::new(part.vehicle, planned))
}

/// The fleet's result from its split and every vehicle's part (in any order).
pub fn assemble(
    mission: &Mission,
    fleet: &Fleet,
    split: FleetSplit,
    parts: Vec<PartResult>,
    control: &Control,
) -> Result<PlanResult, PlanError> {
    let mut planned: Vec<Vec<PlannedSortie>> = vec![Vec::new(); fleet.vehicles.len()];
    for part in parts {
        if let Some(slot) = planned.get_mut(part.vehicle) {
            *slot = part.planned();
        }
    }
    let FleetSplit {
        base,
        split,
        started,
        ..
    } = split;
    super::assemble(mission, fleet, base, &split, planned, control, started)
}

/// [`split`], each [`plan_part`] and [`assemble`] in this process.
pub fn plan_in_parts(
    mission: &Mission,
    fleet: &Fleet,
    limits: &Limits,
    control: &Control,
) -> Result<PlanResult, PlanError> {
    let s = split(mission, fleet, control)?;
    let parts = s
        .parts()
        .iter()
        .map(|p| plan_part(mission, fleet, p, limits, control))
        .collect::<Result<Vec<_>, _>>()?;
    assemble(mission, fleet, s, parts, control)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::plan::plan_request;

    fn fleet_request() -> crate::request::PlanRequest {
        let text = include_str!("../../../examples/paper_fleet.json");
        serde_json::from_str(text).unwrap()
    }

    /// A plan's JSON without its measured times (timings are measured, not planned).
    pub(crate) fn without_timings(mut v: serde_json::Value) -> serde_json::Value {
        fn strip(v: &mut serde_json::Value) {
            match v {
                serde_json::Value::Object(m) => {
                    m.remove("timings_ms");
                    m.remove("time_ms");
                    m.values_mut().for_each(strip);
                }
                serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
                _ => {}
            }
        }
        strip(&mut v);
        v
    }

    #[test]
    fn the_parts_through_json_give_the_fleet_plan() {
        let req = fleet_request();
        let limits = Limits::default();
        let whole = plan_request(&req, &limits, &Control::new()).unwrap();
        let mission = req.parse(&limits).unwrap();
        let fleet = mission.fleet.clone().unwrap();
        let s = split(&mission, &fleet, &Control::new()).unwrap();
        // Each part and its outcome cross a store as JSON.
        let mut parts: Vec<PartResult> = s
            .parts()
            .iter()
            .map(|p| {
                let p: Part = serde_json::from_str(&serde_json::to_string(p).unwrap()).unwrap();
                let r = plan_part(&mission, &fleet, &p, &limits, &Control::new()).unwrap();
                serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap()
            })
            .collect();
        assert_eq!(parts.len(), 3);
        parts.reverse();
        let assembled = assemble(&mission, &fleet, s, parts, &Control::new()).unwrap();
        let a = without_timings(serde_json::to_value(&whole).unwrap());
        let b = without_timings(serde_json::to_value(&assembled).unwrap());
        assert_eq!(first_difference(&a, &b, String::new()), None);
    }

    /// The JSON pointer of the first value where `a` and `b` differ, with both.
    pub(crate) fn first_difference(
        a: &serde_json::Value,
        b: &serde_json::Value,
        at: String,
    ) -> Option<String> {
        use serde_json::Value::{Array, Object};
        match (a, b) {
            (Object(x), Object(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                keys.into_iter().find_map(|k| {
                    let null = serde_json::Value::Null;
                    let (u, v) = (x.get(k).unwrap_or(&null), y.get(k).unwrap_or(&null));
                    first_difference(u, v, format!("{at}/{k}"))
                })
            }
            (Array(x), Array(y)) if x.len() == y.len() => x
                .iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (u, v))| first_difference(u, v, format!("{at}/{i}"))),
            _ if a == b => None,
            _ => Some(format!("{at}: {} vs {}", short(a), short(b))),
        }
    }

    fn short(v: &serde_json::Value) -> String {
        let t = v.to_string();
        t.chars().take(200).collect()
    }
}
