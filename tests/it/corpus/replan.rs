//! The corpus's bad replans (`/v1/replan`): the detour's and the stateless replan's
//! fields, each a 422 at its pointer, every other field valid.

use serde_json::{json, Value};

use super::{answer, base, invalid, Body, Case, TIMEOUT};
use crate::api::spawn_app;

/// The corpus's base request replanned from a point over its area.
fn replan_base() -> Value {
    let mut v = base();
    v["alpha_deg"] = json!(0.0);
    v["position"] = json!([100.0, 65.0, 25.0]);
    v["obstacles"] = json!([{"polygon": [[90, 50], [110, 50], [110, 70]], "top_m": 60}]);
    v
}

fn replan_with(f: impl FnOnce(&mut Value)) -> Body {
    let mut v = replan_base();
    f(&mut v);
    Body::Json(v)
}

/// The replan base with the field `f` sets to `"@@"` replaced by the literal `token`.
fn replan_literal(f: impl FnOnce(&mut Value), token: &str) -> Body {
    let mut v = replan_base();
    f(&mut v);
    Body::Text(v.to_string().replacen("\"@@\"", token, 1))
}

pub(super) fn cases() -> Vec<Case> {
    vec![
        invalid(
            "a velocity that is not a number",
            replan_literal(
                |v| v["obstacles"][0]["velocity_mps"] = json!([1.0, "@@"]),
                "NaN",
            ),
            "/obstacles/0/velocity_mps/1",
        ),
        invalid(
            "a velocity faster than any obstacle",
            replan_with(|v| v["obstacles"][0]["velocity_mps"] = json!([1e6, 0.0])),
            "/obstacles/0/velocity_mps",
        ),
        invalid(
            "a velocity of one component",
            replan_with(|v| v["obstacles"][0]["velocity_mps"] = json!([1.0])),
            "/obstacles/0/velocity_mps",
        ),
        invalid(
            "an old path of one point",
            replan_with(|v| v["old_path"] = json!([[100.0, 65.0, 25.0]])),
            "/old_path",
        ),
        invalid(
            "an old path off the map",
            replan_with(|v| v["old_path"] = json!([[100.0, 65.0, 25.0], [5000.0, 65.0, 25.0]])),
            "/old_path/1",
        ),
        invalid(
            "an old path of pairs",
            replan_with(|v| v["old_path"] = json!([[100.0, 65.0], [120.0, 65.0]])),
            "/old_path/0",
        ),
        invalid(
            "an old path with a plan_id",
            replan_with(|v| {
                v["old_path"] = json!([[100.0, 65.0, 25.0], [120.0, 65.0, 25.0]]);
                v["plan_id"] = json!("not-a-job");
            }),
            "/old_path",
        ),
        invalid(
            "cover_missed that is not a boolean",
            replan_with(|v| v["cover_missed"] = json!("yes")),
            "/cover_missed",
        ),
        invalid(
            "a no-fly zone of two points",
            replan_with(|v| v["no_fly"] = json!([{"polygon": [[10, 10], [20, 10]]}])),
            "/no_fly/0/polygon",
        ),
        invalid(
            "a no-fly zone of negative margin",
            replan_with(|v| {
                v["no_fly"] = json!([{"polygon": [[10, 10], [20, 10], [20, 20]], "margin_m": -1}])
            }),
            "/no_fly/0/margin_m",
        ),
        invalid(
            "the UAV in a no-fly zone",
            replan_with(|v| {
                v["no_fly"] = json!([{"polygon": [[90, 55], [110, 55], [110, 75], [90, 75]]}])
            }),
            "/no_fly/0",
        ),
        invalid(
            "allow_overfly that is not a boolean",
            replan_with(|v| v["params"]["allow_overfly"] = json!(1)),
            "/params/allow_overfly",
        ),
    ]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_bad_replan_of_the_corpus_is_refused_with_its_status_and_pointer() {
    let app = spawn_app().await;
    let mut wrong = Vec::new();
    for case in cases() {
        let got = tokio::time::timeout(TIMEOUT, answer(&app, "/v1/replan", &case))
            .await
            .unwrap_or_else(|_| panic!("{} did not answer", case.name));
        if !got.answers(&case) {
            wrong.push(format!(
                "{}: {got:?}, expected ({}, {}, {:?})",
                case.name, case.status, case.kind, case.pointer
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    app.stop().await.unwrap();
}
