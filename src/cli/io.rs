//! What the commands share: reading a JSON file or standard input, writing the
//! result to a file or standard output, and printing errors with their pointers.

use std::io::{Read, Write};
use std::path::Path;
use std::process::ExitCode;

use crate::plan::PlanError;
use crate::request::{from_json, ReadError};

/// Read a JSON file (`-`: standard input) into `T`, or say why not.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, String> {
    read_with(path, from_json)
}

/// Read a file (`-`: standard input) and parse it with `parse`.
pub fn read_with<T>(
    path: &Path,
    parse: impl Fn(&[u8]) -> Result<T, ReadError>,
) -> Result<T, String> {
    let body = if path.as_os_str() == "-" {
        let mut buf = Vec::new();
        std::io::stdin().read_to_end(&mut buf).map(|_| buf)
    } else {
        std::fs::read(path)
    }
    .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    parse(&body).map_err(|e| e.to_string())
}

/// Print a failed run's errors, each with its pointer; exit status 2.
pub fn report(e: &PlanError) -> ExitCode {
    for fe in e.field_errors() {
        eprintln!("error: {fe}");
    }
    if e.field_errors().is_empty() {
        eprintln!("error: {e}");
    }
    ExitCode::from(2)
}

/// Print `message` as an error of the input; exit status 2.
pub fn bad_input(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::from(2)
}

/// Write `text` and a newline to `out`, or to standard output.
pub fn write_out(mut text: Vec<u8>, out: Option<&Path>) -> ExitCode {
    text.push(b'\n');
    let written = match out {
        Some(p) => std::fs::write(p, text),
        None => std::io::stdout().write_all(&text),
    };
    match written {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: cannot write the result: {e}");
            ExitCode::from(1)
        }
    }
}
