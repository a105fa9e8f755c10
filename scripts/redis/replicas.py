#!/usr/bin/env python3
"""Three `fm2cover serve` replicas on one Redis (--jobs-backend redis), checked
from outside as a client behind a round-robin balancer would see them:

1. 60 jobs submitted round-robin all succeed, and each replica ran some
   (its fm2cover_jobs_finished_total);
2. a job is read (status, result in every format), replanned with its plan_id
   and deleted on replicas other than the one that took it;
3. the replica running a long job is killed (SIGKILL): another takes the job
   over after the lease and it succeeds;
4. a DELETE on a third replica cancels a running job within 1 s;
5. a SIGTERM'd replica hands its running job back within its grace period and
   exits 0; another replica finishes the job;
6. a fleet job (examples/paper_fleet.json) has its vehicles' shares planned
   on at least two replicas, and its result equals the memory backend's
   (`fm2cover plan`), timings aside;
7. Redis stopped: /readyz 503 (store_unavailable), POST /v1/jobs 503
   problem+json (store-unavailable), /v1/plan still 200; Redis back on the same
   port: ready again and jobs run, without a restart;
and every job submitted is accounted for (terminal, or deleted on purpose).

Usage: scripts/redis/replicas.py BINARY   (redis-server on PATH; stdlib only)
Redis and the replicas are started on free loopback ports and stopped by PID.
"""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

LEASE_S = 2
GRACE_S = 1


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def call(method, url, body=None, timeout=30):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method)
    if data is not None:
        req.add_header("content-type", "application/json")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, r.headers, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers, e.read()


def jcall(method, url, body=None):
    status, headers, raw = call(method, url, body)
    return status, headers, (json.loads(raw) if raw else None)


