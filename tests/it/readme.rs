//! README.md's commands, run on the binary `cargo test` built, so that the README
//! cannot drift from what works: the run and test commands of "## The two commands",
//! the offline plan of "## Command line", and the large case of "## Performance".

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// How long the service may take to answer `/healthz`.
const START_LIMIT: Duration = Duration::from_secs(60);

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

/// The text of the section under `heading`, up to the next heading of its level.
fn section<'a>(readme: &'a str, heading: &str) -> &'a str {
    let start = readme
        .find(&format!("\n{heading}\n"))
        .unwrap_or_else(|| panic!("README has no {heading:?} section"));
    let section = &readme[start + heading.len() + 2..];
    &section[..section.find("\n## ").unwrap_or(section.len())]
}

/// The shell commands of the fenced `sh` blocks in the section `heading`.
fn commands(readme: &str, heading: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut block: Option<Vec<&str>> = None;
    for line in section(readme, heading).lines() {
        match (&mut block, line.trim_end()) {
            (None, "```sh") => block = Some(Vec::new()),
            (Some(lines), "```") => {
                out.push(lines.join("\n"));
                block = None;
            }
            (Some(lines), l) => lines.push(l),
            (None, _) => {}
        }
    }
    out
}

/// `cargo run --release [-- ARGS]`, the README's way of running the binary, as the
/// path of the binary this test was built with followed by ARGS: `cargo run` runs
/// the package's `default-run` binary, which is this one.
fn with_built_binary(command: &str) -> String {
    let manifest = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    assert!(
        manifest
            .lines()
            .any(|l| l.trim() == r#"default-run = "fm2cover""#),
        "`cargo run` runs the fm2cover binary"
    );
    let bin = env!("CARGO_BIN_EXE_fm2cover");
    command
        .replace("cargo run --release --", bin)
        .replace("cargo run --release", bin)
}

/// A port that was free a moment ago.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .unwrap()
        .port()
}

/// The status line and body of `GET path`, if the service answers.
fn get(port: u16, path: &str) -> Option<(String, String)> {
    let mut stream = TcpStream::connect(("127.0.0.1", port)).ok()?;
    stream.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut answer = String::new();
    stream.read_to_string(&mut answer).ok()?;
    let (head, body) = answer.split_once("\r\n\r\n")?;
    Some((head.lines().next()?.to_string(), body.to_string()))
}

