# The Redis backend's settings: ../configmap.yaml (apply this in its place)
# with the jobs kept in Redis (redis.yaml, or a managed Redis/Valkey: put its
# redis:// URL here, or in a Secret if it has a password). .ci/check_deploy.py
# checks that nothing else differs.
apiVersion: v1
kind: ConfigMap
metadata:
  name: fm2cover
  labels:
    app.kubernetes.io/name: fm2cover
data:
  FM2COVER_ADDR: "0.0.0.0:8080"
  # Two workers for two CPUs (the container's limit); more would only queue.
  FM2COVER_WORKERS: "2"
  FM2COVER_QUEUE_SIZE: "64"
  FM2COVER_BODY_LIMIT: "67108864"
  # Memory: each running plan may hold up to FM2COVER_MAX_FM2_CELLS × ~40 bytes
  # (~775 MB with its map); the memory budget admits work while its estimated
  # bytes fit (429 past it), held plans included: half the 2 GiB limit, the rest
  # for the bodies being read (4 × 64 MiB) and what the estimates miss.
  FM2COVER_MAX_FM2_CELLS: "16000000"
  FM2COVER_MAX_COLUMNS: "4194304"
  FM2COVER_JOB_TTL: "15m"
  FM2COVER_MAX_FINISHED_JOBS: "256"
  FM2COVER_HELD_PLANS_MIB: "256"
  FM2COVER_MEMORY_BUDGET: "1GiB"
  FM2COVER_JOB_TIME_LIMIT: "10m"
  # Below terminationGracePeriodSeconds (45 s) minus the preStop pause (5 s).
  FM2COVER_SHUTDOWN_GRACE: "30s"
  FM2COVER_LOG_FORMAT: "json"
  FM2COVER_JOBS_BACKEND: "redis"
  FM2COVER_REDIS_URL: "redis://fm2cover-redis:6379"
  # A replica that stops beating for this long loses its running jobs to others.
  FM2COVER_JOB_LEASE: "30s"
  FM2COVER_JOB_MAX_ATTEMPTS: "3"
