//! Bounds on request bodies: the declared `Content-Length` checked before the body
//! is read, and [`BodyReader`], which reads a body within the size limit, the body
//! timeout and a budget of bytes shared by every body being read at once.

use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::extract::Request;
use axum::http::header;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use http_body_util::BodyExt;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use super::error::{ApiError, BodyError};

/// Answer 413 at once when `Content-Length` exceeds `limit`: the client is not made
/// to upload (nor the service to buffer) a body that would be refused anyway. A
/// client that sent `Expect: 100-continue` (curl does for large bodies) sends none of
/// it; one that streams its body regardless may see the connection reset after the
/// answer, as with any server that refuses before reading.
pub async fn refuse_declared_oversize(limit: usize, req: Request, next: Next) -> Response {
    let declared = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    match declared {
        // The answer says the connection closes: the body stays unread.
        Some(n) if n > limit as u64 => ApiError::PayloadTooLarge { limit }.into_response(),
        _ => next.run(req).await,
    }
}

/// The budget is counted in units of this many bytes (a semaphore's permits).
const UNIT: usize = 1024;

/// Reads request bodies: each within the body limit and the body timeout, and all
/// those being read at once within a budget of bytes (the memory their buffers
/// take, counted as it is allocated, so a slow or small body holds little of it).
#[derive(Debug, Clone)]
pub struct BodyReader {
    /// Largest body in bytes.
    limit: usize,
    /// Longest read of one body.
    timeout: Duration,
    /// The budget, in bytes.
    budget: usize,
    /// The budget's units not taken by a body being read.
    free: Arc<Semaphore>,
}

/// A body read whole, holding its share of the budget until it is dropped.
#[derive(Debug)]
pub struct ReadBody {
    /// The body's bytes.
    pub bytes: Vec<u8>,
    _share: Option<OwnedSemaphorePermit>,
}

impl BodyReader {
    /// Bodies of at most `limit` bytes, each read within `timeout`, at most
    /// `concurrent` bodies of the largest size at once (`concurrent × limit` bytes).
    pub fn new(limit: usize, concurrent: usize, timeout: Duration) -> Self {
        let budget = limit.saturating_mul(concurrent.max(1));
        let units = budget.div_ceil(UNIT).min(Semaphore::MAX_PERMITS);
        Self {
            limit,
            timeout,
            budget,
            free: Arc::new(Semaphore::new(units)),
        }
    }

    /// The body limit in bytes.
    pub fn limit(&self) -> usize {
        self.limit
    }

    /// Read `body` whole: 413 past the limit, 408 past the timeout, 503 when its
    /// buffer would take the bodies being read past the budget.
    pub async fn read(&self, body: Body) -> Result<ReadBody, ApiError> {
        tokio::time::timeout(self.timeout, self.read_all(body))
            .await
            .unwrap_or(Err(ApiError::Body(BodyError::Timeout(self.timeout))))
    }

    async fn read_all(&self, mut body: Body) -> Result<ReadBody, ApiError> {
        let mut read = ReadBody {
            bytes: Vec::new(),
            _share: None,
        };
        let mut charged = 0;
        while let Some(frame) = body.frame().await {
            let frame = frame
                .map_err(|e| ApiError::MalformedJson(format!("the body could not be read: {e}")))?;
            let Ok(data) = frame.into_data() else {
                continue; // trailers
            };
            let buf = &mut read.bytes;
            let needed = buf.len() + data.len();
            if needed > self.limit {
                return Err(ApiError::PayloadTooLarge { limit: self.limit });
            }
            if needed > buf.capacity() {
                // Grow from what arrived (doubling, within the limit), never from a
                // declared length, and charge the budget for the new capacity first.
                let capacity = needed.max(2 * buf.capacity()).min(self.limit);
                let units = capacity.div_ceil(UNIT);
                self.charge(&mut read._share, units - charged)?;
                charged = units;
                buf.reserve_exact(capacity - buf.len());
            }
            buf.extend_from_slice(&data);
        }
        Ok(read)
    }

