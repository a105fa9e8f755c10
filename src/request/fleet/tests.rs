use crate::request::{errors_of, flat, from_json, Limits, PlanRequest};
use serde_json::json;

fn parsed(v: serde_json::Value) -> crate::request::Mission {
    let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
    req.parse(&Limits::default()).unwrap()
}

#[test]
fn a_list_and_a_count_read_into_vehicles_with_the_default_reserve() {
    let mut v = flat();
    v["fleet"] = json!([
        {"home": [15, 25], "speed_mps": 5, "max_flight_m": 1500},
        {"home": [180, 25], "speed_mps": 8, "max_flight_s": 100}
    ]);
    let f = parsed(v).fleet.unwrap();
    assert_eq!(f.reserve_fraction, 0.2);
    assert_eq!(f.vehicles.len(), 2);
    assert_eq!(f.vehicles[0].home, [15.0, 25.0]);
    assert_eq!(f.vehicles[1].max_flight_m, Some(800.0));
    assert_eq!(f.vehicles[1].pointer, "/fleet/1");
    assert!((f.vehicles[0].usable_m(f.reserve_fraction) - 1200.0).abs() < 1e-9);
    let mut v = flat();
    v["fleet"] = json!({"count": 2, "home": [15, 25], "speed_mps": 5});
    v["reserve_fraction"] = json!(0.0);
    let f = parsed(v).fleet.unwrap();
    assert_eq!(f.vehicles.len(), 2);
    assert_eq!(f.vehicles[1].home, [15.0, 25.0]);
    assert_eq!(f.vehicles[1].usable_m(0.0), f64::INFINITY);
    assert!(parsed(flat()).fleet.is_none());
}

#[test]
fn every_bad_vehicle_field_is_refused_at_its_pointer_at_once() {
    let mut v = flat();
    v["map"]["obstacles"] =
        json!([{"polygon": [[10, 10], [30, 10], [30, 30], [10, 30]], "top_m": 50}]);
    v["fleet"] = json!([
        {"home": [15, 25], "speed_mps": 5},
        {"home": [190, 140], "speed_mps": 0},
        {"home": [190, 140], "speed_mps": 5, "max_flight_m": 100},
        {"speed_mps": 5},
        {"home": [100, 75], "speed_mps": 5, "max_flight_m": 10, "max_flight_s": 3}
    ]);
    v["reserve_fraction"] = json!(0.9);
    v["min_separation_m"] = json!(-1);
    v["params"]["band_spacing_m"] = json!(20);
    let e = errors_of(v);
    let pointers: Vec<&str> = e.iter().map(|e| e.pointer.as_str()).collect();
    assert_eq!(
        pointers,
        [
            "/reserve_fraction",
            "/min_separation_m",
            "/fleet/0/home",
            "/fleet/1/speed_mps",
            "/fleet/2/max_flight_m",
            "/fleet/3/home",
            "/fleet/4/max_flight_s",
        ],
        "{e:?}"
    );
    assert!(e[2].message.contains("obstacle"), "{}", e[2]);
    // The reserve is refused but still read: 100 m less 90 %.
    // (190, 140) is 30 m east and 30 m north of the area's corner (160, 110).
    let round = 2.0 * 30f64.hypot(30.0);
    assert!(
        e[4].message.contains(&format!("{round:.1} m")) && e[4].message.contains("flies 10.0 m"),
        "{}",
        e[4]
    );
}

#[test]
fn an_empty_fleet_too_many_vehicles_and_fleet_fields_without_a_fleet_are_refused() {
    let mut v = flat();
    v["fleet"] = json!([]);
    assert_eq!(errors_of(v)[0].pointer, "/fleet");
    let mut v = flat();
    v["fleet"] = json!({"count": 0, "home": [15, 25], "speed_mps": 5});
    assert_eq!(errors_of(v)[0].pointer, "/fleet/count");
    // 120 × 70 m at 50 m bands: at most 3 bands at any angle (the diagonal is 139 m).
    let mut v = flat();
    v["fleet"] = json!({"count": 4, "home": [15, 25], "speed_mps": 5});
    let e = errors_of(v);
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].pointer == "/fleet" && e[0].message.contains("at most 3 bands"),
        "{e:?}"
    );
    let mut v = flat();
    v["fleet"] = json!({"count": 3, "home": [15, 25], "speed_mps": 5});
    assert_eq!(parsed(v).fleet.unwrap().vehicles.len(), 3);
    let mut v = flat();
    v["reserve_fraction"] = json!(0.1);
    assert_eq!(errors_of(v)[0].pointer, "/reserve_fraction");
}
