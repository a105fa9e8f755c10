use crate::control::Control;
use crate::examples;
use crate::plan::{plan_request, PlanResult};
use crate::request::fleet::{FleetCount, FleetSpec};
use crate::request::{HomeSpec, Limits, PlanRequest};

/// The centre of the README's example area: every band is within a 1.5 km battery.
const CENTRE: [f64; 2] = [570.0, 440.0];

fn fleet_request(count: u64, battery_m: Option<f64>) -> PlanRequest {
    let mut req = examples::paper();
    req.fleet = Some(FleetSpec::Count(FleetCount {
        count,
        home: Some(HomeSpec::Local(CENTRE)),
        speed_mps: Some(10.0),
        max_flight_m: battery_m,
        ..Default::default()
    }));
    req
}

fn plan(req: &PlanRequest) -> PlanResult {
    plan_request(req, &Limits::default(), &Control::new()).unwrap()
}

#[test]
fn one_vehicle_without_a_battery_flies_todays_plan_from_its_home() {
    let fleet = plan(&fleet_request(1, None));
    let mut req = examples::paper();
    req.params.home = Some(HomeSpec::Local(CENTRE));
    req.params.speed_mps = Some(10.0);
    let today = plan(&req);
    let f = fleet.fleet.as_ref().unwrap();
    let s = &f.vehicles[0].sorties;
    assert_eq!(s.len(), 1);
    assert!((fleet.alpha_deg - today.alpha_deg).abs() < 1e-9);
    assert_eq!(s[0].path, today.path);
    assert_eq!(
        Some(&s[0].transit),
        today
            .transit
            .as_ref()
            .map(|t| {
                // The legs' planning time differs between runs; the rest is the same.
                let mut t = t.clone();
                t.time_ms = s[0].transit.time_ms;
                t
            })
            .as_ref()
    );
    assert!((s[0].length_m - today.mission_length_m.unwrap()).abs() < 1e-9);
    assert_eq!(fleet.path, today.path);
}

/// Every band of the fleet's zigzag flown by one vehicle, its sorties taking it in
/// turn: a band shared by sorties is cut at each one's resume point but the last.
fn check_bands_once(r: &PlanResult) {
    let f = r.fleet.as_ref().unwrap();
    let n = r.bands.len();
    let mut owner = vec![None; n];
    for (k, v) in f.vehicles.iter().enumerate() {
        for b in v.bands[0]..=v.bands[1] {
            assert_eq!(owner[b - 1], None, "band {b} flown twice");
            owner[b - 1] = Some(k);
        }
        // Within the vehicle: each band in one sortie, or in consecutive ones of which
        // all but the last end mid-band on it.
        for b in v.bands[0]..=v.bands[1] {
            let with: Vec<usize> = (0..v.sorties.len())
                .filter(|&i| (v.sorties[i].bands[0]..=v.sorties[i].bands[1]).contains(&b))
                .collect();
            assert!(!with.is_empty(), "band {b} of vehicle {k} not flown");
            for w in with.windows(2) {
                assert_eq!(w[1], w[0] + 1, "band {b}: sorties {with:?}");
                assert!(v.sorties[w[0]].resume_at.is_some(), "band {b}: {with:?}");
            }
        }
    }
    assert!(owner.iter().all(Option::is_some), "{owner:?}");
}

/// With 40 m bands (20 of them) the shares balance to within 10 % of the bound from
/// the centre; at 80 m (10 bands) one band is a fifth of a share at K = 4, and the
/// whole-band split lies 10–18 % above it (docs/DECISIONS.md, "Fleets").
#[test]
fn two_to_four_vehicles_split_within_ten_percent_of_the_bound_with_sorties_that_fit() {
    for k in 2..=4 {
        let mut req = fleet_request(k, Some(1500.0));
        req.params.band_spacing_m = Some(40.0);
        req.min_separation_m = Some(30.0);
        let r = plan(&req);
        let f = r.fleet.as_ref().unwrap();
        assert_eq!(f.vehicles.len(), k as usize);
        assert!(
            f.bound_ratio >= 1.0 - 1e-12 && f.bound_ratio <= 1.10,
            "K = {k}: {}",
            f.bound_ratio
        );
        check_bands_once(&r);
        for v in &f.vehicles {
            let usable = v.usable_m.unwrap();
            assert!((usable - 1200.0).abs() < 1e-9);
            for s in &v.sorties {
                let flown = crate::geometry::length3(&super::flown(&sortie_plan(&r, s)));
                assert!(s.length_m <= usable, "K = {k}: {} m", s.length_m);
                assert!((flown - s.length_m).abs() < 1e-6, "{flown} {}", s.length_m);
            }
        }
        let c = f.closest_approach.unwrap();
        assert!(c.distance_m >= 30.0, "K = {k}: {c:?}");
        // Together from one home they meet at once; the offsets part them.
        assert_eq!(f.closest_together.unwrap().distance_m, 0.0);
    }
}

/// A sortie's survey path and legs as a plan, for [`super::flown`].
fn sortie_plan(r: &PlanResult, s: &super::SortieReport) -> PlanResult {
    PlanResult {
        path: s.path.clone(),
        transit: Some(s.transit.clone()),
        ..r.clone()
    }
}

/// At the example's 80 m bands (10 of them) whole bands cannot balance two or four
/// vehicles to within 10 % of `lower_bound_s`; the split is within 10 % of the
/// whole-band bound, enumerated here afresh at the plan's α.
#[test]
fn two_to_four_vehicles_at_80_m_split_within_ten_percent_of_the_whole_band_bound() {
    for k in 2..=4 {
        let r = plan(&fleet_request(k, Some(1500.0)));
        let f = r.fleet.as_ref().unwrap();
        let vehicles: Vec<crate::request::fleet::Vehicle> = (0..k)
            .map(|i| crate::request::fleet::Vehicle {
                home: CENTRE,
                speed_mps: 10.0,
                max_flight_m: Some(1500.0),
                pointer: format!("/fleet/{i}"),
            })
            .collect();
        let polygon = r.area.clone();
        let enumerated = super::split::tests::whole_band_bound_by_enumeration(
            &polygon,
            r.alpha_deg,
            80.0,
            &vehicles,
        );
        assert!(
            (f.whole_band_bound_s - enumerated).abs() < 1e-9 * enumerated,
            "K = {k}: {} {enumerated}",
            f.whole_band_bound_s
        );
        let ratio = f.longest_estimate_s / enumerated;
        assert!((1.0 - 1e-12..=1.10).contains(&ratio), "K = {k}: {ratio}");
        assert!(f.lower_bound_s <= f.longest_estimate_s + 1e-9, "K = {k}");
        check_bands_once(&r);
    }
}
