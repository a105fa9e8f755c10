//! The job store in Redis, shared by every replica (SCALEOUT.md): a stream with one
//! consumer group is the queue, a hash per job holds its state, the request and
//! the result are deflated JSON strings, finished jobs expire with their time to
//! live and are bounded in count by a sorted set.
//!
//! A replica takes a job only when one of its workers is free ([`JobStore::claim`]:
//! first a job whose runner's lease ran out, by `XAUTOCLAIM`, then a new one, by a
//! blocking `XREADGROUP` on a connection of its own). While a job runs, a
//! heartbeat thread renews its lease every 250 ms (`XCLAIM` to itself), writes its
//! latest progress and reads its cancel flag; a run whose lease is lost stops, and
//! its writes are fenced out by owner and attempt. The methods block on the
//! network (at most about a second each, [`conn::TIMEOUT`]).

mod children;
mod codec;
mod conn;
mod heartbeat;
mod scripts;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use redis::{Connection, Script, ScriptInvocation, Value};
use uuid::Uuid;

use super::budget::Ledger;
use super::clock::Clock;
use super::job::{JobInput, JobSnapshot, JobStatus, Outcome};
use super::memory::Retention;
use super::pool::Rejected;
use super::store::{Cancel, Claim, Finished, JobStore, Lease, Standing, StoreError};
use crate::plan::PlanResult;
use codec::{millis, pack, unpack};
use conn::Conns;

/// How a Redis store is set up.
#[derive(Debug, Clone)]
pub struct RedisSettings {
    /// `redis://…` or `redis+unix://…`.
    pub url: String,
    /// Key prefix (braces are added: every key shares one cluster slot).
    pub prefix: String,
    /// This process's consumer name: unique to it (never reused).
    pub consumer: String,
    /// Time to live and bound of the finished jobs.
    pub retention: Retention,
    /// Most jobs queued across every replica.
    pub queue_size: usize,
    /// How long a run keeps its job without a heartbeat.
    pub lease: Duration,
    /// Most starts of one job.
    pub max_attempts: u32,
}

/// Jobs in Redis.
pub struct RedisStore {
    shared: Arc<Shared>,
}

/// What the store and its heartbeat thread share.
struct Shared {
    conns: Conns,
    settings: RedisSettings,
    prefix: String,
    clock: Arc<dyn Clock>,
    /// The connection of blocking reads, opened when first needed.
    reader: Mutex<Option<Connection>>,
    /// Where the next `XAUTOCLAIM` goes on in the pending entries, and when the
    /// last one found nothing (stale entries are looked for every
    /// [`AUTOCLAIM_EVERY`] then, not before each claim).
    cursor: Mutex<(String, Option<std::time::Instant>)>,
    /// The runs of this process, kept alive by the heartbeat.
    watched: Mutex<HashMap<Uuid, heartbeat::Watch>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// How often a replica looks for jobs whose runner's lease ran out, when the last
/// look found none.
const AUTOCLAIM_EVERY: Duration = Duration::from_millis(250);

/// The failure text of a job out of attempts (`%d`: how many).
const WORKER_LOST: &str = r#"{"kind":"worker_lost","attempts":%d}"#;

impl RedisStore {
    /// A store on `settings.url`, creating the queue's consumer group if missing.
    /// Fails on a bad URL; an unreachable server is not an error here (the store
    /// answers [`StoreError::Unavailable`] until it is back).
    pub fn new(settings: RedisSettings, clock: Arc<dyn Clock>) -> Result<Self, String> {
        let conns = Conns::new(&settings.url)?;
        let prefix = format!("{{{}}}", settings.prefix);
        let shared = Arc::new(Shared {
            conns,
            prefix,
            settings,
            clock,
            reader: Mutex::new(None),
            cursor: Mutex::new(("0-0".into(), None)),
            watched: Mutex::new(HashMap::new()),
        });
        if let Err(e) = shared.ensure_group() {
            tracing::warn!(error = %e, "redis not reachable yet; the job store answers 503 until it is");
        }
        // Shown from the first scrape, at 0.
        for name in [
            "fm2cover_redis_claims_total",
            "fm2cover_redis_redeliveries_total",
            "fm2cover_redis_lease_losses_total",
        ] {
            metrics::counter!(name).absolute(0);
        }
        metrics::gauge!("fm2cover_redis_jobs_in_flight").set(0.0);
        heartbeat::spawn(Arc::downgrade(&shared));
        Ok(Self { shared })
    }

