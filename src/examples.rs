//! Ready request bodies: the built-in scenarios served by `GET /v1/examples/{name}`
//! and printed by `fm2cover example NAME`.

use crate::request::{AreaSpec, DeSpec, MapSpec, ParamsSpec, PlanRequest};
use crate::terrain::{GeoOrigin, SyntheticTerrain};

/// Names of the built-in examples.
pub const NAMES: &[&str] = &["paper"];

/// The example called `name`, if there is one.
pub fn example(name: &str) -> Option<PlanRequest> {
    match name {
        "paper" => Some(paper()),
        _ => None,
    }
}

/// The paper-like scenario: the synthetic 118 × 87 × 40 map of 10 m cells (rough,
/// several peaks and valleys), an irregular eight-sided area of about 0.33 km² with a
/// notch on its west side, bands 80 m apart flown 10 m above the ground, p1 = 0.5,
/// p2 = 1.3, DE with population 20 over 30 generations (§V of the paper).
pub fn paper() -> PlanRequest {
    PlanRequest {
        map: MapSpec {
            synthetic: Some(SyntheticTerrain::default()),
            origin: Some(GeoOrigin {
                lat: 40.3325,
                lon: -3.7654,
            }),
            ..MapSpec::default()
        },
        area: AreaSpec {
            polygon: Some(vec![
                [250.0, 180.0],
                [610.0, 140.0],
                [880.0, 250.0],
                [930.0, 520.0],
                [800.0, 700.0],
                [520.0, 730.0],
                [380.0, 520.0],
                [220.0, 420.0],
            ]),
            ..AreaSpec::default()
        },
        params: ParamsSpec {
            band_spacing_m: Some(80.0),
            flight_level_m: Some(10.0),
            p1: Some(0.5),
            p2: Some(1.3),
            w_max: Some(0.5),
            angle_range_deg: Some([0.0, 360.0]),
            de: Some(DeSpec {
                population: Some(20),
                generations: Some(30),
                f: Some(0.8),
                cr: Some(0.9),
                seed: Some(1),
            }),
            ..ParamsSpec::default()
        },
        no_fly: Vec::new(),
        fleet: None,
        reserve_fraction: None,
        min_separation_m: None,
    }
}

/// README's survey: [`paper`] with a Sony a6000 16 mm at 2 cm/px, 60 % side and 70 %
/// front overlap, 12 m/s; the spacing and height come from the camera. Not among
/// [`NAMES`]: the tests, `examples/survey_flat.rs` and the README share it.
pub fn paper_survey() -> PlanRequest {
    let mut req = paper();
    let p = &mut req.params;
    p.band_spacing_m = None;
    p.flight_level_m = None;
    p.camera = Some(crate::request::CameraSpec::Name("Sony a6000 16mm".into()));
    p.gsd_cm = Some(2.0);
    p.side_overlap = Some(0.6);
    p.front_overlap = Some(0.7);
    p.speed_mps = Some(12.0);
    req
}
