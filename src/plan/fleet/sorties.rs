//! One vehicle's share cut into sorties that each fit its battery less the reserve,
//! legs from and back to its home included: each sortie ends at a band's end where a
//! whole band still fits, else mid-band at a resume point, and is planned as a
//! complete mission (take-off, legs in 3D, FM² over its bands, return).
//!
//! [`plan_share`] depends on nothing but the checked mission, the vehicle and its
//! bands: it is the unit a fleet job can hand to another worker.

use std::f64::consts::PI;
use std::time::Instant;

use crate::control::Control;
use crate::coverage::{Band, FlightOrder, Zigzag};
use crate::geometry::dist2;
use crate::request::fleet::Vehicle;
use crate::request::{FieldError, InvalidRequest, Limits, Mission, Params};

use super::super::transit::HomeField;
use super::super::{plan_along_with, CoverageReport, PlanError, PlanResult, Timings, ZigzagResult};

/// The first guess of the planned mission's length over its straight-leg estimate;
/// each sortie planned corrects it.
const FIRST_RATIO: f64 = 1.05;

/// Tries to fit one sortie before giving up.
const MAX_TRIES: usize = 6;

/// A band piece shorter than this (m) is not worth a sortie of its own: it is
/// joined to its neighbour's or dropped at a band's end.
const MIN_PIECE_M: f64 = 1.0;

/// One vehicle's share of the bands, as [`plan_share`] flies it.
#[derive(Debug, Clone)]
pub struct ShareBands {
    /// The bands in flight order, each flown from its start to its end.
    pub bands: Vec<Band>,
    /// The first band's direction of flight.
    pub heading: [f64; 2],
    /// The order of the fleet zigzag's bands the share flies in.
    pub order: FlightOrder,
}

/// A planned sortie: its mission, and where the next one resumes when it ends
/// mid-band.
#[derive(Debug, Clone)]
pub struct PlannedSortie {
    /// The complete mission (its `transit` holds both legs).
    pub plan: PlanResult,
    /// Its length (m, 3D: legs and survey path).
    pub length_m: f64,
    /// Where the next sortie resumes, when this one ends mid-band.
    pub resume_at: Option<[f64; 2]>,
    /// The share's bands (0-based) it flies, in part or whole.
    pub bands: [usize; 2],
}

/// Where the next sortie starts: band `band` of the share from `from` on it.
#[derive(Debug, Clone, Copy)]
struct Position {
    band: usize,
    from: [f64; 2],
}

/// The share `share` of `vehicle` planned as sorties. `base` is the fleet's angle
/// search (α, its reports), copied into each sortie's plan.
pub fn plan_share(
    mission: &Mission,
    vehicle: &Vehicle,
    reserve_fraction: f64,
    share: &ShareBands,
    base: &ZigzagResult,
    limits: &Limits,
    control: &Control,
) -> Result<Vec<PlannedSortie>, PlanError> {
    let params = Params {
        home: Some(vehicle.home),
        speed_mps: Some(vehicle.speed_mps),
        ..mission.params.clone()
    };
    let usable = vehicle.usable_m(reserve_fraction);
    let n = share.bands.len();
    let mut at = Position {
        band: 0,
        from: share.bands.first().map_or([0.0; 2], |b| b.start),
    };
    // Every leg runs between home and a point of the share's bands: one arrival field
    // from home over their box serves them all (per-leg FM² if it is too large).
    let ends: Vec<[f64; 2]> = share.bands.iter().flat_map(|b| [b.start, b.end]).collect();
    // Without a battery the one sortie is the single plan from the vehicle's home.
    let field = match usable.is_finite() {
        false => None,
        true => match HomeField::new(&mission.map, &params, limits, vehicle.home, &ends, control) {
            Ok(f) => Some(f),
            Err(PlanError::Infeasible(_)) => None,
            Err(e) => return Err(e),
        },
    };
    let mut ratio = FIRST_RATIO;
    let mut out = Vec::new();
    while at.band < n {
        let mut tries = 0;
        let (sortie, next) = loop {
            let cut = cut(share, &params, vehicle.home, at, usable / ratio)
                .ok_or_else(|| too_short(vehicle, usable))?;
            let t0 = Instant::now();
            let zz = sortie_zigzag(share, at.band, &cut.bands, base, &params, mission);
            let plan = plan_along_with(
                (&mission.map, &mission.area, &params),
                zz,
                None,
                limits,
                field.as_ref(),
                control,
                t0,
            )?;
            let length = plan.mission_length_m.unwrap_or(f64::INFINITY);
            tries += 1;
            if length <= usable {
                ratio = ratio.max(length / cut.estimate_m);
                let sortie = PlannedSortie {
                    plan,
                    length_m: length,
                    resume_at: cut.resume_at,
                    bands: [at.band, at.band + cut.bands.len() - 1],
                };
                break (sortie, cut.next);
            }
            if tries >= MAX_TRIES {
                return Err(too_short(vehicle, usable).into());
            }
            // The planned mission is longer than its estimate: cut shorter.
            ratio = (1.01 * ratio).max(1.01 * length / cut.estimate_m);
        };
        out.push(sortie);
        at = next;
    }
    Ok(out)
}

