//! The survey settings of `params`: the camera, the GSD or height, the overlaps and
//! the trigger mode, checked; the band spacing and the flight level they give.

use crate::terrain::Map;

use super::camera::{self, Camera, Survey};
use super::wire::{CameraFields, CameraSpec, ParamsSpec};
use super::FieldError;

/// Default side and front overlap (QGroundControl's CameraCalc defaults).
pub const DEFAULT_OVERLAP: f64 = 0.7;
/// Overlaps are fractions in [0, MAX_OVERLAP).
pub const MAX_OVERLAP: f64 = 0.95;
/// The photos are at least a band spacing over this apart …
pub const MIN_TRIGGER_FRACTION: f64 = 100.0;
/// … and at least this many metres.
pub const MIN_TRIGGER_M: f64 = 0.1;
/// The fastest ground speed taken (m/s): well past any survey aircraft.
pub const MAX_SPEED_MPS: f64 = 100.0;

/// What the survey settings decide of the plan.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SurveyParse {
    /// The survey, when a camera is given and every value is usable.
    pub survey: Option<Survey>,
    /// The band spacing the camera gives (m), to plan with instead of the default.
    pub band_spacing_m: Option<f64>,
    /// The flight level `gsd_cm` gives (m).
    pub flight_level_m: Option<f64>,
}

/// Check the survey settings of `spec`, every error pushed to `errors`.
pub(super) fn parse_survey(
    spec: &ParamsSpec,
    map: Option<&Map>,
    errors: &mut Vec<FieldError>,
) -> SurveyParse {
    let none = SurveyParse {
        survey: None,
        band_spacing_m: None,
        flight_level_m: None,
    };
    let Some(given) = &spec.camera else {
        for (set, name) in [
            (spec.gsd_cm.is_some(), "gsd_cm"),
            (spec.side_overlap.is_some(), "side_overlap"),
            (spec.front_overlap.is_some(), "front_overlap"),
            (spec.trigger_in_turns.is_some(), "trigger_in_turns"),
            (spec.hover_and_capture.is_some(), "hover_and_capture"),
        ] {
            if set {
                errors.push(FieldError::new(
                    format!("/params/{name}"),
                    "needs params.camera: give the survey camera, or drop this field",
                ));
            }
        }
        return none;
    };
    let before = errors.len();
    let camera = camera_of(given, errors);
    if spec.band_spacing_m.is_some() {
        errors.push(FieldError::new(
            "/params/band_spacing_m",
            "drop band_spacing_m: with params.camera the band spacing follows from the camera, the height (gsd_cm or flight_level_m) and side_overlap",
        ));
    }
    let side = overlap(spec.side_overlap, "side_overlap", errors);
    let front = overlap(spec.front_overlap, "front_overlap", errors);
    let height = match (spec.gsd_cm, spec.flight_level_m) {
        (Some(_), Some(_)) => {
            errors.push(FieldError::new(
                "/params/gsd_cm",
                "give gsd_cm or flight_level_m, not both: one gives the other (drop one)",
            ));
            None
        }
        (None, None) => {
            errors.push(FieldError::new(
                "/params/gsd_cm",
                "with params.camera give gsd_cm (cm/px) or flight_level_m (m above the ground)",
            ));
            None
        }
        (Some(gsd), None) if !(gsd.is_finite() && gsd > 0.0) => {
            errors.push(FieldError::new(
                "/params/gsd_cm",
                format!("must be a positive finite number, got {gsd}"),
            ));
            None
        }
        (Some(gsd), None) => camera.as_ref().map(|c| (c.height_for_gsd(gsd), true)),
        (None, Some(level)) => Some((level, false)),
    };
    if let (Some((h, true)), Some(map)) = (height, map) {
        if h < map.cell_size() {
            errors.push(FieldError::new(
                "/params/gsd_cm",
                format!(
                    "puts the flight level at {h:.2} m, under the map's cell ({} m) above the ground: the path keeps its clearance in whole cells and cannot fly that low; ask for a coarser GSD",
                    map.cell_size()
                ),
            ));
        }
    }
    let (Some(camera), Some((h, from_gsd))) = (camera, height) else {
        return none;
    };
    if errors.len() > before || !(h.is_finite() && h > 0.0) {
        return none;
    }
    let mut survey = Survey::new(camera, h, side, front);
    // Photos are counted and measured one by one: a trigger distance far below the
    // band spacing (no real camera gives one under a 25th) would make millions.
    let least = (survey.band_spacing_m / MIN_TRIGGER_FRACTION).max(MIN_TRIGGER_M);
    if survey.trigger_distance_m < least {
        errors.push(FieldError::new(
            "/params/front_overlap",
            format!(
                "the photos would be {:.3} m apart, under {least:.3} m (a {MIN_TRIGGER_FRACTION}th of the band spacing, and at least {MIN_TRIGGER_M} m): lower front_overlap or check the camera's image height",
                survey.trigger_distance_m
            ),
        ));
        return none;
    }
    survey.trigger_in_turns = spec.trigger_in_turns.unwrap_or(false);
    survey.hover_and_capture = spec.hover_and_capture.unwrap_or(false);
    SurveyParse {
        band_spacing_m: Some(survey.band_spacing_m),
        flight_level_m: from_gsd.then_some(h),
        survey: Some(survey),
    }
}

