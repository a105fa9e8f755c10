//! Runs our eikonal solvers on the grids of `benches/skfmm_compare.py`, timing them
//! in-process and writing the fields for the script to compare with scikit-fmm.
//!
//! `fmm_grid free NX NY NZ OUTDIR REPEATS`: speed 1, a point source at the centre.
//! `fmm_grid fm2 OUTDIR REPEATS`: the FM² speeds of the built-in example over the
//! whole paper grid (no window), source at the goal.
//! `fmm_grid distance OUTDIR REPEATS`: the example's corridor W0 on the x–y grid and
//! our velocity-map pass over it.
//! Each writes little-endian f64/u8 files and prints one JSON line of medians (ms).
//! `fmm_grid time first|second NX NY NZ REPEATS`: the free grid only, timed with a
//! reused solver, printing the fastest and the median run (for comparing variants
//! on a busy machine; nothing written).

use std::time::Instant;

use fm2cover::control::Control;
use fm2cover::fm2::{self, Window};
use fm2cover::fmm::{self, EikonalSolver, FastMarching, Order, Problem, Shape};
use fm2cover::request::Limits;

fn median_ms(repeats: usize, mut f: impl FnMut()) -> f64 {
    let mut v: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The free grid of the comparison: speed 1, 10 m cells, a point source at the centre
/// of the middle cell (so that both solvers start from the same point).
fn free_grid(nx: usize, ny: usize, nz: usize) -> (Shape, f64, Vec<f64>, [f64; 3]) {
    let shape = Shape::new(nx, ny, nz);
    let h = 10.0;
    let centre = [nx, ny, nz].map(|n| ((n / 2) as f64 + 0.5) * h);
    (shape, h, vec![1.0; shape.len()], centre)
}

fn order_of(name: &str) -> Order {
    match name {
        "first" => Order::First,
        _ => Order::Second,
    }
}

fn write_f64(path: &std::path::Path, v: &[f64]) {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap();
}

fn solve_both(
    shape: Shape,
    h: f64,
    speed: &[f64],
    source_m: [f64; 3],
    out: &std::path::Path,
    repeats: usize,
) -> String {
    let sources = fmm::point_source(shape, h, speed, source_m);
    let mut results = Vec::new();
    for (name, order) in [("second", Order::Second), ("first", Order::First)] {
        let mut solver = FastMarching::with_order(order);
        let problem = Problem {
            shape,
            h,
            speed,
            sources: &sources,
        };
        let mut times = Vec::new();
        let ms = median_ms(repeats, || {
            times = solver.solve(&problem, None, &|| false).unwrap()
        });
        // The allocating entry point, as callers use it.
        let ms_fresh = median_ms(repeats, || {
            std::hint::black_box(
                FastMarching::with_order(order)
                    .solve(&problem, None, &|| false)
                    .unwrap(),
            );
        });
        write_f64(&out.join(format!("times_{name}.bin")), &times);
        results.push(format!(
            "\"{name}_ms\": {ms:.3}, \"{name}_fresh_ms\": {ms_fresh:.3}"
        ));
    }
    write_f64(&out.join("speed.bin"), speed);
    format!(
        "{{\"shape\": [{}, {}, {}], \"h\": {h}, \"source_m\": [{}, {}, {}], {}}}",
        shape.nx,
        shape.ny,
        shape.nz,
        source_m[0],
        source_m[1],
        source_m[2],
        results.join(", ")
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usize_at = |n: usize| args[n].parse::<usize>().expect("a count");
    match args.get(1).map(String::as_str) {
        Some("free") => {
            let (shape, h, speed, c) = free_grid(usize_at(2), usize_at(3), usize_at(4));
            let out = std::path::Path::new(&args[5]);
            println!("{}", solve_both(shape, h, &speed, c, out, usize_at(6)));
        }
        Some("time") => {
            let order = order_of(&args[2]);
            let (shape, h, speed, c) = free_grid(usize_at(3), usize_at(4), usize_at(5));
            let sources = fmm::point_source(shape, h, &speed, c);
            let problem = Problem {
                shape,
                h,
                speed: &speed,
                sources: &sources,
            };
            let mut solver = FastMarching::with_order(order);
            let mut v: Vec<f64> = (0..usize_at(6).max(1))
                .map(|_| {
                    let t = Instant::now();
                    std::hint::black_box(solver.solve(&problem, None, &|| false).unwrap());
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            v.sort_by(f64::total_cmp);
            println!(
                "{{\"min_ms\": {:.3}, \"median_ms\": {:.3}}}",
                v[0],
                v[v.len() / 2]
            );
        }
        Some("rounds") => {
            // One fresh solve per line read ("first" or "second"), its time printed:
            // the script interleaves these with scikit-fmm's, round by round.
            let (shape, h, speed, c) = free_grid(usize_at(2), usize_at(3), usize_at(4));
            let sources = fmm::point_source(shape, h, &speed, c);
            let problem = Problem {
                shape,
                h,
                speed: &speed,
                sources: &sources,
            };
            for line in std::io::stdin().lines() {
                let order = order_of(line.unwrap().trim());
                let t = Instant::now();
                let times = FastMarching::with_order(order)
                    .solve(&problem, None, &|| false)
                    .unwrap();
                let ms = t.elapsed().as_secs_f64() * 1e3;
                std::hint::black_box(times);
                println!("{ms:.3}");
            }
        }
        Some("fm2") => {
            let out = std::path::Path::new(&args[2]);
            let req = fm2cover::examples::paper();
            let limits = Limits::default();
            let mission = req.parse(&limits).unwrap();
            let r = fm2cover::plan::plan(&mission, &limits, &Control::new()).unwrap();
            let map = &mission.map;
            let p = &mission.params;
            let whole = Window {
                i0: 0,
                j0: 0,
                k0: 0,
                shape: Shape::new(map.width(), map.height(), map.layers()),
            };
            let mask = fm2::corridor_mask(
                map.width(),
                map.height(),
                map.cell_size(),
                &r.zigzag,
                p.corridor_radius_m,
            );
            let w2 = fm2::velocity_2d(
                &mask,
                map.width(),
                map.height(),
                map.cell_size(),
                p.w_max,
                &|| false,
            )
            .expect("the hook never cancels");
            let speed =
                fm2::flight_level_speeds(map, &whole, &w2, p.flight_level_m, p.p1, p.p2, 1e-3);
            let goal = r.path.last().copied().unwrap();
            let g = [goal[0], goal[1], goal[2] - map.datum()];
            println!(
                "{}",
                solve_both(whole.shape, map.cell_size(), &speed, g, out, usize_at(3))
            );
        }
        Some("distance") => {
            let out = std::path::Path::new(&args[2]);
            let req = fm2cover::examples::paper();
            let limits = Limits::default();
            let mission = req.parse(&limits).unwrap();
            let r = fm2cover::plan::plan(&mission, &limits, &Control::new()).unwrap();
            let map = &mission.map;
            let (w, h, c) = (map.width(), map.height(), map.cell_size());
            let mask = fm2::corridor_mask(w, h, c, &r.zigzag, mission.params.corridor_radius_m);
            let mut w2 = Vec::new();
            let ms = median_ms(usize_at(3), || {
                w2 = fm2::velocity_2d(&mask, w, h, c, 1.0, &|| false)
                    .expect("the hook never cancels")
            });
            std::fs::write(
                out.join("mask.bin"),
                mask.iter().map(|m| *m as u8).collect::<Vec<u8>>(),
            )
            .unwrap();
            write_f64(&out.join("w2.bin"), &w2);
            println!("{{\"shape\": [{w}, {h}], \"h\": {c}, \"velocity_ms\": {ms:.4}}}");
        }
        _ => {
            eprintln!("usage: fmm_grid free NX NY NZ OUTDIR REPEATS | fm2 OUTDIR REPEATS | distance OUTDIR REPEATS | time first|second NX NY NZ REPEATS | rounds NX NY NZ");
            std::process::exit(2);
        }
    }
}
