//! The `fm2cover` binary: parse the command line, start telemetry, call the library.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use fm2cover::config::{Config, LogFormat};
use fm2cover::control::Control;
use fm2cover::request::{from_json, Limits, PlanRequest};
use fm2cover::{examples, plan};

/// UAV coverage missions: zigzag band angle by Differential Evolution, a smooth
/// terrain-following 3D path by Fast Marching Square.
///
/// With no command, `fm2cover` serves the HTTP API (as `fm2cover serve`).
#[derive(Parser)]
#[command(
    name = "fm2cover",
    version,
    about,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    serve: Config,
}

#[derive(Subcommand)]
enum Command {
    /// Serve the HTTP API (the default).
    Serve(Config),
    /// Plan one mission offline, on the same code path as the service.
    Plan {
        /// The request body (JSON); `-` reads standard input.
        #[arg(long)]
        request: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Json)]
        format: Format,
        /// Write the result here instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print a ready request body (`paper`: the built-in paper-like scenario).
    Example {
        /// The example's name.
        name: String,
    },
    /// Print the OpenAPI document (as committed at openapi/openapi.json).
    Openapi,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    /// The result body of DESIGN §2.
    Json,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let log_format = match &cli.command {
        Some(Command::Serve(c)) => c.log_format,
        None => cli.serve.log_format,
        Some(_) => LogFormat::Text,
    };
    init_logging(log_format);
    match cli.command {
        Some(Command::Serve(config)) => serve(config),
        None => serve(cli.serve),
        Some(Command::Plan {
            request,
            format,
            out,
        }) => run_plan(&request, format, out.as_deref()),
        Some(Command::Example { name }) => match examples::example(&name) {
            Some(req) => {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&req).expect("a request serialises")
                );
                ExitCode::SUCCESS
            }
            None => {
                eprintln!(
                    "error: no example {name:?}; known: {}",
                    examples::NAMES.join(", ")
                );
                ExitCode::from(2)
            }
        },
        Some(Command::Openapi) => {
            print!("{}", fm2cover::api::openapi::openapi_json());
            ExitCode::SUCCESS
        }
    }
}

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

fn serve(config: Config) -> ExitCode {
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: cannot start the runtime: {e}");
            return ExitCode::from(1);
        }
    };
    let outcome = runtime.block_on(async {
        let service = fm2cover::api::Service::bind(&config).await?;
        service.run(fm2cover::api::shutdown_signal()).await?;
        anyhow::Ok(())
    });
    match outcome {
        Ok(()) => {
            tracing::info!("stopped");
            ExitCode::SUCCESS
        }
        Err(e) => {
            tracing::error!(error = format!("{e:#}"), "the service failed");
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run_plan(path: &std::path::Path, format: Format, out: Option<&std::path::Path>) -> ExitCode {
    let body = if path.as_os_str() == "-" {
        let mut buf = Vec::new();
        std::io::stdin().read_to_end(&mut buf).map(|_| buf)
    } else {
        std::fs::read(path)
    };
    let body = match body {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    let request: PlanRequest = match from_json(&body) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let control = Control::new().with_progress(|stage, fraction| {
        tracing::debug!(?stage, fraction, "progress");
    });
    let result = match plan::plan(&request, &Limits::default(), &control) {
        Ok(r) => r,
        Err(e) => {
            for fe in e.field_errors() {
                eprintln!("error: {fe}");
            }
            if e.field_errors().is_empty() {
                eprintln!("error: {e}");
            }
            return ExitCode::from(2);
        }
    };
    tracing::info!(
        alpha_deg = result.alpha_deg,
        cost_m = result.cost_m,
        path_points = result.path.len(),
        total_ms = result.timings_ms.total,
        "planned"
    );
    let text = match format {
        Format::Json => serde_json::to_string_pretty(&result).expect("a result serialises"),
    };
    let written = match out {
        Some(p) => std::fs::write(p, text + "\n"),
        None => writeln!(std::io::stdout(), "{text}"),
    };
    match written {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: cannot write the result: {e}");
            ExitCode::from(1)
        }
    }
}
