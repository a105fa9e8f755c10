//! The Dockerfile, read as its instructions (no Docker engine runs in CI): the
//! stages, the cached dependency layer, a runtime stage that copies the binary
//! only and runs it as a non-root user on the exposed port.

use std::path::Path;

/// One instruction: its keyword (upper case) and the rest of its logical line.
#[derive(Debug, Clone)]
struct Instruction {
    keyword: String,
    args: String,
}

/// A build stage: its base image, its name and its instructions after `FROM`.
#[derive(Debug)]
struct Stage {
    image: String,
    name: Option<String>,
    instructions: Vec<Instruction>,
}

impl Stage {
    fn all(&self, keyword: &str) -> Vec<&Instruction> {
        self.instructions
            .iter()
            .filter(|i| i.keyword == keyword)
            .collect()
    }

    fn position(&self, keyword: &str, contains: &str) -> Option<usize> {
        self.instructions
            .iter()
            .position(|i| i.keyword == keyword && i.args.contains(contains))
    }
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The logical lines: comments and blank lines dropped, `\` continuations joined.
fn instructions(text: &str) -> Vec<Instruction> {
    let mut out = Vec::new();
    let mut pending = String::new();
    for line in text.lines() {
        let trimmed = line.trim();
        if trimmed.starts_with('#') || (trimmed.is_empty() && pending.is_empty()) {
            continue;
        }
        match trimmed.strip_suffix('\\') {
            Some(head) => {
                pending.push_str(head);
                pending.push(' ');
            }
            None => {
                pending.push_str(trimmed);
                let logical = std::mem::take(&mut pending);
                let (keyword, args) = logical
                    .split_once(char::is_whitespace)
                    .unwrap_or((&logical, ""));
                out.push(Instruction {
                    keyword: keyword.to_ascii_uppercase(),
                    args: args.split_whitespace().collect::<Vec<_>>().join(" "),
                });
            }
        }
    }
    assert!(pending.is_empty(), "a continuation runs off the end");
    out
}

/// The stages, with `ARG`s declared before the first `FROM` substituted in images.
fn stages(text: &str) -> Vec<Stage> {
    let mut args: Vec<(String, String)> = Vec::new();
    let mut stages: Vec<Stage> = Vec::new();
    for i in instructions(text) {
        if i.keyword == "FROM" {
            let words: Vec<&str> = i.args.split_whitespace().collect();
            let mut image = words[0].to_string();
            for (k, v) in &args {
                image = image.replace(&format!("${{{k}}}"), v);
            }
            let name = match words.as_slice() {
                [_, as_, name] if as_.eq_ignore_ascii_case("as") => Some(name.to_string()),
                [_] => None,
                _ => panic!("unexpected FROM {:?}", i.args),
            };
            stages.push(Stage {
                image,
                name,
                instructions: Vec::new(),
            });
        } else if let Some(stage) = stages.last_mut() {
            stage.instructions.push(i);
        } else if i.keyword == "ARG" {
            let (k, v) = i.args.split_once('=').expect("a global ARG has a default");
            args.push((k.to_string(), v.to_string()));
        } else {
            panic!("{} before the first FROM", i.keyword);
        }
    }
    stages
}

fn dockerfile() -> Vec<Stage> {
    let text = std::fs::read_to_string(root().join("Dockerfile")).expect("Dockerfile at the top");
    stages(&text)
}

#[test]
fn the_dockerfile_builds_in_a_rust_stage_and_runs_in_a_slim_one() {
    let stages = dockerfile();
    assert_eq!(stages.len(), 2, "{stages:#?}");
    let (builder, runtime) = (&stages[0], &stages[1]);
    assert_eq!(builder.name.as_deref(), Some("builder"));
    assert!(builder.image.starts_with("rust:"), "{}", builder.image);
    assert!(
        runtime.image.starts_with("debian:") && runtime.image.ends_with("-slim")
            || runtime.image.starts_with("gcr.io/distroless/"),
        "a small runtime image, not {}",
        runtime.image
    );
    // Builder and runtime on the same Debian release: the binary links its glibc.
    let release = |image: &str| {
        image
            .rsplit(['-', ':'])
            .find(|p| *p != "slim")
            .unwrap()
            .to_string()
    };
    assert_eq!(release(&builder.image), release(&runtime.image));
}

#[test]
fn dependencies_build_in_their_own_layer_before_the_sources_are_copied() {
    let stages = dockerfile();
    let builder = &stages[0];
    let manifests = builder
        .position("COPY", "Cargo.toml Cargo.lock")
        .expect("COPY Cargo.toml Cargo.lock");
    let deps = builder
        .position("RUN", "cargo build --release --locked")
        .expect("a dependency build");
    let sources = builder.position("COPY", "src").expect("COPY src");
    let build = builder.instructions[sources..]
        .iter()
        .position(|i| i.keyword == "RUN" && i.args.contains("cargo build --release --locked"))
        .expect("the real build after COPY src");
    assert!(
        manifests < deps && deps < sources,
        "{:#?}",
        builder.instructions
    );
    assert!(builder.instructions[sources + build]
        .args
        .contains("touch src/main.rs src/lib.rs"));
    // The placeholder build needs every target Cargo.toml declares a path for.
    let placeholder = &builder.instructions[deps].args;
    let manifest = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    for line in manifest.lines() {
        if let Some(path) = line.trim().strip_prefix("path = \"") {
            let path = path.trim_end_matches('"');
            assert!(
                placeholder.contains(path),
                "the placeholder build lacks {path}"
            );
        }
    }
    for bench in manifest.split("[[bench]]").skip(1) {
        let name = bench
            .lines()
            .find_map(|l| l.trim().strip_prefix("name = \""))
            .unwrap();
        let file = format!("benches/{}.rs", name.trim_end_matches('"'));
        assert!(
            placeholder.contains(&file),
            "the placeholder build lacks {file}"
        );
    }
}

#[test]
fn the_runtime_stage_copies_only_the_binary_and_runs_it_as_a_non_root_user() {
    let stages = dockerfile();
    let runtime = stages.last().unwrap();
    assert!(runtime.all("ADD").is_empty(), "no ADD in the runtime stage");
    let copies = runtime.all("COPY");
    assert_eq!(copies.len(), 1, "one COPY: the binary; {copies:#?}");
    let words: Vec<&str> = copies[0].args.split_whitespace().collect();
    assert_eq!(
        words,
        [
            "--from=builder",
            "/usr/local/bin/fm2cover",
            "/usr/local/bin/fm2cover"
        ]
    );
    let users = runtime.all("USER");
    assert_eq!(users.len(), 1, "{users:#?}");
    let user = users[0].args.split(':').next().unwrap();
    let uid: u32 = user.parse().expect("a numeric uid, as runAsNonRoot needs");
    assert_ne!(uid, 0, "not root");
    // USER comes after every RUN: nothing is left to run as root afterwards.
    let user_at = runtime.position("USER", "").unwrap();
    assert!(runtime.instructions[user_at..]
        .iter()
        .all(|i| i.keyword != "RUN"));
    let entrypoint = &runtime.all("ENTRYPOINT")[0].args;
    assert_eq!(entrypoint, r#"["/usr/local/bin/fm2cover"]"#);
}

#[test]
fn the_image_listens_on_the_exposed_port_and_checks_healthz() {
    let stages = dockerfile();
    let runtime = stages.last().unwrap();
    let exposed: Vec<&str> = runtime
        .all("EXPOSE")
        .iter()
        .map(|i| i.args.as_str())
        .collect();
    assert_eq!(exposed, ["8080"]);
    let env: String = runtime
        .all("ENV")
        .iter()
        .map(|i| i.args.clone())
        .collect::<Vec<_>>()
        .join(" ");
    assert!(
        env.split_whitespace()
            .any(|kv| kv == "FM2COVER_ADDR=0.0.0.0:8080"),
        "{env}"
    );
    let health = runtime.all("HEALTHCHECK");
    assert_eq!(health.len(), 1);
    assert!(
        health[0].args.contains("http://127.0.0.1:8080/healthz"),
        "{:?}",
        health[0]
    );
    assert_eq!(runtime.all("STOPSIGNAL")[0].args, "SIGTERM");
}

#[test]
fn the_build_context_holds_only_the_manifest_the_lock_file_and_src() {
    let ignore = std::fs::read_to_string(root().join(".dockerignore")).expect(".dockerignore");
    let rules: Vec<&str> = ignore
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    assert_eq!(rules, ["*", "!Cargo.toml", "!Cargo.lock", "!src/"]);
    // What the builder copies is what the context lets in.
    let stages = dockerfile();
    for copy in stages[0].all("COPY") {
        let words: Vec<&str> = copy.args.split_whitespace().collect();
        for source in &words[..words.len() - 1] {
            assert!(
                ["Cargo.toml", "Cargo.lock", "src"].contains(source),
                "{source} is not in the build context"
            );
        }
    }
}
