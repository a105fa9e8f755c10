//! The `fm2cover` binary: parse the command line, start telemetry, call the library.

use std::process::ExitCode;

use clap::Parser;
use fm2cover::cli::Cli;
use fm2cover::config::LogFormat;

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logging(cli.log_format());
    cli.run()
}

/// Log lines to standard error in `format`, at the level `RUST_LOG` gives (default
/// `info`); text is coloured only on a terminal.
fn init_logging(format: LogFormat) {
    let filter =
        tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into());
    let builder = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(filter);
    match format {
        LogFormat::Text => builder
            .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
            .init(),
        LogFormat::Json => builder.json().init(),
    }
}