class Redis:
    def __init__(self, port=None):
        self.port = port or free_port()
        self.dir = tempfile.mkdtemp(prefix="fm2cover-redis-")
        self.start()

    def start(self):
        self.proc = subprocess.Popen(
            ["redis-server", "--bind", "127.0.0.1", "--port", str(self.port),
             "--save", "", "--appendonly", "no", "--dir", self.dir,
             "--maxmemory", "512mb", "--maxmemory-policy", "volatile-ttl"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(200):
            try:
                socket.create_connection(("127.0.0.1", self.port), 0.2).close()
                return
            except OSError:
                time.sleep(0.05)
        raise SystemExit("redis-server did not start")

    def stop(self):
        self.proc.kill()
        self.proc.wait()

    @property
    def url(self):
        return f"redis://127.0.0.1:{self.port}"


class Replica:
    def __init__(self, binary, name, redis_url, prefix, logdir):
        self.name, self.port = name, free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ, FM2COVER_REDIS_URL=redis_url, FM2COVER_REDIS_PREFIX=prefix)
        self.log = open(os.path.join(logdir, f"{name}.log"), "w")
        self.proc = subprocess.Popen(
            [binary, "serve", "--addr", f"127.0.0.1:{self.port}", "--jobs-backend", "redis",
             "--workers", "1", "--queue-size", "200", "--job-lease", f"{LEASE_S}s",
             "--shutdown-grace", f"{GRACE_S}s", "--replica-id", name],
            env=env, stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        while time.time() < deadline:
            try:
                if call("GET", self.base + "/readyz", timeout=2)[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.05)
        raise SystemExit(f"{name} did not become ready")

    def running(self):
        return jcall("GET", self.base + "/readyz")[2]["running"]

    def finished(self):
        """Jobs this replica ran to the end, by status (its own counter)."""
        _, _, raw = call("GET", self.base + "/metrics")
        out = {}
        for line in raw.decode().splitlines():
            if line.startswith("fm2cover_jobs_finished_total{"):
                status = line.split('status="')[1].split('"')[0]
                out[status] = out.get(status, 0) + int(float(line.split()[-1]))
        return out

    def metric(self, name):
        _, _, raw = call("GET", self.base + "/metrics")
        return sum(float(l.split()[-1]) for l in raw.decode().splitlines()
                   if l.startswith(name + " ") or l.startswith(name + "{"))

    def alive(self):
        return self.proc.poll() is None

    def stop(self):
        if self.alive():
            self.proc.kill()
            self.proc.wait()


def check(cond, what):
    if not cond:
        raise AssertionError(what)
    print("ok:", what)


def submit(replica, body, submitted):
    status, headers, v = jcall("POST", replica.base + "/v1/jobs", body)
    assert status == 202, (status, v)
    submitted[v["id"]] = None
    return v["id"]


def wait(replica, job_id, timeout=120, until=lambda v: v["status"] in ("succeeded", "failed", "cancelled")):
    deadline = time.time() + timeout
    while time.time() < deadline:
        status, _, v = jcall("GET", f"{replica.base}/v1/jobs/{job_id}")
        if status == 200 and until(v):
            return v
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} not done on {replica.name}: {v}")


def without_timings(v):
    """`v` without the measured times (they differ from run to run)."""
    if isinstance(v, dict):
        return {k: without_timings(x) for k, x in v.items() if k not in ("timings_ms", "time_ms")}
    if isinstance(v, list):
        return [without_timings(x) for x in v]
    return v


def fleet_job(binary, replicas, submitted, logdir):
    """A fleet job spread over the replicas plans as the memory backend does."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "examples", "paper_fleet.json")
    with open(path) as f:
        body = json.load(f)
    before = {r.name: r.metric("fm2cover_fleet_parts_total") for r in replicas}
    job_id = submit(replicas[0], body, submitted)
    v = wait(replicas[1], job_id)
    submitted[job_id] = v["status"]
    assert v["status"] == "succeeded", v
    spread = json.loads(call("GET", f"{replicas[2].base}/v1/jobs/{job_id}/result")[2])
    out = os.path.join(logdir, "fleet-memory.json")
    subprocess.run([binary, "plan", "--request", path, "--out", out], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(out) as f:
        memory = json.load(f)
    parts = {r.name: r.metric("fm2cover_fleet_parts_total") - before[r.name] for r in replicas}
    check(sum(parts.values()) == 3 and sum(1 for n in parts.values() if n > 0) >= 2,
          f"a fleet job's 3 shares planned on several replicas: {parts}")
    check(without_timings(spread) == without_timings(memory),
          "the spread fleet plan equals the memory backend's (fm2cover plan), timings aside")


def runner_of(replicas, timeout=60):
    """The replica whose worker runs the one long job now."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        busy = [r for r in replicas if r.alive() and r.running() > 0]
        if len(busy) == 1:
            return busy[0]
        time.sleep(0.05)
    raise AssertionError("no replica runs the job")


def main():
    binary = sys.argv[1]
    if not shutil.which("redis-server"):
        raise SystemExit("redis-server is not installed")
    logdir = tempfile.mkdtemp(prefix="fm2cover-replicas-")
    redis = Redis()
    prefix = f"ci{os.getpid()}"
    replicas = []
    submitted = {}
    try:
        replicas = [Replica(binary, f"r{i}", redis.url, prefix, logdir) for i in range(3)]
        example = jcall("GET", replicas[0].base + "/v1/examples/paper")[2]
        long_job = json.loads(json.dumps(example))
        long_job["map"]["synthetic"].update(width=590, height=435, cell_size_m=2.0)

        # 1. 60 jobs round-robin.
        t0 = time.time()
        ids = []
        for i in range(60):
            body = json.loads(json.dumps(example))
            body["params"]["de"]["seed"] = i + 1
            ids.append(submit(replicas[i % 3], body, submitted))
        for i, job_id in enumerate(ids):
            v = wait(replicas[(i + 1) % 3], job_id)
            assert v["status"] == "succeeded", v
            submitted[job_id] = v["status"]
        took = time.time() - t0
        # A replica counts a job just after the store shows it finished.
        for _ in range(40):
            ran = {r.name: r.finished().get("succeeded", 0) for r in replicas}
            if sum(ran.values()) >= 60:
                break
            time.sleep(0.05)
        check(sum(ran.values()) == 60 and all(n > 0 for n in ran.values()),
              f"60 jobs succeeded in {took:.1f} s, each replica ran some: {ran}")

        # 2. Read, result in every format, replan and delete on other replicas.
        job_id = ids[0]
        for fmt in ("json", "geojson", "qgc", "wpl", "kml"):
            status, _, raw = call("GET", f"{replicas[2].base}/v1/jobs/{job_id}/result?format={fmt}")
            assert status == 200 and raw, (fmt, status, raw[:200])
        check(True, "result in json, geojson, qgc, wpl and kml from another replica")
        plan = json.loads(call("GET", f"{replicas[1].base}/v1/jobs/{job_id}/result")[2])
        path = plan["path"]
        pos, mid = path[int(0.4 * len(path))], path[int(0.5 * len(path))]
        x, y, z = mid
        body = json.loads(json.dumps(example))
        body["params"]["de"]["seed"] = 1
        body.update(alpha_deg=plan["alpha_deg"], position=pos, plan_id=job_id, obstacles=[
            {"polygon": [[x - 15, y - 15], [x + 15, y - 15], [x + 15, y + 15], [x - 15, y + 15]],
             "top_m": z + 60}])
        for r in replicas:
            status, _, v = jcall("POST", r.base + "/v1/replan", body)
            assert status == 200 and v["changes"]["reused_plan"] is True, (r.name, status, v)
        check(True, "/v1/replan with the plan_id reuses the plan on every replica")
        status, _, _ = jcall("DELETE", f"{replicas[2].base}/v1/jobs/{ids[1]}")
        check(status == 200 and jcall("GET", f"{replicas[0].base}/v1/jobs/{ids[1]}")[0] == 404,
              "a finished job deleted on one replica is gone on the others")
        submitted[ids[1]] = "deleted"

        # Fleet: the shares spread, the result as in one process.
        fleet_job(binary, replicas, submitted, logdir)

        # 3. SIGKILL the replica running a long job: another finishes it.
        job_id = submit(replicas[0], long_job, submitted)
        owner = runner_of(replicas)
        v = wait(replicas[0], job_id, until=lambda v: v["progress"]["overall"] > 0.0 and v["status"] == "running")
        owner.proc.send_signal(signal.SIGKILL)
        owner.proc.wait()
        killed_at = time.time()
        others = [r for r in replicas if r is not owner]
        v = wait(others[0], job_id, timeout=180)
        check(v["status"] == "succeeded",
              f"{owner.name} SIGKILLed while running a long job: it succeeded on another replica "
              f"{time.time() - killed_at:.1f} s later (lease {LEASE_S} s)")
        submitted[job_id] = v["status"]
        taken = sum(r.metric("fm2cover_redis_redeliveries_total") for r in others)
        claims = sum(r.metric("fm2cover_redis_claims_total") for r in others)
        check(taken == 1 and claims >= 3, f"/metrics: 1 re-delivery, {claims:.0f} claims on the survivors")
        replicas[replicas.index(owner)] = Replica(binary, owner.name + "b", redis.url, prefix, logdir)

        # 4. DELETE on a third replica cancels a running job within 1 s.
        job_id = submit(replicas[0], long_job, submitted)
        owner = runner_of(replicas)
        third = [r for r in replicas if r is not owner and r is not replicas[0]]
        third = third[0] if third else [r for r in replicas if r is not owner][0]
        asked = time.time()
        status, _, v = jcall("DELETE", f"{third.base}/v1/jobs/{job_id}")
        assert status == 202, (status, v)
        v = wait(third, job_id, timeout=5)
        stopped = time.time() - asked
        check(v["status"] == "cancelled" and stopped < 1.0,
              f"DELETE on {third.name} stopped the job running on {owner.name} in {stopped * 1000:.0f} ms")
        submitted[job_id] = v["status"]

        # 5. SIGTERM: the replica hands its running job back and exits 0.
        job_id = submit(replicas[1], long_job, submitted)
        owner = runner_of(replicas)
        wait(replicas[1], job_id, until=lambda v: v["status"] == "running")
        owner.proc.send_signal(signal.SIGTERM)
        code = owner.proc.wait(timeout=GRACE_S + 15)
        others = [r for r in replicas if r is not owner]
        v = wait(others[0], job_id, timeout=180)
        check(code == 0 and v["status"] == "succeeded",
              f"{owner.name} SIGTERM'd mid-job exited {code}; the job was handed back and succeeded elsewhere")
        submitted[job_id] = v["status"]
        replicas = others

        # 6. Redis down and back.
        redis.stop()
        r = replicas[0]
        status, _, v = jcall("GET", r.base + "/readyz")
        check(status == 503 and v["status"] == "store_unavailable", "Redis down: /readyz 503 store_unavailable")
        status, headers, v = jcall("POST", r.base + "/v1/jobs", example)
        check(status == 503 and headers["content-type"] == "application/problem+json"
              and v["type"].endswith("store-unavailable"), "Redis down: POST /v1/jobs 503 problem+json")
        status, _, _ = jcall("GET", f"{r.base}/v1/jobs/{ids[0]}")
        check(status == 503, "Redis down: GET /v1/jobs/{id} 503")
        status, _, v = jcall("POST", r.base + "/v1/plan", example)
        check(status == 200 and v["path"], "Redis down: /v1/plan still answers 200")
        redis.start()
        deadline = time.time() + 10
        while jcall("GET", r.base + "/readyz")[0] != 200:
            assert time.time() < deadline, "not ready again"
            time.sleep(0.1)
        job_id = submit(replicas[1], example, submitted)
        v = wait(replicas[0], job_id)
        check(v["status"] == "succeeded", "Redis back: ready again and a new job ran, no restart")
        submitted[job_id] = v["status"]

        lost = [j for j, s in submitted.items() if s is None]
        counts = {}
        for s in submitted.values():
            counts[s] = counts.get(s, 0) + 1
        check(not lost, f"every job accounted for: {len(submitted)} submitted, {counts}")
    except BaseException:
        for r in replicas:
            print(f"--- {r.name} log (last lines)", file=sys.stderr)
            r.log.flush()
            with open(r.log.name) as f:
                sys.stderr.write("".join(f.readlines()[-30:]))
        raise
    finally:
        for r in replicas:
            r.stop()
        redis.stop()


if __name__ == "__main__":
    main()
