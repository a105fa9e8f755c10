//! The HTTP service (DESIGN §2, §3, §5): the axum router, its handlers,
//! problem+json errors, the OpenAPI document, and serving with header, body and idle
//! timeouts and graceful shutdown.
//!
//! ```no_run
//! # async fn run() -> anyhow::Result<()> {
//! let service = fm2cover::api::Service::bind(&fm2cover::config::Config::default()).await?;
//! println!("listening on {}", service.local_addr());
//! service.run(fm2cover::api::shutdown_signal()).await?;
//! # Ok(()) }
//! ```

pub mod auth;
pub mod cameras;
pub mod conn;
pub mod error;
pub mod extract;
pub mod format;
pub mod jobs;
pub mod limit;
pub mod meta;
pub mod openapi;
pub mod plans;
pub mod replan;
mod store;
pub mod telemetry;
pub mod terrain;
pub mod viewer;

use std::future::Future;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use axum::extract::DefaultBodyLimit;
use axum::http::{header, HeaderMap, HeaderName, HeaderValue, Method, Request};
use axum::response::{IntoResponse, Response};
use axum::{middleware, Router};
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use utoipa_swagger_ui::SwaggerUi;

use crate::config::Config;
use crate::jobs::Jobs;
use crate::request::Limits;
use error::ApiError;
use limit::BodyReader;

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    /// The job store and its pool.
    pub jobs: Arc<Jobs>,
    /// Request limits for the planner.
    pub limits: Limits,
    /// The bearer token, when one is required.
    pub token: Option<Arc<str>>,
    /// Reads request bodies within the body limit, the body timeout and the budget
    /// of bodies read at once.
    pub bodies: BodyReader,
    /// Set when shutdown begins (readiness answers 503).
    pub shutting_down: Arc<AtomicBool>,
    /// This replica's id: jobs live in its memory only (see [`REPLICA_HEADER`]).
    pub replica: Arc<str>,
    /// Requests being checked before they are queued, at most one a worker: each
    /// builds its map off the runtime, outside the memory budget, so their count is
    /// bounded as the planning workers' is.
    pub checks: Arc<tokio::sync::Semaphore>,
}

impl AppState {
    /// The state of a service configured by `config`, planning on `jobs`.
    pub fn new(config: &Config, jobs: Arc<Jobs>) -> Self {
        Self {
            jobs,
            limits: config.limits(),
            token: config
                .token
                .as_deref()
                .filter(|t| !t.is_empty())
                .map(Arc::from),
            bodies: BodyReader::new(
                config.body_limit,
                config.max_concurrent_bodies,
                config.body_timeout,
            ),
            shutting_down: Arc::new(AtomicBool::new(false)),
            replica: Arc::from(config.replica()),
            checks: Arc::new(tokio::sync::Semaphore::new(config.worker_count())),
        }
    }
}

/// The response header that names the replica which answered. A job lives in the
/// memory of the replica that took it, so a load balancer must route
/// `/v1/jobs/{id}` back there (session affinity); this header and the jobs'
/// `replica` field show whether it did.
pub const REPLICA_HEADER: &str = "x-fm2cover-replica";

/// The /v1 routes and their OpenAPI paths, from one `routes!` list per path.
fn v1_routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(jobs::submit_job))
        .routes(routes!(jobs::job_status, jobs::cancel_job))
        .routes(routes!(jobs::job_result))
        .routes(routes!(plans::post_plan))
        .routes(routes!(plans::post_zigzag))
        .routes(routes!(replan::post_replan))
        .routes(routes!(meta::example))
        .routes(routes!(cameras::cameras))
        .routes(routes!(terrain::post_terrain))
}

/// Health and readiness: never behind the token.
fn open_routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(meta::healthz))
        .routes(routes!(meta::readyz))
}

/// Metrics: open unless `--metrics-need-token`.
fn metrics_routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(meta::metrics))
}

/// Every route, with the document's fixed parts.
pub(crate) fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(openapi::ApiDoc::openapi())
        .merge(v1_routes())
        .merge(open_routes())
        .merge(metrics_routes())
}