/// The ground speed: positive and at most [`MAX_SPEED_MPS`].
pub(super) fn speed(given: Option<f64>, errors: &mut Vec<FieldError>) -> Option<f64> {
    let v = given?;
    if !(v.is_finite() && v > 0.0 && v <= MAX_SPEED_MPS) {
        errors.push(FieldError::new(
            "/params/speed_mps",
            format!("must be in (0, {MAX_SPEED_MPS}] m/s, got {v}"),
        ));
    }
    Some(v)
}

/// The mission item budget: a positive count (whether the mission can fit it is
/// known only once the bands are: the plan checks that).
pub(super) fn max_items(given: Option<u64>, errors: &mut Vec<FieldError>) -> Option<usize> {
    let n = given?;
    if n == 0 {
        errors.push(FieldError::new(
            "/params/max_mission_items",
            "must be at least 1",
        ));
    }
    Some(usize::try_from(n).unwrap_or(usize::MAX))
}

/// An overlap in [0, MAX_OVERLAP), [`DEFAULT_OVERLAP`] when not given.
fn overlap(given: Option<f64>, name: &str, errors: &mut Vec<FieldError>) -> f64 {
    let v = given.unwrap_or(DEFAULT_OVERLAP);
    if !(v.is_finite() && (0.0..MAX_OVERLAP).contains(&v)) {
        errors.push(FieldError::new(
            format!("/params/{name}"),
            format!("must be a fraction in [0, {MAX_OVERLAP}), got {v}"),
        ));
    }
    v
}

/// The camera a name or figures give.
fn camera_of(given: &CameraSpec, errors: &mut Vec<FieldError>) -> Option<Camera> {
    match given {
        CameraSpec::Name(name) => {
            let found = camera::by_name(name);
            if found.is_none() {
                let shown: String = name.chars().take(64).collect();
                errors.push(FieldError::new(
                    "/params/camera",
                    format!(
                        "unknown camera {shown:?}; known: {} (or give sensor_width_mm, sensor_height_mm, image_width_px, image_height_px and focal_length_mm)",
                        camera::names().join(", ")
                    ),
                ));
            }
            found
        }
        CameraSpec::Fields(f) => camera_from_fields(f, errors),
    }
}

