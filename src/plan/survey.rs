//! The survey report of a plan: the photos along the flown path, what GSD and overlap
//! they achieve, how much of the area their footprints cover, and the warnings a
//! pilot must see.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::photos::{self, BandSpan, Photo, Spread};
use crate::control::{Cancelled, Control};
use crate::coverage::Band;
use crate::request::camera::Survey;
use crate::terrain::Map;

/// Most samples of the footprint coverage raster: its step is the larger of half a
/// metre and what keeps the area's box under this many.
const MAX_COVERAGE_SAMPLES: f64 = 250_000.0;

/// The survey part of a plan's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SurveyReport {
    /// The camera and the distances it gives at the planned height.
    pub settings: Survey,
    /// The band entries and exits on the path, in flight order: where the missions
    /// start and stop triggering.
    pub bands: Vec<BandSpan>,
    /// How many photos.
    pub photo_count: usize,
    /// The photos, in flight order.
    pub photos: Vec<Photo>,
    /// GSD of the photos (cm/px), from each photo's height above its ground.
    pub gsd_cm: Spread,
    /// Front overlap between consecutive photos on a band, from their distance and
    /// their footprints' lengths along the track.
    pub front_overlap: Spread,
    /// Side overlap between each photo and the nearest photo on the next band, from
    /// their distance across the track and their footprints' widths.
    pub side_overlap: Spread,
    /// Fraction of the area inside the union of the photos' footprints.
    pub footprint_covered_fraction: f64,
    /// The fastest ground speed (m/s) at which the camera's shortest trigger interval
    /// still allows the trigger distance; `None` when the camera's interval is not known.
    pub max_speed_mps: Option<f64>,
    /// Time between photos (s) at `params.speed_mps`, when given.
    pub photo_interval_s: Option<f64>,
    /// What the pilot must know: a speed too fast for the camera.
    pub warnings: Vec<String>,
}

/// The survey report of `path` over `bands` (flight order).
pub fn survey_report(
    map: &Map,
    area: &[[f64; 2]],
    path: &[[f64; 3]],
    bands: &[Band],
    survey: &Survey,
    speed_mps: Option<f64>,
    control: &Control,
) -> Result<SurveyReport, Cancelled> {
    let spans = photos::band_spans(path, bands);
    control.checkpoint()?;
    let shots = photos::photos(map, path, &spans, survey);
    control.checkpoint()?;
    let footprints: Vec<[[f64; 2]; 4]> = shots.iter().map(|p| footprint(p, survey)).collect();
    let covered = footprint_coverage(area, &footprints, control)?;
    let interval = survey.camera.min_trigger_interval_s;
    let max_speed_mps = (interval > 0.0).then(|| survey.trigger_distance_m / interval);
    let photo_interval_s = speed_mps.map(|v| survey.trigger_distance_m / v);
    let mut warnings = Vec::new();
    if let (Some(v), Some(most)) = (speed_mps, max_speed_mps) {
        if v > most {
            warnings.push(format!(
                "at {v} m/s photos {:.2} m apart come every {:.2} s, faster than the camera's shortest interval of {interval} s: fly at most {most:.2} m/s, or lower front_overlap",
                survey.trigger_distance_m,
                survey.trigger_distance_m / v
            ));
        }
    }
    Ok(SurveyReport {
        settings: survey.clone(),
        bands: spans,
        photo_count: shots.len(),
        gsd_cm: Spread::of(shots.iter().map(|p| p.gsd_cm)),
        front_overlap: Spread::of(front_overlaps(&shots, survey)),
        side_overlap: Spread::of(side_overlaps(&shots, survey)),
        photos: shots,
        footprint_covered_fraction: covered,
        max_speed_mps,
        photo_interval_s,
        warnings,
    })
}

/// Footprint (across, along) of a photo at its own height above its ground.
fn size(p: &Photo, survey: &Survey) -> (f64, f64) {
    survey.camera.footprint_m(p.position[2] - p.ground_m)
}

/// The overlap of two footprints of lengths `a` and `b` whose centres are `d` apart
/// along that axis: the shared length over the mean length.
fn overlap(a: f64, b: f64, d: f64) -> f64 {
    1.0 - 2.0 * d / (a + b)
}

