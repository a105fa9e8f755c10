//! Survey missions (issue 16): a camera in, the photos along the flown path, the
//! camera commands in the mission files, the waypoint budget.

use std::sync::OnceLock;

use fm2cover::control::Control;
use fm2cover::export::mission::MissionOptions;
use fm2cover::export::qgc::qgc_plan;
use fm2cover::export::wpl::wpl;
use fm2cover::plan::{plan_request, PlanError, PlanResult};
use fm2cover::request::{Limits, PlanRequest};

use crate::api::spawn_app;

/// The README's survey ([`fm2cover::examples::paper_survey`]).
pub(crate) fn survey_request() -> PlanRequest {
    fm2cover::examples::paper_survey()
}

fn planned() -> &'static PlanResult {
    static PLAN: OnceLock<PlanResult> = OnceLock::new();
    PLAN.get_or_init(|| {
        plan_request(&survey_request(), &Limits::default(), &Control::new()).expect("plans")
    })
}

#[test]
fn the_camera_sets_the_height_the_spacing_and_the_photos_along_the_path() {
    let r = planned();
    let s = r.survey.as_ref().expect("a survey report");
    // SURVEY.md §c1: H = 6000 · 2 · 16 / (23.5 · 100), footprint 120 × 80 m.
    let h = 6000.0 * 2.0 * 16.0 / 2350.0;
    assert!((r.flight_level.target_m - h).abs() < 1e-9);
    assert!((r.band_spacing_m - 120.0 * 0.4).abs() < 1e-9);
    assert!((s.settings.trigger_distance_m - 80.0 * 0.3).abs() < 1e-9);
    // Photos: each band's length over the trigger distance, plus its two end shots.
    let expected: f64 = s
        .bands
        .iter()
        .map(|b| {
            let len = fm2cover::geometry::length3(&r.path[b.entry.index..=b.exit.index]);
            len / s.settings.trigger_distance_m + 1.0
        })
        .sum();
    let n = s.photo_count as f64;
    assert!(
        (n - expected).abs() <= s.bands.len() as f64,
        "{n} photos, {expected:.1} expected"
    );
    assert_eq!(s.photos.len(), s.photo_count);
    // Constant height above the ground: the GSD holds within 1 % over the hills.
    assert!(s.gsd_cm.min > 1.98 && s.gsd_cm.max < 2.02, "{:?}", s.gsd_cm);
    assert!(s.front_overlap.min > 0.69, "{:?}", s.front_overlap);
    assert!(
        (s.side_overlap.mean - 0.6).abs() < 0.05,
        "{:?}",
        s.side_overlap
    );
    assert!(s.footprint_covered_fraction > 0.99);
    for p in &s.photos {
        let ground = p.ground_m;
        assert!((p.position[2] - ground - h).abs() < 0.5, "{p:?}");
    }
    // 24 m at 12 m/s: 2 s, slower than the a6000's 1 s.
    assert!(s.warnings.is_empty());
    assert!((s.photo_interval_s.unwrap() - 2.0).abs() < 1e-12);
}

#[test]
fn a_speed_too_fast_for_the_shutter_is_warned_of() {
    let mut req = survey_request();
    req.params.speed_mps = Some(30.0);
    req.params.de = Some(fm2cover::request::DeSpec {
        population: Some(8),
        generations: Some(3),
        ..Default::default()
    });
    let r = plan_request(&req, &Limits::default(), &Control::new()).unwrap();
    let w = &r.survey.unwrap().warnings;
    assert!(
        w.len() == 1 && w[0].contains("fly at most 24.00 m/s"),
        "{w:?}"
    );
}

#[test]
fn without_a_camera_the_result_has_no_survey_and_the_missions_no_camera_commands() {
    let mut req = fm2cover::examples::paper();
    req.params.de = Some(fm2cover::request::DeSpec {
        population: Some(8),
        generations: Some(3),
        ..Default::default()
    });
    let r = plan_request(&req, &Limits::default(), &Control::new()).unwrap();
    assert!(r.survey.is_none());
    let v = serde_json::to_value(&r).unwrap();
    assert!(v.get("survey").is_none());
    let text = default_wpl(&r);
    assert!(text
        .lines()
        .skip(1)
        .all(|l| l.split('\t').nth(3) == Some("16")));
}

/// Commands of WPL lines after home: (command, param 1).
/// `r`'s WPL with the default mission options.
fn default_wpl(r: &PlanResult) -> String {
    wpl(r, &r.waypoints, &MissionOptions::default(), &Control::new()).unwrap()
}

fn wpl_commands(text: &str) -> Vec<(u16, f64)> {
    text.lines()
        .skip(2)
        .map(|l| {
            let c: Vec<&str> = l.split('\t').collect();
            (c[3].parse().unwrap(), c[4].parse().unwrap())
        })
        .collect()
}

