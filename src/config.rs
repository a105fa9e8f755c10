//! Settings of the service, from flags and environment variables (DESIGN §3).
//!
//! Every flag has an environment variable `FM2COVER_…`; a flag given on the command
//! line wins over the variable. [`Config::default`] equals what an empty command line
//! and environment give.

use std::net::SocketAddr;
use std::time::Duration;

use clap::{Args, ValueEnum};

pub use crate::request::limits::{
    DEFAULT_MAX_CELLS, DEFAULT_MAX_COLUMNS, DEFAULT_MAX_DE_EVALUATIONS, DEFAULT_MAX_FM2_CELLS,
};

/// Default number of jobs that may wait for a worker.
pub const DEFAULT_QUEUE_SIZE: usize = 64;
/// Default request body limit: 64 MiB (a 1000 × 1000 grid as JSON text fits).
pub const DEFAULT_BODY_LIMIT: usize = 64 * 1024 * 1024;
/// Default number of largest bodies that may be read at once: their bytes in memory
/// are bounded by this × the body limit (256 MiB with the default limit).
pub const DEFAULT_MAX_CONCURRENT_BODIES: usize = 4;
/// Default time for a request's line and headers, from its first byte (and for a
/// new connection's first request, from the accept).
pub const DEFAULT_HEADER_TIMEOUT: Duration = Duration::from_secs(10);
/// Default time for a whole request body, once its headers are read: a 64 MiB body
/// must come at 1.1 MB/s or faster.
pub const DEFAULT_BODY_TIMEOUT: Duration = Duration::from_secs(60);
/// Default time a kept-alive connection may wait for its next request.
pub const DEFAULT_IDLE_TIMEOUT: Duration = Duration::from_secs(60);
/// Default number of finished jobs kept in memory.
pub const DEFAULT_MAX_FINISHED_JOBS: usize = 256;
/// Default memory for held plans (MiB): the paper's map takes ~0.3 MiB, the
/// 2000 × 2000 one ~100 MiB.
pub const DEFAULT_HELD_PLANS_MIB: usize = 256;
/// Default memory budget (bytes) of queued, running and finished work, held plans
/// included: 1 GiB, half the 2 GiB pod limit in deploy/, leaving the rest for the
/// bodies being read (4 × 64 MiB), the error documents, the runtime and what the
/// estimates miss (README, Sizing).
pub const DEFAULT_MEMORY_BUDGET: u64 = 1 << 30;

/// How log lines are written to standard error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object per line (for log collectors).
    Json,
}

/// Where jobs are kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum JobsBackend {
    /// In this replica's memory: a job is seen and run only by the replica that took it.
    Memory,
    /// In Redis (`FM2COVER_REDIS_URL`): every replica sees every job, and any
    /// replica with a free worker runs it.
    Redis,
}

/// Default lease of a running job in a shared store.
pub const DEFAULT_JOB_LEASE: Duration = Duration::from_secs(30);
/// Default most starts of one job in a shared store.
pub const DEFAULT_JOB_MAX_ATTEMPTS: u32 = 3;