/// The whole application: routes, docs, and the middleware stack.
pub fn app(config: &Config, state: AppState) -> anyhow::Result<Router> {
    // The token guards /v1 (and metrics when asked): health, readiness and docs stay open.
    let guard = || middleware::from_fn_with_state(state.clone(), auth::require_token);
    let v1 = v1_routes().route_layer(guard());
    let metrics = if config.metrics_need_token {
        metrics_routes().route_layer(guard())
    } else {
        metrics_routes()
    };
    let (router, mut spec) = OpenApiRouter::with_openapi(openapi::ApiDoc::openapi())
        .merge(v1)
        .merge(open_routes())
        .merge(metrics)
        .split_for_parts();
    openapi::link_fields_in_camel_case(&mut spec);
    let replica = HeaderValue::from_str(&state.replica)
        .with_context(|| format!("replica id {:?}", state.replica))?;
    let body_limit = config.body_limit;
    let router = router
        .with_state(state)
        .merge(SwaggerUi::new("/docs").url("/openapi.json", spec))
        .merge(viewer::routes())
        .fallback(|| async { ApiError::NotFound("no such route".into()) })
        .method_not_allowed_fallback(|| async { ApiError::MethodNotAllowed })
        .layer(middleware::from_fn(telemetry::track))
        .layer(middleware::map_response(move |mut response: Response| {
            let replica = replica.clone();
            async move {
                response
                    .headers_mut()
                    .insert(HeaderName::from_static(REPLICA_HEADER), replica);
                response
            }
        }))
        // A declared length over the limit is refused before a byte of the body is
        // read; a chunked body is cut off by DefaultBodyLimit as it is read.
        .layer(middleware::from_fn(move |req, next| {
            limit::refuse_declared_oversize(body_limit, req, next)
        }))
        .layer(DefaultBodyLimit::max(body_limit));
    let router = match cors(&config.cors_origins)? {
        Some(cors) => router.layer(cors),
        None => router,
    };
    let request_id = HeaderName::from_static("x-request-id");
    Ok(router.layer(
        ServiceBuilder::new()
            .map_request(drop_unusable_request_id)
            .layer(SetRequestIdLayer::new(request_id.clone(), MakeRequestUuid))
            .layer(
                TraceLayer::new_for_http()
                    .make_span_with(|req: &Request<_>| {
                        let id = req
                            .headers()
                            .get("x-request-id")
                            .and_then(|v| v.to_str().ok())
                            .unwrap_or("");
                        tracing::info_span!("request", method = %req.method(), uri = %req.uri(), request_id = %id)
                    })
                    .on_response(DefaultOnResponse::new().level(tracing::Level::INFO)),
            )
            .layer(PropagateRequestIdLayer::new(request_id))
            .layer(CatchPanicLayer::custom(panic_response)),
    ))
}

/// Longest `X-Request-Id` taken from a client.
pub const MAX_REQUEST_ID_LEN: usize = 128;

/// Remove an `X-Request-Id` that is longer than [`MAX_REQUEST_ID_LEN`] or holds
/// anything but visible ASCII, so that a fresh one is made instead of echoing it
/// back (and into every log line).
fn drop_unusable_request_id<B>(mut req: Request<B>) -> Request<B> {
    if !request_id_usable(req.headers()) {
        req.headers_mut().remove("x-request-id");
    }
    req
}

/// No `X-Request-Id`, or exactly one, of 1 to [`MAX_REQUEST_ID_LEN`] visible ASCII characters.
fn request_id_usable(headers: &HeaderMap) -> bool {
    let mut ids = headers.get_all("x-request-id").iter();
    match (ids.next(), ids.next()) {
        (None, _) => true,
        (Some(id), None) => {
            let id = id.as_bytes();
            (1..=MAX_REQUEST_ID_LEN).contains(&id.len()) && id.iter().all(u8::is_ascii_graphic)
        }
        (Some(_), Some(_)) => false,
    }
}

fn panic_response(panic: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_default();
    ApiError::Internal(format!("a handler panicked: {what}")).into_response()
}