/// Front overlaps of consecutive photos on the same band.
fn front_overlaps<'a>(shots: &'a [Photo], survey: &'a Survey) -> impl Iterator<Item = f64> + 'a {
    shots.windows(2).filter_map(move |w| {
        let (p, q) = (&w[0], &w[1]);
        (p.band.is_some() && p.band == q.band).then(|| {
            let d = (q.position[0] - p.position[0]).hypot(q.position[1] - p.position[1]);
            overlap(size(p, survey).1, size(q, survey).1, d)
        })
    })
}

/// Side overlaps: each photo on a band against the nearest photo on the next band,
/// where the two footprints meet along the track. The next band's photos are sorted
/// along the band, so each search looks at a few neighbours only.
fn side_overlaps(shots: &[Photo], survey: &Survey) -> Vec<f64> {
    let bands = shots
        .iter()
        .filter_map(|p| p.band)
        .max()
        .map_or(0, |b| b + 1);
    let mut on: Vec<Vec<&Photo>> = vec![Vec::new(); bands];
    for p in shots {
        if let Some(b) = p.band {
            on[b].push(p);
        }
    }
    let xy = |p: &Photo| [p.position[0], p.position[1]];
    let mut out = Vec::new();
    for k in 0..bands.saturating_sub(1) {
        let (here, next) = (&on[k], &on[k + 1]);
        let (Some(first), Some(last)) = (here.first(), here.last()) else {
            continue;
        };
        let (a, b) = (xy(first), xy(last));
        let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(1e-9);
        let dir = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let along = |p: &Photo| p.position[0] * dir[0] + p.position[1] * dir[1];
        let mut sorted: Vec<(f64, &Photo)> = next.iter().map(|q| (along(q), *q)).collect();
        sorted.sort_by(|x, y| x.0.total_cmp(&y.0));
        for p in here {
            let at = sorted.partition_point(|(s, _)| *s < along(p));
            let lo = at.saturating_sub(3);
            let hi = (at + 3).min(sorted.len());
            let nearest = sorted[lo..hi].iter().map(|(_, q)| *q).min_by(|x, y| {
                let dx = (x.position[0] - p.position[0]).hypot(x.position[1] - p.position[1]);
                let dy = (y.position[0] - p.position[0]).hypot(y.position[1] - p.position[1]);
                dx.total_cmp(&dy)
            });
            let Some(q) = nearest else { continue };
            let h = p.heading_deg.to_radians();
            let (u, n) = ([h.cos(), h.sin()], [-h.sin(), h.cos()]);
            let d = [q.position[0] - p.position[0], q.position[1] - p.position[1]];
            let (sp, sq) = (size(p, survey), size(q, survey));
            if (d[0] * u[0] + d[1] * u[1]).abs() < (sp.1 + sq.1) / 2.0 {
                out.push(overlap(sp.0, sq.0, (d[0] * n[0] + d[1] * n[1]).abs()));
            }
        }
    }
    out
}

/// The corners of a photo's footprint in the plane, counter-clockwise.
pub fn footprint(p: &Photo, survey: &Survey) -> [[f64; 2]; 4] {
    let (across, along) = size(p, survey);
    let h = p.heading_deg.to_radians();
    let (u, n) = ([h.cos(), h.sin()], [-h.sin(), h.cos()]);
    let c = [p.position[0], p.position[1]];
    let corner = |a: f64, b: f64| {
        [
            c[0] + a * along / 2.0 * u[0] + b * across / 2.0 * n[0],
            c[1] + a * along / 2.0 * u[1] + b * across / 2.0 * n[1],
        ]
    };
    [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ]
}