#[test]
fn the_missions_start_triggering_at_each_band_entry_and_stop_at_each_exit() {
    let r = planned();
    let s = r.survey.as_ref().unwrap();
    // WPL writes 6 decimals.
    let t = (s.settings.trigger_distance_m * 1e6).round() / 1e6;
    let text = default_wpl(r);
    let cmds = wpl_commands(&text);
    let triggers: Vec<f64> = cmds.iter().filter(|c| c.0 == 206).map(|c| c.1).collect();
    let expected: Vec<f64> = s.bands.iter().flat_map(|_| [t, 0.0]).collect();
    assert_eq!(triggers, expected);
    for (k, c) in cmds.iter().enumerate() {
        if c.0 == 206 {
            assert_eq!(cmds[k - 1].0, 16, "206 at item {k} follows a waypoint");
        }
    }
    // The .plan holds the same items in the same order.
    let plan = serde_json::to_value(qgc_plan(r, &r.waypoints, &MissionOptions::default()).unwrap())
        .unwrap();
    let items = plan["mission"]["items"].as_array().unwrap();
    assert_eq!(items.len(), cmds.len());
    for (item, c) in items.iter().zip(&cmds) {
        assert_eq!(item["command"], c.0);
        assert!((item["params"][0].as_f64().unwrap() - c.1).abs() < 1e-6);
        if c.0 == 206 {
            assert_eq!(item["frame"], 2);
            assert!(item.get("Altitude").is_none());
        }
    }
}

#[test]
fn triggering_kept_on_through_turns_stops_only_at_the_last_exit() {
    let mut req = survey_request();
    req.params.trigger_in_turns = Some(true);
    let r = plan_request(&req, &Limits::default(), &Control::new()).unwrap();
    let s = r.survey.as_ref().unwrap();
    let text = default_wpl(&r);
    let triggers: Vec<f64> = wpl_commands(&text)
        .iter()
        .filter(|c| c.0 == 206)
        .map(|c| c.1)
        .collect();
    let t = (s.settings.trigger_distance_m * 1e6).round() / 1e6;
    let mut expected = vec![t; s.bands.len()];
    expected.push(0.0);
    assert_eq!(triggers, expected);
    assert!(
        s.photos.iter().any(|p| p.band.is_none()),
        "photos in the turns"
    );
    assert!(s.photo_count > planned().survey.as_ref().unwrap().photo_count);
}

#[test]
fn hover_and_capture_holds_at_every_photo_and_captures_one_image() {
    let mut req = survey_request();
    req.params.hover_and_capture = Some(true);
    let r = plan_request(&req, &Limits::default(), &Control::new()).unwrap();
    let s = r.survey.as_ref().unwrap();
    let text = default_wpl(&r);
    let lines: Vec<Vec<&str>> = text
        .lines()
        .skip(2)
        .map(|l| l.split('\t').collect())
        .collect();
    let captures: Vec<usize> = (0..lines.len())
        .filter(|&k| lines[k][3] == "2000")
        .collect();
    assert_eq!(captures.len(), s.photo_count);
    for (n, &k) in captures.iter().enumerate() {
        assert_eq!(lines[k - 1][3], "16");
        assert_eq!(lines[k - 1][4].parse::<f64>().unwrap(), 1.0, "held 1 s");
        assert_eq!(lines[k][7].parse::<f64>().unwrap(), (n + 1) as f64);
    }
    assert!(!lines.iter().any(|l| l[3] == "206"));
}

#[test]
fn a_waypoint_budget_is_met_by_a_larger_tolerance_or_refused() {
    let r = planned();
    let full = fm2cover::export::triggers::item_count(&r.waypoints, r.survey.as_ref());
    let mut req = survey_request();
    let budget = full * 2 / 3;
    req.params.max_mission_items = Some(budget as u64);
    let fit = plan_request(&req, &Limits::default(), &Control::new()).unwrap();
    let items = fm2cover::export::triggers::item_count(&fit.waypoints, fit.survey.as_ref());
    assert!(items <= budget, "{items} > {budget}");
    assert!(fit.waypoints.tolerance_m > r.waypoints.tolerance_m);
    assert!(fit.waypoints.max_deviation_m <= fit.waypoints.tolerance_m + 1e-9);
    req.params.max_mission_items = Some(20);
    match plan_request(&req, &Limits::default(), &Control::new()) {
        Err(PlanError::Invalid(e)) => {
            assert_eq!(e.0[0].pointer, "/params/max_mission_items");
            assert!(e.0[0].message.contains("allow"), "{}", e.0[0].message);
        }
        other => panic!("{:?}", other.map(|r| r.waypoints.points.len())),
    }
}

