//! Separation between vehicles in the air at once: each vehicle's flight as a track
//! of horizontal positions over time (its sorties back to back at its speed), the
//! closest approach of two tracks (exact between breakpoints: both move linearly),
//! and start offsets that keep every pair `min_separation_m` apart.

/// A vehicle's flight: times (s from its own start) and horizontal positions.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    times: Vec<f64>,
    points: Vec<[f64; 2]>,
    /// The speed along the path (m/s): no faster across the ground.
    speed_mps: f64,
}

impl Track {
    /// The track of `paths` (3D polylines flown one after another) at `speed_mps`.
    pub fn new(paths: &[Vec<[f64; 3]>], speed_mps: f64) -> Self {
        let (mut times, mut points) = (Vec::new(), Vec::new());
        let mut t = 0.0;
        let mut last: Option<[f64; 3]> = None;
        for q in paths.iter().flatten() {
            if let Some(p) = last {
                t += crate::geometry::dist3(p, *q) / speed_mps;
            }
            times.push(t);
            points.push([q[0], q[1]]);
            last = Some(*q);
        }
        Self {
            times,
            points,
            speed_mps,
        }
    }

    /// How long the flight lasts (s).
    pub fn duration_s(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// The position at `t` (s from the track's start), clamped to its ends, searched
    /// from breakpoint `*from` on, which must not be past the first breakpoint after
    /// `t` (the answer for an earlier time is not): a walk along a track then costs
    /// O(1) a breakpoint.
    fn at_from(&self, t: f64, from: &mut usize) -> [f64; 2] {
        let mut i = *from;
        while i < self.times.len() && self.times[i] <= t {
            i += 1;
        }
        *from = i;
        if i == 0 {
            return self.points[0];
        }
        if i >= self.times.len() {
            return self.points[self.points.len() - 1];
        }
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        let (a, b) = (self.points[i - 1], self.points[i]);
        [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
    }
}

/// The closest horizontal approach of two tracks started at `oa` and `ob` (s), while
/// both fly: (distance m, time s); `None` when they are never in the air together.
pub fn closest(a: &Track, oa: f64, b: &Track, ob: f64) -> Option<(f64, f64)> {
    closest_until(a, oa, b, ob, f64::NEG_INFINITY)
}

/// [`closest`], stopping at the first approach closer than `floor` (m): enough to
/// tell whether two tracks keep `floor` apart.
fn closest_until(a: &Track, oa: f64, b: &Track, ob: f64, floor: f64) -> Option<(f64, f64)> {
    if a.times.is_empty() || b.times.is_empty() {
        return None;
    }
    let (lo, hi) = (oa.max(ob), (oa + a.duration_s()).min(ob + b.duration_s()));
    if lo > hi {
        return None;
    }
    // Both walks start at `lo` and only move on.
    let mut ha = a.times.partition_point(|&x| x <= lo - oa);
    let mut hb = b.times.partition_point(|&x| x <= lo - ob);
    let mut rel = |t: f64| {
        let (p, q) = (a.at_from(t - oa, &mut ha), b.at_from(t - ob, &mut hb));
        [p[0] - q[0], p[1] - q[1]]
    };
    let mut best = (f64::INFINITY, lo);
    let check = |r: [f64; 2], t: f64, best: &mut (f64, f64)| {
        let d = r[0].hypot(r[1]);
        if d < best.0 {
            *best = (d, t);
        }
    };
    // Two tracks d apart close at most at the sum of their speeds: with a finite
    // `floor` the walk skips the breakpoints before they can come within it, and
    // picks up again from the last one skipped.
    let closing = a.speed_mps + b.speed_mps;
    let (mut skip_until, mut skipped) = (f64::NEG_INFINITY, None);
    let (mut t0, mut r0) = (lo, rel(lo));
    check(r0, t0, &mut best);
    for t1 in breakpoints(a, oa, b, ob, lo, hi) {
        if best.0 < floor {
            break;
        }
        if t1 <= t0 {
            continue;
        }
        if t1 < skip_until {
            skipped = Some(t1);
            continue;
        }
        if let Some(t) = skipped.take() {
            (t0, r0) = (t, rel(t));
        }
        let r1 = rel(t1);
        // |r0 + s (r1 − r0)| is least at s = −r0·Δ / |Δ|², within [0, 1].
        let dr = [r1[0] - r0[0], r1[1] - r0[1]];
        let dd = dr[0] * dr[0] + dr[1] * dr[1];
        if dd > 0.0 {
            let s = (-(r0[0] * dr[0] + r0[1] * dr[1]) / dd).clamp(0.0, 1.0);
            let r = [r0[0] + s * dr[0], r0[1] + s * dr[1]];
            check(r, t0 + s * (t1 - t0), &mut best);
        }
        check(r1, t1, &mut best);
        let d1 = r1[0].hypot(r1[1]);
        if floor.is_finite() && closing > 0.0 && d1 > floor {
            skip_until = t1 + (d1 - floor) / closing;
        }
        (t0, r0) = (t1, r1);
    }
    Some(best)
}

/// Both tracks' breakpoints within (`lo`, `hi`) in order (a merge of the two sorted
/// time lists), then `hi`: between two of them both tracks move linearly.
fn breakpoints<'a>(
    a: &'a Track,
    oa: f64,
    b: &'a Track,
    ob: f64,
    lo: f64,
    hi: f64,
) -> impl Iterator<Item = f64> + 'a {
    let from = |tr: &Track, o: f64| tr.times.partition_point(|&t| t + o <= lo);
    let (mut i, mut j) = (from(a, oa), from(b, ob));
    let mut done = false;
    std::iter::from_fn(move || {
        let ta = a.times.get(i).map_or(f64::INFINITY, |t| t + oa);
        let tb = b.times.get(j).map_or(f64::INFINITY, |t| t + ob);
        let t = ta.min(tb);
        if t < hi {
            if ta <= tb {
                i += 1;
            } else {
                j += 1;
            }
            return Some(t);
        }
        if done {
            return None;
        }
        done = true;
        Some(hi)
    })
}

