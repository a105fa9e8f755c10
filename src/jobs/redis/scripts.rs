//! The Lua scripts of the Redis store: each step of a job is one script, so that
//! it is atomic, and each touches a handful of keys (never a scan).
//!
//! Every script takes the same keys, those of one job: `KEYS[1]` the queue
//! (stream, group `workers`), `[2]` the job's hash, `[3]` its request, `[4]` its
//! result, `[5]` the finished jobs (sorted set by finish time), `[6]` the counts
//! (hash: `queued`, `running`); `ARGV[1]` is the key prefix, `ARGV[2]` the job's
//! id. The fence of a run's writes is `status == running`, `owner == me` and
//! `attempt == mine`. Only Redis 7.0 commands, so that Valkey and managed
//! services run them too.

use std::sync::LazyLock;

use redis::Script;

/// Retire the job (finished now): into the finished set, whose oldest members
/// beyond `maxf` are deleted; returns their ids.
const RETIRE: &str = r#"
local function retire(now, maxf)
  -- Scores strictly rise, so jobs finished in the same millisecond keep their order.
  -- A sub-job is not one of the finished jobs kept: it expires with its hash.
  if redis.call('HEXISTS', KEYS[2], 'parent') == 1 then return {} end
  local score = tonumber(now)
  local last = redis.call('ZRANGE', KEYS[5], -1, -1, 'WITHSCORES')
  if last[2] and tonumber(last[2]) >= score then
    score = tonumber(last[2]) + 0.01
  end
  redis.call('ZADD', KEYS[5], score, ARGV[2])
  local evicted = {}
  local extra = redis.call('ZCARD', KEYS[5]) - maxf
  if extra > 0 then
    local old = redis.call('ZPOPMIN', KEYS[5], extra)
    for i = 1, #old, 2 do
      local o = old[i]
      redis.call('DEL', ARGV[1]..':job:'..o, ARGV[1]..':req:'..o, ARGV[1]..':res:'..o)
      table.insert(evicted, o)
    end
  end
  return evicted
end
local function drop_entry(entry)
  if entry and entry ~= '' then
    redis.call('XACK', KEYS[1], 'workers', entry)
    redis.call('XDEL', KEYS[1], entry)
  end
end
local function fenced(me, attempt)
  local h = redis.call('HMGET', KEYS[2], 'status', 'owner', 'attempt', 'cancel', 'entry')
  if h[1] ~= 'running' or h[2] ~= me or h[3] ~= attempt then return nil end
  return h
end
"#;

/// A script with the shared functions before `body`.
pub(super) fn script(body: &str) -> Script {
    Script::new(&format!("{RETIRE}\n{body}"))
}

/// Queue a job. ARGV: 3 created (ms), 4 bytes, 5 queue bound, 6 request blob.
/// Returns 1, or 0 if the queue is full.
pub static ENQUEUE: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local n = tonumber(redis.call('HGET', KEYS[6], 'queued') or '0')
if n >= tonumber(ARGV[5]) then return 0 end
redis.call('SET', KEYS[3], ARGV[6])
local entry = redis.call('XADD', KEYS[1], '*', 'id', ARGV[2])
redis.call('HSET', KEYS[2], 'status', 'queued', 'attempt', 0, 'cancel', 0, 'created', ARGV[3],
  'bytes', ARGV[4], 'entry', entry, 'stage', 'validate', 'fraction', 0)
redis.call('HINCRBY', KEYS[6], 'queued', 1)
return 1
"#,
    )
});

/// Take the job of stream entry ARGV 3 for consumer ARGV 4. ARGV: 5 most
/// attempts, 6 now (ms), 7 time to live (ms), 8 most finished jobs, 9 the failure
/// text of a job out of attempts (`%d` for the count). Returns `{attempt,
/// request blob, created (ms)}` to run it, `{0}` if it is not to run (gone, finished, cancelled while its runner
/// was lost: the entry is dropped), `{-1, evicted…}` if it has run out of
/// attempts and failed now, `{-2, evicted…}` if its lost run had been cancelled
/// and it is cancelled now.
pub static CLAIM: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local h = redis.call('HMGET', KEYS[2], 'status', 'entry', 'cancel')
local st = h[1]
if (st ~= 'queued' and st ~= 'running') or h[2] ~= ARGV[3] then
  drop_entry(ARGV[3])
  return {0}
end
if st == 'queued' then
  redis.call('HINCRBY', KEYS[6], 'queued', -1)
  redis.call('HINCRBY', KEYS[6], 'running', 1)
end
local attempt = redis.call('HINCRBY', KEYS[2], 'attempt', 1)
local over = attempt > tonumber(ARGV[5])
if over or (st == 'running' and h[3] == '1') then
  local fields = {'status', 'cancelled', 'finished', ARGV[6], 'owner', ''}
  if over then
    fields[2] = 'failed'
    table.insert(fields, 'failure')
    table.insert(fields, string.format(ARGV[9], attempt - 1))
  end
  redis.call('HSET', KEYS[2], unpack(fields))
  redis.call('HINCRBY', KEYS[6], 'running', -1)
  drop_entry(ARGV[3])
  redis.call('DEL', KEYS[3])
  redis.call('PEXPIRE', KEYS[2], ARGV[7])
  local out = {over and -1 or -2}
  for _, e in ipairs(retire(tonumber(ARGV[6]), tonumber(ARGV[8]))) do table.insert(out, e) end
  return out
