#!/usr/bin/env python3
"""Checks of deploy/ that a schema cannot make: the Kubernetes manifests and the
compose file agree with each other, with the Dockerfile and with the service's
settings (the FM2COVER_* variables of src/config.rs).

    python3 .ci/check_deploy.py COMPOSE_SCHEMA_JSON

The Kubernetes schemas themselves are checked by kubernetes-validate in .ci/run;
the compose file is checked here against the Compose Specification's JSON
schema (the file given), then for what the service needs.
"""

import json
import re
import sys
from pathlib import Path

import jsonschema
import yaml

ROOT = Path(__file__).resolve().parent.parent
failures = []


def check(ok, what):
    print(("ok:   " if ok else "FAIL: ") + what)
    if not ok:
        failures.append(what)


def seconds(text):
    """A duration as the service reads it: 90, 250ms, 30s, 15m, 2h."""
    m = re.fullmatch(r"([0-9.]+)\s*(ms|s|m|min|h)?", str(text).strip())
    if not m:
        raise ValueError(f"not a duration: {text!r}")
    scale = {None: 1, "s": 1, "ms": 1e-3, "m": 60, "min": 60, "h": 3600}[m.group(2)]
    return float(m.group(1)) * scale


def size_bytes(text):
    """A size as Kubernetes or the service writes it: 1073741824, 512Mi, 2Gi, 1GiB."""
    m = re.fullmatch(r"([0-9]+)\s*(Ki|Mi|Gi|KiB|MiB|GiB)?", str(text).strip())
    if not m:
        raise ValueError(f"not a size: {text!r}")
    return int(m.group(1)) << {None: 0, "Ki": 10, "Mi": 20, "Gi": 30}[(m.group(2) or "").rstrip("B") or None]


def port_of(addr):
    return int(addr.rsplit(":", 1)[1])


known = set(re.findall(r'env = "(FM2COVER_[A-Z0-9_]+)"', (ROOT / "src/config.rs").read_text()))
check(len(known) >= 10, f"src/config.rs names {len(known)} FM2COVER_* variables")
dockerfile = (ROOT / "Dockerfile").read_text()
image_uid = int(re.search(r"^USER (\d+)", dockerfile, re.M).group(1))
image_port = int(re.search(r"^EXPOSE (\d+)", dockerfile, re.M).group(1))

# ---- Kubernetes ------------------------------------------------------------
docs = {}
for path in sorted((ROOT / "deploy/kubernetes").glob("*.yaml")):
    for doc in yaml.safe_load_all(path.read_text()):
        docs[doc["kind"]] = doc
wanted = {"ConfigMap", "Deployment", "Service", "HorizontalPodAutoscaler", "PodDisruptionBudget", "Ingress"}
check(wanted <= set(docs), f"deploy/kubernetes has {sorted(wanted)}")

cm = docs["ConfigMap"]
settings = cm["data"]
check(set(settings) <= known, f"ConfigMap keys are settings of the service: {sorted(set(settings) - known) or 'all'}")
check(all(isinstance(v, str) for v in settings.values()), "ConfigMap values are strings")

dep = docs["Deployment"]
pod = dep["spec"]["template"]
labels = pod["metadata"]["labels"]
check(dep["spec"]["selector"]["matchLabels"].items() <= labels.items(), "the Deployment selects its pods")
(c,) = pod["spec"]["containers"]
check([e["configMapRef"]["name"] for e in c["envFrom"]] == [cm["metadata"]["name"]], "env comes from the ConfigMap")
check({e["name"] for e in c.get("env", [])} <= known, "every env entry is a setting of the service")
ports = {p["name"]: p["containerPort"] for p in c["ports"]}
check(ports.get("http") == port_of(settings["FM2COVER_ADDR"]) == image_port,
      f"containerPort {ports.get('http')} = FM2COVER_ADDR's port = the image's EXPOSE {image_port}")
check(c["livenessProbe"]["httpGet"] == {"path": "/healthz", "port": "http"}, "liveness on /healthz")
check(c["readinessProbe"]["httpGet"] == {"path": "/readyz", "port": "http"}, "readiness on /readyz")
res = c["resources"]
check(all(k in res[t] for t in ("requests", "limits") for k in ("cpu", "memory")), "cpu and memory requests and limits")
check(int(settings["FM2COVER_WORKERS"]) <= int(res["limits"]["cpu"]), "no more workers than the CPU limit")
budget, limit = size_bytes(settings["FM2COVER_MEMORY_BUDGET"]), size_bytes(res["limits"]["memory"])
check(budget <= limit // 2 and size_bytes(settings["FM2COVER_HELD_PLANS_MIB"] + "Mi") < budget,
      f"the memory budget ({budget >> 20} MiB, held plans inside it) is at most half the memory limit ({limit >> 20} MiB)")