/// The service's settings.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct Config {
    /// Address to listen on.
    #[arg(long, env = "FM2COVER_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Planning worker threads (default: one per core).
    #[arg(long, env = "FM2COVER_WORKERS", value_parser = clap::value_parser!(u16).range(1..))]
    pub workers: Option<u16>,
    /// Jobs that may wait for a worker; beyond that, 429 with Retry-After.
    #[arg(long, env = "FM2COVER_QUEUE_SIZE", default_value_t = DEFAULT_QUEUE_SIZE)]
    pub queue_size: usize,
    /// Largest request body in bytes.
    #[arg(long, env = "FM2COVER_BODY_LIMIT", default_value_t = DEFAULT_BODY_LIMIT)]
    pub body_limit: usize,
    /// Bodies of the largest size (`--body-limit`) that may be read at once: the
    /// bytes of the bodies being read are bounded by this × the body limit, however
    /// many small ones share it; a body that would go past it is answered 503.
    #[arg(long, env = "FM2COVER_MAX_CONCURRENT_BODIES", default_value_t = DEFAULT_MAX_CONCURRENT_BODIES, value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u16).range(1..), usize::from))]
    pub max_concurrent_bodies: usize,
    /// Longest wait for a request's line and headers, from its first byte (for a
    /// connection's first request, from the accept); past it the connection is closed.
    #[arg(long, env = "FM2COVER_HEADER_TIMEOUT", default_value = "10s", value_parser = parse_timeout)]
    pub header_timeout: Duration,
    /// Longest read of one request body; past it the answer is 408.
    #[arg(long, env = "FM2COVER_BODY_TIMEOUT", default_value = "60s", value_parser = parse_timeout)]
    pub body_timeout: Duration,
    /// Longest a kept-alive connection may wait for its next request before it is closed.
    #[arg(long, env = "FM2COVER_IDLE_TIMEOUT", default_value = "60s", value_parser = parse_timeout)]
    pub idle_timeout: Duration,
    /// Largest grid in cells (width × height × layers).
    #[arg(long, env = "FM2COVER_MAX_CELLS", default_value_t = DEFAULT_MAX_CELLS)]
    pub max_cells: u64,
    /// Most columns (width × height) of a map: the terrain costs ~24 bytes a column.
    #[arg(long, env = "FM2COVER_MAX_COLUMNS", default_value_t = DEFAULT_MAX_COLUMNS)]
    pub max_columns: u64,
    /// Most cells FM² may solve on (the corridor's box × usable layers), ~40 bytes each.
    #[arg(long, env = "FM2COVER_MAX_FM2_CELLS", default_value_t = DEFAULT_MAX_FM2_CELLS)]
    pub max_fm2_cells: u64,
    /// How long a finished job is kept (e.g. `900`, `30s`, `15m`, `2h`).
    #[arg(long, env = "FM2COVER_JOB_TTL", default_value = "15m", value_parser = parse_duration)]
    pub job_ttl: Duration,
    /// Most Differential Evolution evaluations (population × generations) of one request.
    #[arg(long, env = "FM2COVER_MAX_DE_EVALUATIONS", default_value_t = DEFAULT_MAX_DE_EVALUATIONS)]
    pub max_de_evaluations: u64,
    /// Most finished jobs kept; the oldest are dropped first.
    #[arg(long, env = "FM2COVER_MAX_FINISHED_JOBS", default_value_t = DEFAULT_MAX_FINISHED_JOBS)]
    pub max_finished_jobs: usize,
    /// Most memory (MiB) the finished jobs keep for replans: the parsed map and what
    /// else a replan with `plan_id` reuses; past it, the oldest jobs keep only their
    /// result (0: keep nothing).
    #[arg(long, env = "FM2COVER_HELD_PLANS_MIB", default_value_t = DEFAULT_HELD_PLANS_MIB)]
    pub held_plans_mib: usize,
    /// Most memory (bytes, or with a unit KiB, MiB, GiB) the queued, running and
    /// finished work may hold, estimated from its sizes, the held plans' share
    /// (--held-plans-mib) included; past it a new plan or job is refused (429).
    #[arg(long, env = "FM2COVER_MEMORY_BUDGET", default_value_t = DEFAULT_MEMORY_BUDGET, value_parser = parse_bytes)]
    pub memory_budget: u64,
    /// Bearer token required on every /v1 route (unset: no authentication).
    #[arg(long, env = "FM2COVER_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Put `/metrics` behind the bearer token too (health and readiness stay open).
    #[arg(long, env = "FM2COVER_METRICS_NEED_TOKEN")]
    pub metrics_need_token: bool,
    /// Origins allowed by CORS, comma-separated (`*` for any; unset: no CORS headers).
    #[arg(long, env = "FM2COVER_CORS_ORIGINS", value_delimiter = ',')]
    pub cors_origins: Vec<String>,
    /// Log format.
    #[arg(long, env = "FM2COVER_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    /// On SIGTERM or Ctrl-C, how long running jobs may take to finish before they are cancelled.
    #[arg(long, env = "FM2COVER_SHUTDOWN_GRACE", default_value = "30s", value_parser = parse_duration)]
    pub shutdown_grace: Duration,
    /// Longest run of one plan; past it the plan is cancelled and fails.
    #[arg(long, env = "FM2COVER_JOB_TIME_LIMIT", default_value = "10m", value_parser = parse_duration)]
    pub job_time_limit: Duration,
    /// This replica's id, named in every job and in the X-Fm2cover-Replica header
    /// (default: the host name, else a random id); 1–63 of `A-Z a-z 0-9 . _ -`.
    #[arg(long, env = "FM2COVER_REPLICA_ID", value_parser = parse_replica_id)]
    pub replica_id: Option<String>,
    /// Where jobs are kept: `memory` (this replica only) or `redis` (shared by every
    /// replica on FM2COVER_REDIS_URL).
    #[arg(long, env = "FM2COVER_JOBS_BACKEND", value_enum, default_value_t = JobsBackend::Memory)]
    pub jobs_backend: JobsBackend,
    /// The Redis of `--jobs-backend redis`: `redis://[user:password@]host:port[/db]`
    /// (or `redis+unix:///path`).
    #[arg(long, env = "FM2COVER_REDIS_URL", hide_env_values = true)]
    pub redis_url: Option<String>,
    /// Prefix of every Redis key (several services may share one Redis); wrapped in
    /// braces so that all keys share one cluster slot.
    #[arg(long, env = "FM2COVER_REDIS_PREFIX", default_value = "fm2", value_parser = parse_replica_id)]
    pub redis_prefix: String,
    /// With Redis: how long a running job stays its replica's without a heartbeat
    /// (sent every 250 ms); past it another replica takes the job over.
    #[arg(long, env = "FM2COVER_JOB_LEASE", default_value = "30s", value_parser = parse_timeout)]
    pub job_lease: Duration,
    /// With Redis: most starts of one job; a job whose replica was lost this many
    /// times fails (`worker-lost`) rather than take every replica down in turn.
    #[arg(long, env = "FM2COVER_JOB_MAX_ATTEMPTS", default_value_t = DEFAULT_JOB_MAX_ATTEMPTS, value_parser = clap::value_parser!(u32).range(1..))]
    pub job_max_attempts: u32,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            workers: None,
            queue_size: DEFAULT_QUEUE_SIZE,
            body_limit: DEFAULT_BODY_LIMIT,
            max_concurrent_bodies: DEFAULT_MAX_CONCURRENT_BODIES,
            header_timeout: DEFAULT_HEADER_TIMEOUT,
            body_timeout: DEFAULT_BODY_TIMEOUT,
            idle_timeout: DEFAULT_IDLE_TIMEOUT,
            max_cells: DEFAULT_MAX_CELLS,
            max_columns: DEFAULT_MAX_COLUMNS,
            max_fm2_cells: DEFAULT_MAX_FM2_CELLS,
            job_ttl: Duration::from_secs(15 * 60),
            max_de_evaluations: DEFAULT_MAX_DE_EVALUATIONS,
            max_finished_jobs: DEFAULT_MAX_FINISHED_JOBS,
            held_plans_mib: DEFAULT_HELD_PLANS_MIB,
            memory_budget: DEFAULT_MEMORY_BUDGET,
            token: None,
            metrics_need_token: false,
            cors_origins: Vec::new(),
            log_format: LogFormat::Text,
            shutdown_grace: Duration::from_secs(30),
            job_time_limit: Duration::from_secs(10 * 60),
            replica_id: None,
            jobs_backend: JobsBackend::Memory,
            redis_url: None,
            redis_prefix: "fm2".into(),
            job_lease: DEFAULT_JOB_LEASE,
            job_max_attempts: DEFAULT_JOB_MAX_ATTEMPTS,
        }
    }
}

