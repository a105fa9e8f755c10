use super::*;

const CONCAVE: [[f64; 2]; 6] = [
    [300.0, 200.0],
    [800.0, 220.0],
    [760.0, 650.0],
    [560.0, 420.0],
    [420.0, 640.0],
    [350.0, 600.0],
];

fn vehicle(home: [f64; 2], speed_mps: f64) -> Vehicle {
    Vehicle {
        home,
        speed_mps,
        max_flight_m: None,
        pointer: "/fleet/0".into(),
    }
}

/// The least longest time over every contiguous split, by enumeration of the cut
/// positions, with the vehicles in the split's order.
fn brute_force(layout: &Layout, vehicles: &[Vehicle], order: &[usize]) -> f64 {
    let n = layout.bands();
    let k = vehicles.len();
    let mut best = f64::INFINITY;
    // Cuts c_1 < … < c_{k−1} in 1..n.
    let mut cuts: Vec<usize> = (1..k).collect();
    loop {
        let bounds: Vec<usize> = std::iter::once(0)
            .chain(cuts.iter().copied())
            .chain([n])
            .collect();
        let worst = bounds
            .windows(2)
            .zip(order)
            .map(|(w, &v)| layout.group(w[0], w[1] - 1, vehicles[v].home).0 / vehicles[v].speed_mps)
            .fold(0.0, f64::max);
        best = best.min(worst);
        // The next combination of cuts.
        let mut i = k - 1;
        loop {
            if i == 0 {
                return best;
            }
            i -= 1;
            if cuts[i] < n - (k - 1 - i) {
                cuts[i] += 1;
                for j in i + 1..k - 1 {
                    cuts[j] = cuts[j - 1] + 1;
                }
                break;
            }
        }
    }
}

/// Two vehicles at opposite corners, three of unequal speeds, four sharing a home.
fn fleets() -> [Vec<Vehicle>; 3] {
    [
        vec![vehicle([100.0, 100.0], 10.0), vehicle([900.0, 700.0], 10.0)],
        vec![
            vehicle([100.0, 100.0], 8.0),
            vehicle([550.0, 150.0], 12.0),
            vehicle([900.0, 700.0], 10.0),
        ],
        vec![vehicle([560.0, 500.0], 10.0); 4],
    ]
}

#[test]
fn the_split_is_the_least_longest_of_every_contiguous_split_and_above_its_bound() {
    for vehicles in &fleets() {
        for alpha in [0.0, 17.3, 90.0, 133.0] {
            let layout = Layout::new(&CONCAVE, alpha, 40.0).unwrap();
            let s = split(&layout, vehicles).unwrap();
            let order = vehicle_order(&layout, vehicles);
            let brute = brute_force(&layout, vehicles, &order);
            assert!(
                (s.longest_s - brute).abs() < 1e-9,
                "{alpha}: {} {brute}",
                s.longest_s
            );
            // The shares tile the bands in order, each non-empty.
            let mut next = 0;
            for sh in &s.shares {
                assert_eq!(sh.first, next);
                assert!(sh.last >= sh.first);
                next = sh.last + 1;
            }
            assert_eq!(next, layout.bands());
            let worst = s.shares.iter().map(|x| x.estimate_s).fold(0.0, f64::max);
            assert!((worst - s.longest_s).abs() < 1e-9);
            assert!(s.lower_bound_s <= s.longest_s + 1e-9, "{alpha}");
        }
    }
}

#[test]
fn one_vehicle_flies_the_whole_zigzag_as_the_home_mission_estimate_does() {
    for home in [[100.0, 100.0], [900.0, 700.0], [560.0, 500.0]] {
        for alpha in [3.0, 45.0, 101.0, 300.0] {
            let layout = Layout::new(&CONCAVE, alpha, 80.0).unwrap();
            let s = split(&layout, &[vehicle(home, 1.0)]).unwrap();
            let expected = crate::coverage::mission_estimate(&CONCAVE, alpha, 80.0, home);
            assert!((s.longest_s - expected).abs() < 1e-6, "{alpha} {home:?}");
            let best = crate::coverage::best_candidate(&CONCAVE, alpha, 80.0, home).unwrap();
            assert_eq!(s.shares[0].order, best.order, "{alpha} {home:?}");
        }
    }
}

