//! The command line: its arguments, and one function per command (serve, plan,
//! replan, example, openapi) that `main` calls.

mod dem;
mod example;
mod io;
mod plan;
mod replan;
mod serve;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::builder::PossibleValue;
use clap::{Parser, Subcommand, ValueEnum};

use crate::config::{Config, LogFormat};
use crate::export::mission::{AltitudeFrame, Firmware, MissionOptions};
use crate::export::Format;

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
pub struct Cli {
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
        #[arg(long, required_unless_present = "dem", conflicts_with_all = ["dem", "area", "params"])]
        request: Option<PathBuf>,
        /// Instead of a request: a DEM file, GeoTIFF (.tif) or SRTM tile (.hgt, named
        /// like N46E007.hgt), with --area.
        #[arg(long, requires = "area")]
        dem: Option<PathBuf>,
        /// With --dem: the area, a GeoJSON Polygon (or a Feature or FeatureCollection
        /// holding one) in lon/lat.
        #[arg(long, requires = "dem")]
        area: Option<PathBuf>,
        /// With --dem: the request's `params` (JSON object).
        #[arg(long, requires = "dem")]
        params: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Json)]
        format: Format,
        /// Write the result here instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Altitude frame of mission files (qgc, wpl).
        #[arg(long, value_enum, default_value_t = AltitudeFrame::Absolute)]
        altitude_frame: AltitudeFrame,
        /// Autopilot of mission files (qgc, wpl).
        #[arg(long, value_enum, default_value_t = Firmware::Px4)]
        firmware: Firmware,
        /// qgc: the survey as QGroundControl's editable Survey item (needs params.camera).
        #[arg(long)]
        survey: bool,
        /// geojson: each photo's footprint as a Polygon.
        #[arg(long)]
        footprints: bool,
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

impl Cli {
    /// How log lines are written: as configured when serving, else as text.
    pub fn log_format(&self) -> LogFormat {
        match &self.command {
            Some(Command::Serve(c)) => c.log_format,
            None => self.serve.log_format,
            Some(_) => LogFormat::Text,
        }
    }

    /// Run the command; its exit status: 0, 1 when the service or an output fails,
    /// 2 for bad input.
    pub fn run(self) -> ExitCode {
        match self.command {
            Some(Command::Serve(config)) => serve::serve(&config),
            None => serve::serve(&self.serve),
            Some(Command::Plan {
                request,
                dem,
                area,
                params,
                format,
                out,
                altitude_frame,
                firmware,
                survey,
                footprints,
            }) => {
                let mission = MissionOptions {
                    altitude_frame,
                    firmware,
                    survey,
                    footprints,
                    ..MissionOptions::default()
                };
                let input = match (request, dem, area) {
                    (Some(request), _, _) => plan::Input::Request(request),
                    (None, Some(dem), Some(area)) => plan::Input::Dem { dem, area, params },
                    _ => return io::bad_input("give --request, or --dem with --area"),
                };
                plan::run(&input, format, &mission, out.as_deref())
            }
            Some(Command::Replan {
                request,
                plan,
                format,
                out,
            }) => replan::run(&request, plan.as_deref(), format, out.as_deref()),
            Some(Command::Example { name }) => example::print(&name),
            Some(Command::Openapi) => {
                print!("{}", crate::api::openapi::openapi_json());
                ExitCode::SUCCESS
            }
        }
    }
}

impl ValueEnum for Format {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::ALL
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.name()).help(self.describe()))
    }
}

impl ValueEnum for AltitudeFrame {
    fn value_variants<'a>() -> &'a [Self] {
        &[Self::Absolute, Self::Relative]
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(match self {
            Self::Absolute => {
                PossibleValue::new("absolute").help("Above mean sea level (the map's datum)")
            }
            Self::Relative => PossibleValue::new("relative").help("Above the home position"),
        })
    }
}

impl ValueEnum for Firmware {
    fn value_variants<'a>() -> &'a [Self] {
        &[Self::Px4, Self::Ardupilot, Self::Generic]
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(match self {
            Self::Px4 => PossibleValue::new("px4").help("PX4"),
            Self::Ardupilot => PossibleValue::new("ardupilot").help("ArduPilot"),
            Self::Generic => PossibleValue::new("generic").help("Any MAVLink autopilot"),
        })
    }
}
