//! The corpus's bad holes and no-fly zones: each a 422 at its pointer, every other
//! field valid (the base's area is the rectangle (40, 40)–(160, 110)).

use serde_json::{json, Value};

use super::{invalid, with, Case};

fn square(x: f64, y: f64, s: f64) -> Value {
    json!([[x, y], [x + s, y], [x + s, y + s], [x, y + s]])
}

/// `n` 2 m squares in rows inside the base's area.
fn tiny_squares(n: usize) -> Vec<Value> {
    (0..n)
        .map(|k| {
            square(
                42.0 + 3.0 * (k % 39) as f64,
                42.0 + 3.0 * (k / 39) as f64,
                2.0,
            )
        })
        .collect()
}

pub(super) fn cases() -> Vec<Case> {
    vec![
        invalid(
            "a hole crossing the outer ring",
            with(|v| v["area"]["holes"] = json!([square(150.0, 50.0, 20.0)])),
            "/area/holes/0",
        )
        .saying("outer ring"),
        invalid(
            "two holes crossing each other",
            with(|v| {
                v["area"]["holes"] = json!([square(50.0, 50.0, 20.0), square(60.0, 60.0, 20.0)])
            }),
            "/area/holes/1",
        )
        .saying("overlaps hole 0"),
        invalid(
            "holes covering the whole area",
            with(|v| {
                v["area"]["holes"] = json!([
                    [[40, 40], [160, 40], [160, 110]],
                    [[40, 40], [160, 110], [40, 110]]
                ])
            }),
            "/area/holes",
        )
        .saying("whole area"),
        invalid(
            "a self-intersecting hole",
            with(|v| v["area"]["holes"] = json!([[[50, 50], [70, 70], [70, 50], [50, 70]]])),
            "/area/holes/0",
        ),
        invalid(
            "a hole of one repeated point",
            with(|v| v["area"]["holes"] = json!([[[50, 50], [50, 50], [50, 50]]])),
            "/area/holes/0",
        ),
        invalid(
            "a hole of zero area",
            with(|v| v["area"]["holes"] = json!([[[50, 50], [60, 50], [70, 50]]])),
            "/area/holes/0",
        ),
        invalid(
            "more holes than the limit",
            with(|v| v["area"]["holes"] = json!(tiny_squares(2001))),
            "/area/holes",
        )
        .saying("limit"),
        invalid(
            "a self-intersecting no-fly zone",
            with(|v| v["no_fly"] = json!([{"polygon": [[50, 50], [70, 70], [70, 50], [50, 70]]}])),
            "/no_fly/0/polygon",
        ),
        invalid(
            "a no-fly zone of two points",
            with(|v| v["no_fly"] = json!([{"polygon": [[50, 50], [70, 70]]}])),
            "/no_fly/0/polygon",
        ),
        invalid(
            "a no-fly zone over home",
            with(|v| {
                v["params"]["home"] = json!([100, 75]);
                v["no_fly"] = json!([{"polygon": square(90.0, 65.0, 20.0)}]);
            }),
            "/no_fly/0",
        )
        .saying("params.home"),
        invalid(
            "more no-fly zones than the limit",
            with(|v| {
                let zones: Vec<Value> = tiny_squares(2001)
                    .into_iter()
                    .map(|p| json!({"polygon": p}))
                    .collect();
                v["no_fly"] = json!(zones);
            }),
            "/no_fly",
        )
        .saying("limit"),
    ]
}
