//! Every JSON request committed as a fixture parses, with the reader and the checks
//! the service and the command line use, so a fixture cannot silently rot.

use std::path::{Path, PathBuf};

use fm2cover::request::{check_declared_sizes, read_request, Limits};

/// The folders that hold request bodies: the benches' fixtures and the examples.
const FOLDERS: &[&str] = &["benches/fixtures", "examples", "tests/fixtures"];

/// The `.json` files under `dir`, recursively (none if it does not exist).
fn json_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for entry in entries {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(json_files(&path));
        } else if path.extension().is_some_and(|e| e == "json") {
            out.push(path);
        }
    }
    out.sort();
    out
}

#[test]
fn every_json_fixture_parses_as_a_plan_request() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files: Vec<PathBuf> = FOLDERS
        .iter()
        .flat_map(|f| json_files(&root.join(f)))
        .collect();
    assert!(
        files
            .iter()
            .any(|f| f.ends_with("synthetic_2000x2000x64_1km2.json")),
        "the README's 2000 × 2000 × 64 request is among {files:?}"
    );
    let limits = Limits::default();
    for file in &files {
        let name = file.strip_prefix(root).unwrap().display();
        let body = std::fs::read(file).unwrap();
        check_declared_sizes(&body, &limits)
            .unwrap_or_else(|e| panic!("{name}: sizes over the limits: {e:?}"));
        let request = read_request(&body).unwrap_or_else(|e| panic!("{name}: {e}"));
        request
            .parse(&limits)
            .unwrap_or_else(|e| panic!("{name}: invalid: {e}"));
    }
}