impl Config {
    /// Worker threads: the configured number, or one per core.
    pub fn worker_count(&self) -> usize {
        match self.workers {
            Some(n) => usize::from(n),
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }

    /// The replica id: the configured one, else the host name (a pod's name in
    /// Kubernetes, the container id in Docker), else a random id. Jobs live in the
    /// memory of one replica; the id lets a client or a load balancer tell which.
    /// Call it once: the random fallback differs at every call.
    pub fn replica(&self) -> String {
        self.replica_id
            .clone()
            .or_else(host_name)
            .unwrap_or_else(|| uuid::Uuid::new_v4().simple().to_string()[..12].to_string())
    }

    /// The held plans' share of the memory budget (bytes).
    pub fn held_plans_bytes(&self) -> usize {
        self.held_plans_mib.saturating_mul(1 << 20)
    }

    /// What the memory budget leaves for the jobs and the answered-when-done plans
    /// once the held plans have their share (bytes).
    pub fn jobs_memory_bytes(&self) -> usize {
        usize::try_from(self.memory_budget)
            .unwrap_or(usize::MAX)
            .saturating_sub(self.held_plans_bytes())
    }

    /// An error unless the held plans' share leaves room in the memory budget.
    pub fn check_memory(&self) -> Result<(), String> {
        if self.jobs_memory_bytes() == 0 {
            return Err(format!(
                "--held-plans-mib {} leaves nothing of --memory-budget {} bytes for plans",
                self.held_plans_mib, self.memory_budget
            ));
        }
        Ok(())
    }

    /// The request limits the planner enforces.
    pub fn limits(&self) -> crate::request::Limits {
        crate::request::Limits {
            max_cells: self.max_cells,
            max_columns: self.max_columns,
            max_fm2_cells: self.max_fm2_cells,
            max_evaluations: self.max_de_evaluations,
            ..crate::request::Limits::default()
        }
    }
}

/// A replica id: 1–63 ASCII letters, digits, `.`, `_` or `-`, so that it is a
/// valid header value and a DNS label or pod name fits.
pub fn parse_replica_id(text: &str) -> Result<String, String> {
    let ok = (1..=63).contains(&text.len())
        && text
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'));
    if ok {
        Ok(text.to_string())
    } else {
        Err(format!(
            "{text:?} is not a replica id (1 to 63 of A-Z a-z 0-9 . _ -)"
        ))
    }
}

/// The host's name, when it is a valid replica id.
fn host_name() -> Option<String> {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| std::fs::read_to_string(p).ok())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .and_then(|name| parse_replica_id(name.trim()).ok())
}