/// The closest approach over every pair started at `offsets`: (distance m, time s,
/// the pair's indices); `None` when no two are in the air together.
pub fn closest_pair(tracks: &[Track], offsets: &[f64]) -> Option<(f64, f64, [usize; 2])> {
    let mut best: Option<(f64, f64, [usize; 2])> = None;
    for i in 0..tracks.len() {
        for j in i + 1..tracks.len() {
            if let Some((d, t)) = closest(&tracks[i], offsets[i], &tracks[j], offsets[j]) {
                if best.is_none_or(|b| d < b.0) {
                    best = Some((d, t, [i, j]));
                }
            }
        }
    }
    best
}

/// Start offsets (s) keeping every pair at least `separation_m` apart: each
/// vehicle in turn waits, in steps of `step_s`, until it keeps clear of those before
/// it (at worst until they have all landed).
pub fn offsets(tracks: &[Track], separation_m: f64, step_s: f64) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(tracks.len());
    for k in 0..tracks.len() {
        let latest = (0..k)
            .map(|j| out[j] + tracks[j].duration_s())
            .fold(0.0, f64::max);
        let mut o = 0.0;
        while o <= latest {
            let clear = (0..k).all(|j| {
                closest_until(&tracks[j], out[j], &tracks[k], o, separation_m)
                    .is_none_or(|(d, _)| d >= separation_m)
            });
            if clear {
                break;
            }
            o += step_s;
        }
        out.push(o.min(latest.max(0.0) + step_s));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 3]> {
        vec![[a[0], a[1], 0.0], [b[0], b[1], 0.0]]
    }

    #[test]
    fn two_crossing_tracks_meet_where_and_when_they_cross() {
        // A along x from (0, 0), B along y from (50, −50), both at 10 m/s: both reach
        // (50, 0) at t = 5 s.
        let a = Track::new(&[line([0.0, 0.0], [100.0, 0.0])], 10.0);
        let b = Track::new(&[line([50.0, -50.0], [50.0, 50.0])], 10.0);
        let (d, t) = closest(&a, 0.0, &b, 0.0).unwrap();
        assert!(d < 1e-9 && (t - 5.0).abs() < 1e-9, "{d} {t}");
        // B 2 s late: at A's time t, A is at (10t, 0), B at (50, 10(t − 2) − 50);
        // |rel|² = (10t − 50)² + (10t − 70)² is least at t = 6: 10·√2.
        let (d, t) = closest(&a, 0.0, &b, 2.0).unwrap();
        assert!((d - 10.0 * 2f64.sqrt()).abs() < 1e-9 && (t - 6.0).abs() < 1e-9);
        assert_eq!(closest(&a, 0.0, &b, 20.0), None);
    }

    #[test]
    fn offsets_keep_vehicles_from_one_home_apart() {
        // Both leave (0, 0) along +x at 10 m/s: the second must wait 30 m, 3 s.
        let a = Track::new(&[line([0.0, 0.0], [300.0, 0.0])], 10.0);
        let b = a.clone();
        let o = offsets(&[a.clone(), b.clone()], 30.0, 0.5);
        assert_eq!(o[0], 0.0);
        assert!((o[1] - 3.0).abs() < 1e-9, "{o:?}");
        let (d, _, pair) = closest_pair(&[a, b], &o).unwrap();
        assert!(d >= 30.0 - 1e-9 && pair == [0, 1], "{d}");
    }
}