sc, psc = c["securityContext"], pod["spec"]["securityContext"]
check(sc.get("runAsNonRoot") is True and psc.get("runAsNonRoot") is True, "runAsNonRoot")
check(psc.get("runAsUser") == image_uid, f"runAsUser is the image's USER {image_uid}")
check(sc.get("readOnlyRootFilesystem") is True, "readOnlyRootFilesystem")
check(sc.get("allowPrivilegeEscalation") is False, "allowPrivilegeEscalation false")
check(sc.get("capabilities", {}).get("drop") == ["ALL"], "all capabilities dropped")
pause = c["lifecycle"]["preStop"]["sleep"]["seconds"]
grace = seconds(settings["FM2COVER_SHUTDOWN_GRACE"])
check(pod["spec"]["terminationGracePeriodSeconds"] > pause + grace,
      "terminationGracePeriodSeconds exceeds the preStop pause plus FM2COVER_SHUTDOWN_GRACE")

svc = docs["Service"]
check(svc["spec"]["selector"].items() <= labels.items(), "the Service selects the pods")
check([p["targetPort"] for p in svc["spec"]["ports"]] == ["http"], "the Service targets the http port")
check(svc["spec"].get("sessionAffinity") == "ClientIP", "the Service keeps a client on one replica (jobs live there)")
check(svc["spec"]["sessionAffinityConfig"]["clientIP"]["timeoutSeconds"] > seconds(settings["FM2COVER_JOB_TTL"]),
      "the affinity outlasts FM2COVER_JOB_TTL")

hpa = docs["HorizontalPodAutoscaler"]
check(hpa["apiVersion"] == "autoscaling/v2", "HPA is autoscaling/v2")
target = hpa["spec"]["scaleTargetRef"]
check((target["kind"], target["name"]) == ("Deployment", dep["metadata"]["name"]), "HPA scales the Deployment")
check([m["resource"]["name"] for m in hpa["spec"]["metrics"] if m["type"] == "Resource"] == ["cpu"], "HPA on CPU")
check(hpa["spec"]["minReplicas"] >= 2, "at least two replicas")

pdb = docs["PodDisruptionBudget"]
check(pdb["spec"]["selector"]["matchLabels"].items() <= labels.items(), "the PDB covers the pods")
check(pdb["spec"]["minAvailable"] < hpa["spec"]["minReplicas"], "the PDB lets a drain proceed")

ing = docs["Ingress"]
backends = [p["backend"]["service"] for r in ing["spec"]["rules"] for p in r["http"]["paths"]]
check(all(b["name"] == svc["metadata"]["name"] and b["port"]["name"] == "http" for b in backends),
      "the Ingress sends to the Service")
check(ing["metadata"]["annotations"].get("nginx.ingress.kubernetes.io/affinity") == "cookie",
      "the Ingress keeps a client on one replica")

# ---- compose ---------------------------------------------------------------
schema = json.loads(Path(sys.argv[1]).read_text())
compose = yaml.safe_load((ROOT / "deploy/compose.yaml").read_text())
errors = sorted(jsonschema.Draft201909Validator(schema).iter_errors(compose), key=str)
for e in errors:
    print(f"      {'/'.join(map(str, e.absolute_path))}: {e.message}")
check(not errors, "deploy/compose.yaml follows the Compose Specification schema")
s = compose["services"]["fm2cover"]
context = (ROOT / "deploy" / s["build"]["context"]).resolve()
check(context == ROOT and (context / s["build"]["dockerfile"]).is_file(), "compose builds the Dockerfile at the top")
env = s["environment"]
check(set(env) <= known, f"compose's environment are settings of the service: {sorted(set(env) - known) or 'all'}")
published = [p.rsplit(":", 1)[1] for p in s["ports"]]
check(published == [str(port_of(env["FM2COVER_ADDR"]))] == [str(image_port)], "compose publishes FM2COVER_ADDR's port")
check(int(str(s["user"]).split(":")[0]) == image_uid != 0, "compose runs as the image's non-root user")
check(s.get("read_only") is True and s.get("cap_drop") == ["ALL"], "compose: read-only root file system, no capabilities")
check("http://127.0.0.1:8080/healthz" in s["healthcheck"]["test"], "compose's healthcheck is /healthz")
check(seconds(s["stop_grace_period"]) > seconds(env["FM2COVER_SHUTDOWN_GRACE"]), "stop_grace_period exceeds FM2COVER_SHUTDOWN_GRACE")

