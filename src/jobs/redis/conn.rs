//! Connections to Redis: a few kept open for short commands, each bounded by a
//! timeout, so that an unreachable server is an answer ([`StoreError::Unavailable`])
//! within about a second and a server back is used again without a restart.

use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use redis::{Client, Connection, RedisError, RedisResult};

use crate::jobs::store::StoreError;

/// Longest wait for a connection or a short command's answer.
pub const TIMEOUT: Duration = Duration::from_secs(1);
/// Connections kept open when idle.
const KEPT: usize = 8;

/// The server and the idle connections to it.
pub struct Conns {
    client: Client,
    /// `host:port`, for messages (the URL may hold a password).
    pub server: String,
    idle: Mutex<Vec<Connection>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Run `f`, which blocks on the network, without stalling the async runtime when
/// called from one of its threads (`block_in_place` on the multi-threaded one).
pub fn blocking<T>(f: impl FnOnce() -> T) -> T {
    use tokio::runtime::{Handle, RuntimeFlavor};
    match Handle::try_current() {
        Ok(h) if h.runtime_flavor() == RuntimeFlavor::MultiThread => tokio::task::block_in_place(f),
        _ => f(),
    }
}

impl Conns {
    /// For `url` (checked now; nothing is connected yet).
    pub fn new(url: &str) -> Result<Self, String> {
        let client = Client::open(url).map_err(|e| format!("FM2COVER_REDIS_URL: {e}"))?;
        let server = match client.get_connection_info().addr() {
            redis::ConnectionAddr::Tcp(host, port) => format!("{host}:{port}"),
            redis::ConnectionAddr::TcpTls { host, port, .. } => format!("{host}:{port} (TLS)"),
            redis::ConnectionAddr::Unix(path) => path.display().to_string(),
            other => format!("{other}"),
        };
        Ok(Self {
            client,
            server,
            idle: Mutex::new(Vec::new()),
        })
    }

    /// A new connection whose reads wait at most `read` (`None`: for ever).
    pub fn open(&self, read: Option<Duration>) -> Result<Connection, StoreError> {
        let c = self
            .client
            .get_connection_with_timeout(TIMEOUT)
            .map_err(|e| self.unavailable(&e))?;
        c.set_read_timeout(read)
            .and_then(|_| c.set_write_timeout(Some(TIMEOUT)))
            .map_err(|e| self.unavailable(&e))?;
        Ok(c)
    }

    /// The error of a failed command.
    pub fn unavailable(&self, e: &RedisError) -> StoreError {
        StoreError::Unavailable(format!("redis at {}: {e}", self.server))
    }

    /// Run `f` on an idle connection (or a new one); a connection that failed is
    /// dropped, and `f` is tried once more on a new one if an idle connection
    /// failed (it may have been closed by a server restart). Records the time in
    /// `fm2cover_redis_seconds`.
    pub fn with<T>(
        &self,
        op: &'static str,
        mut f: impl FnMut(&mut Connection) -> RedisResult<T>,
    ) -> Result<T, StoreError> {
        blocking(|| {
            let started = Instant::now();
            let idle = lock(&self.idle).pop();
            let reused = idle.is_some();
            let mut c = match idle {
                Some(c) => c,
                None => self.open(Some(TIMEOUT))?,
            };
            let mut out = f(&mut c);
            if reused && matches!(&out, Err(e) if e.code().is_none()) {
                c = self.open(Some(TIMEOUT))?;
                out = f(&mut c);
            }
            metrics::histogram!("fm2cover_redis_seconds", "op" => op)
                .record(started.elapsed().as_secs_f64());
            match out {
                Ok(v) => {
                    let mut idle = lock(&self.idle);
                    if idle.len() < KEPT {
                        idle.push(c);
                    }
                    Ok(v)
                }
                Err(e) => {
                    metrics::counter!("fm2cover_redis_errors_total", "op" => op).increment(1);
                    // An error reply leaves the connection usable; anything else not.
                    if e.code().is_some() {
                        lock(&self.idle).push(c);
                    }
                    Err(self.unavailable(&e))
                }
            }
        })
    }
}
