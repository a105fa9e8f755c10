//! The photos of a survey along the flown path: where the camera fires, as the
//! autopilot fires it, and the GSD and overlaps those photos achieve.
//!
//! The mission arms distance triggering at each band's entry with "trigger once now"
//! and stops it at the exit with one last shot (MAV_CMD_DO_SET_CAM_TRIGG_DIST, as
//! QGroundControl writes a survey; SURVEY.md §c3). The autopilot fires each time its
//! horizontal distance from the last shot reaches the trigger distance (PX4's
//! camera_trigger and ArduPilot's AP_Camera both measure it in 2D), so the photos are
//! found the same way along the 3D path: at the entry, then at each point a trigger
//! distance from the previous one, then at the exit. With triggering kept on through
//! the turns, the shots run on from one band to the next, each entry adding its shot.
//!
//! Each photo is nadir; its footprint is the camera's at its own height above the
//! ground under it (taken locally flat), its long axis as the camera is mounted and
//! turned with the path's heading there.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::coverage::Band;
use crate::request::camera::Survey;
use crate::terrain::Map;

/// A place on the dense path: segment `index` (from point `index` to `index + 1`) at
/// fraction `t`.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize, ToSchema)]
pub struct PathAt {
    /// The segment's first point.
    pub index: usize,
    /// Fraction along the segment, in [0, 1].
    pub t: f64,
}

/// One photo.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Photo {
    /// Where it is taken, [x, y, z] (m).
    #[schema(value_type = Vec<f64>)]
    pub position: [f64; 3],
    /// Ground height under it (m).
    pub ground_m: f64,
    /// Its GSD (cm/px) at its height above that ground.
    pub gsd_cm: f64,
    /// The band it is on (0-based, flight order); `None` in a turn.
    pub band: Option<usize>,
    /// Heading of the path there (degrees from east towards north).
    pub heading_deg: f64,
    /// Where on the path.
    pub at: PathAt,
}

/// Where the path enters and leaves one band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BandSpan {
    /// The entry (nearest path point to the band's start).
    pub entry: PathAt,
    /// The exit (nearest path point to the band's end, after the entry).
    pub exit: PathAt,
}