    /// The ledger a service on this store gives its answered-when-done plans: the
    /// jobs' own bytes are in Redis, not counted here.
    pub fn ledger(budget: usize) -> Arc<Ledger> {
        Ledger::new(budget)
    }
}

impl Shared {
    fn key(&self, what: &str) -> String {
        format!("{}:{what}", self.prefix)
    }

    /// The keys every script takes, for job `id`.
    fn invocation<'a>(&self, script: &'a Script, id: Uuid) -> ScriptInvocation<'a> {
        let mut inv = script.prepare_invoke();
        for k in [
            self.key("q"),
            self.key(&format!("job:{id}")),
            self.key(&format!("req:{id}")),
            self.key(&format!("res:{id}")),
            self.key("finished"),
            self.key("counts"),
        ] {
            inv.key(k);
        }
        inv.arg(&self.prefix).arg(id.to_string());
        inv
    }

    fn ensure_group(&self) -> Result<(), StoreError> {
        let q = self.key("q");
        self.conns.with("group", |c| {
            let made: redis::RedisResult<()> = redis::cmd("XGROUP")
                .arg("CREATE")
                .arg(&q)
                .arg("workers")
                .arg("0")
                .arg("MKSTREAM")
                .query(c);
            match made {
                Err(e) if e.code() == Some("BUSYGROUP") => Ok(()),
                other => other,
            }
        })
    }

    fn now_ms(&self) -> u64 {
        millis(self.clock.now())
    }

    fn ttl_ms(&self) -> u64 {
        (self.settings.retention.ttl.as_millis() as u64).max(1)
    }

    fn hash(&self, id: Uuid) -> Result<HashMap<String, String>, StoreError> {
        let key = self.key(&format!("job:{id}"));
        self.conns
            .with("get", |c| redis::cmd("HGETALL").arg(&key).query(c))
    }

    /// Take the job of stream entry `entry`, if it is to run.
    fn take(&self, entry: &str, id: &str, redelivered: bool) -> Result<Option<Claim>, StoreError> {
        let Ok(id) = Uuid::parse_str(id) else {
            // Not one of ours: drop it.
            let q = self.key("q");
            self.conns.with("claim", |c| {
                redis::pipe()
                    .cmd("XACK")
                    .arg(&q)
                    .arg("workers")
                    .arg(entry)
                    .cmd("XDEL")
                    .arg(&q)
                    .arg(entry)
                    .query::<()>(c)
            })?;
            return Ok(None);
        };
        let mut inv = self.invocation(&scripts::CLAIM, id);
        inv.arg(entry)
            .arg(&self.settings.consumer)
            .arg(self.settings.max_attempts)
            .arg(self.now_ms())
            .arg(self.ttl_ms())
            .arg(self.settings.retention.max_finished)
            .arg(WORKER_LOST);
        let out: Vec<Value> = self.conns.with("claim", |c| inv.invoke(c))?;
        self.claimed(id, &out, redelivered)
    }

    /// The claim of job `id` from a CLAIM-like script's reply `out`.
    fn claimed(
        &self,
        id: Uuid,
        out: &[Value],
        redelivered: bool,
    ) -> Result<Option<Claim>, StoreError> {
        let first = out
            .first()
            .map(|v| redis::from_redis_value::<i64>(v.clone()).unwrap_or(0))
            .unwrap_or(0);
        match first {
            0 => return Ok(None),
            -1 => {
                metrics::counter!("fm2cover_jobs_finished_total", "status" => "failed")
                    .increment(1);
                tracing::warn!(job = %id, "the job ran out of attempts: failed (worker lost)");
                return Ok(None);
            }
            -2 => return Ok(None),
            _ => {}
        }
        let attempt = u32::try_from(first).unwrap_or(u32::MAX);
        metrics::counter!("fm2cover_redis_claims_total").increment(1);
        if redelivered {
            metrics::counter!("fm2cover_redis_redeliveries_total").increment(1);
            tracing::info!(job = %id, attempt, "took over a job whose runner was lost");
        }
        let lease = Lease { id, attempt };
        let blob: Vec<u8> = out
            .get(1)
            .and_then(|v| redis::from_redis_value(v.clone()).ok())
            .unwrap_or_default();
        let created: u64 = out
            .get(2)
            .and_then(|v| redis::from_redis_value::<String>(v.clone()).ok())
            .and_then(|t| t.parse().ok())
            .unwrap_or(0);
        match unpack::<JobInput>(&blob) {
            Ok(input) => Ok(Some(Claim {
                lease,
                input,
                created_at: std::time::UNIX_EPOCH + Duration::from_millis(created),
            })),
            Err(why) => {
                tracing::error!(job = %id, error = %why, "a job's request cannot be read: failed");
                self.finish(&lease, Outcome::Failed(super::job::Failure::Panicked))?;
                Ok(None)
            }
        }
    }

    /// The next stale entry of the pending list (its runner lost), if any.
    fn autoclaim(&self) -> Result<Option<(String, String)>, StoreError> {
        let q = self.key("q");
        let start = {
            let cursor = lock(&self.cursor);
            if cursor.1.is_some_and(|t| t.elapsed() < AUTOCLAIM_EVERY) {
                return Ok(None);
            }
            cursor.0.clone()
        };
        let lease_ms = self.settings.lease.as_millis() as u64;
        type Reply = (String, Vec<(String, Vec<String>)>, Vec<String>);
        let (next, entries, _deleted): Reply = self.conns.with("autoclaim", |c| {
            redis::cmd("XAUTOCLAIM")
                .arg(&q)
                .arg("workers")
                .arg(&self.settings.consumer)
                .arg(lease_ms)
                .arg(&start)
                .arg("COUNT")
                .arg(1)
                .query(c)
        })?;
        let found = entries.into_iter().next().and_then(entry_id);
        let idle = found.is_none().then(std::time::Instant::now);
        *lock(&self.cursor) = (next, idle);
        Ok(found)
    }

    /// A new entry, waiting at most `wait` for one.
    fn read_new(&self, wait: Duration) -> Result<Option<(String, String)>, StoreError> {
        let q = self.key("q");
        let mut reader = lock(&self.reader);
        if reader.is_none() {
            *reader = Some(self.conns.open(Some(wait + conn::TIMEOUT))?);
        }
        let Some(c) = reader.as_mut() else {
            return Ok(None);
        };
        type Reply = Option<Vec<(String, Vec<(String, Vec<String>)>)>>;
        let got: redis::RedisResult<Reply> = conn::blocking(|| {
            redis::cmd("XREADGROUP")
                .arg("GROUP")
                .arg("workers")
                .arg(&self.settings.consumer)
                .arg("COUNT")
                .arg(1)
                .arg("BLOCK")
                .arg(wait.as_millis().max(1) as u64)
                .arg("STREAMS")
                .arg(&q)
                .arg(">")
                .query(c)
        });
        match got {
            Ok(reply) => Ok(reply
                .unwrap_or_default()
                .into_iter()
                .flat_map(|(_, entries)| entries)
                .next()
                .and_then(entry_id)),
            Err(e) => {
                *reader = None;
                if e.code() == Some("NOGROUP") {
                    drop(reader);
                    self.ensure_group()?;
                }
                Err(self.conns.unavailable(&e))
            }
        }
    }

    /// Send one heartbeat of `lease` with `progress`.
    fn beat(&self, lease: &Lease, progress: super::job::Progress) -> Result<Standing, StoreError> {
        let mut inv = self.invocation(&scripts::HEARTBEAT, lease.id);
        inv.arg(&self.settings.consumer)
            .arg(lease.attempt)
            .arg(codec::stage_name(progress.stage))
            .arg(progress.fraction);
        let flag: i64 = self.conns.with("heartbeat", |c| inv.invoke(c))?;
        Ok(match flag {
            -1 => Standing::Lost,
            1 => Standing::CancelRequested,
            _ => Standing::Running,
        })
    }

    fn finish(&self, lease: &Lease, outcome: Outcome) -> Result<Finished, StoreError> {
        lock(&self.watched).remove(&lease.id);
        let status = outcome.status();
        let (failure, result) = match &outcome {
            Outcome::Succeeded(r) => (
                String::new(),
                pack(r.as_ref()).map_err(StoreError::Unavailable)?,
            ),
            Outcome::Failed(f) => (codec::failure_text(f), Vec::new()),
            Outcome::Cancelled => (String::new(), Vec::new()),
        };
        self.finish_raw(lease, status, failure, result)
    }

    /// Record a run's end: its status, failure text (or '') and result blob (or
    /// empty).
    fn finish_raw(
        &self,
        lease: &Lease,
        status: JobStatus,
        failure: String,
        result: Vec<u8>,
    ) -> Result<Finished, StoreError> {
        lock(&self.watched).remove(&lease.id);
        let mut inv = self.invocation(&scripts::FINISH, lease.id);
        inv.arg(&self.settings.consumer)
            .arg(lease.attempt)
            .arg(status.as_str())
            .arg(self.now_ms())
            .arg(self.ttl_ms())
            .arg(self.settings.retention.max_finished)
            .arg(failure)
            .arg(result);
        let out: Vec<String> = self.conns.with("finish", |c| inv.invoke(c))?;
        if out.first().map(String::as_str) != Some("1") {
            return Ok(Finished::Lost);
        }
        let evicted = out[1..]
            .iter()
            .filter_map(|s| Uuid::parse_str(s).ok())
            .collect();
        let snapshot = self
            .hash(lease.id)
            .ok()
            .and_then(|h| codec::snapshot(lease.id, &h))
            .unwrap_or_else(|| JobSnapshot {
                id: lease.id,
                status,
                progress: super::job::Progress::done(),
                cancel_requested: false,
                created_at: self.clock.now(),
                started_at: None,
                finished_at: Some(self.clock.now()),
                failure: None,
            });
        Ok(Finished::Recorded { snapshot, evicted })
    }
}