/// A camera from its figures: each needed, positive and below a bound no real
/// camera reaches (pixel counts whole).
fn camera_from_fields(f: &CameraFields, errors: &mut Vec<FieldError>) -> Option<Camera> {
    let before = errors.len();
    let mut figure = |v: Option<f64>, name: &str, most: f64, whole: bool| -> f64 {
        let at = format!("/params/camera/{name}");
        match v {
            None => errors.push(FieldError::new(
                at,
                "is needed for a camera given by its figures",
            )),
            Some(v) if !(v.is_finite() && v > 0.0 && v <= most) => errors.push(FieldError::new(
                at,
                format!("must be a positive number up to {most}, got {v}"),
            )),
            Some(v) if whole && v.fract() != 0.0 => errors.push(FieldError::new(
                at,
                format!("must be a whole number of pixels, got {v}"),
            )),
            Some(_) => {}
        }
        v.unwrap_or(0.0)
    };
    let sw = figure(f.sensor_width_mm, "sensor_width_mm", 1000.0, false);
    let sh = figure(f.sensor_height_mm, "sensor_height_mm", 1000.0, false);
    let iw = figure(f.image_width_px, "image_width_px", 1e6, true);
    let ih = figure(f.image_height_px, "image_height_px", 1e6, true);
    let focal = figure(f.focal_length_mm, "focal_length_mm", 10_000.0, false);
    let interval = f.min_trigger_interval_s.unwrap_or(0.0);
    if !(interval.is_finite() && (0.0..=3600.0).contains(&interval)) {
        errors.push(FieldError::new(
            "/params/camera/min_trigger_interval_s",
            format!("must be in [0, 3600] s, got {interval}"),
        ));
    }
    (errors.len() == before).then(|| Camera {
        name: "Custom Camera".into(),
        sensor_width_mm: sw,
        sensor_height_mm: sh,
        image_width_px: iw,
        image_height_px: ih,
        focal_length_mm: focal,
        landscape: f.landscape.unwrap_or(true),
        min_trigger_interval_s: interval,
    })
}