/// Smallest, mean and largest of a measure.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, ToSchema)]
pub struct Spread {
    /// Smallest.
    pub min: f64,
    /// Mean.
    pub mean: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values`; zeros when empty.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let (mut n, mut sum, mut min, mut max) = (0usize, 0.0, f64::INFINITY, f64::NEG_INFINITY);
        for v in values {
            n += 1;
            sum += v;
            min = min.min(v);
            max = max.max(v);
        }
        if n == 0 {
            return Self::default();
        }
        Self {
            min,
            mean: sum / n as f64,
            max,
        }
    }
}

/// The band entries and exits on `path`, in flight order.
pub fn band_spans(path: &[[f64; 3]], bands: &[Band]) -> Vec<BandSpan> {
    let mut from = PathAt { index: 0, t: 0.0 };
    bands
        .iter()
        .map(|b| {
            let entry = snap(path, nearest_after(path, b.start, from));
            let exit = snap(path, nearest_after(path, b.end, entry));
            from = exit;
            BandSpan { entry, exit }
        })
        .collect()
}

/// The place on `path` at or after `from` nearest to `p` in the plane.
fn nearest_after(path: &[[f64; 3]], p: [f64; 2], from: PathAt) -> PathAt {
    let mut best = (f64::INFINITY, from);
    for k in from.index..path.len().saturating_sub(1) {
        let (a, b) = (path[k], path[k + 1]);
        let v = [b[0] - a[0], b[1] - a[1]];
        let len2 = v[0] * v[0] + v[1] * v[1];
        let lo = if k == from.index { from.t } else { 0.0 };
        let t = if len2 > 0.0 {
            (((p[0] - a[0]) * v[0] + (p[1] - a[1]) * v[1]) / len2).clamp(lo, 1.0)
        } else {
            lo
        };
        let d = (a[0] + t * v[0] - p[0]).hypot(a[1] + t * v[1] - p[1]);
        if d < best.0 {
            best = (d, PathAt { index: k, t });
        }
    }
    best.1
}

/// The dense path point nearest to `at`: the missions keep band entries and exits as
/// waypoints of the path itself.
fn snap(path: &[[f64; 3]], at: PathAt) -> PathAt {
    let index = if at.t >= 0.5 { at.index + 1 } else { at.index };
    PathAt {
        index: index.min(path.len().saturating_sub(1)),
        t: 0.0,
    }
}

/// The point of `path` at `at`.
pub fn point_at(path: &[[f64; 3]], at: PathAt) -> [f64; 3] {
    let a = path[at.index.min(path.len() - 1)];
    let b = path[(at.index + 1).min(path.len() - 1)];
    [0, 1, 2].map(|i| a[i] + at.t * (b[i] - a[i]))
}

/// Heading (degrees) of the segment at `at` (the one arriving there when `arriving`
/// and `at` is a path point), or of the nearest one that has length.
fn heading_at(path: &[[f64; 3]], at: PathAt, arriving: bool) -> f64 {
    let n = path.len();
    let dir = |k: usize| {
        let (a, b) = (path[k], path[k + 1]);
        [b[0] - a[0], b[1] - a[1]]
    };
    let back = usize::from(arriving && at.t == 0.0 && at.index > 0);
    let k0 = (at.index - back).min(n.saturating_sub(2));
    let found = (k0..n - 1)
        .chain((0..k0).rev())
        .map(dir)
        .find(|d| d[0] != 0.0 || d[1] != 0.0)
        .unwrap_or([1.0, 0.0]);
    found[1].atan2(found[0]).to_degrees()
}

/// The shots between `start` and `end` on `path`: one at `start`, then one each time
/// the horizontal distance from the previous shot reaches `every` m, and one at `end`
/// unless the last one is there already.
fn shots_between(path: &[[f64; 3]], start: PathAt, end: PathAt, every: f64) -> Vec<PathAt> {
    let mut shots = vec![start];
    let mut last = point_at(path, start);
    let mut at = start;
    while at < end {
        let k = at.index;
        let t_end = if k == end.index { end.t } else { 1.0 };
        let (a, b) = (path[k], path[(k + 1).min(path.len() - 1)]);
        // |a + t·(b − a) − last| = every in the plane, the larger root past `at.t`.
        let d0 = [a[0] - last[0], a[1] - last[1]];
        let v = [b[0] - a[0], b[1] - a[1]];
        let qa = v[0] * v[0] + v[1] * v[1];
        let qb = 2.0 * (d0[0] * v[0] + d0[1] * v[1]);
        let qc = d0[0] * d0[0] + d0[1] * d0[1] - every * every;
        let disc = qb * qb - 4.0 * qa * qc;
        let root = (qa > 0.0 && disc >= 0.0).then(|| (-qb + disc.sqrt()) / (2.0 * qa));
        match root.filter(|&t| t > at.t && t <= t_end) {
            Some(t) => {
                at = PathAt { index: k, t };
                last = point_at(path, at);
                shots.push(at);
            }
            None if k < end.index => {
                at = PathAt {
                    index: k + 1,
                    t: 0.0,
                }
            }
            None => break,
        }
    }
    let end_point = point_at(path, end);
    if crate::geometry::dist3(last, end_point) > 1e-9 {
        shots.push(end);
    }
    shots
}

/// The photos of `survey` along `path` over `spans` (one per band, flight order).
pub fn photos(map: &Map, path: &[[f64; 3]], spans: &[BandSpan], survey: &Survey) -> Vec<Photo> {
    if path.len() < 2 || spans.is_empty() {
        return Vec::new();
    }
    let every = survey.trigger_distance_m;
    // (place, band, whether the shot ends a run: its heading is the arriving one)
    let mut shots: Vec<(PathAt, Option<usize>, bool)> = Vec::new();
    if survey.trigger_in_turns && !survey.hover_and_capture {
        for (k, s) in spans.iter().enumerate() {
            let last_band = k + 1 == spans.len();
            let end = spans.get(k + 1).map_or(s.exit, |next| next.entry);
            let run = shots_between(path, s.entry, end, every);
            let keep = if last_band { run.len() } else { run.len() - 1 };
            shots.extend(run[..keep].iter().enumerate().map(|(i, &at)| {
                let band = (at <= s.exit).then_some(k);
                (at, band, last_band && i + 1 == keep)
            }));
        }
    } else {
        for (k, s) in spans.iter().enumerate() {
            let run = shots_between(path, s.entry, s.exit, every);
            let n = run.len();
            shots.extend(
                run.into_iter()
                    .enumerate()
                    .map(|(i, at)| (at, Some(k), i + 1 == n)),
            );
        }
    }
    shots
        .into_iter()
        .map(|(at, band, arriving)| {
            let position = point_at(path, at);
            let ground_m = map.ground(position[0], position[1]);
            Photo {
                position,
                ground_m,
                gsd_cm: survey.camera.gsd_cm(position[2] - ground_m),
                band,
                heading_deg: heading_at(path, at, arriving),
                at,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::request::camera::{by_name, Survey};

    fn straight(n: usize, step: f64, z: f64) -> Vec<[f64; 3]> {
        (0..n).map(|k| [10.0 + k as f64 * step, 50.0, z]).collect()
    }

    #[test]
    fn shots_on_a_straight_band_are_a_trigger_distance_apart_with_one_at_each_end() {
        let path = straight(101, 1.0, 30.0);
        let start = PathAt { index: 0, t: 0.0 };
        let end = PathAt { index: 99, t: 1.0 };
        let shots = shots_between(&path, start, end, 7.0);
        // 100 m: shots at 0, 7, …, 98 and the exit at 100.
        assert_eq!(shots.len(), 16);
        for (k, s) in shots[..15].iter().enumerate() {
            let x = point_at(&path, *s)[0] - 10.0;
            assert!((x - 7.0 * k as f64).abs() < 1e-9, "{k}: {x}");
        }
        assert_eq!(point_at(&path, shots[15])[0], 110.0);
    }

    #[test]
    fn photos_carry_their_ground_and_gsd_and_bands_their_spans() {
        let map = Map::new(30, 10, 10, 10.0, 0.0, vec![5.0; 300]).unwrap();
        let mut path = straight(201, 1.0, 35.0);
        path.extend((0..=200).map(|k| [210.0 - k as f64, 60.0, 35.0]));
        let bands = [
            Band {
                start: [10.0, 50.0],
                end: [210.0, 50.0],
            },
            Band {
                start: [210.0, 60.0],
                end: [10.0, 60.0],
            },
        ];
        let spans = band_spans(&path, &bands);
        assert_eq!(spans[0].entry, PathAt { index: 0, t: 0.0 });
        assert_eq!(point_at(&path, spans[1].exit), [10.0, 60.0, 35.0]);
        let survey = Survey::new(by_name("Sony a6000 16mm").unwrap(), 30.0, 0.7, 0.7);
        let photos = photos(&map, &path, &spans, &survey);
        let per_band = (200.0 / survey.trigger_distance_m).floor() as usize + 2;
        assert_eq!(photos.len(), 2 * per_band);
        for p in &photos {
            assert_eq!(p.ground_m, 5.0);
            assert!((p.gsd_cm - survey.gsd_cm).abs() < 1e-9);
        }
        assert_eq!(photos[per_band].band, Some(1));
        assert!((photos[per_band].heading_deg.abs() - 180.0).abs() < 1e-9);
    }
}
