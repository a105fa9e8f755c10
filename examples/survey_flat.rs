//! The README's survey table: GSD and overlap achieved over the example terrain by
//! fm2cover's path (constant height above the ground) and by a flat-altitude survey
//! of the same bands, the same camera and trigger distance, flown at one altitude set
//! at the highest ground under its lines plus the same height, as a flat survey must
//! be to keep its clearance.
//!
//! `cargo run --example survey_flat` prints the table in Markdown.

use fm2cover::control::Control;
use fm2cover::plan::survey::{survey_report, SurveyReport};
use fm2cover::plan::{plan, validate};
use fm2cover::request::Limits;

fn main() {
    let req = fm2cover::examples::paper_survey();
    let (limits, control) = (Limits::default(), Control::new());
    let (mission, _) = validate(&req, &limits, &control).expect("valid");
    let r = plan(&mission, &limits, &control).expect("plans");
    let fm2 = r.survey.as_ref().expect("a survey");
    let s = &fm2.settings;

    // The flat survey: the zigzag sampled every metre at one altitude.
    let map = &mission.map;
    let mut line: Vec<[f64; 2]> = Vec::new();
    for w in r.zigzag.windows(2) {
        let n = (fm2cover::geometry::dist2(w[0], w[1]).ceil() as usize).max(1);
        line.extend((0..n).map(|k| {
            let t = k as f64 / n as f64;
            [
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ]
        }));
    }
    line.extend(r.zigzag.last().copied());
    let highest = line
        .iter()
        .map(|q| map.ground(q[0], q[1]))
        .fold(f64::NEG_INFINITY, f64::max);
    let z = highest + s.height_m;
    let flat_path: Vec<[f64; 3]> = line.iter().map(|q| [q[0], q[1], z]).collect();
    let flat = survey_report(map, &r.area, &flat_path, &r.bands, s, Some(12.0), &control)
        .expect("measured");

    println!(
        "{} at {:.1} cm/px ({:.1} m above the ground), side {:.0} %, front {:.0} %: bands {:.1} m apart, photos every {:.1} m.\n",
        s.camera.name,
        s.gsd_cm,
        s.height_m,
        100.0 * s.side_overlap,
        100.0 * s.front_overlap,
        s.band_spacing_m,
        s.trigger_distance_m
    );
    println!("| survey | photos | GSD cm/px min / mean / max | front overlap min / mean / max | side overlap min / mean / max | footprint coverage |");
    println!("|---|---|---|---|---|---|");
    row("fm2cover (constant height above the ground)", fm2);
    row(
        &format!(
            "flat at {z:.1} m (highest ground {highest:.1} m + {:.1} m)",
            s.height_m
        ),
        &flat,
    );
}

fn row(name: &str, s: &SurveyReport) {
    let pct = |v: f64| format!("{:.1}", 100.0 * v);
    println!(
        "| {name} | {} | {:.2} / {:.2} / {:.2} | {} / {} / {} % | {} / {} / {} % | {} % |",
        s.photo_count,
        s.gsd_cm.min,
        s.gsd_cm.mean,
        s.gsd_cm.max,
        pct(s.front_overlap.min),
        pct(s.front_overlap.mean),
        pct(s.front_overlap.max),
        pct(s.side_overlap.min),
        pct(s.side_overlap.mean),
        pct(s.side_overlap.max),
        pct(s.footprint_covered_fraction),
    );
}