# ---- the Redis backend: deploy/kubernetes/redis/ and compose's redis profile ----
# The Redis variants replace the base ConfigMap, Service, Ingress and HPA; they
# differ from them only where the backend needs it.
REDIS_KEYS = {"FM2COVER_JOBS_BACKEND", "FM2COVER_REDIS_URL", "FM2COVER_JOB_LEASE", "FM2COVER_JOB_MAX_ATTEMPTS"}
rdocs = {}
for path in sorted((ROOT / "deploy/kubernetes/redis").glob("*.yaml")):
    for doc in yaml.safe_load_all(path.read_text()):
        rdocs[(doc["kind"], doc["metadata"]["name"])] = doc
rcm = rdocs[("ConfigMap", "fm2cover")]["data"]
check(set(rcm) <= known and set(rcm) - set(settings) == REDIS_KEYS
      and all(rcm[k] == v for k, v in settings.items()),
      "the Redis ConfigMap is the base one plus the backend's settings")
redis_host, redis_port = re.match(r"redis://([^:/]+):(\d+)$", rcm["FM2COVER_REDIS_URL"]).groups()
rsvc = rdocs[("Service", redis_host)]
sts = rdocs[("StatefulSet", redis_host)]
check(rcm["FM2COVER_JOBS_BACKEND"] == "redis" and sts["spec"]["serviceName"] == redis_host
      and [p["port"] for p in rsvc["spec"]["ports"]] == [int(redis_port)],
      f"FM2COVER_REDIS_URL names the Redis StatefulSet's Service {redis_host}:{redis_port}")
args = sts["spec"]["template"]["spec"]["containers"][0]["args"]
opt = dict(zip(args[::2], args[1::2]))
check(opt.get("--maxmemory-policy") == "volatile-ttl" and opt.get("--appendonly") == "yes" and "--maxmemory" in opt,
      "Redis: appendonly, a maxmemory, volatile-ttl")
fsvc = rdocs[("Service", "fm2cover")]
check(fsvc["spec"].get("sessionAffinity") == "None" and "sessionAffinityConfig" not in fsvc["spec"]
      and fsvc["spec"]["ports"] == svc["spec"]["ports"] and fsvc["spec"]["selector"] == svc["spec"]["selector"],
      "the Redis Service is the base one without session affinity")
ring = rdocs[("Ingress", "fm2cover")]
check(not any("affinity" in a or "session-cookie" in a for a in ring["metadata"]["annotations"])
      and ring["spec"] == ing["spec"], "the Redis Ingress is the base one without the affinity cookie")
rhpa = rdocs[("HorizontalPodAutoscaler", "fm2cover")]
check(rhpa["spec"]["behavior"]["scaleDown"]["stabilizationWindowSeconds"] <= 300
      and {k: v for k, v in rhpa["spec"].items() if k != "behavior"} == {k: v for k, v in hpa["spec"].items() if k != "behavior"},
      "the Redis HPA scales down without being held back (stabilisation at most the default 300 s)")
rs = compose["services"]["fm2cover-redis"]
renv = rs["environment"]
check(set(renv) <= known and REDIS_KEYS <= set(renv) and "FM2COVER_REPLICA_ID" not in renv
      and all(renv[k] == env[k] for k in set(env) & set(renv)),
      "compose's Redis replicas: the same settings plus the backend's, no fixed replica id")
check(rs["deploy"]["replicas"] >= 3 and renv["FM2COVER_REDIS_URL"].split("//")[1].split(":")[0] in compose["services"],
      "compose: three replicas on the compose Redis")
proxy = (ROOT / "deploy/nginx-redis.conf").read_text()
check("fm2cover-redis:8080" in proxy and not re.search(r"ip_hash|hash |sticky", proxy),
      "compose's proxy is round robin over the replicas, no affinity")

# The settings shared by both files agree.
shared = set(settings) & set(env)
check(all(settings[k] == env[k] for k in shared), f"ConfigMap and compose agree on {len(shared)} settings")

if failures:
    print(f"deploy checks: {len(failures)} failed")
    sys.exit(1)
print("deploy checks: all passed")
