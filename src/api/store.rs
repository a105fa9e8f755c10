//! Which job store the service runs on (`--jobs-backend`).

use std::sync::Arc;

use anyhow::Context;

use crate::config::{Config, JobsBackend};
use crate::control::Control;
use crate::jobs::{
    Clock, JobInput, JobSettings, Jobs, Ledger, Planned, RedisSettings, RedisStore, Retention,
    SystemClock,
};
use crate::plan::PlanError;

/// The jobs of a service configured by `config`, on its backend, run by `planner`.
pub fn jobs(
    config: &Config,
    planner: impl Fn(JobInput, &Control) -> Result<Planned, PlanError> + Send + Sync + 'static,
) -> anyhow::Result<Arc<Jobs>> {
    let settings = JobSettings::from_config(config);
    match config.jobs_backend {
        JobsBackend::Memory => Jobs::new(settings, planner).context("starting the planning pool"),
        JobsBackend::Redis => {
            let url = config
                .redis_url
                .clone()
                .context("--jobs-backend redis needs FM2COVER_REDIS_URL (redis://host:port)")?;
            let clock: Arc<dyn Clock> = Arc::new(SystemClock);
            let store = RedisStore::new(redis_settings(config, url), Arc::clone(&clock))
                .map_err(anyhow::Error::msg)?;
            let ledger = Ledger::new(settings.memory_bytes);
            let jobs = Jobs::with_store(settings, planner, Arc::new(store), ledger, clock)
                .context("starting the planning pool")?;
            // A fleet job's vehicle shares run as sub-jobs on any replica.
            jobs.spread_fleets(config.limits());
            Ok(jobs)
        }
    }
}

/// The Redis store's settings from `config`; the consumer name is new for each
/// process (a reused one would take over another process's pending jobs).
fn redis_settings(config: &Config, url: String) -> RedisSettings {
    let suffix = uuid::Uuid::new_v4().simple().to_string();
    RedisSettings {
        url,
        prefix: config.redis_prefix.clone(),
        consumer: format!("{}-{}", config.replica(), &suffix[..12]),
        retention: Retention {
            ttl: config.job_ttl,
            max_finished: config.max_finished_jobs,
        },
        queue_size: config.queue_size,
        lease: config.job_lease,
        max_attempts: config.job_max_attempts,
    }
}