#[tokio::test]
async fn the_built_in_cameras_are_listed() {
    let app = spawn_app().await;
    let cams: serde_json::Value = app
        .client
        .get(app.url("/v1/cameras"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let cams = cams.as_array().unwrap();
    assert!(cams.len() >= 8);
    assert!(cams
        .iter()
        .any(|c| c["name"] == "Sony a6000 16mm" && c["focal_length_mm"] == 16.0));
}

#[test]
fn the_qgc_survey_item_carries_the_camera_and_flies_fm2covers_own_items() {
    use fm2cover::export::qgc_survey::qgc_survey_plan;
    let r = planned();
    let options = MissionOptions::default();
    let plain = serde_json::to_value(qgc_plan(r, &r.waypoints, &options).unwrap()).unwrap();
    let v = qgc_survey_plan(r, &r.waypoints, &options).unwrap();
    let items = v["mission"]["items"].as_array().unwrap();
    assert_eq!(items.len(), 1);
    let t = &items[0]["TransectStyleComplexItem"];
    assert_eq!(items[0]["complexItemType"], "survey");
    assert_eq!(t["Items"], plain["mission"]["items"]);
    let c = &t["CameraCalc"];
    assert_eq!(c["DistanceMode"], 3);
    assert_eq!(c["FrontalOverlap"], 70.0);
    assert!((c["AdjustedFootprintSide"].as_f64().unwrap() - r.band_spacing_m).abs() < 1e-9);
    // QGroundControl's angle: the bands' heading clockwise from north.
    let a = items[0]["angle"].as_f64().unwrap();
    assert!(((90.0 - r.alpha_deg).rem_euclid(360.0) - a).abs() < 1e-9);
    let mut plain_plan = r.clone();
    plain_plan.survey = None;
    assert!(qgc_survey_plan(&plain_plan, &r.waypoints, &options).is_err());
}

/// A survey flown from a home: the take-off and the leg out come before the first
/// band's trigger, the leg back and the landing after the last band's stop, in both
/// files, and the legs' items count against `params.max_mission_items`.
#[test]
fn a_survey_from_a_home_triggers_only_between_the_take_off_and_the_landing() {
    let mut req = survey_request();
    req.params.home = Some(serde_json::from_value(serde_json::json!([100, 100])).unwrap());
    let r = plan_request(&req, &Limits::default(), &Control::new()).expect("plans");
    let t = r.transit.as_ref().expect("a transit report");
    let s = r.survey.as_ref().unwrap();
    let text = default_wpl(&r);
    let cmds: Vec<u16> = wpl_commands(&text).iter().map(|c| c.0).collect();
    let plan =
        serde_json::to_value(qgc_plan(&r, &r.waypoints, &MissionOptions::default()).unwrap())
            .unwrap();
    let items: Vec<u16> = plan["mission"]["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["command"].as_u64().unwrap() as u16)
        .collect();
    // The same items in the same order in both files (WPL's item 0 is home).
    assert_eq!(items[0], 22);
    assert_eq!(items, cmds);
    assert_eq!(*items.last().unwrap(), 21);
    let first = items.iter().position(|&c| c == 206).unwrap();
    let last = items.iter().rposition(|&c| c == 206).unwrap();
    let out_wps = t.out_waypoints.len() - 2;
    let back_wps = t.back_waypoints.len() - 1;
    // Take-off, the leg out, then the first band's entry waypoint and its 206.
    assert_eq!(first, 1 + out_wps + 1, "{items:?}");
    // The last exit's stop, then the leg back and the landing.
    assert_eq!(items.len() - 1 - last, back_wps + 1, "{items:?}");
    assert_eq!(
        items.iter().filter(|&&c| c == 206).count(),
        2 * s.bands.len()
    );
    let jumps: Vec<u64> = plan["mission"]["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["doJumpId"].as_u64().unwrap())
        .collect();
    assert_eq!(jumps, (1..=items.len() as u64).collect::<Vec<_>>());

    // QGroundControl's Survey sits between the legs, holding only the survey's items.
    let editable =
        fm2cover::export::qgc_survey::qgc_survey_plan(&r, &r.waypoints, &MissionOptions::default())
            .unwrap();
    let e = editable["mission"]["items"].as_array().unwrap();
    assert_eq!(e.len(), 1 + out_wps + 1 + back_wps + 1);
    assert_eq!(
        (
            e[0]["command"].as_u64(),
            e.last().unwrap()["command"].as_u64()
        ),
        (Some(22), Some(21))
    );
    let inner = e[1 + out_wps]["TransectStyleComplexItem"]["Items"]
        .as_array()
        .unwrap();
    assert_eq!(inner.len(), items.len() - (1 + out_wps) - (back_wps + 1));
    assert_eq!(inner[0]["doJumpId"].as_u64(), Some(2 + out_wps as u64));

    let whole = items.len();
    assert_eq!(
        whole,
        fm2cover::export::triggers::item_count(&r.waypoints, Some(s)) + t.mission_items()
    );
    req.params.max_mission_items = Some((whole - 5) as u64);
    let fit = plan_request(&req, &Limits::default(), &Control::new()).expect("fits");
    let plan = qgc_plan(&fit, &fit.waypoints, &MissionOptions::default()).unwrap();
    assert!(
        plan.mission.items.len() <= whole - 5,
        "{}",
        plan.mission.items.len()
    );
}
