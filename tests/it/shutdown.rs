//! SIGTERM to the real binary mid-job: readiness turns 503 at once, new
//! plans are refused, the running job finishes within the grace period (or is
//! cancelled when the grace period is shorter), and the process exits 0; a
//! connection that never finishes its request does not keep it alive past the
//! grace period. [`serve`] starts the binary for other subprocess tests too.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use reqwest::header::CONTENT_TYPE;
use reqwest::StatusCode;
use serde_json::Value;

use crate::api::{example, slow_example};

/// `fm2cover serve` on a free loopback port, its standard error collected.
pub(crate) struct Server {
    pub(crate) child: Child,
    pub(crate) addr: std::net::SocketAddr,
    pub(crate) base: String,
    log: Arc<Mutex<String>>,
    pub(crate) client: reqwest::Client,
}

impl Drop for Server {
    fn drop(&mut self) {
        // Only if a test failed before the process exited: never leave it running.
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .unwrap()
        .port()
}

async fn start(grace: &str) -> Server {
    serve(&["--shutdown-grace", grace]).await
}

/// `fm2cover serve --workers 1` with `args`, once it answers `/healthz`.
pub(crate) async fn serve(args: &[&str]) -> Server {
    let port = free_port();
    let mut child = Command::new(env!("CARGO_BIN_EXE_fm2cover"))
        .args(["serve", "--addr", &format!("127.0.0.1:{port}")])
        .args(["--workers", "1"])
        .args(args)
        .env("RUST_LOG", "info")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let stderr = child.stderr.take().unwrap();
    let log = Arc::new(Mutex::new(String::new()));
    let sink = Arc::clone(&log);
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let mut log = sink.lock().unwrap();
            log.push_str(&line);
            log.push('\n');
        }
    });
    let server = Server {
        child,
        addr: std::net::SocketAddr::from(([127, 0, 0, 1], port)),
        base: format!("http://127.0.0.1:{port}"),
        log,
        client: reqwest::Client::new(),
    };
    let t = Instant::now();
    while server.get("/healthz").await.is_err() {
        assert!(t.elapsed() < Duration::from_secs(20), "no /healthz");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    server
}

impl Server {
    pub(crate) async fn get(&self, path: &str) -> reqwest::Result<reqwest::Response> {
        self.client.get(format!("{}{path}", self.base)).send().await
    }

    pub(crate) async fn post(
        &self,
        path: &str,
        body: &Value,
    ) -> reqwest::Result<reqwest::Response> {
        self.client
            .post(format!("{}{path}", self.base))
            .header(CONTENT_TYPE, "application/json")
            .body(body.to_string())
            .send()
            .await
    }

    async fn submit(&self, body: &Value) -> String {
        let r = self.post("/v1/jobs", body).await.unwrap();
        assert_eq!(r.status(), StatusCode::ACCEPTED);
        r.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string()
    }

    async fn until_running(&self, id: &str) {
        let t = Instant::now();
        loop {
            let v: Value = self
                .get(&format!("/v1/jobs/{id}"))
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if v["status"] == "running" {
                return;
            }
            assert_eq!(v["status"], "queued", "{v}");
            assert!(t.elapsed() < Duration::from_secs(20), "{v}");
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }

    pub(crate) fn sigterm(&self) {
        let status = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }

    /// Wait (at most `limit`) for the process to exit; its exit status.
    pub(crate) async fn exit(&mut self, limit: Duration) -> std::process::ExitStatus {
        let t = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(t.elapsed() < limit, "still running after {limit:?}");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    pub(crate) fn log(&self) -> String {
        self.log.lock().unwrap().clone()
    }

    /// The log line saying how job `id` ended.
    fn outcome(&self, id: &str) -> Option<String> {
        self.log()
            .lines()
            .find(|l| l.contains("job finished") && l.contains(id))
            .map(str::to_string)
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_mid_job_lets_it_finish_within_the_grace_period_then_exits_0() {
    let mut server = start("30s").await;
    // A job running when the signal comes, and a plan waiting behind it.
    let id = server.submit(&slow_example(100, 3000)).await;
    server.until_running(&id).await;
    let (client, url) = (server.client.clone(), format!("{}/v1/plan", server.base));
    let waiting = tokio::spawn(async move {
        let r = client
            .post(url)
            .header(CONTENT_TYPE, "application/json")
            .body(example().to_string())
            .send()
            .await
            .unwrap();
        (r.status(), r.json::<Value>().await.unwrap())
    });
    tokio::time::sleep(Duration::from_millis(100)).await;
    let t = Instant::now();
    server.sigterm();
    // Not ready, and refusing new plans, while it drains.
    loop {
        let r = server.get("/readyz").await.unwrap();
        if r.status() == StatusCode::SERVICE_UNAVAILABLE {
            assert_eq!(r.json::<Value>().await.unwrap()["status"], "shutting_down");
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(5), "readyz stayed 200");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let r = server.post("/v1/jobs", &example()).await.unwrap();
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    // Both finish; then the process exits 0, well within the grace period.
    let (status, plan) = waiting.await.unwrap();
    assert_eq!(status, StatusCode::OK, "{plan}");
    assert_eq!(plan["de"]["evaluations"], 600);
    let exit = server.exit(Duration::from_secs(30)).await;
    assert!(exit.success(), "{exit:?}\n{}", server.log());
    assert!(t.elapsed() < Duration::from_secs(30));
    let outcome = server.outcome(&id).unwrap_or_else(|| server.log());
    assert!(outcome.contains("succeeded"), "{outcome}");
    assert!(server.log().contains("finished=true"), "{}", server.log());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_with_a_grace_period_shorter_than_the_job_cancels_it_and_exits_0() {
    let mut server = start("300ms").await;
    // 10⁶ DE evaluations: seconds of work.
    let id = server.submit(&slow_example(100, 10_000)).await;
    server.until_running(&id).await;
    let t = Instant::now();
    server.sigterm();
    let exit = server.exit(Duration::from_secs(15)).await;
    assert!(exit.success(), "{exit:?}\n{}", server.log());
    // The grace period, then a checkpoint: far less than the job would take.
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    let outcome = server.outcome(&id).unwrap_or_else(|| server.log());
    assert!(outcome.contains("cancelled"), "{outcome}");
    assert!(server.log().contains("finished=false"), "{}", server.log());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_with_a_half_sent_request_exits_0_within_the_grace_period() {
    use std::io::Write;
    // A header timeout far past the grace period: only the end of the grace
    // period may close the connection.
    let mut server = serve(&["--shutdown-grace", "1s", "--header-timeout", "60s"]).await;
    let mut half = std::net::TcpStream::connect(server.addr).unwrap();
    half.write_all(b"GET /healthz HTTP/1.1\r\nHost: fm2cover\r\n")
        .unwrap();
    // And one that sent a whole head but only part of its body.
    let mut body = std::net::TcpStream::connect(server.addr).unwrap();
    body.write_all(
        b"POST /v1/plan HTTP/1.1\r\nHost: fm2cover\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{",
    )
    .unwrap();
    tokio::time::sleep(Duration::from_millis(200)).await;
    let t = Instant::now();
    server.sigterm();
    let exit = server.exit(Duration::from_secs(10)).await;
    let took = t.elapsed();
    assert!(exit.success(), "{exit:?}\n{}", server.log());
    assert!(took < Duration::from_secs(2), "{took:?}\n{}", server.log());
    assert!(took >= Duration::from_millis(900), "{took:?}");
    assert!(server.log().contains("forced=2"), "{}", server.log());
}
