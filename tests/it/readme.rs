//! README.md's "## The two commands", run in a scratch clone of the repository, so
//! that the README cannot drift from what works on a fresh checkout.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How long the run command may take to answer `/healthz`. In a fresh CI clone it
/// compiles the release binary; `.ci/run` builds it first, so that here only the
/// crate itself is rebuilt (its sources are newer in the clone).
const START_LIMIT: Duration = Duration::from_secs(30 * 60);

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The shell commands of the fenced `sh` blocks in the section `heading`.
fn commands(readme: &str, heading: &str) -> Vec<String> {
    let start = readme
        .find(&format!("\n{heading}\n"))
        .unwrap_or_else(|| panic!("README has no {heading:?} section"));
    let section = &readme[start + heading.len() + 2..];
    let section = &section[..section.find("\n## ").unwrap_or(section.len())];
    let mut out = Vec::new();
    let mut block: Option<Vec<&str>> = None;
    for line in section.lines() {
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

/// The target directory this test was built in: the clone reuses it, so that
/// the dependencies are not compiled again.
fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => PathBuf::from(dir),
        // CARGO_TARGET_TMPDIR is <target>/tmp.
        None => Path::new(env!("CARGO_TARGET_TMPDIR"))
            .parent()
            .unwrap()
            .to_path_buf(),
    }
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

#[test]
fn the_readme_commands_serve_and_test_a_fresh_clone() {
    let scratch =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("readme-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    let clone = scratch.join("fm2cover");
    // A clone holds what is committed (HEAD), as CI's fresh clone does.
    let status = Command::new("git")
        .args(["clone", "--quiet"])
        .arg(root())
        .arg(&clone)
        .status()
        .expect("git runs");
    assert!(status.success(), "git clone failed");

    // The commands as the clone's README gives them.
    let readme = std::fs::read_to_string(clone.join("README.md")).unwrap();
    let found = commands(&readme, "## The two commands");
    let [run, test] = found.as_slice() else {
        panic!("expected two commands, found {found:?}");
    };

    // The run command, in the background until /healthz answers.
    let words: Vec<&str> = run.split_whitespace().collect();
    assert!(
        !run.contains('\n') && !words.is_empty(),
        "one command: {run:?}"
    );
    let program = match words[0] {
        // The cargo that runs this test, so that the toolchain is the same.
        "cargo" => std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()),
        other => other.to_string(),
    };
    let port = free_port();
    let log = scratch.join("run.log");
    let mut command = Command::new(program);
    command
        .args(&words[1..])
        .current_dir(&clone)
        .env("CARGO_TARGET_DIR", target_dir())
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
        std::thread::sleep(Duration::from_millis(250));
    };
    eprintln!("`{run}` answered /healthz after {:.1?}", started.elapsed());
    assert_eq!(health.0, "HTTP/1.1 200 OK");
    assert!(health.1.contains(r#""status":"ok""#), "{}", health.1);

    // Then stopped: on Unix `cargo run` execs the binary, so the signal reaches
    // the service, which drains and exits 0 (README "## Running the service").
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
    let ci = std::fs::read_to_string(clone.join(".ci/run")).unwrap();
    assert!(
        ci.lines().any(|l| l.trim() == test),
        ".ci/run does not run `{test}`"
    );

    let _ = std::fs::remove_dir_all(&scratch);
}