fn cors(origins: &[String]) -> anyhow::Result<Option<CorsLayer>> {
    if origins.is_empty() {
        return Ok(None);
    }
    let allow = if origins.iter().any(|o| o == "*") {
        AllowOrigin::any()
    } else {
        let values = origins
            .iter()
            .map(|o| HeaderValue::from_str(o).with_context(|| format!("CORS origin {o:?}")))
            .collect::<anyhow::Result<Vec<_>>>()?;
        AllowOrigin::list(values)
    };
    Ok(Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST, Method::DELETE])
            .allow_headers([header::CONTENT_TYPE, header::AUTHORIZATION, header::ACCEPT])
            .expose_headers([
                header::LOCATION,
                header::RETRY_AFTER,
                HeaderName::from_static("x-request-id"),
                HeaderName::from_static(REPLICA_HEADER),
            ]),
    ))
}

/// A bound service, ready to run.
pub struct Service {
    listener: tokio::net::TcpListener,
    router: Router,
    state: AppState,
    grace: Duration,
    timeouts: conn::Timeouts,
}

/// After the plans are drained, how long their answers at least get to be written
/// before the connections still open are closed.
const ANSWER_TIME: Duration = Duration::from_millis(500);

impl Service {
    /// Bind the address and build the application; must run inside a tokio runtime.
    pub async fn bind(config: &Config) -> anyhow::Result<Self> {
        config.check_memory().map_err(anyhow::Error::msg)?;
        telemetry::prometheus();
        let jobs = store::jobs(config, jobs::planner(config.limits()))?;
        let state = AppState::new(config, jobs);
        let router = app(config, state.clone())?;
        let listener = tokio::net::TcpListener::bind(config.addr)
            .await
            .with_context(|| format!("binding {}", config.addr))?;
        Ok(Self {
            listener,
            router,
            state,
            grace: config.shutdown_grace,
            timeouts: conn::Timeouts {
                header: config.header_timeout,
                idle: config.idle_timeout,
            },
        })
    }

    /// The address actually bound (port 0 becomes a free port).
    pub fn local_addr(&self) -> SocketAddr {
        self.listener
            .local_addr()
            .unwrap_or_else(|_| SocketAddr::from(([0, 0, 0, 0], 0)))
    }

    /// Serve until `shutdown` completes; then answer 503 on `/readyz` and refuse new
    /// plans while the queued and running ones finish (at most the grace period,
    /// then they are cancelled); then stop accepting, let each connection finish
    /// the request it is answering, and at the end of the grace period close those
    /// still open.
    pub async fn run(
        self,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> std::io::Result<()> {
        let Self {
            listener,
            router,
            state,
            grace,
            timeouts,
        } = self;
        tracing::info!(addr = %listener.local_addr()?, workers = state.jobs.pool().workers(), replica = %state.replica, "serving");
        let drain = async move {
            shutdown.await;
            let deadline = tokio::time::Instant::now() + grace;
            // The pool closes first, so once `/readyz` answers 503 new plans are refused.
            state.jobs.pool().close();
            state.shutting_down.store(true, Ordering::SeqCst);
            tracing::info!(
                grace_s = grace.as_secs_f64(),
                "shutting down: finishing the plans in progress"
            );
            let finished = state.jobs.shutdown(grace).await;
            tracing::info!(finished, "plans drained; closing connections");
            deadline
        };
        tokio::pin!(drain);
        let mut connections = conn::Connections::new(router, timeouts);
        let deadline = loop {
            tokio::select! {
                deadline = &mut drain => break deadline,
                accepted = listener.accept() => match accepted {
                    Ok((stream, _)) => {
                        connections.reap();
                        connections.serve(stream);
                    }
                    Err(e) => accept_failed(&e).await,
                },
            }
        };
        drop(listener);
        let deadline = deadline.max(tokio::time::Instant::now() + ANSWER_TIME);
        let open = connections.open();
        let forced = connections.shutdown(deadline).await;
        tracing::info!(open, forced, "connections closed");
        Ok(())
    }
}

/// After a failed accept: a connection reset before it was taken is nothing; out
/// of file descriptors or memory, wait a little before accepting again.
async fn accept_failed(e: &std::io::Error) {
    use std::io::ErrorKind::{ConnectionAborted, ConnectionRefused, ConnectionReset};
    if !matches!(
        e.kind(),
        ConnectionAborted | ConnectionRefused | ConnectionReset
    ) {
        tracing::warn!(error = %e, "accepting a connection failed");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Completes on Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}