/// A battery that cannot fly a useful piece of a band, as the vehicle's field.
fn too_short(vehicle: &Vehicle, usable: f64) -> InvalidRequest {
    InvalidRequest(vec![FieldError::new(
        format!("{}/max_flight_m", vehicle.pointer),
        format!(
            "the battery less its reserve ({usable:.1} m) cannot fly out, a piece of a band and back"
        ),
    )])
}

/// The bands of one sortie and what it leads to.
struct Cut {
    bands: Vec<Band>,
    estimate_m: f64,
    resume_at: Option<[f64; 2]>,
    next: Position,
}

/// The longest sortie from `at` whose straight-leg estimate fits `budget`: whole
/// bands while one fits, else the longest piece of the current band.
fn cut(share: &ShareBands, p: &Params, home: [f64; 2], at: Position, budget: f64) -> Option<Cut> {
    let arc = PI * 0.5 * p.band_spacing_m;
    let bands = &share.bands;
    let first = Band {
        start: at.from,
        end: bands[at.band].end,
    };
    let out = dist2(home, first.start);
    let mut work = first.length();
    let mut best: Option<(usize, f64)> = None;
    for (m, band) in bands.iter().enumerate().skip(at.band) {
        if m > at.band {
            work += arc + band.length();
        }
        let est = out + work + dist2(band.end, home);
        if est > budget {
            break;
        }
        best = Some((m, est));
    }
    if let Some((m, est)) = best {
        let mut list = vec![first];
        list.extend_from_slice(&bands[at.band + 1..=m]);
        let next = Position {
            band: m + 1,
            from: bands.get(m + 1).map_or([0.0; 2], |b| b.start),
        };
        return Some(Cut {
            bands: list,
            estimate_m: est,
            resume_at: None,
            next,
        });
    }
    // Mid-band: out + x + back(x) grows with x, so bisect for the longest piece.
    let len = first.length();
    let point = |x: f64| {
        let t = x / len;
        [
            first.start[0] + t * (first.end[0] - first.start[0]),
            first.start[1] + t * (first.end[1] - first.start[1]),
        ]
    };
    let fits = |x: f64| out + x + dist2(point(x), home) <= budget;
    let (mut lo, mut hi) = (0.0, len);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    if lo < MIN_PIECE_M.max(p.band_spacing_m * 0.05) {
        return None;
    }
    let q = point(lo);
    Some(Cut {
        bands: vec![Band {
            start: first.start,
            end: q,
        }],
        estimate_m: out + lo + dist2(q, home),
        resume_at: Some(q),
        next: Position {
            band: at.band,
            from: q,
        },
    })
}

/// The zigzag result FM² plans a sortie along: `bands` from the share's band
/// `first` on, with the fleet's α and reports.
fn sortie_zigzag(
    share: &ShareBands,
    first: usize,
    bands: &[Band],
    base: &ZigzagResult,
    p: &Params,
    mission: &Mission,
) -> ZigzagResult {
    let d = p.band_spacing_m;
    let sign = if first % 2 == 0 { 1.0 } else { -1.0 };
    let band_length_m: f64 = bands.iter().map(Band::length).sum();
    let arc_length_m = bands.len().saturating_sub(1) as f64 * PI * 0.5 * d;
    let zz = Zigzag {
        alpha_deg: base.alpha_deg,
        spacing_m: d,
        bands: bands.to_vec(),
        band_length_m,
        arc_length_m,
        cost_m: band_length_m + arc_length_m,
        heading: [sign * share.heading[0], sign * share.heading[1]],
    };
    let home = p.home.unwrap_or_default();
    let estimate = zz.cost_m + dist2(home, zz.start()) + dist2(zz.end(), home);
    ZigzagResult {
        alpha_deg: base.alpha_deg,
        cost_m: zz.cost_m,
        zigzag: zz.polyline(super::super::ARC_STEP_M),
        bands: zz.bands,
        band_spacing_m: d,
        de: base.de.clone(),
        optimum: base.optimum,
        coverage: CoverageReport {
            area_m2: mission.area.area(),
            covered_fraction: 0.0,
            zigzag_outside_m: 0.0,
        },
        area: base.area.clone(),
        origin: base.origin,
        flight_order: Some(share.order),
        mission_estimate_m: Some(estimate),
        timings_ms: Timings::default(),
    }
}