/// Kills the service if the test fails before it is stopped.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(30)..].join("\n")
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("readme-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_readme_commands_serve_and_test() {
    let scratch = scratch("serve");
    let readme = readme();
    let found = commands(&readme, "## The two commands");
    let [run, test] = found.as_slice() else {
        panic!("expected two commands, found {found:?}");
    };

    // The run command, in the background until /healthz answers.
    assert_eq!(run, "cargo run --release", "the run command");
    let words: Vec<String> = with_built_binary(run)
        .split_whitespace()
        .map(String::from)
        .collect();
    let port = free_port();
    let log = scratch.join("run.log");
    let mut command = Command::new(&words[0]);
    command
        .args(&words[1..])
        .current_dir(root())
        .env("FM2COVER_ADDR", format!("127.0.0.1:{port}"))
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(scratch.join("run.out")).unwrap())
        .stderr(std::fs::File::create(&log).unwrap());
    for (key, _) in std::env::vars_os() {
        if key.to_string_lossy().starts_with("FM2COVER_") && key != "FM2COVER_ADDR" {
            command.env_remove(key);
        }
    }
    let started = Instant::now();
    let mut service = Running(command.spawn().expect("the run command starts"));
    let health = loop {
        if let Some(status) = service.0.try_wait().unwrap() {
            panic!(
                "`{run}` exited with {status} before /healthz answered:\n{}",
                tail(&log)
            );
        }
        if let Some(answer) = get(port, "/healthz") {
            break answer;
        }
        assert!(
            started.elapsed() < START_LIMIT,
            "/healthz did not answer within {START_LIMIT:?}:\n{}",
            tail(&log)
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(health.0, "HTTP/1.1 200 OK");
    assert!(health.1.contains(r#""status":"ok""#), "{}", health.1);

    // Then stopped: it drains and exits 0 (README "## Running the service").
    let pid = service.0.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let stopping = Instant::now();
    let exit = loop {
        if let Some(status) = service.0.try_wait().unwrap() {
            break status;
        }
        assert!(
            stopping.elapsed() < Duration::from_secs(60),
            "no exit after SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(exit.success(), "exit {exit} after SIGTERM:\n{}", tail(&log));

    // The test command is the one running this test: running it again here would
    // run this test inside itself, without end. The enclosing run is its run, so
    // check only that it is `cargo test` and that CI runs that very command.
    assert_eq!(test, "cargo test");
    let ci = std::fs::read_to_string(root().join(".ci/run")).unwrap();
    assert!(
        ci.lines().any(|l| l.trim() == test),
        ".ci/run does not run `{test}`"
    );

    let _ = std::fs::remove_dir_all(&scratch);
}

#[test]
fn the_readme_offline_plan_command_plans_the_example() {
    let scratch = scratch("plan");
    let readme = readme();
    let found = commands(&readme, "## Command line");
    let [command] = found.as_slice() else {
        panic!("expected one command, found {found:?}");
    };
    assert!(command.contains("example paper") && command.contains(" plan "));
    let out = Command::new("sh")
        .args(["-c", &with_built_binary(command)])
        .current_dir(&scratch)
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success(), "`{command}`: {}", out.status);
    let result: Value = serde_json::from_slice(&out.stdout).unwrap();
    // The worked example's figures, as the README shows them.
    let worked = section(&readme, "## Worked example");
    let cost = result["cost_m"].as_f64().unwrap();
    assert!(
        worked.contains(&format!("\"cost_m\": {cost}")),
        "the worked example shows cost_m {cost}"
    );
    assert_eq!(result["de"]["evaluations"], 600);

    let _ = std::fs::remove_dir_all(&scratch);
}

#[test]
fn the_readme_large_map_command_plans_what_its_row_says() {
    let readme = readme();
    let performance = section(&readme, "## Performance");
    let line = commands(&readme, "## Performance")
        .iter()
        .flat_map(|block| block.lines().map(String::from).collect::<Vec<_>>())
        .find(|l| l.contains("--request benches/fixtures/"))
        .expect("a plan command on a bench fixture");
    let request = line
        .split_whitespace()
        .skip_while(|w| *w != "--request")
        .nth(1)
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fm2cover"))
        .args(["plan", "--request", request])
        .current_dir(root())
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "plan --request {request}: {}",
        out.status
    );
    let result: Value = serde_json::from_slice(&out.stdout).unwrap();

    // The table's row: "W × H × L synthetic map, A km² area … FM² on N cells".
    let row = performance
        .lines()
        .find(|l| l.contains("synthetic map") && l.contains("km² area"))
        .expect("the large case's row");
    let grid = &result["grid"];
    let size = format!(
        "{} × {} × {} synthetic map",
        grid["width"], grid["height"], grid["layers"]
    );
    assert!(row.contains(&size), "{row:?} names {size:?}");
    let km2 = result["coverage"]["area_m2"].as_f64().unwrap() / 1e6;
    assert!(
        row.contains(&format!("{km2:.2} km² area")),
        "{row:?}: {km2} km²"
    );
    let cells = result["fm2_cells"].as_u64().unwrap();
    let cells = format!("FM² on {} cells", thousands(cells));
    assert!(row.contains(&cells), "{row:?} says {cells:?}");
}

/// `n` with a comma between groups of three digits, as the README writes counts.
fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[test]
fn the_readme_home_mission_command_plans_what_it_shows() {
    let readme = readme();
    let heading = "## Take-off and return";
    let found = commands(&readme, heading);
    let [command] = found.as_slice() else {
        panic!("expected one command, found {found:?}");
    };
    assert!(command.contains("examples/paper_home.json"), "{command}");
    let out = Command::new("sh")
        .args(["-c", &with_built_binary(command)])
        .current_dir(root())
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success(), "`{command}`: {}", out.status);
    let result: Value = serde_json::from_slice(&out.stdout).unwrap();
    let shown = section(&readme, heading);
    let transit = &result["transit"];
    for (name, v) in [
        ("alpha_deg", &result["alpha_deg"]),
        ("cost_m", &result["cost_m"]),
        ("path_length_m", &result["path_length_m"]),
        ("mission_length_m", &result["mission_length_m"]),
        ("out_m", &transit["out_m"]),
        ("back_m", &transit["back_m"]),
        ("estimate_m", &transit["estimate_m"]),
        ("fm2_cells", &transit["fm2_cells"]),
    ] {
        assert!(
            shown.contains(&format!("\"{name}\": {v}")),
            "the README shows {name} {v}"
        );
    }
}

#[test]
fn the_readme_fleet_command_plans_what_it_shows() {
    let readme = readme();
    let heading = "## Fleets and batteries";
    let found = commands(&readme, heading);
    let [command] = found.as_slice() else {
        panic!("expected one command, found {found:?}");
    };
    assert!(command.contains("examples/paper_fleet.json"), "{command}");
    let out = Command::new("sh")
        .args(["-c", &with_built_binary(command)])
        .current_dir(root())
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success(), "`{command}`: {}", out.status);
    let result: Value = serde_json::from_slice(&out.stdout).unwrap();
    let shown = section(&readme, heading);
    let f = &result["fleet"];
    let mut figures = vec![
        ("alpha_deg", &result["alpha_deg"]),
        ("longest_estimate_s", &f["longest_estimate_s"]),
        ("lower_bound_s", &f["lower_bound_s"]),
        ("bound_ratio", &f["bound_ratio"]),
        ("whole_band_bound_s", &f["whole_band_bound_s"]),
        ("whole_band_ratio", &f["whole_band_ratio"]),
        ("longest_mission_s", &f["longest_mission_s"]),
        ("distance_m", &f["closest_approach"]["distance_m"]),
    ];
    for v in f["vehicles"].as_array().unwrap() {
        figures.push(("mission_m", &v["mission_m"]));
        figures.push(("start_offset_s", &v["start_offset_s"]));
        let b = &v["bands"];
        let bands = format!("\"bands\": [{}, {}]", b[0], b[1]);
        assert!(shown.contains(&bands), "the README shows {bands}");
    }
    // serde_json reads floats to within an ulp: the README's figures are compared
    // to 1e-12 relative.
    let numbers = |name: &str| -> Vec<f64> {
        let key = format!("\"{name}\": ");
        shown
            .match_indices(&key)
            .filter_map(|(i, _)| {
                let rest = &shown[i + key.len()..];
                let end = rest
                    .find(|c: char| !(c.is_ascii_digit() || ".-e".contains(c)))
                    .unwrap_or(rest.len());
                rest[..end].parse().ok()
            })
            .collect()
    };
    for (name, v) in figures {
        let v = v.as_f64().unwrap();
        assert!(
            numbers(name)
                .iter()
                .any(|x| (x - v).abs() <= 1e-12 * v.abs().max(1.0)),
            "the README shows {name} {v}"
        );
    }
    // Every sortie within the battery less the reserve.
    for v in f["vehicles"].as_array().unwrap() {
        for s in v["sorties"].as_array().unwrap() {
            assert!(
                s["length_m"].as_f64().unwrap() <= 1200.0,
                "{}",
                s["length_m"]
            );
        }
    }
}

#[test]
fn the_readme_no_fly_command_plans_what_it_shows() {
    let readme = readme();
    let heading = "## No-fly zones and holes";
    let found = commands(&readme, heading);
    let [command] = found.as_slice() else {
        panic!("expected one command, found {found:?}");
    };
    assert!(command.contains("examples/paper_no_fly.json"), "{command}");
    let out = Command::new("sh")
        .args(["-c", &with_built_binary(command)])
        .current_dir(root())
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success(), "`{command}`: {}", out.status);
    let result: Value = serde_json::from_slice(&out.stdout).unwrap();
    let shown = section(&readme, heading);
    let e = &result["exclusions"];
    for (name, v) in [
        ("alpha_deg", &result["alpha_deg"]),
        ("path_length_m", &result["path_length_m"]),
        ("cells", &e["cells"]),
        ("cells_unreachable", &e["cells_unreachable"]),
        ("area_to_cover_m2", &e["area_to_cover_m2"]),
        ("covered_m2", &e["covered_m2"]),
        ("uncovered_m2", &e["uncovered_m2"]),
        ("connection_length_m", &e["connection_length_m"]),
        ("clear_of_no_fly", &e["clear_of_no_fly"]),
    ] {
        assert!(
            shown.contains(&format!("\"{name}\": {v}")),
            "the README shows {name} {v}"
        );
    }
    // The prose's rounded figures, and a time of the same order as this run's.
    let f = |k: &str| e[k].as_f64().unwrap();
    for words in [
        format!(
            "{:.2} km long",
            result["path_length_m"].as_f64().unwrap() / 1000.0
        ),
        format!("covers {:.0} m²", f("covered_m2")),
        format!("{:.0} m² to cover", f("area_to_cover_m2")),
        format!("{:.0} m² is left", f("uncovered_m2")),
    ] {
        let flat = shown.split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(flat.contains(&words), "the README says {words:?}");
    }
    let total = result["timings_ms"]["total"].as_f64().unwrap();
    let said: f64 = shown
        .split("\"total\": ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .and_then(|s| s.trim().parse().ok())
        .expect("the README shows timings_ms.total");
    assert!(
        (said / 20.0..said * 20.0).contains(&total),
        "the README says {said} ms, this run took {total} ms"
    );
}