/// A timeout: a [`parse_duration`] that is not zero (a zero timeout would close
/// every connection at once).
pub fn parse_timeout(text: &str) -> Result<Duration, String> {
    match parse_duration(text)? {
        d if d.is_zero() => Err(format!("{text:?}: a timeout must be longer than 0")),
        d => Ok(d),
    }
}

/// A size in bytes: a whole number (`1073741824`), or one with a unit `KiB`,
/// `MiB`, `GiB` (also `Ki`, `Mi`, `Gi`, as in Kubernetes).
pub fn parse_bytes(text: &str) -> Result<u64, String> {
    let text = text.trim();
    let split = text
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    let shift = match unit.trim() {
        "" => 0,
        "KiB" | "Ki" => 10,
        "MiB" | "Mi" => 20,
        "GiB" | "Gi" => 30,
        other => {
            return Err(format!(
                "{text:?}: unknown unit {other:?} (KiB, MiB or GiB)"
            ))
        }
    };
    number
        .parse::<u64>()
        .ok()
        .and_then(|n| n.checked_mul(1 << shift))
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("{text:?} is not a size in bytes above 0"))
}

/// A duration: whole seconds (`90`) or a number with a unit `ms`, `s`, `m`, `h`.
pub fn parse_duration(text: &str) -> Result<Duration, String> {
    let text = text.trim();
    let split = text
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    let value: f64 = number
        .parse()
        .map_err(|_| format!("{text:?} is not a duration (e.g. 90, 30s, 15m, 2h)"))?;
    let seconds = match unit.trim() {
        "" | "s" => value,
        "ms" => value / 1e3,
        "m" | "min" => value * 60.0,
        "h" => value * 3600.0,
        other => return Err(format!("unknown unit {other:?} in {text:?} (ms, s, m, h)")),
    };
    Duration::try_from_secs_f64(seconds).map_err(|e| format!("{text:?}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        config: Config,
    }

    #[test]
    fn durations_read_with_and_without_units() {
        assert_eq!(parse_duration("90"), Ok(Duration::from_secs(90)));
        assert_eq!(parse_duration("30s"), Ok(Duration::from_secs(30)));
        assert_eq!(parse_duration("250ms"), Ok(Duration::from_millis(250)));
        assert_eq!(parse_duration("15m"), Ok(Duration::from_secs(900)));
        assert_eq!(parse_duration("1.5h"), Ok(Duration::from_secs(5400)));
        assert!(parse_duration("soon").is_err());
        assert!(parse_duration("5 days").is_err());
    }

    #[test]
    fn flags_override_defaults() {
        let cli = Cli::try_parse_from([
            "fm2cover",
            "--addr",
            "0.0.0.0:9000",
            "--workers",
            "3",
            "--queue-size",
            "5",
            "--cors-origins",
            "http://a.example,http://b.example",
            "--log-format",
            "json",
            "--job-ttl",
            "2m",
        ])
        .unwrap();
        let c = cli.config;
        assert_eq!(c.addr, "0.0.0.0:9000".parse().unwrap());
        assert_eq!(c.worker_count(), 3);
        assert_eq!(c.queue_size, 5);
        assert_eq!(c.cors_origins, ["http://a.example", "http://b.example"]);
        assert_eq!(c.log_format, LogFormat::Json);
        assert_eq!(c.job_ttl, Duration::from_secs(120));
        assert!(Cli::try_parse_from(["fm2cover", "--workers", "0"]).is_err());
    }

    #[test]
    fn a_replica_id_is_configured_or_made_up_valid() {
        let cli = Cli::try_parse_from(["fm2cover", "--replica-id", "fm2cover-7d9f-x2"]).unwrap();
        assert_eq!(cli.config.replica(), "fm2cover-7d9f-x2");
        for bad in ["", "a b", "é", "x\r\nSet-Cookie: a=b", &"a".repeat(64)] {
            assert!(parse_replica_id(bad).is_err(), "{bad:?}");
        }
        // Unset: the host name or a random id, both valid header values.
        let made = Config::default().replica();
        assert_eq!(parse_replica_id(&made), Ok(made.clone()));
    }

    /// The command line alone, with no environment variable read: each argument's
    /// `env` is removed before parsing, whatever the test's environment holds.
    fn parse_without_env(args: &[&str]) -> Result<Config, clap::Error> {
        use clap::{CommandFactory, FromArgMatches};
        let matches = Cli::command()
            .mut_args(|a| a.env(None))
            .try_get_matches_from(args)?;
        Cli::from_arg_matches(&matches).map(|cli| cli.config)
    }

    #[test]
    fn the_default_matches_an_empty_command_line() {
        assert_eq!(parse_without_env(&["fm2cover"]).unwrap(), Config::default());
        assert_eq!(Config::default().limits().max_cells, DEFAULT_MAX_CELLS);
        // The isolation is real: a flag still parses, so only the environment is gone.
        let c = parse_without_env(&["fm2cover", "--queue-size", "5"]).unwrap();
        assert_eq!(c.queue_size, 5);
    }

    #[test]
    fn memory_budgets_read_bytes_or_binary_units_and_leave_room_for_plans() {
        assert_eq!(parse_bytes("1073741824"), Ok(1 << 30));
        assert_eq!(parse_bytes("1536MiB"), Ok(1536 << 20));
        assert_eq!(parse_bytes("2Gi"), Ok(2 << 30));
        assert_eq!(parse_bytes("64 KiB"), Ok(64 << 10));
        for bad in ["", "0", "1.5GiB", "12 GB", "-1", "99999999999999999999GiB"] {
            assert!(parse_bytes(bad).is_err(), "{bad:?}");
        }
        let c = parse_without_env(&["fm2cover", "--memory-budget", "300MiB"]).unwrap();
        assert_eq!(c.jobs_memory_bytes(), 44 << 20, "300 MiB less 256 MiB held");
        assert!(c.check_memory().is_ok());
        let c = parse_without_env(&["fm2cover", "--memory-budget", "256MiB"]).unwrap();
        assert!(c.check_memory().is_err());
        assert_eq!(Config::default().jobs_memory_bytes(), 768 << 20);
    }

    #[test]
    fn every_flag_has_its_fm2cover_variable() {
        use clap::CommandFactory;
        let command = Cli::command();
        let mut flags = 0;
        for arg in command.get_arguments() {
            let Some(long) = arg.get_long() else { continue };
            if long == "help" {
                continue;
            }
            let expected = format!("FM2COVER_{}", long.replace('-', "_").to_uppercase());
            assert_eq!(
                arg.get_env().and_then(|e| e.to_str()),
                Some(expected.as_str()),
                "--{long}"
            );
            flags += 1;
        }
        assert_eq!(flags, 28);
    }
}