    /// Take `units` more of the budget into `share`, or say the budget is spent.
    fn charge(
        &self,
        share: &mut Option<OwnedSemaphorePermit>,
        units: usize,
    ) -> Result<(), ApiError> {
        let busy = || {
            ApiError::Body(BodyError::Busy {
                budget: self.budget,
            })
        };
        let n = u32::try_from(units).map_err(|_| busy())?;
        let more = Arc::clone(&self.free)
            .try_acquire_many_owned(n)
            .map_err(|_| busy())?;
        match share {
            Some(held) => held.merge(more),
            None => *share = Some(more),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;
    use std::convert::Infallible;
    use std::pin::Pin;
    use std::task::{Context, Poll};

    use axum::body::{Bytes, HttpBody};
    use hyper::body::Frame;

    use super::*;

    /// A body of the given chunks; when `stall`, it then never ends.
    struct Chunks {
        chunks: VecDeque<Bytes>,
        stall: bool,
    }

    impl HttpBody for Chunks {
        type Data = Bytes;
        type Error = Infallible;

        fn poll_frame(
            mut self: Pin<&mut Self>,
            _: &mut Context<'_>,
        ) -> Poll<Option<Result<Frame<Bytes>, Infallible>>> {
            match self.chunks.pop_front() {
                Some(b) => Poll::Ready(Some(Ok(Frame::data(b)))),
                None if self.stall => Poll::Pending,
                None => Poll::Ready(None),
            }
        }
    }

    fn body(sizes: &[usize], stall: bool) -> Body {
        let chunks = sizes.iter().map(|&n| Bytes::from(vec![b'a'; n])).collect();
        Body::new(Chunks { chunks, stall })
    }

    const LONG: Duration = Duration::from_secs(10);

    #[tokio::test]
    async fn a_body_is_read_whole_in_its_chunks() {
        let reader = BodyReader::new(10_000, 1, LONG);
        let read = reader.read(body(&[1, 1000, 3000], false)).await.unwrap();
        assert_eq!(read.bytes.len(), 4001);
        assert!(read.bytes.capacity() <= 10_000);
    }

    #[tokio::test]
    async fn a_body_over_the_limit_is_413_as_it_arrives() {
        let reader = BodyReader::new(10_000, 1, LONG);
        let e = reader.read(body(&[6000, 6000], true)).await.unwrap_err();
        assert_eq!(e, ApiError::PayloadTooLarge { limit: 10_000 });
    }

    #[tokio::test]
    async fn bodies_read_at_once_share_the_budget_and_return_it_when_dropped() {
        // A budget of one 64 KiB body.
        let reader = BodyReader::new(64 * 1024, 1, LONG);
        let big = reader.read(body(&[40 * 1024], false)).await.unwrap();
        let e = reader.read(body(&[30 * 1024], false)).await.unwrap_err();
        assert_eq!(e, ApiError::Body(BodyError::Busy { budget: 64 * 1024 }));
        // Small bodies still fit beside it.
        for _ in 0..100 {
            reader.read(body(&[1000], false)).await.unwrap();
        }
        drop(big);
        reader.read(body(&[30 * 1024], false)).await.unwrap();
        assert_eq!(reader.free.available_permits(), 64);
    }

    #[tokio::test]
    async fn a_body_that_stalls_is_408_after_the_timeout() {
        let reader = BodyReader::new(10_000, 1, Duration::from_millis(50));
        let t = std::time::Instant::now();
        let e = reader.read(body(&[10], true)).await.unwrap_err();
        assert_eq!(
            e,
            ApiError::Body(BodyError::Timeout(Duration::from_millis(50)))
        );
        assert!(t.elapsed() < Duration::from_secs(2));
        // Its share of the budget is back.
        assert_eq!(reader.free.available_permits(), 10);
    }
}
