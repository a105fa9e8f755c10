//! A fleet plan: the angle chosen for the fleet (DE and the scan over α on the
//! longest vehicle's mission, each α's bands split exactly by [`split`]), each
//! vehicle's share cut into sorties ([`sorties`]), and start offsets for the
//! separation ([`separation`]).

pub mod bound;
pub mod parts;
mod report;
pub mod separation;
pub mod sorties;
pub mod split;

use std::time::Instant;

use rayon::prelude::*;

use crate::control::{elapsed_ms, Control, Stage};
use crate::coverage;
use crate::request::fleet::Fleet;
use crate::request::{Limits, Mission};

use super::{adherence, grid_report, CoverageReport, PlanError, PlanResult, Timings, ZigzagResult};

pub use report::{Approach, FleetReport, SortieReport, VehicleReport};
use separation::Track;
use sorties::PlannedSortie;
use split::Split;

/// Plan `mission` for `fleet` (see the module's doc): [`parts::split`], then the
/// shares, then [`assemble`].
pub fn plan_fleet(
    mission: &Mission,
    fleet: &Fleet,
    limits: &Limits,
    control: &Control,
) -> Result<PlanResult, PlanError> {
    let s = parts::split(mission, fleet, control)?;
    // The vehicles' shares are independent: planned side by side on the rayon pool,
    // the first error in band order reported.
    let results: Vec<Result<Vec<PlannedSortie>, PlanError>> = s
        .split
        .shares
        .par_iter()
        .zip(s.bands.par_iter())
        .map(|(share, bands)| {
            sorties::plan_share(
                mission,
                &fleet.vehicles[share.vehicle],
                fleet.reserve_fraction,
                bands,
                &s.base,
                limits,
                control,
            )
        })
        .collect();
    let mut planned: Vec<Vec<PlannedSortie>> = vec![Vec::new(); fleet.vehicles.len()];
    for (share, r) in s.split.shares.iter().zip(results) {
        planned[share.vehicle] = r?;
    }
    let parts::FleetSplit {
        base,
        split,
        started,
        ..
    } = s;
    assemble(mission, fleet, base, &split, planned, control, started)
}

/// The fleet's result: the vehicles' reports, the separation, and the top level
/// made of the survey paths joined in band order.
fn assemble(
    mission: &Mission,
    fleet: &Fleet,
    base: ZigzagResult,
    split: &Split,
    planned: Vec<Vec<PlannedSortie>>,
    control: &Control,
    t0: Instant,
) -> Result<PlanResult, PlanError> {
    let (map, p) = (&mission.map, &mission.params);
    let t = Instant::now();
    let tracks: Vec<Track> = fleet
        .vehicles
        .iter()
        .zip(&planned)
        .map(|(v, sorties)| {
            let paths: Vec<Vec<[f64; 3]>> = sorties.iter().map(|s| flown(&s.plan)).collect();
            Track::new(&paths, v.speed_mps)
        })
        .collect();
    let together = vec![0.0; tracks.len()];
    let offsets = match fleet.min_separation_m {
        Some(sep) => {
            let fastest = fleet
                .vehicles
                .iter()
                .map(|v| v.speed_mps)
                .fold(0.0, f64::max);
            separation::offsets(&tracks, sep, (0.5 * sep / fastest).max(0.5))
        }
        None => together.clone(),
    };
    let approach = |o: &[f64]| {
        separation::closest_pair(&tracks, o).map(|(distance_m, time_s, [a, b])| Approach {
            distance_m,
            time_s,
            vehicles: [a + 1, b + 1],
        })
    };
    let closest_together = approach(&together);
    let closest_approach = approach(&offsets);
    let mut vehicles = Vec::with_capacity(planned.len());
    for (k, (v, sorties)) in fleet.vehicles.iter().zip(&planned).enumerate() {
        let share = split.shares.iter().find(|s| s.vehicle == k);
        let Some(share) = share else { continue };
        vehicles.push(vehicle_report(v, fleet, share, sorties, offsets[k]));
    }
    // The top level: every survey path in band order.
    let mut path = Vec::new();
    let (mut fm2_ms, mut cells, mut columns) = (0.0, 0, 0);
    for share in &split.shares {
        for s in &planned[share.vehicle] {
            path.extend_from_slice(&s.plan.path);
            fm2_ms += s.plan.timings_ms.fm2;
            cells += s.plan.fm2_cells;
            columns += s.plan.corridor_columns;
        }
    }
    let waypoints = crate::export::waypoints::simplify_path_in(
        map,
        &path,
        p.flight_level_m,
        p.waypoint_tolerance_m,
        control,
    )?;
    let xy: Vec<[f64; 2]> = path.iter().map(|q| [q[0], q[1]]).collect();
    let (area_m2, covered_fraction) = coverage::footprint_coverage(
        mission.area.vertices(),
        &xy,
        0.5 * p.band_spacing_m,
        control,
    )?;
    let longest_mission_s = vehicles.iter().map(|v| v.mission_s).fold(0.0, f64::max);
    let report = FleetReport {
        longest_estimate_s: split.longest_s,
        lower_bound_s: split.lower_bound_s,
        bound_ratio: split.longest_s / split.lower_bound_s,
        whole_band_bound_s: split.whole_band_bound_s,
        whole_band_ratio: split.longest_s / split.whole_band_bound_s,
        longest_mission_s,
        reserve_fraction: fleet.reserve_fraction,
        min_separation_m: fleet.min_separation_m,
        closest_together,
        closest_approach,
        vehicles,
    };
    control.report(Stage::Done, 1.0);
    Ok(PlanResult {
        alpha_deg: base.alpha_deg,
        cost_m: base.cost_m,
        zigzag: base.zigzag,
        bands: base.bands,
        band_spacing_m: p.band_spacing_m,
        path_length_m: crate::geometry::length3(&path),
        flight_level: adherence(map, p.flight_level_m, &path),
        path,
        de: base.de,
        optimum: Some(base.optimum),
        coverage: CoverageReport {
            area_m2,
            covered_fraction,
            zigzag_outside_m: 0.0,
        },
        waypoints,
        corridor_columns: columns,
        fm2_cells: cells,
        grid: grid_report(map, p.refine),
        area: base.area,
        origin: base.origin,
        transit: None,
        mission_length_m: None,
        timings_ms: Timings {
            fm2: fm2_ms,
            metrics: elapsed_ms(t),
            total: elapsed_ms(t0),
            ..base.timings_ms
        },
        survey: None,
        fleet: Some(report),
        exclusions: None,
    })
}

