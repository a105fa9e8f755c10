#!/usr/bin/env python3
"""Soak a running fm2cover on this machine with mixed valid and invalid requests.

Posts --requests operations, --concurrency at a time, drawn from a fixed mix (valid
jobs followed to their end, jobs cancelled, plans and zigzags answered at once,
malformed JSON, NaN, wrong types, unknown fields, bad polygons, wrong content types,
unknown jobs, examples, health). Then checks:
  * zero 5xx answers and zero transport errors;
  * zero lost jobs: every 202 ends succeeded, failed with a problem document, or
    cancelled (a job that 404s or never ends is lost);
  * the service's resident memory (VmRSS of --pid, from /proc) before and after,
    and that it grew by at most --max-rss-growth-mib.
Exits 1 if a check fails. Loopback addresses only; bounded by --requests and
--max-seconds (it stops by itself). Python standard library only.

  python3 scripts/soak.py --url http://127.0.0.1:8080 --pid "$(pgrep -n fm2cover)"
"""

import argparse
import concurrent.futures
import http.client
import json
import os
import random
import sys
import threading
import time
import urllib.parse
import uuid

LOOPBACK = {"127.0.0.1", "localhost", "::1"}
TERMINAL = {"succeeded", "failed", "cancelled"}


def small_request(rng, generations=4):
    """A valid 20 x 15 x 10 request with gentle random terrain: plans in milliseconds."""
    w, h = 20, 15
    elevation = [round(5.0 + 3.0 * rng.random(), 2) for _ in range(w * h)]
    # At least D/2 plus the corridor radius (37.5 m) inside the 200 x 150 m map.
    x0, y0 = rng.choice([40, 45, 50]), rng.choice([40, 45])
    return {
        "map": {"width": w, "height": h, "layers": 10, "cell_size_m": 10.0,
                "elevation_m": elevation},
        "area": {"polygon": [[x0, y0], [155, 40], [160, 105], [x0, 100]]},
        "params": {"band_spacing_m": 50,
                   "de": {"population": 8, "generations": generations,
                          "seed": rng.randrange(1000)}},
    }


