//! Graceful shutdown: running jobs are cancelled cleanly, event streams end, the port is released; and the
//! same through `run` and a real SIGTERM in a child process.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use muplace_service::ServiceConfig;

use crate::client::{Server, events_signalling, get, post_toml, wait_job};
use crate::common::{LONG_JOB, LONG_SPEC};

fn submit_long(addr: SocketAddr) -> String {
    let r = post_toml(addr, LONG_JOB, LONG_SPEC);
    assert_eq!(r.status, 202, "{}", r.text());
    r.json()["id"].as_str().unwrap().to_owned()
}

#[test]
fn shutdown_cancels_jobs_ends_streams_and_releases_the_port() {
    let mut server = Server::start(ServiceConfig { workers: 1, ..ServiceConfig::default() });
    let a = server.addr;
    let running = submit_long(a);
    let queued = submit_long(a);
    wait_job(a, &running, Duration::from_secs(60), |v| v["status"] == "running");
    std::thread::scope(|s| {
        // Shut down once both streams are open: each has sent its first event.
        let (open_tx, open_rx) = std::sync::mpsc::channel();
        let open = open_tx.clone();
        let running_events = s.spawn(move || events_signalling(a, &format!("/v1/jobs/{running}/events"), Some(open)));
        let queued_events = s.spawn(move || events_signalling(a, &format!("/v1/jobs/{queued}/events"), Some(open_tx)));
        for _ in 0..2 {
            open_rx.recv_timeout(Duration::from_secs(60)).expect("an event stream did not open");
        }
        let took = server.shutdown(Duration::from_secs(30));
        eprintln!("graceful shutdown took {took:?}");
        let (_, evs) = running_events.join().unwrap();
        let last = evs.last().unwrap();
        assert_eq!(last.event, "end", "{evs:?}");
        assert_eq!(last.data["status"], "cancelled");
        assert_eq!(last.data["result"]["optimiser"]["converged"], false);
        let (_, evs) = queued_events.join().unwrap();
        let last = evs.last().unwrap();
        assert_eq!(last.data["status"], "cancelled");
        assert_eq!(last.data["error"]["error"], "shutting_down");
    });
    // The port is free again.
    let again = std::net::TcpListener::bind(a);
    assert!(again.is_ok(), "the port {a} was not released: {again:?}");
}

/// The child side of the SIGTERM test: runs only when the parent sets the variable.
#[test]
fn sigterm_child_entry() {
    if std::env::var_os("MUPLACE_SERVICE_TEST_CHILD").is_none() {
        return;
    }
    let addr: SocketAddr = "127.0.0.1:0".parse().unwrap();
    let code = match muplace_service::run(addr, ServiceConfig::default()) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("child: {e}");
            1
        }
    };
    std::process::exit(code);
}

#[cfg(unix)]
#[test]
fn sigterm_stops_run_gracefully() {
    let exe = std::env::current_exe().unwrap();
    let mut child = Command::new(exe)
        .args(["--exact", "shutdown::sigterm_child_entry", "--nocapture", "--test-threads=1"])
        .env("MUPLACE_SERVICE_TEST_CHILD", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let addr: SocketAddr = loop {
        line.clear();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "the child ended before listening");
        if let Some(rest) = line.trim().strip_prefix("muplace serve: listening on http://") {
            break rest.parse().unwrap();
        }
    };
    let id = submit_long(addr);
    wait_job(addr, &id, Duration::from_secs(60), |v| v["status"] == "running");
    assert_eq!(get(addr, "/healthz").json()["jobs"]["running"], 1);
    let status = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let start = Instant::now();
    let exit = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("the child did not stop within 30 s of SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut rest = String::new();
    let _ = std::io::Read::read_to_string(&mut stderr, &mut rest);
    assert!(exit.success(), "child exit {exit:?}; stderr: {rest}");
    assert!(rest.contains("SIGTERM, shutting down") && rest.contains("muplace serve: stopped"), "{rest}");
    eprintln!("SIGTERM to exit: {:?}", start.elapsed());
    assert!(std::net::TcpListener::bind(addr).is_ok(), "the port {addr} was not released");
}