/// A sortie's whole flight: the leg out, the survey path, the leg back.
pub fn flown(plan: &PlanResult) -> Vec<[f64; 3]> {
    let Some(t) = &plan.transit else {
        return plan.path.clone();
    };
    t.out
        .iter()
        .chain(&plan.path)
        .chain(&t.back)
        .copied()
        .collect()
}

/// One vehicle's report from its share and planned sorties.
fn vehicle_report(
    v: &crate::request::fleet::Vehicle,
    fleet: &Fleet,
    share: &split::Share,
    sorties: &[PlannedSortie],
    offset_s: f64,
) -> VehicleReport {
    // Share band i is fleet band first + i, or last − i when flown backwards.
    let band = |i: usize| {
        1 + if share.order.reversed {
            share.last - i
        } else {
            share.first + i
        }
    };
    let mut start_s = offset_s;
    let reports: Vec<SortieReport> = sorties
        .iter()
        .map(|s| {
            let time_s = s.length_m / v.speed_mps;
            let (a, b) = (band(s.bands[0]), band(s.bands[1]));
            let r = SortieReport {
                bands: [a.min(b), a.max(b)],
                length_m: s.length_m,
                time_s,
                start_s,
                resume_at: s.resume_at,
                photos: s.plan.survey.as_ref().map(|x| x.photo_count),
                path: s.plan.path.clone(),
                path_length_m: s.plan.path_length_m,
                waypoints: s.plan.waypoints.clone(),
                transit: s.plan.transit.clone().expect("a sortie has a home"),
                flight_level: s.plan.flight_level,
                coverage: s.plan.coverage,
                survey: s.plan.survey.clone(),
            };
            start_s += time_s;
            r
        })
        .collect();
    let mission_m: f64 = sorties.iter().map(|s| s.length_m).sum();
    VehicleReport {
        home: v.home,
        speed_mps: v.speed_mps,
        max_flight_m: v.max_flight_m,
        usable_m: v.max_flight_m.map(|_| v.usable_m(fleet.reserve_fraction)),
        bands: [share.first + 1, share.last + 1],
        order: share.order,
        estimate_m: share.estimate_m,
        mission_m,
        mission_s: mission_m / v.speed_mps,
        start_offset_s: offset_s,
        sorties: reports,
    }
}

#[cfg(test)]
mod tests;
