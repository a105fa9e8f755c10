# syntax=docker/dockerfile:1
# fm2cover: the HTTP service in a small image (README "## Deploy").
#
#   docker build -t fm2cover:0.1.0 .
#   docker run --rm -p 8080:8080 fm2cover:0.1.0
#
# Every flag of `fm2cover serve` has an FM2COVER_* environment variable
# (README "## Configuration"): pass limits with -e, e.g. -e FM2COVER_WORKERS=2.

ARG RUST_VERSION=1.95
ARG DEBIAN_RELEASE=bookworm

# ---- builder: the release binary -------------------------------------------
FROM rust:${RUST_VERSION}-slim-${DEBIAN_RELEASE} AS builder
WORKDIR /src

# Dependencies first, against placeholder sources: this layer is rebuilt only
# when Cargo.toml or Cargo.lock change, not at every source edit.
COPY Cargo.toml Cargo.lock ./
RUN mkdir -p src benches \
 && echo 'fn main() {}' > src/main.rs \
 && touch src/lib.rs \
 && echo 'fn main() {}' > benches/planner.rs \
 && echo 'fn main() {}' > benches/detour.rs \
 && echo 'fn main() {}' > benches/fleet.rs \
 && echo 'fn main() {}' > benches/holes.rs \
 && cargo build --release --locked --bin fm2cover \
 && rm -rf src

# The real sources; touch them so that cargo does not take the placeholder
# build, whose outputs are newer than the copied files, as up to date.
COPY src ./src
RUN touch src/main.rs src/lib.rs \
 && cargo build --release --locked --bin fm2cover \
 && cp target/release/fm2cover /usr/local/bin/fm2cover

# ---- runtime: the binary only, as a non-root user --------------------------
FROM debian:${DEBIAN_RELEASE}-slim AS runtime

# curl serves the HEALTHCHECK only; hadolint's DL3008 (pin apt versions) would
# pin a version that Debian's security updates remove.
# hadolint ignore=DL3008
RUN apt-get update \
 && apt-get install -y --no-install-recommends curl \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 fm2cover \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --shell /usr/sbin/nologin fm2cover

COPY --from=builder /usr/local/bin/fm2cover /usr/local/bin/fm2cover

# Numeric, so that Kubernetes' runAsNonRoot can check it.
USER 10001:10001

ENV FM2COVER_ADDR=0.0.0.0:8080 \
    FM2COVER_LOG_FORMAT=json
EXPOSE 8080

# Liveness; /readyz tells readiness (503 while draining at shutdown).
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
    CMD ["curl", "-fsS", "-o", "/dev/null", "http://127.0.0.1:8080/healthz"]

# SIGTERM (Docker's and Kubernetes' stop signal) drains the plans in progress
# within FM2COVER_SHUTDOWN_GRACE, then exits 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/fm2cover"]
CMD ["serve"]
