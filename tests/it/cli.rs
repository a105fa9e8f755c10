//! The command line end to end (DESIGN §4).

use std::io::Write;
use std::process::{Command, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fm2cover"))
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("fm2cover-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn example_then_plan_gives_the_result_document() {
    let dir = scratch("example");
    let out = bin().args(["example", "paper"]).output().unwrap();
    assert!(out.status.success());
    let req = dir.join("paper.json");
    std::fs::write(&req, &out.stdout).unwrap();
    let result = dir.join("result.json");
    let status = bin()
        .args([
            "plan",
            "--request",
            req.to_str().unwrap(),
            "--out",
            result.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&result).unwrap()).unwrap();
    for key in [
        "alpha_deg",
        "cost_m",
        "zigzag",
        "path",
        "path_length_m",
        "de",
        "flight_level",
        "coverage",
        "timings_ms",
    ] {
        assert!(v.get(key).is_some(), "result lacks {key}");
    }
    assert_eq!(v["de"]["evaluations"], 600);
    let alpha = v["alpha_deg"].as_f64().unwrap();
    assert!((0.0..360.0).contains(&alpha));
    // The cost is Ct at α, recomputed independently of the run.
    let poly = fm2cover::examples::paper().area.polygon.unwrap();
    let cost = fm2cover::coverage::cost(&poly, alpha, 80.0);
    assert!((v["cost_m"].as_f64().unwrap() - cost).abs() < 1e-6 * cost);
    assert!(v["path"].as_array().unwrap().len() > 100);
}

#[test]
fn plan_reads_standard_input_and_is_deterministic() {
    let req = serde_json::to_vec(&fm2cover::examples::paper()).unwrap();
    let run = || {
        let mut child = bin()
            .args(["plan", "--request", "-"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        child.stdin.take().unwrap().write_all(&req).unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success());
        let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v.as_object_mut().unwrap().remove("timings_ms");
        v
    };
    assert_eq!(run(), run());
}

#[test]
fn a_dem_in_esri_ascii_plans_end_to_end() {
    let dir = scratch("esri");
    // A tilted plane with a ridge: 60 × 50 cells of 10 m, written north row first.
    let (nc, nr) = (60, 50);
    let mut text = format!("ncols {nc}\nnrows {nr}\nxllcorner 431000\nyllcorner 4467000\ncellsize 10\nNODATA_value -9999\n");
    for r in 0..nr {
        let j = nr - 1 - r; // row from the south
        let row: Vec<String> = (0..nc)
            .map(|i| {
                let ridge = 30.0 * (-((i as f64 - 30.0) / 6.0).powi(2)).exp();
                format!("{:.2}", 700.0 + 0.5 * j as f64 + ridge)
            })
            .collect();
        text.push_str(&row.join(" "));
        text.push('\n');
    }
    let req = serde_json::json!({
        "map": { "esri_ascii": text },
        "area": { "polygon": [[120, 100], [470, 110], [460, 380], [130, 390]] },
        "params": { "band_spacing_m": 60, "flight_level_m": 20 }
    });
    let req_path = dir.join("dem.json");
    std::fs::write(&req_path, serde_json::to_vec(&req).unwrap()).unwrap();
    let out = bin()
        .args(["plan", "--request", req_path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The datum is the lowest value rounded down to a cell (700 m), the layers reach above the ridge.
    assert_eq!(v["grid"]["datum_m"], 700.0);
    assert_eq!(v["grid"]["width"], 60);
    let path = v["path"].as_array().unwrap();
    for p in path {
        let z = p[2].as_f64().unwrap();
        assert!(z > 700.0 && z < 700.0 + 10.0 * v["grid"]["layers"].as_f64().unwrap());
    }
    assert!(v["flight_level"]["min_clearance_m"].as_f64().unwrap() > 0.0);
}

#[test]
fn bad_input_names_the_field_and_exits_with_status_2() {
    let dir = scratch("bad");
    let mut req = serde_json::to_value(fm2cover::examples::paper()).unwrap();
    req["params"]["band_spacing_m"] = serde_json::json!(-5);
    let p = dir.join("bad.json");
    std::fs::write(&p, serde_json::to_vec(&req).unwrap()).unwrap();
    let out = bin()
        .args(["plan", "--request", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/params/band_spacing_m"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    std::fs::write(&p, b"{\"map\": ").unwrap();
    let out = bin()
        .args(["plan", "--request", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("malformed JSON"));

    let out = bin().args(["example", "nope"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn plan_writes_each_export_format() {
    let dir = scratch("formats");
    let req = dir.join("paper.json");
    std::fs::write(
        &req,
        serde_json::to_vec(&fm2cover::examples::paper()).unwrap(),
    )
    .unwrap();
    let run = |format: &str| {
        let out = bin()
            .args([
                "plan",
                "--request",
                req.to_str().unwrap(),
                "--format",
                format,
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{format}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let gj: serde_json::Value = serde_json::from_str(&run("geojson")).unwrap();
    assert_eq!(gj["type"], "FeatureCollection");
    let qgc: serde_json::Value = serde_json::from_str(&run("qgc")).unwrap();
    assert_eq!(qgc["fileType"], "Plan");
    assert!(run("wpl").starts_with("QGC WPL 110"));
    assert!(run("kml").contains("<kml"));
    // Without an origin the geographic formats are a clear error, status 2.
    let mut v = serde_json::to_value(fm2cover::examples::paper()).unwrap();
    v["map"].as_object_mut().unwrap().remove("origin");
    std::fs::write(&req, serde_json::to_vec(&v).unwrap()).unwrap();
    let out = bin()
        .args([
            "plan",
            "--request",
            req.to_str().unwrap(),
            "--format",
            "qgc",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("map.origin"));
}