/// Errors the later checks found at `/params/flight_level_m` or
/// `/params/band_spacing_m` when the survey derived those values: pointed at the
/// field the request gave (`gsd_cm`, or `flight_level_m` for the spacing), saying
/// which derived value failed.
pub(super) fn repoint(errors: &mut [FieldError], spec: &ParamsSpec) {
    if spec.camera.is_none() {
        return;
    }
    let height_field = if spec.gsd_cm.is_some() {
        "/params/gsd_cm"
    } else {
        "/params/flight_level_m"
    };
    for e in errors.iter_mut() {
        if e.pointer == "/params/flight_level_m" && spec.gsd_cm.is_some() {
            e.pointer = height_field.into();
            e.message = format!("the flight level gsd_cm gives: {}", e.message);
        } else if e.pointer == "/params/band_spacing_m" && spec.band_spacing_m.is_none() {
            e.pointer = height_field.into();
            e.message = format!(
                "the band spacing the camera, this height and side_overlap give: {}",
                e.message
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{errors_of, flat, from_json, Limits, PlanRequest};
    use serde_json::{json, Value};

    /// The flat test request with a camera instead of the band spacing.
    fn with_camera(camera: Value, f: impl FnOnce(&mut Value)) -> Value {
        let mut v = flat();
        v["params"] = json!({"camera": camera, "flight_level_m": 30});
        f(&mut v);
        v
    }

    fn pointers(v: Value) -> Vec<String> {
        errors_of(v).into_iter().map(|e| e.pointer).collect()
    }

    #[test]
    fn a_named_camera_gives_the_spacing_and_the_gsd_the_height() {
        let v =
            with_camera(
                json!("Sony a6000 16mm"),
                |v| {
                    v["params"] =
                        json!({"camera": "sony a6000 16mm", "gsd_cm": 0.9, "side_overlap": 0.6})
                },
            );
        let req: PlanRequest = from_json(&serde_json::to_vec(&v).unwrap()).unwrap();
        let p = req.parse(&Limits::default()).unwrap().params;
        let s = p.survey.unwrap();
        // H = 6000 · 0.9 · 16 / (23.5 · 100), spacing = 6000 · 0.009 · 0.4.
        let h = 6000.0 * 0.9 * 16.0 / 2350.0;
        assert!((p.flight_level_m - h).abs() < 1e-12);
        assert!((p.band_spacing_m - 21.6).abs() < 1e-12);
        assert!((s.trigger_distance_m - 4000.0 * 0.009 * 0.3).abs() < 1e-12);
        assert!((s.front_overlap, s.trigger_in_turns) == (0.7, false));
    }

    #[test]
    fn a_camera_by_its_figures_is_checked_field_by_field_at_once() {
        let v = with_camera(
            json!({"sensor_width_mm": 0, "image_width_px": 4000.5, "image_height_px": 3000,
                   "focal_length_mm": -3, "min_trigger_interval_s": -1}),
            |_| {},
        );
        assert_eq!(
            pointers(v),
            [
                "/params/camera/sensor_width_mm",
                "/params/camera/sensor_height_mm",
                "/params/camera/image_width_px",
                "/params/camera/focal_length_mm",
                "/params/camera/min_trigger_interval_s",
            ]
        );
    }

    #[test]
    fn bad_survey_values_are_refused_with_their_pointers() {
        let e = errors_of(with_camera(json!("Hasselblad"), |_| {}));
        assert_eq!(e[0].pointer, "/params/camera");
        assert!(
            e[0].message.contains("known: Sony a6000 16mm,"),
            "{}",
            e[0].message
        );
        let e = errors_of(with_camera(json!("Sony a6000 16mm"), |v| {
            v["params"]["band_spacing_m"] = json!(40)
        }));
        assert!(
            e[0].pointer == "/params/band_spacing_m"
                && e[0].message.starts_with("drop band_spacing_m")
        );
        for bad in [-0.1, 0.95, 1.0] {
            for field in ["side_overlap", "front_overlap"] {
                let v = with_camera(json!("Sony a6000 16mm"), |v| {
                    v["params"][field] = json!(bad)
                });
                assert_eq!(pointers(v), [format!("/params/{field}")]);
            }
        }
        let v = with_camera(json!("Sony a6000 16mm"), |v| {
            v["params"]["gsd_cm"] = json!(1)
        });
        assert_eq!(pointers(v), ["/params/gsd_cm"]);
        let v = with_camera(json!("Sony a6000 16mm"), |v| {
            v["params"] = json!({"camera": "Sony a6000 16mm"})
        });
        assert_eq!(pointers(v), ["/params/gsd_cm"]);
        // 0.05 cm/px is 2 m up, under a 10 m cell; 5 cm/px is 204 m, past the grid's 100 m.
        for gsd in [0.05, 5.0] {
            let v = with_camera(json!("Sony a6000 16mm"), |v| {
                v["params"] = json!({"camera": "Sony a6000 16mm", "gsd_cm": gsd})
            });
            assert_eq!(pointers(v), ["/params/gsd_cm"], "{gsd}");
        }
        let mut v = flat();
        v["params"]["front_overlap"] = json!(0.8);
        v["params"]["speed_mps"] = json!(0);
        v["params"]["max_mission_items"] = json!(0);
        assert_eq!(
            pointers(v),
            [
                "/params/front_overlap",
                "/params/speed_mps",
                "/params/max_mission_items"
            ]
        );
    }

    #[test]
    fn photos_far_closer_than_the_band_spacing_are_refused() {
        // A 6000 × 1 px image: photos 3 mm apart at 70 % front overlap.
        let v = with_camera(
            json!({"sensor_width_mm": 23.5, "sensor_height_mm": 15.6, "image_width_px": 6000,
                   "image_height_px": 1, "focal_length_mm": 16}),
            |_| {},
        );
        let e = errors_of(v);
        assert!(
            e.len() == 1 && e[0].pointer == "/params/front_overlap",
            "{e:?}"
        );
        assert!(e[0].message.contains("apart"), "{}", e[0].message);
    }

    #[test]
    fn a_derived_spacing_that_fails_is_pointed_at_the_height_given() {
        // The a6000 at 300 m sees 440 m across: wider than this 200 m map.
        let v = with_camera(json!("Sony a6000 16mm"), |v| {
            v["params"]["flight_level_m"] = json!(300);
            v["params"]["side_overlap"] = json!(0);
            v["map"]["layers"] = json!(40);
        });
        let e = errors_of(v);
        assert!(
            e.iter().any(|e| e.pointer == "/params/flight_level_m"
                && e.message.starts_with("the band spacing the camera")),
            "{e:?}"
        );
    }
}
