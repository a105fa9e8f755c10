//! Serving HTTP/1 connections: a header-read and an idle timeout on each, graceful
//! shutdown of them all, and a forced close of those still open when it ends.
//!
//! Each connection has a watchdog that knows its phase: reading a request's head
//! (from the accept, or from the first byte after a response), busy with requests
//! (the body timeout and the job time limit bound those), or idle between them.
//! A head that takes longer than the header timeout, or an idle spell longer than
//! the idle timeout, closes the connection.

use std::io;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::body::Body;
use axum::Router;
use http_body_util::BodyExt;
use hyper::body::Incoming;
use hyper_util::rt::TokioIo;
use hyper_util::server::graceful::GracefulShutdown;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::TcpStream;
use tokio::sync::Notify;
use tokio::task::JoinSet;
use tokio::time::Instant;
use tower::ServiceExt;

/// How long a connection may take over a request's head, and stay idle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timeouts {
    /// From a head's first byte (or the accept) to its end.
    pub header: Duration,
    /// From the end of a response to the next request's first byte.
    pub idle: Duration,
}

/// Where a connection is between requests.
#[derive(Debug, Clone, Copy)]
enum Phase {
    /// Reading a request's line and headers, since then.
    Head(Instant),
    /// This many requests are being answered.
    Busy(usize),
    /// Waiting for the next request, since then.
    Idle(Instant),
}

/// A connection's phase, changed by its reads and its requests, watched by its
/// watchdog.
#[derive(Debug)]
struct Activity {
    phase: Mutex<Phase>,
    changed: Notify,
}

impl Activity {
    fn new() -> Self {
        Self {
            phase: Mutex::new(Phase::Head(Instant::now())),
            changed: Notify::new(),
        }
    }

    fn update(&self, f: impl FnOnce(Phase) -> Phase) {
        let mut phase = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        *phase = f(*phase);
        drop(phase);
        self.changed.notify_one();
    }

    fn phase(&self) -> Phase {
        *self.phase.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Bytes arrived: an idle connection starts reading a head.
    fn on_read(&self) {
        if matches!(self.phase(), Phase::Idle(_)) {
            self.update(|p| match p {
                Phase::Idle(_) => Phase::Head(Instant::now()),
                other => other,
            });
        }
    }

    /// A request's head was read; the guard ends the request when dropped.
    fn start_request(self: &Arc<Self>) -> RequestGuard {
        self.update(|p| match p {
            Phase::Busy(n) => Phase::Busy(n + 1),
            Phase::Head(_) | Phase::Idle(_) => Phase::Busy(1),
        });
        RequestGuard(Arc::clone(self))
    }

    /// Completes when the connection has been too long over a head or idle; says which.
    async fn expired(&self, timeouts: Timeouts) -> &'static str {
        loop {
            let notified = self.changed.notified();
            let (deadline, what) = match self.phase() {
                Phase::Head(since) => (Some(since + timeouts.header), "header"),
                Phase::Idle(since) => (Some(since + timeouts.idle), "idle"),
                Phase::Busy(_) => (None, "busy"),
            };
            match deadline {
                Some(d) if d <= Instant::now() => return what,
                Some(d) => {
                    tokio::select! {
                        () = tokio::time::sleep_until(d) => {}
                        () = notified => {}
                    }
                }
                None => notified.await,
            }
        }
    }
}

/// A request being answered: its response body holds it, so the request ends
/// when the last byte of the answer has been handed to the connection.
struct RequestGuard(Arc<Activity>);

impl Drop for RequestGuard {
    fn drop(&mut self) {
        self.0.update(|p| match p {
            Phase::Busy(n) if n > 1 => Phase::Busy(n - 1),
            _ => Phase::Idle(Instant::now()),
        });
    }
}

/// A TCP stream that tells its [`Activity`] when bytes arrive.
struct Watched {
    stream: TcpStream,
    activity: Arc<Activity>,
}

impl AsyncRead for Watched {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let polled = Pin::new(&mut self.stream).poll_read(cx, buf);
        if matches!(polled, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            self.activity.on_read();
        }
        polled
    }
}

impl AsyncWrite for Watched {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write(cx, buf)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
}

/// The open connections: each served on a task of its own, all shut down together.
pub struct Connections {
    router: Router,
    timeouts: Timeouts,
    graceful: GracefulShutdown,
    tasks: JoinSet<()>,
}

impl Connections {
    /// Connections answered by `router` within `timeouts`.
    pub fn new(router: Router, timeouts: Timeouts) -> Self {
        Self {
            router,
            timeouts,
            graceful: GracefulShutdown::new(),
            tasks: JoinSet::new(),
        }
    }

    /// Serve `stream` on a task of its own.
    pub fn serve(&mut self, stream: TcpStream) {
        let activity = Arc::new(Activity::new());
        let router = self.router.clone();
        let watched = Arc::clone(&activity);
        let service = hyper::service::service_fn(move |req: hyper::Request<Incoming>| {
            let guard = watched.start_request();
            let router = router.clone();
            async move {
                let response = router.oneshot(req.map(Body::new)).await?;
                // The guard lives as long as the response body: until it is sent.
                Ok::<_, std::convert::Infallible>(response.map(|body| {
                    Body::new(body.map_frame(move |frame| {
                        let _request = &guard;
                        frame
                    }))
                }))
            }
        });
        let io = TokioIo::new(Watched {
            stream,
            activity: Arc::clone(&activity),
        });
        let mut builder = hyper::server::conn::http1::Builder::new();
        // The watchdog times heads; hyper's own header timer would also cut idle
        // connections at the header timeout.
        builder.header_read_timeout(None);
        let connection = self.graceful.watch(builder.serve_connection(io, service));
        let timeouts = self.timeouts;
        self.tasks.spawn(async move {
            tokio::select! {
                served = connection => {
                    if let Err(e) = served {
                        tracing::debug!(error = %e, "connection ended with an error");
                    }
                }
                what = activity.expired(timeouts) => {
                    tracing::debug!(timeout = what, "closing a connection past its timeout");
                }
            }
        });
    }

    /// Forget the tasks of connections that have closed.
    pub fn reap(&mut self) {
        while self.tasks.try_join_next().is_some() {}
    }

    /// Open connections.
    pub fn open(&self) -> usize {
        self.tasks.len()
    }

    /// Ask every connection to close once its requests are answered (an idle one
    /// closes at once); at `deadline`, close those still open. Returns how many
    /// had to be closed.
    pub async fn shutdown(self, deadline: Instant) -> usize {
        let Self {
            graceful,
            mut tasks,
            ..
        } = self;
        let forced = match tokio::time::timeout_at(deadline, graceful.shutdown()).await {
            Ok(()) => 0,
            Err(_) => {
                while tasks.try_join_next().is_some() {}
                let open = tasks.len();
                tasks.abort_all();
                open
            }
        };
        while tasks.join_next().await.is_some() {}
        forced
    }
}
