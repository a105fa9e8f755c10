#!/usr/bin/env python3
"""Jobs on the memory and the Redis backends, side by side in one run:

- throughput: N paper-example jobs (different DE seeds) submitted at once and
  waited for, on (a) one replica with the memory store, (b) one replica on Redis,
  (c) three replicas on one Redis, submitted round-robin; every replica has
  --workers W;
- latency of one job alone (submit, poll every 2 ms until succeeded, read the
  result), median of K, memory against Redis: what the Redis path adds.

Usage: benches/jobs_redis.py BINARY [N=60] [K=20] [W=2]
(redis-server on PATH; Redis and the replicas on free loopback ports, stopped by PID.)
The figures mean what the machine allows: three replicas on the same cores share
them, so (c) against (b) shows the cost or gain of spreading, not of more CPUs.
"""

import json
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "scripts", "redis"))
from replicas import Redis, call, free_port, jcall  # noqa: E402


class Serve:
    def __init__(self, binary, workers, redis_url=None, prefix="bench"):
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        args = [binary, "serve", "--addr", f"127.0.0.1:{self.port}", "--workers", str(workers),
                "--queue-size", "1000", "--max-finished-jobs", "1000",
                "--memory-budget", "8GiB"]
        env = dict(os.environ, RUST_LOG="warn")
        if redis_url:
            args += ["--jobs-backend", "redis"]
            env.update(FM2COVER_REDIS_URL=redis_url, FM2COVER_REDIS_PREFIX=prefix)
        self.proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(600):
            try:
                if call("GET", self.base + "/readyz", timeout=2)[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.05)
        raise SystemExit("not ready")

    def stop(self):
        self.proc.terminate()
        self.proc.wait()


def throughput(servers, example, n):
    bodies = []
    for i in range(n):
        b = json.loads(json.dumps(example))
        b["params"]["de"]["seed"] = 1000 + i
        bodies.append(b)
    t0 = time.time()
    ids = []
    for i, b in enumerate(bodies):
        status, _, v = jcall("POST", servers[i % len(servers)].base + "/v1/jobs", b)
        assert status == 202, v
        ids.append(v["id"])
    pending = set(ids)
    while pending:
        for job_id in list(pending):
            v = jcall("GET", f"{servers[0].base}/v1/jobs/{job_id}")[2]
            if v["status"] in ("succeeded", "failed", "cancelled"):
                assert v["status"] == "succeeded", v
                pending.discard(job_id)
        time.sleep(0.02)
    return n / (time.time() - t0)


def one_job(server, example, seed):
    b = json.loads(json.dumps(example))
    b["params"]["de"]["seed"] = seed
    t0 = time.perf_counter()
    status, _, v = jcall("POST", server.base + "/v1/jobs", b)
    assert status == 202, v
    while jcall("GET", f"{server.base}/v1/jobs/{v['id']}")[2]["status"] != "succeeded":
        time.sleep(0.002)
    status, _, raw = call("GET", f"{server.base}/v1/jobs/{v['id']}/result")
    assert status == 200 and raw
    return time.perf_counter() - t0


def latency(servers, example, k):
    """Median time of one job alone on each server, the servers taking turns
    (so that the machine's other load falls on both alike)."""
    times = [[] for _ in servers]
    for i in range(k):
        for j, s in enumerate(servers):
            times[j].append(one_job(s, example, 5000 + i))
    return [statistics.median(t) for t in times]


def main():
    binary = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 60
    k = int(sys.argv[3]) if len(sys.argv) > 3 else 20
    w = int(sys.argv[4]) if len(sys.argv) > 4 else 2
    redis = Redis()
    started = []
    try:
        mem = Serve(binary, w)
        one = Serve(binary, w, redis.url, "bench1")
        started += [mem, one]
        example = jcall("GET", mem.base + "/v1/examples/paper")[2]
        one_job(mem, example, 1)
        one_job(one, example, 1)
        lat_mem, lat_redis = latency([mem, one], example, k)
        tp_mem = throughput([mem], example, n)
        tp_one = throughput([one], example, n)
        mem.stop()
        one.stop()
        three = [Serve(binary, w, redis.url, "bench3") for _ in range(3)]
        started.extend(three)
        tp_three = throughput(three, example, n)
        print(f"cores: {os.cpu_count()}, workers per replica: {w}, jobs: {n}")
        print(f"throughput  memory, 1 replica : {tp_mem:6.2f} jobs/s")
        print(f"throughput  redis,  1 replica : {tp_one:6.2f} jobs/s")
        print(f"throughput  redis,  3 replicas: {tp_three:6.2f} jobs/s")
        print(f"one job, submit to result read (median of {k}): memory {lat_mem * 1000:.1f} ms, "
              f"redis {lat_redis * 1000:.1f} ms, added {1000 * (lat_redis - lat_mem):+.1f} ms")
    finally:
        for s in started:
            if s.proc.poll() is None:
                s.stop()
        redis.stop()


if __name__ == "__main__":
    main()
