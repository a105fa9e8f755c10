//! `fm2cover example NAME`: print a built-in request body.

use std::process::ExitCode;

use crate::examples;

/// Print the example called `name` as indented JSON, or say which ones there are.
pub fn print(name: &str) -> ExitCode {
    let Some(request) = examples::example(name) else {
        eprintln!(
            "error: no example {name:?}; known: {}",
            examples::NAMES.join(", ")
        );
        return ExitCode::from(2);
    };
    match serde_json::to_string_pretty(&request) {
        Ok(text) => super::io::write_out(text.into_bytes(), None),
        Err(e) => {
            eprintln!("error: the example does not serialise: {e}");
            ExitCode::from(1)
        }
    }
}