class Soak:
    def __init__(self, base, token, deadline):
        u = urllib.parse.urlsplit(base)
        if u.scheme != "http" or u.hostname not in LOOPBACK:
            sys.exit(f"refusing {base}: this soak only targets a server on this machine")
        self.host, self.port = u.hostname, u.port or 80
        self.token = token
        self.deadline = deadline
        self.local = threading.local()
        self.lock = threading.Lock()
        self.statuses = {}   # (operation, status) -> count
        self.http_requests = 0
        self.operations = 0
        self.server_errors = []
        self.transport_errors = []
        self.jobs = {"accepted": 0, "succeeded": 0, "failed": 0, "cancelled": 0, "lost": 0}
        self.lost = []

    # One keep-alive connection per thread.
    def request(self, method, path, body=None, content_type="application/json"):
        headers = {}
        if body is not None:
            headers["Content-Type"] = content_type
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        for attempt in (0, 1):
            conn = getattr(self.local, "conn", None)
            if conn is None:
                conn = self.local.conn = http.client.HTTPConnection(self.host, self.port, timeout=60)
            try:
                conn.request(method, path, body=body, headers=headers)
                r = conn.getresponse()
                data = r.read()
                with self.lock:
                    self.http_requests += 1
                if r.status >= 500:
                    with self.lock:
                        self.server_errors.append(f"{method} {path}: {r.status} {data[:200]!r}")
                return r.status, data
            except (http.client.HTTPException, OSError) as e:
                conn.close()
                self.local.conn = None
                if attempt == 1:
                    with self.lock:
                        self.transport_errors.append(f"{method} {path}: {e!r}")
                    return None, b""
        return None, b""

    def count(self, op, status):
        with self.lock:
            self.statuses[(op, status)] = self.statuses.get((op, status), 0) + 1

    def follow(self, job_id, cancel=False):
        """Poll a job until it ends; count its outcome."""
        with self.lock:
            self.jobs["accepted"] += 1
        outcome = None
        if cancel:
            status, data = self.request("DELETE", f"/v1/jobs/{job_id}")
            self.count("cancel", status)
            # 200: cancelled while queued, or it had finished and is now removed
            # (later reads 404); either way the answer is its end.
            if status == 200:
                outcome = self.outcome(json.loads(data))
        limit = time.monotonic() + 120
        while outcome is None:
            status, data = self.request("GET", f"/v1/jobs/{job_id}")
            if status == 200:
                outcome = self.outcome(json.loads(data))
                if outcome is not None:
                    break
            elif status != 429:
                outcome = "lost"
                break
            if time.monotonic() > limit:
                outcome = "lost"
                break
            time.sleep(0.02)
        with self.lock:
            self.jobs[outcome] += 1
            if outcome == "lost":
                self.lost.append(f"{job_id}: {status} {data[:200]!r}")

    @staticmethod
    def outcome(v):
        """How a job's status ends it: its status, "lost" for a failure without a
        reason, None while it runs."""
        if v["status"] not in TERMINAL:
            return None
        if v["status"] == "failed":
            e = v.get("error") or {}
            if not (e.get("type") and e.get("detail")):
                return "lost"  # failed without a reason
        return v["status"]

    def submit(self, body, cancel=False, op="job"):
        status, data = self.request("POST", "/v1/jobs", json.dumps(body).encode())
        self.count(op, status)
        if status == 202:
            self.follow(json.loads(data)["id"], cancel)

    def one(self, n):
        """Operation number n: the mix is drawn from a generator seeded with n."""
        if time.monotonic() > self.deadline:
            return
        with self.lock:
            self.operations += 1
        rng = random.Random(n)
        good = small_request(rng)
        kind = rng.choices(
            ["job", "job_cancel", "job_invalid", "plan", "zigzag", "plan_geojson",
             "nan", "malformed", "wrong_type", "unknown_field", "bad_polygon", "huge_grid",
             "media_type", "unknown_job", "example", "health", "metrics", "paper_zigzag",
             "paper_plan", "paper_job"],
            weights=[20, 5, 6, 8, 12, 3, 6, 6, 5, 5, 6, 2, 3, 3, 2, 3, 2, 3, 6, 4])[0]
        post = lambda path, body, ct="application/json": self.request("POST", path, body, ct)
        if kind == "job":
            self.submit(good)
        elif kind == "job_cancel":
            self.submit(small_request(rng, generations=40), cancel=True, op="job_cancel")
        elif kind == "job_invalid":
            good["params"]["band_spacing_m"] = rng.choice([0, -5, 1e6])
            self.submit(good, op="job_invalid")
        elif kind in ("plan", "zigzag"):
            self.count(kind, post(f"/v1/{kind}", json.dumps(good).encode())[0])
        elif kind == "plan_geojson":
            # No origin: 422 needs-origin.
            self.count(kind, post("/v1/plan?format=geojson", json.dumps(good).encode())[0])
        elif kind == "nan":
            text = json.dumps(good).replace(
                '"band_spacing_m": 50',
                '"band_spacing_m": ' + rng.choice(["NaN", "Infinity", "-Infinity", "1e999"]))
            self.count(kind, post(rng.choice(["/v1/plan", "/v1/jobs"]), text.encode())[0])
        elif kind == "malformed":
            text = json.dumps(good).encode()
            body = rng.choice([text[: rng.randrange(len(text))], text + b"}", b"", b"{'map': 1}",
                               b"[" * 5000, b'{"map": "\xff\xfe"}'])
            self.count(kind, post(rng.choice(["/v1/plan", "/v1/jobs", "/v1/zigzag"]), body)[0])
        elif kind == "wrong_type":
            good["map"]["width"] = rng.choice(["20", None, [20], {"w": 20}, 20.5, -1])
            self.count(kind, post("/v1/zigzag", json.dumps(good).encode())[0])
        elif kind == "unknown_field":
            good["params"][rng.choice(["band_spacing", "speed", "alpha"])] = 1
            self.count(kind, post("/v1/jobs", json.dumps(good).encode())[0])
        elif kind == "bad_polygon":
            good["area"]["polygon"] = rng.choice([
                [], [[40, 40]], [[40, 40], [160, 40]], [[40, 40], [160, 110], [160, 40], [40, 110]],
                [[40, 40], [100, 40], [160, 40]], [[-10, 40], [160, 40], [160, 110]],
                [[40, 40], [160, 40], [160, 40], [40, 110]]])
            self.count(kind, post("/v1/plan", json.dumps(good).encode())[0])
        elif kind == "huge_grid":
            good["map"].update(width=100000, height=100000, layers=100)
            self.count(kind, post("/v1/jobs", json.dumps(good).encode())[0])
        elif kind == "media_type":
            self.count(kind, post("/v1/plan", json.dumps(good).encode(), "text/plain")[0])
        elif kind == "unknown_job":
            self.count(kind, self.request("GET", f"/v1/jobs/{uuid.uuid4()}/result")[0])
        elif kind == "example":
            self.count(kind, self.request("GET", "/v1/examples/paper")[0])
        elif kind == "health":
            self.count(kind, self.request("GET", rng.choice(["/healthz", "/readyz"]))[0])
        elif kind == "metrics":
            self.count(kind, self.request("GET", "/metrics")[0])
        elif kind in ("paper_plan", "paper_job"):
            # The built-in 118 x 87 x 40 scenario, the whole pipeline.
            status, paper = self.request("GET", "/v1/examples/paper")
            if status == 200 and kind == "paper_plan":
                self.count(kind, post("/v1/plan", paper)[0])
            elif status == 200:
                self.submit(json.loads(paper), op=kind)
        elif kind == "paper_zigzag":
            # The built-in 118 x 87 scenario, DE and zigzag only.
            status, paper = self.request("GET", "/v1/examples/paper")
            if status == 200:
                self.count(kind, post("/v1/zigzag", paper)[0])


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for pid {pid}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--url", default="http://127.0.0.1:8080")
    ap.add_argument("--pid", type=int, required=True, help="the service's process id (for VmRSS)")
    ap.add_argument("--requests", type=int, default=3000, help="operations (at most 100000)")
    ap.add_argument("--concurrency", type=int, default=8, help="operations in parallel (at most 64)")
    ap.add_argument("--max-seconds", type=float, default=600,
                    help="start no operation after this many seconds (those running finish)")
    ap.add_argument("--max-rss-growth-mib", type=float, default=256)
    ap.add_argument("--token", default=None, help="bearer token (default: $FM2COVER_TOKEN)")
    a = ap.parse_args()
    if not (1 <= a.requests <= 100_000 and 1 <= a.concurrency <= 64):
        sys.exit("--requests must be 1..100000 and --concurrency 1..64")
    token = a.token if a.token is not None else os.environ.get("FM2COVER_TOKEN")
    start = time.monotonic()
    soak = Soak(a.url, token, start + a.max_seconds)
    status, _ = soak.request("GET", "/healthz")
    if status != 200:
        sys.exit(f"{a.url}/healthz answered {status}")
    before = rss_kib(a.pid)
    with concurrent.futures.ThreadPoolExecutor(a.concurrency) as pool:
        list(pool.map(soak.one, range(a.requests)))
    took = time.monotonic() - start
    after = rss_kib(a.pid)
    done = sum(soak.statuses.values())

    print(f"soak: {soak.operations} of {a.requests} operations (the rest past --max-seconds), "
          f"{soak.http_requests} HTTP requests, "
          f"concurrency {a.concurrency}, {took:.1f} s ({soak.http_requests / took:.0f} req/s)")
    by_op = {}
    for (op, status), n in sorted(soak.statuses.items(), key=lambda kv: (kv[0][0], str(kv[0][1]))):
        by_op.setdefault(op, []).append(f"{status}×{n}")
    for op, counts in by_op.items():
        print(f"  {op:14} {' '.join(counts)}")
    j = soak.jobs
    print(f"jobs: {j['accepted']} accepted: {j['succeeded']} succeeded, {j['failed']} failed "
          f"with a reason, {j['cancelled']} cancelled, {j['lost']} lost")
    print(f"5xx: {len(soak.server_errors)}, transport errors: {len(soak.transport_errors)}")
    print(f"RSS: {before / 1024:.1f} MiB before, {after / 1024:.1f} MiB after "
          f"({(after - before) / 1024:+.1f} MiB)")
    ok = True
    for what, items in (("5xx", soak.server_errors), ("transport error", soak.transport_errors),
                        ("lost job", soak.lost)):
        for item in items[:10]:
            print(f"FAIL {what}: {item}")
        ok &= not items
    if done == 0 or j["accepted"] != j["succeeded"] + j["failed"] + j["cancelled"] + j["lost"]:
        print("FAIL: nothing was sent, or jobs were not all followed")
        ok = False
    if (after - before) / 1024 > a.max_rss_growth_mib:
        print(f"FAIL: RSS grew by more than {a.max_rss_growth_mib} MiB")
        ok = False
    print("soak: passed" if ok else "soak: FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