/// `(entry id, job id)` of a stream entry.
fn entry_id((entry, fields): (String, Vec<String>)) -> Option<(String, String)> {
    let id = fields
        .chunks(2)
        .find(|kv| kv[0] == "id")
        .and_then(|kv| kv.get(1).cloned());
    Some((entry, id.unwrap_or_default()))
}

impl JobStore for RedisStore {
    fn create(&self, input: JobInput) -> Result<JobSnapshot, StoreError> {
        let s = &self.shared;
        let now = s.clock.now();
        let id = Uuid::new_v4();
        let blob = pack(&input).map_err(StoreError::Unavailable)?;
        let mut inv = s.invocation(&scripts::ENQUEUE, id);
        inv.arg(millis(now))
            .arg(input.bytes)
            .arg(s.settings.queue_size)
            .arg(blob);
        let queued: i64 = s.conns.with("enqueue", |c| inv.invoke(c))?;
        if queued != 1 {
            return Err(StoreError::Rejected(Rejected::QueueFull {
                capacity: s.settings.queue_size,
            }));
        }
        Ok(JobSnapshot {
            id,
            status: JobStatus::Queued,
            progress: super::job::Progress::start(),
            cancel_requested: false,
            created_at: now,
            started_at: None,
            finished_at: None,
            failure: None,
        })
    }