end
redis.call('HSET', KEYS[2], 'status', 'running', 'owner', ARGV[4], 'started', ARGV[6],
  'stage', 'validate', 'fraction', 0)
return {attempt, redis.call('GET', KEYS[3]) or '', redis.call('HGET', KEYS[2], 'created')}
"#,
    )
});

/// Renew run ARGV 3 (consumer), 4 (attempt)'s lease and record its progress
/// (ARGV 5 stage, 6 fraction). Returns -1 if the lease is lost, else the cancel
/// flag (0 or 1).
pub static HEARTBEAT: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local h = fenced(ARGV[3], ARGV[4])
if not h then return -1 end
-- A sub-job its parent took has no entry: nothing to renew.
if h[5] ~= '' then redis.call('XCLAIM', KEYS[1], 'workers', ARGV[3], 0, h[5], 'JUSTID') end
redis.call('HSET', KEYS[2], 'stage', ARGV[5], 'fraction', ARGV[6])
return tonumber(h[4])
"#,
    )
});

/// Record how run ARGV 3 (consumer), 4 (attempt) ended. ARGV: 5 status, 6 now
/// (ms), 7 time to live (ms), 8 most finished jobs, 9 failure text (or ''), 10
/// result blob (or ''). Returns `{1, evicted…}`, or `{0}` if fenced out.
pub static FINISH: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local h = fenced(ARGV[3], ARGV[4])
if not h then return {0} end
if ARGV[5] == 'succeeded' then
  redis.call('SET', KEYS[4], ARGV[10], 'PX', ARGV[7])
  redis.call('HSET', KEYS[2], 'stage', 'done', 'fraction', 1)
end
if ARGV[9] ~= '' then redis.call('HSET', KEYS[2], 'failure', ARGV[9]) end
redis.call('HSET', KEYS[2], 'status', ARGV[5], 'finished', ARGV[6], 'owner', '')
redis.call('HINCRBY', KEYS[6], 'running', -1)
drop_entry(h[5])
redis.call('DEL', KEYS[3])
redis.call('PEXPIRE', KEYS[2], ARGV[7])
local out = {1}
for _, e in ipairs(retire(tonumber(ARGV[6]), tonumber(ARGV[8]))) do table.insert(out, e) end
return out
"#,
    )
});

/// Cancel: a queued job now, a running one by its flag. ARGV: 3 now (ms), 4 time
/// to live (ms), 5 most finished jobs. Returns `{what, hash}` with what
/// `cancelled`, `requested` or `finished`, or `{}` for no such job.
pub static CANCEL: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local st = redis.call('HGET', KEYS[2], 'status')
if not st then return {} end
local what = 'finished'
if st == 'queued' then
  what = 'cancelled'
  redis.call('HSET', KEYS[2], 'status', 'cancelled', 'cancel', 1, 'finished', ARGV[3])
  redis.call('HINCRBY', KEYS[6], 'queued', -1)
  drop_entry(redis.call('HGET', KEYS[2], 'entry'))
  redis.call('DEL', KEYS[3])
  redis.call('PEXPIRE', KEYS[2], ARGV[4])
  retire(tonumber(ARGV[3]), tonumber(ARGV[5]))
elseif st == 'running' then
  what = 'requested'
  redis.call('HSET', KEYS[2], 'cancel', 1)
end
return {what, redis.call('HGETALL', KEYS[2])}
"#,
    )
});

/// Forget the job whatever its state. Returns its hash (empty if none).
pub static DELETE: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local h = redis.call('HGETALL', KEYS[2])
if #h == 0 then return h end
local st = redis.call('HGET', KEYS[2], 'status')
if st == 'queued' then
  redis.call('HINCRBY', KEYS[6], 'queued', -1)
  drop_entry(redis.call('HGET', KEYS[2], 'entry'))
elseif st == 'running' then
  redis.call('HINCRBY', KEYS[6], 'running', -1)
end
redis.call('DEL', KEYS[2], KEYS[3], KEYS[4])
redis.call('ZREM', KEYS[5], ARGV[2])
return h
"#,
    )
});

/// Hand run ARGV 3 (consumer), 4 (attempt)'s job back to the queue, as a new
/// entry that a waiting reader takes at once; this attempt does not count.
/// Returns 1, or 0 if fenced out.
pub static RELEASE: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local h = fenced(ARGV[3], ARGV[4])
if not h then return 0 end
drop_entry(h[5])
local entry = redis.call('XADD', KEYS[1], '*', 'id', ARGV[2])
redis.call('HSET', KEYS[2], 'status', 'queued', 'owner', '', 'entry', entry)
redis.call('HINCRBY', KEYS[2], 'attempt', -1)
redis.call('HINCRBY', KEYS[6], 'running', -1)
redis.call('HINCRBY', KEYS[6], 'queued', 1)
return 1
"#,
    )
});

/// The counts: `{queued, running, status of each finished job…}` (at most the
/// bound of finished jobs).
pub static COUNTS: LazyLock<Script> = LazyLock::new(|| {
    script(
        r#"
local c = redis.call('HMGET', KEYS[6], 'queued', 'running')
local out = {tonumber(c[1] or '0'), tonumber(c[2] or '0')}
for _, id in ipairs(redis.call('ZRANGE', KEYS[5], 0, -1)) do
  table.insert(out, redis.call('HGET', ARGV[1]..':job:'..id, 'status') or '')
end
return out
"#,
    )
});
