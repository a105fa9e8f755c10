//! `fm2cover serve` (and plain `fm2cover`): the HTTP API until Ctrl-C or SIGTERM.

use std::process::ExitCode;

use crate::api::{shutdown_signal, Service};
use crate::config::Config;

/// Serve with `config` on a multi-threaded runtime until a shutdown signal, then
/// drain. Exit status 0 after a graceful stop, 1 if the service could not start or
/// failed.
pub fn serve(config: &Config) -> ExitCode {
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
        let service = Service::bind(config).await?;
        service.run(shutdown_signal()).await?;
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