    /// A shared store's runners take jobs by [`claim`](JobStore::claim) only.
    fn start(&self, _id: Uuid) -> Result<Option<Claim>, StoreError> {
        Ok(None)
    }

    fn get(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        Ok(codec::snapshot(id, &self.shared.hash(id)?))
    }

    fn result(&self, id: Uuid) -> Result<Option<Arc<PlanResult>>, StoreError> {
        let key = self.shared.key(&format!("res:{id}"));
        let blob: Option<Vec<u8>> = self
            .shared
            .conns
            .with("result", |c| redis::cmd("GET").arg(&key).query(c))?;
        match blob {
            None => Ok(None),
            Some(b) => unpack::<PlanResult>(&b)
                .map(|r| Some(Arc::new(r)))
                .map_err(|e| StoreError::Unavailable(format!("the result of {id}: {e}"))),
        }
    }

    fn set_progress(
        &self,
        lease: &Lease,
        progress: super::job::Progress,
    ) -> Result<Standing, StoreError> {
        if let Some(w) = lock(&self.shared.watched).get_mut(&lease.id) {
            if w.lease == *lease {
                w.progress = progress;
                return Ok(w.standing);
            }
        }
        self.shared.beat(lease, progress)
    }

    fn finish(&self, lease: &Lease, outcome: Outcome) -> Result<Finished, StoreError> {
        self.shared.finish(lease, outcome)
    }

