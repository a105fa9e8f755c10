# One host: `docker compose -f deploy/compose.yaml up -d --build` (README "## Deploy").
# The same settings as the Kubernetes ConfigMap; override any FM2COVER_* here.
services:
  fm2cover:
    build:
      context: ..
      dockerfile: Dockerfile
    image: fm2cover:0.1.0
    command: ["serve"]
    ports:
      # Loopback only; put a TLS proxy in front, or publish "8080:8080".
      - "127.0.0.1:8080:8080"
    environment:
      FM2COVER_ADDR: "0.0.0.0:8080"
      FM2COVER_WORKERS: "2"
      FM2COVER_QUEUE_SIZE: "64"
      FM2COVER_BODY_LIMIT: "67108864"
      FM2COVER_MAX_FM2_CELLS: "16000000"
      FM2COVER_JOB_TTL: "15m"
      FM2COVER_MAX_FINISHED_JOBS: "256"
      FM2COVER_HELD_PLANS_MIB: "256"
      FM2COVER_MEMORY_BUDGET: "1GiB"
      FM2COVER_JOB_TIME_LIMIT: "10m"
      FM2COVER_SHUTDOWN_GRACE: "30s"
      FM2COVER_LOG_FORMAT: "json"
      FM2COVER_REPLICA_ID: "fm2cover-1"
      # Set FM2COVER_TOKEN in the shell (or an .env file) to require a bearer token.
      FM2COVER_TOKEN: "${FM2COVER_TOKEN:-}"
    user: "10001:10001"
    read_only: true
    cap_drop: ["ALL"]
    security_opt: ["no-new-privileges:true"]
    healthcheck:
      test: ["CMD", "curl", "-fsS", "-o", "/dev/null", "http://127.0.0.1:8080/healthz"]
      interval: 10s
      timeout: 3s
      start_period: 5s
      retries: 3
    # Longer than FM2COVER_SHUTDOWN_GRACE: running plans may finish.
    stop_grace_period: 45s
    restart: unless-stopped
    deploy:
      resources:
        limits:
          cpus: "2"
          memory: 2G
        reservations:
          cpus: "1"
          memory: 512M

  # ---- The Redis backend (README "Scale-out") --------------------------------
  # `docker compose -f deploy/compose.yaml --profile redis up -d --build`: three
  # replicas on one Redis behind a round-robin proxy with no affinity, on
  # 127.0.0.1:8081; every replica serves every job.
  redis:
    profiles: ["redis"]
    image: redis:7.0.15
    # Append-only every second; finished jobs and results (they expire) give way
    # first when memory is short, the queue and live jobs never.
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec", "--save", "",
              "--maxmemory", "1536mb", "--maxmemory-policy", "volatile-ttl"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 5
    restart: unless-stopped
  fm2cover-redis:
    profiles: ["redis"]
    image: fm2cover:0.1.0
    command: ["serve"]
    environment:
      FM2COVER_ADDR: "0.0.0.0:8080"
      FM2COVER_WORKERS: "2"
      FM2COVER_QUEUE_SIZE: "64"
      FM2COVER_BODY_LIMIT: "67108864"
      FM2COVER_MAX_FM2_CELLS: "16000000"
      FM2COVER_JOB_TTL: "15m"
      FM2COVER_MAX_FINISHED_JOBS: "256"
      FM2COVER_HELD_PLANS_MIB: "256"
      FM2COVER_MEMORY_BUDGET: "1GiB"
      FM2COVER_JOB_TIME_LIMIT: "10m"
      FM2COVER_SHUTDOWN_GRACE: "30s"
      FM2COVER_LOG_FORMAT: "json"
      FM2COVER_TOKEN: "${FM2COVER_TOKEN:-}"
      FM2COVER_JOBS_BACKEND: "redis"
      FM2COVER_REDIS_URL: "redis://redis:6379"
      FM2COVER_JOB_LEASE: "30s"
      FM2COVER_JOB_MAX_ATTEMPTS: "3"
    depends_on:
      redis:
        condition: service_healthy
    user: "10001:10001"
    read_only: true
    cap_drop: ["ALL"]
    security_opt: ["no-new-privileges:true"]
    healthcheck:
      test: ["CMD", "curl", "-fsS", "-o", "/dev/null", "http://127.0.0.1:8080/healthz"]
      interval: 10s
      timeout: 3s
      start_period: 5s
      retries: 3
    stop_grace_period: 45s
    restart: unless-stopped
    deploy:
      replicas: 3
      resources:
        limits:
          cpus: "2"
          memory: 2G
        reservations:
          cpus: "1"
          memory: 512M
  proxy:
    profiles: ["redis"]
    image: nginx:1.27-alpine
    ports:
      - "127.0.0.1:8081:8081"
    volumes:
      - ./nginx-redis.conf:/etc/nginx/nginx.conf:ro
    depends_on:
      - fm2cover-redis
    restart: unless-stopped

volumes:
  redis-data: {}
