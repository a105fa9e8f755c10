# The service's settings: every flag of `fm2cover serve` has an FM2COVER_*
# variable (README "## Configuration"). The Deployment takes them all by envFrom.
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
