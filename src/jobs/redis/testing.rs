//! A real redis-server for tests, on a free loopback port, stopped by its PID when
//! dropped. Under `CI=true` a missing server fails the test; elsewhere the test
//! is skipped (with a line saying so).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A running server.
pub struct Server {
    child: Child,
    /// `redis://127.0.0.1:port`.
    pub url: String,
    _dir: TempDir,
}

struct TempDir(std::path::PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Start a server, or `None` (skip) when redis-server is missing and `CI` is
/// not `true`.
pub fn server() -> Option<Server> {
    server_on(free_port())
}

/// A free loopback port (nothing listens on it once this returns).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// [`server`] on `port`.
pub fn server_on(port: u16) -> Option<Server> {
    let found = Command::new("redis-server")
        .arg("--version")
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !found {
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!(
                "redis-server is missing, and CI=true: install it (apt-get install redis-server)"
            );
        }
        eprintln!("skipped: redis-server is not installed (CI=true makes this a failure)");
        return None;
    }
    let dir = std::env::temp_dir().join(format!("fm2cover-redis-{}", uuid::Uuid::new_v4()));
    std::fs::create_dir_all(&dir).expect("a temporary directory");
    let child = Command::new("redis-server")
        .args([
            "--bind",
            "127.0.0.1",
            "--port",
            &port.to_string(),
            "--save",
            "",
            "--appendonly",
            "no",
        ])
        .arg("--dir")
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("redis-server starts");
    let url = format!("redis://127.0.0.1:{port}");
    let server = Server {
        child,
        url,
        _dir: TempDir(dir),
    };
    let client = redis::Client::open(server.url.as_str()).expect("a URL");
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if let Ok(mut c) = client.get_connection() {
            if redis::cmd("PING").query::<String>(&mut c).is_ok() {
                return Some(server);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("redis-server did not answer on {}", server.url);
}

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use super::{RedisSettings, RedisStore};
use crate::jobs::job::{JobInput, JobSnapshot, JobStatus, Outcome, Progress};
use crate::jobs::memory::Retention;
use crate::jobs::store::{Cancel, Claim, Finished, JobStore, Lease, Standing, StoreError};
use crate::jobs::SystemClock;
use crate::plan::PlanResult;

/// The settings of a store on `url` for tests: a prefix of its own, a queue of 8.
pub fn settings(url: &str, retention: Retention) -> RedisSettings {
    RedisSettings {
        url: url.to_string(),
        prefix: format!("t{}", uuid::Uuid::new_v4().simple()),
        consumer: format!("test-{}", uuid::Uuid::new_v4().simple()),
        retention,
        queue_size: 8,
        lease: Duration::from_secs(30),
        max_attempts: 3,
    }
}

/// A store on `settings`.
pub fn store(settings: RedisSettings) -> RedisStore {
    RedisStore::new(settings, Arc::new(SystemClock)).expect("a store")
}

/// A Redis store with its own server, which stops when it is dropped.
pub struct Stored {
    store: RedisStore,
    _server: Server,
}

impl Stored {
    /// A store keeping finished jobs as `retention` says, on `server`.
    pub fn new(server: Server, retention: Retention) -> Self {
        let store = store(settings(&server.url, retention));
        Self {
            store,
            _server: server,
        }
    }
}

impl JobStore for Stored {
    fn create(&self, input: JobInput) -> Result<JobSnapshot, StoreError> {
        self.store.create(input)
    }
    fn start(&self, id: uuid::Uuid) -> Result<Option<Claim>, StoreError> {
        self.store.start(id)
    }
    fn get(&self, id: uuid::Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        self.store.get(id)
    }
    fn result(&self, id: uuid::Uuid) -> Result<Option<Arc<PlanResult>>, StoreError> {
        self.store.result(id)
    }
    fn set_progress(&self, lease: &Lease, progress: Progress) -> Result<Standing, StoreError> {
        self.store.set_progress(lease, progress)
    }
    fn finish(&self, lease: &Lease, outcome: Outcome) -> Result<Finished, StoreError> {
        self.store.finish(lease, outcome)
    }
    fn cancel(&self, id: uuid::Uuid) -> Result<Option<Cancel>, StoreError> {
        self.store.cancel(id)
    }
    fn delete(&self, id: uuid::Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        self.store.delete(id)
    }
    fn expire(&self) -> Result<Vec<uuid::Uuid>, StoreError> {
        self.store.expire()
    }
    fn make_room(&self, bytes: usize) -> Result<Vec<uuid::Uuid>, StoreError> {
        self.store.make_room(bytes)
    }
    fn counts(&self) -> Result<Vec<(JobStatus, usize)>, StoreError> {
        self.store.counts()
    }
    fn pulls(&self) -> bool {
        self.store.pulls()
    }
    fn claim(&self, wait: Duration) -> Result<Option<Claim>, StoreError> {
        self.store.claim(wait)
    }
    fn watch(&self, lease: &Lease, cancel: Arc<AtomicBool>) {
        self.store.watch(lease, cancel)
    }
    fn release(&self, lease: &Lease) -> Result<bool, StoreError> {
        self.store.release(lease)
    }
    fn children(&self) -> Option<&dyn crate::jobs::children::Children> {
        self.store.children()
    }
    fn check(&self) -> Result<(), StoreError> {
        self.store.check()
    }
}
