//! DE's best zigzag against a dense sweep of the angle: costs, not angles,
//! are compared, since near-equal minima can lie far apart.

use fm2cover::control::Control;
use fm2cover::coverage;
use fm2cover::optimize::{minimize, Boundary, Bounds, DeSettings};

fn polygons() -> Vec<(&'static str, Vec<[f64; 2]>, f64)> {
    let many: Vec<[f64; 2]> = (0..60)
        .map(|k| {
            let t = k as f64 / 60.0 * std::f64::consts::TAU;
            let r = 300.0 + 60.0 * (3.0 * t).sin() + 25.0 * (7.0 * t).cos();
            [600.0 + r * t.cos(), 450.0 + 0.8 * r * t.sin()]
        })
        .collect();
    let mut cw = vec![
        [100.0, 100.0],
        [520.0, 160.0],
        [610.0, 430.0],
        [330.0, 560.0],
        [90.0, 380.0],
    ];
    let ccw = cw.clone();
    cw.reverse();
    vec![
        ("convex pentagon, counter-clockwise", ccw, 80.0),
        ("convex pentagon, clockwise", cw, 80.0),
        (
            "L-shape",
            vec![
                [0.0, 0.0],
                [600.0, 0.0],
                [600.0, 200.0],
                [250.0, 200.0],
                [250.0, 500.0],
                [0.0, 500.0],
            ],
            70.0,
        ),
        (
            "elongated sliver",
            vec![[0.0, 0.0], [1500.0, 220.0], [1480.0, 330.0], [-20.0, 90.0]],
            60.0,
        ),
        ("many-vertex blob", many, 80.0),
        (
            "paper example area",
            fm2cover::examples::paper().area.polygon.unwrap(),
            80.0,
        ),
    ]
}

fn sweep(poly: &[[f64; 2]], d: f64, lo: f64, hi: f64) -> f64 {
    let steps = ((hi - lo) / 0.05).round() as usize;
    (0..=steps)
        .map(|k| coverage::cost(poly, lo + k as f64 * 0.05, d))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn de_best_cost_is_within_a_tenth_of_a_percent_of_a_dense_sweep() {
    for (name, poly, d) in polygons() {
        let reference = sweep(&poly, d, 0.0, 360.0);
        let bounds = Bounds {
            lo: vec![0.0],
            hi: vec![360.0],
            boundary: Boundary::Wrap,
        };
        let out = minimize(
            |x: &[f64]| coverage::cost(&poly, x[0], d),
            &bounds,
            &DeSettings::default(),
            &Control::new(),
        )
        .unwrap();
        let best = out.best.cost;
        assert!(
            best <= reference * 1.001,
            "{name}: DE best {best:.3} m vs sweep {reference:.3} m ({:+.3} %)",
            100.0 * (best / reference - 1.0)
        );
        // DE may beat the 0.05° grid, never the true minimum by more than the grid's resolution allows.
        assert!(
            best >= reference * (1.0 - 1e-3),
            "{name}: {best} below the sweep {reference}"
        );
    }
}

#[test]
fn de_on_the_papers_range_finds_that_ranges_minimum() {
    for (name, poly, d) in polygons() {
        let reference = sweep(&poly, d, 1.0, 89.0);
        let bounds = Bounds {
            lo: vec![1.0],
            hi: vec![89.0],
            boundary: Boundary::Midpoint,
        };
        let out = minimize(
            |x: &[f64]| coverage::cost(&poly, x[0], d),
            &bounds,
            &DeSettings::default(),
            &Control::new(),
        )
        .unwrap();
        assert!(
            (1.0..=89.0).contains(&out.best.x[0]),
            "{name}: α {} outside [1, 89]",
            out.best.x[0]
        );
        assert!(
            out.best.cost <= reference * 1.001,
            "{name}: DE best {:.3} m vs sweep {reference:.3} m over [1°, 89°]",
            out.best.cost
        );
    }
}
