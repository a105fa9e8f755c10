//! Sub-jobs in Redis: a child is a job of the same queue (its hash names its
//! `parent`, and it stays out of the finished set: it expires with its hash); the
//! parent's hash lists its `children`. A child its parent takes itself leaves the
//! stream (entry `''`) and records the parent's run (`inline`, owner and attempt):
//! a later run of the parent takes it again if that run was lost.

use std::sync::LazyLock;

use redis::{Script, Value};
use uuid::Uuid;

use super::codec::{pack, unpack};
use super::scripts::script;
use super::{lock, RedisStore, WORKER_LOST};
use crate::jobs::children::Children;
use crate::jobs::job::{JobInput, JobStatus};
use crate::jobs::store::{Claim, Finished, Lease, StoreError};
use crate::plan::fleet::parts::PartResult;

/// Queue the children of run ARGV 3 (consumer), 4 (attempt), unless the job has
/// some. ARGV: 5 now (ms), 6 how many, then for each: id, bytes, request blob.
/// Returns `{1, ids}` (comma-separated), or `{0}` if fenced out.
static SPAWN: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
if not fenced(ARGV[3], ARGV[4]) then return {0} end
local have = redis.call('HGET', KEYS[2], 'children')
if have and have ~= '' then return {1, have} end
local ids = {}
for i = 0, tonumber(ARGV[6]) - 1 do
  local id, bytes, blob = ARGV[7 + 3 * i], ARGV[8 + 3 * i], ARGV[9 + 3 * i]
  redis.call('SET', ARGV[1]..':req:'..id, blob)
  local entry = redis.call('XADD', KEYS[1], '*', 'id', id)
  redis.call('HSET', ARGV[1]..':job:'..id, 'status', 'queued', 'attempt', 0, 'cancel', 0,
    'created', ARGV[5], 'bytes', bytes, 'entry', entry, 'stage', 'validate', 'fraction', 0,
    'parent', ARGV[2])
  redis.call('HINCRBY', KEYS[6], 'queued', 1)
  table.insert(ids, id)
end
local list = table.concat(ids, ',')
redis.call('HSET', KEYS[2], 'children', list)
return {1, list}
"#,
    )
});

/// Take child ARGV 2 for consumer ARGV 3, for the parent's run ARGV 4 (`owner|attempt`).
/// ARGV: 5 lease (ms), 6 most attempts, 7 now (ms), 8 time to live (ms), 9 the
/// failure text of a job out of attempts. Returns as CLAIM does: `{attempt,
/// request blob, created}`, `{0}` (not to take), `{-1}` (out of attempts: failed
/// now), `{-2}` (its lost run had been cancelled: cancelled now).
static TAKE: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local h = redis.call('HMGET', KEYS[2], 'status', 'entry', 'inline', 'cancel')
local st = h[1]
if st == 'running' then
  local stale = false
  if h[3] and h[3] ~= '' then
    stale = h[3] ~= ARGV[4]
  elseif h[2] and h[2] ~= '' then
    stale = #redis.call('XPENDING', KEYS[1], 'workers', 'IDLE', ARGV[5], h[2], h[2], 1) > 0
  end
  if not stale then return {0} end
elseif st == 'queued' then
  redis.call('HINCRBY', KEYS[6], 'queued', -1)
  redis.call('HINCRBY', KEYS[6], 'running', 1)
else
  return {0}
end
drop_entry(h[2])
local attempt = redis.call('HINCRBY', KEYS[2], 'attempt', 1)
local over = attempt > tonumber(ARGV[6])
if over or (st == 'running' and h[4] == '1') then
  local fields = {'status', 'cancelled', 'finished', ARGV[7], 'owner', '', 'entry', ''}
  if over then
    fields[2] = 'failed'
    table.insert(fields, 'failure')
    table.insert(fields, string.format(ARGV[9], attempt - 1))
  end
  redis.call('HSET', KEYS[2], unpack(fields))
  redis.call('HINCRBY', KEYS[6], 'running', -1)
  redis.call('DEL', KEYS[3])
  redis.call('PEXPIRE', KEYS[2], ARGV[8])
  return {over and -1 or -2}
end
redis.call('HSET', KEYS[2], 'status', 'running', 'owner', ARGV[3], 'started', ARGV[7],
  'stage', 'validate', 'fraction', 0, 'entry', '', 'inline', ARGV[4])
return {attempt, redis.call('GET', KEYS[3]) or '', redis.call('HGET', KEYS[2], 'created')}
"#,
    )
});

impl Children for RedisStore {
    fn spawn(
        &self,
        parent: &Lease,
        inputs: Vec<JobInput>,
    ) -> Result<Option<Vec<Uuid>>, StoreError> {
        let s = &self.shared;
        let mut inv = s.invocation(&SPAWN, parent.id);
        inv.arg(&s.settings.consumer)
            .arg(parent.attempt)
            .arg(s.now_ms())
            .arg(inputs.len());
        for input in &inputs {
            let blob = pack(input).map_err(StoreError::Unavailable)?;
            inv.arg(Uuid::new_v4().to_string())
                .arg(input.bytes)
                .arg(blob);
        }
        let out: Vec<Value> = s.conns.with("spawn", |c| inv.invoke(c))?;
        let done = out
            .first()
            .and_then(|v| redis::from_redis_value::<i64>(v.clone()).ok());
        if done != Some(1) {
            return Ok(None);
        }
        let list: String = out
            .get(1)
            .and_then(|v| redis::from_redis_value(v.clone()).ok())
            .unwrap_or_default();
        Ok(Some(ids(&list)))
    }

    fn of(&self, parent: Uuid) -> Result<Vec<Uuid>, StoreError> {
        let key = self.shared.key(&format!("job:{parent}"));
        let list: Option<String> = self.shared.conns.with("children", |c| {
            redis::cmd("HGET").arg(&key).arg("children").query(c)
        })?;
        Ok(ids(&list.unwrap_or_default()))
    }

    fn take(&self, parent: &Lease, id: Uuid) -> Result<Option<Claim>, StoreError> {
        let s = &self.shared;
        let mut inv = s.invocation(&TAKE, id);
        inv.arg(&s.settings.consumer)
            .arg(format!("{}|{}", s.settings.consumer, parent.attempt))
            .arg(s.settings.lease.as_millis() as u64)
            .arg(s.settings.max_attempts)
            .arg(s.now_ms())
            .arg(s.ttl_ms())
            .arg(WORKER_LOST);
        let out: Vec<Value> = s.conns.with("take", |c| inv.invoke(c))?;
        s.claimed(id, &out, false)
    }

    fn succeed(&self, lease: &Lease, output: &PartResult) -> Result<Finished, StoreError> {
        lock(&self.shared.watched).remove(&lease.id);
        let blob = pack(output).map_err(StoreError::Unavailable)?;
        self.shared
            .finish_raw(lease, JobStatus::Succeeded, String::new(), blob)
    }

    fn output(&self, id: Uuid) -> Result<Option<PartResult>, StoreError> {
        let key = self.shared.key(&format!("res:{id}"));
        let blob: Option<Vec<u8>> = self
            .shared
            .conns
            .with("output", |c| redis::cmd("GET").arg(&key).query(c))?;
        blob.map(|b| unpack::<PartResult>(&b))
            .transpose()
            .map_err(|e| StoreError::Unavailable(format!("the output of {id}: {e}")))
    }
}

/// The ids of a comma-separated list.
fn ids(list: &str) -> Vec<Uuid> {
    list.split(',')
        .filter_map(|i| Uuid::parse_str(i).ok())
        .collect()
}
