//! The `fm2cover` binary: parse the command line, start telemetry, call the library.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use fm2cover::config::{Config, LogFormat};
use fm2cover::control::Control;
use fm2cover::export::mission::{AltitudeFrame, Firmware, MissionOptions};
use fm2cover::export::{self, ExportError};
use fm2cover::plan::PlanResult;
use fm2cover::replan::{replan, ReplanRequest};
use fm2cover::request::{from_json, read_request, Limits, PlanRequest, ReadError};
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
    Serve(Box<Config>),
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
        /// Altitude frame of mission files (qgc, wpl).
        #[arg(long, value_enum, default_value_t = Frame::Absolute)]
        altitude_frame: Frame,
        /// Autopilot of mission files (qgc, wpl).
        #[arg(long, value_enum, default_value_t = Autopilot::Px4)]
        firmware: Autopilot,
    },
    /// Replan in flight: a new path from the UAV's position around new obstacles.
    Replan {
        /// The replan request (JSON); `-` reads standard input.
        #[arg(long)]
        request: PathBuf,
        /// The result of the plan being flown (as `fm2cover plan` wrote it): its path
        /// is reused instead of recomputed.
        #[arg(long)]
        plan: Option<PathBuf>,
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
    /// RFC 7946 FeatureCollection (needs map.origin).
    Geojson,
    /// QGroundControl .plan (needs map.origin).
    Qgc,
    /// QGC WPL 110 text, as Mission Planner reads it (needs map.origin).
    Wpl,
    /// KML 2.2 (needs map.origin).
    Kml,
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
        Some(Command::Serve(config)) => serve(*config),
        None => serve(cli.serve),
        Some(Command::Plan {
            request,
            format,
            out,
            altitude_frame,
            firmware,
        }) => {
            let mission = MissionOptions {
                altitude_frame: match altitude_frame {
                    Frame::Absolute => AltitudeFrame::Absolute,
                    Frame::Relative => AltitudeFrame::Relative,
                },
                firmware: match firmware {
                    Autopilot::Px4 => Firmware::Px4,
                    Autopilot::Ardupilot => Firmware::Ardupilot,
                    Autopilot::Generic => Firmware::Generic,
                },
                ..MissionOptions::default()
            };
            run_plan(&request, format, &mission, out.as_deref())
        }
        Some(Command::Replan {
            request,
            plan,
            format,
            out,
        }) => run_replan(&request, plan.as_deref(), format, out.as_deref()),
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

#[derive(Clone, Copy, ValueEnum)]
enum Frame {
    /// Above mean sea level (the map's datum).
    Absolute,
    /// Above the home position.
    Relative,
}

#[derive(Clone, Copy, ValueEnum)]
enum Autopilot {
    /// PX4.
    Px4,
    /// ArduPilot.
    Ardupilot,
    /// Any MAVLink autopilot.
    Generic,
}

/// The result as text in `format`.
fn render(
    result: &PlanResult,
    format: Format,
    mission: &MissionOptions,
) -> Result<String, ExportError> {
    Ok(match format {
        Format::Json => pretty(result),
        Format::Geojson => pretty(&export::plan_geojson(result)?),
        Format::Qgc => pretty(&export::qgc::qgc_plan(result, &result.waypoints, mission)?),
        Format::Wpl => export::wpl::wpl(result, &result.waypoints, mission)?,
        Format::Kml => export::kml::kml(result)?,
    })
}

fn pretty<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_string_pretty(value).expect("results serialise")
}

/// Read a JSON file (`-`: standard input) into `T`, or say why not.
fn read_json<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T, String> {
    read_with(path, from_json)
}

/// Read a file (`-`: standard input) and parse it with `parse`.
fn read_with<T>(
    path: &std::path::Path,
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

/// Print a failed run's errors, each with its pointer.
fn report(e: &plan::PlanError) -> ExitCode {
    for fe in e.field_errors() {
        eprintln!("error: {fe}");
    }
    if e.field_errors().is_empty() {
        eprintln!("error: {e}");
    }
    ExitCode::from(2)
}

/// Write `text` to `out` or standard output.
fn write_out(text: String, out: Option<&std::path::Path>) -> ExitCode {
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

fn run_replan(
    path: &std::path::Path,
    plan_file: Option<&std::path::Path>,
    format: Format,
    out: Option<&std::path::Path>,
) -> ExitCode {
    let request: ReplanRequest = match read_json(path) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let held: Option<PlanResult> = match plan_file.map(read_json) {
        None => None,
        Some(Ok(r)) => Some(r),
        Some(Err(e)) => {
            eprintln!("error: --plan: {e}");
            return ExitCode::from(2);
        }
    };
    let result = match replan(&request, &Limits::default(), &Control::new(), held.as_ref()) {
        Ok(r) => r,
        Err(e) => return report(&e),
    };
    tracing::info!(
        added_length_m = result.changes.added_length_m,
        total_ms = result.plan.timings_ms.total,
        "replanned"
    );
    let text = match format {
        Format::Json => pretty(&result),
        _ => match render(&result.plan, format, &MissionOptions::default()) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        },
    };
    write_out(text, out)
}

fn run_plan(
    path: &std::path::Path,
    format: Format,
    mission: &MissionOptions,
    out: Option<&std::path::Path>,
) -> ExitCode {
    let request: PlanRequest = match read_with(path, read_request) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let control = Control::new().with_progress(|stage, fraction| {
        tracing::debug!(?stage, fraction, "progress");
    });
    let result = match plan::plan_request(&request, &Limits::default(), &control) {
        Ok(r) => r,
        Err(e) => return report(&e),
    };
    tracing::info!(
        alpha_deg = result.alpha_deg,
        cost_m = result.cost_m,
        path_points = result.path.len(),
        total_ms = result.timings_ms.total,
        "planned"
    );
    match render(&result, format, mission) {
        Ok(text) => write_out(text, out),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
