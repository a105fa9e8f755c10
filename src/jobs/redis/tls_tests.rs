//! `rediss://`: a real redis-server with TLS only, a CA and a certificate made by
//! the `openssl` CLI for the test. Under `CI=true` a missing server or `openssl`
//! fails the test; elsewhere it is skipped.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use super::testing;
use crate::jobs::job::{JobInput, JobStatus};
use crate::jobs::memory::Retention;
use crate::jobs::store::{JobStore, StoreError};

const RETENTION: Retention = Retention {
    ttl: Duration::from_secs(600),
    max_finished: 16,
};

/// A TLS-only server (plain port closed), stopped by its PID when dropped.
struct TlsServer {
    child: Child,
    port: u16,
    dir: std::path::PathBuf,
}

impl Drop for TlsServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn found(tool: &str) -> bool {
    Command::new(tool)
        .arg("version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok()
}

fn run(dir: &Path, args: &[&str]) {
    let ok = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "openssl {args:?} failed");
}

/// A CA and a server certificate for 127.0.0.1 signed by it, in `dir`.
fn certificates(dir: &Path) {
    std::fs::write(dir.join("ext.cnf"), "subjectAltName=IP:127.0.0.1\n").unwrap();
    run(
        dir,
        &[
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-days",
            "2",
            "-subj",
            "/CN=fm2cover test CA",
            "-keyout",
            "ca.key",
            "-out",
            "ca.crt",
        ],
    );
    run(
        dir,
        &[
            "req",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-subj",
            "/CN=127.0.0.1",
            "-keyout",
            "server.key",
            "-out",
            "server.csr",
        ],
    );
    run(
        dir,
        &[
            "x509",
            "-req",
            "-in",
            "server.csr",
            "-CA",
            "ca.crt",
            "-CAkey",
            "ca.key",
            "-CAcreateserial",
            "-days",
            "2",
            "-extfile",
            "ext.cnf",
            "-out",
            "server.crt",
        ],
    );
}

fn tls_server(password: &str) -> Option<TlsServer> {
    // Skips, or fails under CI=true, as the plain server does.
    drop(testing::server()?);
    if !found("openssl") {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "openssl is missing, and CI=true"
        );
        eprintln!("skipped: openssl is not installed");
        return None;
    }
    let dir = std::env::temp_dir().join(format!("fm2cover-rediss-{}", uuid::Uuid::new_v4()));
    std::fs::create_dir_all(&dir).unwrap();
    certificates(&dir);
    let port = testing::free_port();
    let child = Command::new("redis-server")
        .args([
            "--bind",
            "127.0.0.1",
            "--port",
            "0",
            "--tls-port",
            &port.to_string(),
        ])
        .args([
            "--tls-cert-file",
            "server.crt",
            "--tls-key-file",
            "server.key",
        ])
        .args(["--tls-ca-cert-file", "ca.crt", "--tls-auth-clients", "no"])
        .args([
            "--requirepass",
            password,
            "--save",
            "",
            "--appendonly",
            "no",
        ])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("redis-server starts");
    let server = TlsServer { child, port, dir };
    let deadline = Instant::now() + Duration::from_secs(10);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            Instant::now() < deadline,
            "redis-server (TLS) did not listen on {port}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    Some(server)
}

/// A job's round trip through a store on `url`.
fn round_trip(url: &str) {
    let store = testing::store(testing::settings(url, RETENTION));
    store.check().expect("the TLS server answers");
    let job = store
        .create(JobInput::plan(crate::examples::paper()))
        .unwrap();
    let got = store.get(job.id).unwrap().expect("the job is stored");
    assert_eq!(got.status, JobStatus::Queued);
    let claim = store
        .claim(Duration::from_secs(1))
        .unwrap()
        .expect("a claim");
    assert_eq!(claim.lease.id, job.id);
    assert!(store.delete(job.id).unwrap().is_some());
}

#[test]
fn rediss_with_insecure_round_trips_a_job() {
    let Some(server) = tls_server("s3cret-pw") else {
        return;
    };
    round_trip(&format!(
        "rediss://:s3cret-pw@127.0.0.1:{}/#insecure",
        server.port
    ));
}

#[test]
fn rediss_verifies_the_certificate() {
    let Some(server) = tls_server("s3cret-pw") else {
        return;
    };
    // Without #insecure, the test CA is not among the bundled roots: refused,
    // with the cause and without the password.
    let url = format!("rediss://:s3cret-pw@127.0.0.1:{}", server.port);
    let store = testing::store(testing::settings(&url, RETENTION));
    let StoreError::Unavailable(msg) = store.check().unwrap_err() else {
        panic!()
    };
    assert!(msg.contains("(TLS)") && !msg.contains("s3cret"), "{msg}");
    assert!(msg.to_lowercase().contains("certificate"), "{msg}");
    // Trusting the test CA, the certificate is verified and accepted.
    let ca = std::fs::read(server.dir.join("ca.crt")).unwrap();
    let certs = redis::TlsCertificates {
        client_tls: None,
        root_cert: Some(ca),
    };
    let client = redis::Client::build_with_tls(url.as_str(), certs).unwrap();
    let mut c = client
        .get_connection_with_timeout(Duration::from_secs(2))
        .unwrap();
    assert_eq!(redis::cmd("PING").query::<String>(&mut c).unwrap(), "PONG");
}

#[test]
fn plain_url_to_the_tls_port_fails_clearly() {
    let Some(server) = tls_server("s3cret-pw") else {
        return;
    };
    let url = format!("redis://:s3cret-pw@127.0.0.1:{}", server.port);
    let store = testing::store(testing::settings(&url, RETENTION));
    let StoreError::Unavailable(msg) = store.check().unwrap_err() else {
        panic!()
    };
    assert!(
        msg.starts_with(&format!("redis at 127.0.0.1:{}:", server.port)),
        "{msg}"
    );
    assert!(!msg.contains("s3cret"), "{msg}");
}