/// Fraction of `area` inside the union of `footprints`, on a raster of sample
/// points (at cell centres) fine enough to resolve a footprint's edge.
fn footprint_coverage(
    area: &[[f64; 2]],
    footprints: &[[[f64; 2]; 4]],
    control: &Control,
) -> Result<f64, Cancelled> {
    let (lo, hi) = crate::terrain::map::bbox(area);
    let box_area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
    if box_area.is_nan() || box_area <= 0.0 {
        return Ok(0.0);
    }
    let step = (box_area / MAX_COVERAGE_SAMPLES).sqrt().max(0.5);
    let nx = ((hi[0] - lo[0]) / step).ceil() as usize;
    let ny = ((hi[1] - lo[1]) / step).ceil() as usize;
    let mut seen = vec![false; nx * ny];
    for (k, f) in footprints.iter().enumerate() {
        if k % 256 == 0 {
            control.checkpoint()?;
        }
        let (flo, fhi) = crate::terrain::map::bbox(f);
        let i0 = ((flo[0] - lo[0]) / step).floor().max(0.0) as usize;
        let j0 = ((flo[1] - lo[1]) / step).floor().max(0.0) as usize;
        let i1 = (((fhi[0] - lo[0]) / step).ceil().max(0.0) as usize).min(nx);
        let j1 = (((fhi[1] - lo[1]) / step).ceil().max(0.0) as usize).min(ny);
        for j in j0..j1 {
            for i in i0..i1 {
                let p = [
                    lo[0] + (i as f64 + 0.5) * step,
                    lo[1] + (j as f64 + 0.5) * step,
                ];
                if inside_convex(f, p) {
                    seen[j * nx + i] = true;
                }
            }
        }
    }
    let (mut inside, mut covered) = (0usize, 0usize);
    for j in 0..ny {
        for i in 0..nx {
            let p = [
                lo[0] + (i as f64 + 0.5) * step,
                lo[1] + (j as f64 + 0.5) * step,
            ];
            if crate::geometry::inside_ring(area, p) {
                inside += 1;
                covered += usize::from(seen[j * nx + i]);
            }
        }
    }
    Ok(if inside == 0 {
        0.0
    } else {
        covered as f64 / inside as f64
    })
}

/// `p` inside the counter-clockwise convex quadrilateral `q` (edges included).
fn inside_convex(q: &[[f64; 2]; 4], p: [f64; 2]) -> bool {
    (0..4).all(|k| {
        let (a, b) = (q[k], q[(k + 1) % 4]);
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::request::camera::by_name;

    /// Two straight bands exactly a band spacing apart at the planned height over
    /// flat ground achieve the planned overlaps (front: but for the short last gap).
    #[test]
    fn a_flat_survey_achieves_the_planned_overlaps_and_covers_its_bands() {
        let map = Map::new(60, 30, 20, 10.0, 0.0, vec![0.0; 1800]).unwrap();
        let survey = Survey::new(by_name("Sony a6000 16mm").unwrap(), 60.0, 0.7, 0.7);
        let d = survey.band_spacing_m;
        let (y0, y1) = (100.0, 100.0 + d);
        let mut path: Vec<[f64; 3]> = (0..=400).map(|k| [100.0 + k as f64, y0, 60.0]).collect();
        path.extend((0..=400).map(|k| [500.0 - k as f64, y1, 60.0]));
        let bands = [
            Band {
                start: [100.0, y0],
                end: [500.0, y0],
            },
            Band {
                start: [500.0, y1],
                end: [100.0, y1],
            },
        ];
        let area = [[150.0, y0], [450.0, y0], [450.0, y1], [150.0, y1]];
        let r = survey_report(
            &map,
            &area,
            &path,
            &bands,
            &survey,
            Some(30.0),
            &Control::new(),
        )
        .unwrap();
        assert!((r.gsd_cm.min - survey.gsd_cm).abs() < 1e-9);
        assert!((r.gsd_cm.max - survey.gsd_cm).abs() < 1e-9);
        assert!(
            (r.front_overlap.min - 0.7).abs() < 1e-9,
            "{:?}",
            r.front_overlap
        );
        assert!(
            (r.side_overlap.min - 0.7).abs() < 1e-9,
            "{:?}",
            r.side_overlap
        );
        assert!(
            (r.side_overlap.max - 0.7).abs() < 1e-9,
            "{:?}",
            r.side_overlap
        );
        assert!(
            r.footprint_covered_fraction > 0.999,
            "{}",
            r.footprint_covered_fraction
        );
        // 17.6 m apart at 30 m/s: 0.59 s, under the a6000's 1 s.
        assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
        assert!((r.max_speed_mps.unwrap() - survey.trigger_distance_m).abs() < 1e-12);
    }

    #[test]
    fn a_footprint_raster_measures_a_known_fraction() {
        let area = [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]];
        let half = [[0.0, 0.0], [50.0, 0.0], [50.0, 100.0], [0.0, 100.0]];
        let f = footprint_coverage(&area, &[half], &Control::new()).unwrap();
        assert!((f - 0.5).abs() < 0.01, "{f}");
    }
}