#[test]
fn fewer_bands_than_vehicles_is_no_split() {
    let layout = Layout::new(&CONCAVE, 0.0, 200.0).unwrap();
    let n = layout.bands();
    assert!(split(&layout, &vec![vehicle([0.0, 0.0], 1.0); n + 1]).is_none());
    assert!(split(&layout, &vec![vehicle([0.0, 0.0], 1.0); n]).is_some());
}

/// Every way to cut `n` bands into `k` non-empty contiguous groups, as the groups'
/// (first, last) bands.
pub(crate) fn compositions(n: usize, k: usize) -> Vec<Vec<(usize, usize)>> {
    if k == 1 {
        return vec![vec![(0, n - 1)]];
    }
    let mut out = Vec::new();
    // The last group's first band.
    for c in k - 1..n {
        for mut head in compositions(c, k - 1) {
            head.push((c, n - 1));
            out.push(head);
        }
    }
    out
}

/// The whole-band bound by enumeration, from zigzags built afresh: each group's
/// shorter entries, its turns and the legs to the nearest end of its first and last
/// band, at best over the vehicles; the least longest over every split.
pub(crate) fn whole_band_bound_by_enumeration(
    polygon: &[[f64; 2]],
    alpha: f64,
    d: f64,
    vehicles: &[Vehicle],
) -> f64 {
    let zz = [false, true].map(|flipped| {
        let order = FlightOrder {
            flipped,
            reversed: false,
        };
        crate::coverage::zigzag_in_order(polygon, alpha, d, order)
    });
    let n = zz[0].bands.len();
    let near = |v: &Vehicle, i: usize| {
        let (x, y) = (zz[0].bands[i], zz[1].bands[i]);
        [x.start, x.end, y.start, y.end]
            .iter()
            .map(|e| dist2(v.home, *e))
            .fold(f64::INFINITY, f64::min)
    };
    let group = |(i, j): (usize, usize)| {
        let bands: f64 = (i..=j)
            .map(|b| zz[0].bands[b].length().min(zz[1].bands[b].length()))
            .sum();
        let flown = bands + (j - i) as f64 * PI * 0.5 * d;
        vehicles
            .iter()
            .map(|v| (flown + near(v, i) + near(v, j)) / v.speed_mps)
            .fold(f64::INFINITY, f64::min)
    };
    compositions(n, vehicles.len())
        .into_iter()
        .map(|c| c.into_iter().map(group).fold(0.0, f64::max))
        .fold(f64::INFINITY, f64::min)
}

/// The least longest time of every contiguous whole-band split with every
/// assignment of the groups to the vehicles (not only the split's order).
fn optimum_any_assignment(layout: &Layout, vehicles: &[Vehicle]) -> f64 {
    fn permutations(k: usize) -> Vec<Vec<usize>> {
        if k == 0 {
            return vec![Vec::new()];
        }
        let mut out = Vec::new();
        for p in permutations(k - 1) {
            for at in 0..=p.len() {
                let mut q = p.clone();
                q.insert(at, k - 1);
                out.push(q);
            }
        }
        out
    }
    let mut best = f64::INFINITY;
    for c in compositions(layout.bands(), vehicles.len()) {
        for p in permutations(vehicles.len()) {
            let worst = c
                .iter()
                .zip(&p)
                .map(|(&(i, j), &v)| layout.group(i, j, vehicles[v].home).0 / vehicles[v].speed_mps)
                .fold(0.0, f64::max);
            best = best.min(worst);
        }
    }
    best
}

#[test]
fn the_whole_band_bound_is_its_enumeration_and_below_every_whole_band_split() {
    for vehicles in &fleets() {
        for alpha in [0.0, 17.3, 90.0, 133.0] {
            let layout = Layout::new(&CONCAVE, alpha, 40.0).unwrap();
            let s = split(&layout, vehicles).unwrap();
            let enumerated = whole_band_bound_by_enumeration(&CONCAVE, alpha, 40.0, vehicles);
            assert!(
                (s.whole_band_bound_s - enumerated).abs() < 1e-9 * enumerated,
                "{alpha}: {} {enumerated}",
                s.whole_band_bound_s
            );
            let any = optimum_any_assignment(&layout, vehicles);
            assert!(s.whole_band_bound_s <= any + 1e-9, "{alpha}: {s:?} {any}");
            assert!(any <= s.longest_s + 1e-9, "{alpha}");
            // The bound over all speeds is below every split too.
            assert!(s.lower_bound_s <= any + 1e-9, "{alpha}");
        }
    }
}