    fn cancel(&self, id: Uuid) -> Result<Option<Cancel>, StoreError> {
        let s = &self.shared;
        let mut inv = s.invocation(&scripts::CANCEL, id);
        inv.arg(s.now_ms())
            .arg(s.ttl_ms())
            .arg(s.settings.retention.max_finished);
        let out: Vec<Value> = s.conns.with("cancel", |c| inv.invoke(c))?;
        let [what, hash] = out.as_slice() else {
            return Ok(None);
        };
        let what: String = redis::from_redis_value(what.clone())
            .map_err(|e| StoreError::Unavailable(e.to_string()))?;
        let hash: HashMap<String, String> = redis::from_redis_value(hash.clone())
            .map_err(|e| StoreError::Unavailable(e.to_string()))?;
        let Some(snapshot) = codec::snapshot(id, &hash) else {
            return Ok(None);
        };
        Ok(Some(match what.as_str() {
            "cancelled" => Cancel::Cancelled(snapshot),
            "requested" => Cancel::Requested(snapshot),
            _ => Cancel::Finished(snapshot),
        }))
    }

    fn delete(&self, id: Uuid) -> Result<Option<JobSnapshot>, StoreError> {
        let inv = self.shared.invocation(&scripts::DELETE, id);
        let hash: HashMap<String, String> = self.shared.conns.with("delete", |c| inv.invoke(c))?;
        Ok(codec::snapshot(id, &hash))
    }

    fn expire(&self) -> Result<Vec<Uuid>, StoreError> {
        let s = &self.shared;
        let cutoff = s.now_ms().saturating_sub(s.ttl_ms());
        let key = s.key("finished");
        let (ids, _): (Vec<String>, i64) = s.conns.with("expire", |c| {
            redis::pipe()
                .atomic()
                .cmd("ZRANGEBYSCORE")
                .arg(&key)
                .arg("-inf")
                .arg(cutoff)
                .cmd("ZREMRANGEBYSCORE")
                .arg(&key)
                .arg("-inf")
                .arg(cutoff)
                .query(c)
        })?;
        Ok(ids.iter().filter_map(|i| Uuid::parse_str(i).ok()).collect())
    }

    /// The jobs' bytes are in Redis: nothing here can give way.
    fn make_room(&self, _bytes: usize) -> Result<Vec<Uuid>, StoreError> {
        Ok(Vec::new())
    }

    fn counts(&self) -> Result<Vec<(JobStatus, usize)>, StoreError> {
        let inv = self.shared.invocation(&scripts::COUNTS, Uuid::nil());
        let out: Vec<Value> = self.shared.conns.with("counts", |c| inv.invoke(c))?;
        let mut counts: HashMap<JobStatus, usize> = HashMap::new();
        let num = |v: Option<&Value>| {
            v.and_then(|v| redis::from_redis_value::<i64>(v.clone()).ok())
                .unwrap_or(0)
                .max(0) as usize
        };
        counts.insert(JobStatus::Queued, num(out.first()));
        counts.insert(JobStatus::Running, num(out.get(1)));
        for v in out.iter().skip(2) {
            let st: String = redis::from_redis_value(v.clone()).unwrap_or_default();
            if let Some(st) = JobStatus::ALL.into_iter().find(|s| s.as_str() == st) {
                *counts.entry(st).or_default() += 1;
            }
        }
        Ok(JobStatus::ALL
            .into_iter()
            .map(|s| (s, counts.get(&s).copied().unwrap_or(0)))
            .collect())
    }

    fn pulls(&self) -> bool {
        true
    }

    fn claim(&self, wait: Duration) -> Result<Option<Claim>, StoreError> {
        let s = &self.shared;
        if let Some((entry, id)) = s.autoclaim()? {
            return s.take(&entry, &id, true);
        }
        match s.read_new(wait)? {
            Some((entry, id)) => s.take(&entry, &id, false),
            None => Ok(None),
        }
    }

    fn watch(&self, lease: &Lease, cancel: Arc<std::sync::atomic::AtomicBool>) {
        lock(&self.shared.watched).insert(lease.id, heartbeat::Watch::new(lease.clone(), cancel));
    }

    fn release(&self, lease: &Lease) -> Result<bool, StoreError> {
        let s = &self.shared;
        lock(&s.watched).remove(&lease.id);
        let mut inv = s.invocation(&scripts::RELEASE, lease.id);
        inv.arg(&s.settings.consumer).arg(lease.attempt);
        let done: i64 = s.conns.with("release", |c| inv.invoke(c))?;
        Ok(done == 1)
    }

    fn children(&self) -> Option<&dyn crate::jobs::children::Children> {
        Some(self)
    }

    fn check(&self) -> Result<(), StoreError> {
        self.shared
            .conns
            .with("ping", |c| redis::cmd("PING").query::<String>(c))?;
        self.shared.ensure_group()
    }
}

#[cfg(test)]
pub(crate) mod testing;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tls_tests;
