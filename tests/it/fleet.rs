//! Fleets over the service and on a real DEM: the 422s at each vehicle's field, a
//! sortie's mission file and the zip of them all, and the split on a GeoTIFF.

use std::io::Read;

use reqwest::StatusCode;
use serde_json::{json, Value};

use crate::api::spawn_app;
use crate::dem;

fn example() -> Value {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/paper_fleet.json"),
    )
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

#[tokio::test]
async fn every_bad_vehicle_is_one_422_with_each_pointer() {
    let app = spawn_app().await;
    let mut v = example();
    v["fleet"] = json!([
        {"home": [570, 440], "speed_mps": 0},
        {"home": [150, 100], "speed_mps": 10, "max_flight_m": 50},
        {"home": [5000, 440], "speed_mps": 10}
    ]);
    v["reserve_fraction"] = json!(-0.1);
    let r = app.post_json("/v1/jobs", &v).await;
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let body: Value = r.json().await.unwrap();
    let pointers: Vec<&str> = body["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["pointer"].as_str().unwrap())
        .collect();
    assert_eq!(
        pointers,
        [
            "/reserve_fraction",
            "/fleet/0/speed_mps",
            "/fleet/1/max_flight_m",
            "/fleet/2/home"
        ],
        "{body}"
    );
    let mut v = example();
    v["fleet"] = json!([]);
    let r = app.post_json("/v1/jobs", &v).await;
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
}

#[tokio::test]
async fn a_fleet_job_serves_each_sortie_as_a_mission_and_all_of_them_as_a_zip() {
    let app = spawn_app().await;
    let id = app.submit(&example()).await;
    let (done, _) = app.wait(&id).await;
    assert_eq!(done["status"], "succeeded", "{done}");
    let result: Value = app
        .get(&format!("/v1/jobs/{id}/result"))
        .await
        .json()
        .await
        .unwrap();
    let vehicles = result["fleet"]["vehicles"].as_array().unwrap();
    assert_eq!(vehicles.len(), 3);
    let s2 = &vehicles[0]["sorties"][1];
    let r = app
        .get(&format!(
            "/v1/jobs/{id}/result?format=qgc&vehicle=1&sortie=2"
        ))
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    let plan: Value = r.json().await.unwrap();
    let items = plan["mission"]["items"].as_array().unwrap();
    // Take-off first, landing last, and the sortie's waypoints between.
    assert_eq!(items[0]["command"], 22);
    assert_eq!(items[items.len() - 1]["command"], 21);
    let wp = s2["waypoints"]["points"].as_array().unwrap().len();
    assert!(items.len() >= wp, "{} items, {wp} waypoints", items.len());
    // Mission files of a fleet need the sortie; a sortie past the last is refused.
    let r = app.get(&format!("/v1/jobs/{id}/result?format=qgc")).await;
    assert_eq!(r.status(), StatusCode::BAD_REQUEST);
    let r = app
        .get(&format!(
            "/v1/jobs/{id}/result?format=wpl&vehicle=1&sortie=99"
        ))
        .await;
    assert_eq!(r.status(), StatusCode::BAD_REQUEST);
    // The zip: three files per sortie, every sortie.
    let r = app.get(&format!("/v1/jobs/{id}/result?format=zip")).await;
    assert_eq!(r.status(), StatusCode::OK);
    let bytes = r.bytes().await.unwrap();
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes.to_vec())).unwrap();
    let sorties: usize = vehicles
        .iter()
        .map(|v| v["sorties"].as_array().unwrap().len())
        .sum();
    assert_eq!(zip.len(), 3 * sorties);
    let mut text = String::new();
    zip.by_name("vehicle1/sortie2.plan")
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    let zipped: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(zipped, plan);
    // The GeoJSON draws every sortie in its vehicle's colour.
    let g: Value = app
        .get(&format!("/v1/jobs/{id}/result?format=geojson"))
        .await
        .json()
        .await
        .unwrap();
    let drawn: Vec<&Value> = g["features"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["properties"]["role"] == "sortie")
        .collect();
    assert_eq!(drawn.len(), sorties);
    let colours: std::collections::BTreeSet<&str> = drawn
        .iter()
        .map(|f| f["properties"]["stroke"].as_str().unwrap())
        .collect();
    assert_eq!(colours.len(), 3);
}

/// The DEM fixture's area from its centre: two to four vehicles, every sortie within
/// its battery, the longest mission within 10 % of both bounds at 40 m bands.
#[test]
fn a_fleet_on_a_geotiff_splits_within_ten_percent_of_the_bound() {
    let map = json!({"geotiff": dem::b64(&dem::tiff_4326())});
    for k in 2..=4 {
        let mut v = dem::request(map.clone());
        v["params"]["band_spacing_m"] = json!(40);
        v["fleet"] = json!({"count": k, "home": {"lon": 7.5, "lat": 46.5}, "speed_mps": 12, "max_flight_m": 3000});
        v["min_separation_m"] = json!(25);
        let req: fm2cover::request::PlanRequest =
            fm2cover::request::from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        let r = fm2cover::plan::plan_request(
            &req,
            &fm2cover::request::Limits::default(),
            &fm2cover::control::Control::new(),
        )
        .unwrap();
        let f = r.fleet.as_ref().unwrap();
        assert!(f.bound_ratio <= 1.10, "K = {k}: {}", f.bound_ratio);
        assert!(
            f.whole_band_ratio >= 1.0 - 1e-12 && f.whole_band_ratio <= 1.10,
            "K = {k}: {}",
            f.whole_band_ratio
        );
        let mut flown = vec![0; r.bands.len()];
        for v in &f.vehicles {
            for b in v.bands[0]..=v.bands[1] {
                flown[b - 1] += 1;
            }
            for s in &v.sorties {
                assert!(s.length_m <= 0.8 * 3000.0, "K = {k}: {}", s.length_m);
            }
        }
        assert!(flown.iter().all(|&n| n == 1), "{flown:?}");
        assert!(f.closest_approach.unwrap().distance_m >= 25.0);
    }
}
