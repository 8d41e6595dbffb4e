//! Optimisation jobs: done with progress and events, cancelled, queue full, time limit, retention.

use std::time::Duration;

use muplace_service::ServiceConfig;

use crate::client::{Server, delete, events, get, is_terminal, post_toml, wait_job};
use crate::common::{EXAMPLES, LONG_JOB, LONG_SPEC, SHOULDER};

/// A small, quick optimisation: the cube of A1 at 5 mm with a small budget.
const QUICK: &str = "/v1/optimise?resolution=5&budget=300&seed=3";

fn submit(addr: std::net::SocketAddr, path: &str, toml: &str) -> String {
    let r = post_toml(addr, path, toml);
    assert_eq!(r.status, 202, "{}", r.text());
    let v = r.json();
    let id = v["id"].as_str().unwrap().to_owned();
    assert_eq!(r.header("location"), Some(format!("/v1/jobs/{id}").as_str()));
    assert!(matches!(v["status"].as_str(), Some("queued" | "running")), "{v}");
    id
}

#[test]
fn a_job_runs_to_done_with_progress_events_result_and_figure() {
    let server = Server::default();
    let a = server.addr;
    let id = submit(a, QUICK, EXAMPLES[1].1);
    let (r, evs) = events(a, &format!("/v1/jobs/{id}/events"));
    assert_eq!(r.status, 200);
    assert!(r.header("content-type").unwrap().starts_with("text/event-stream"));
    let last = evs.last().unwrap();
    assert_eq!(last.event, "end");
    assert_eq!(last.data["status"], "done", "{}", last.data);
    assert!(evs[..evs.len() - 1].iter().all(|e| e.event == "progress"));
    // Progress grows.
    let evals: Vec<u64> = evs.iter().map(|e| e.data["progress"]["evaluations"].as_u64().unwrap()).collect();
    assert!(evals.windows(2).all(|w| w[0] <= w[1]), "{evals:?}");
    let v = wait_job(a, &id, Duration::from_secs(120), is_terminal);
    assert_eq!(v["status"], "done");
    assert_eq!(v["error"], serde_json::Value::Null);
    let result = &v["result"];
    for key in ["mu_v", "placement", "feasible", "baseline", "optimiser", "sensitivity", "histogram"] {
        assert!(!result[key].is_null() || key == "baseline", "result lacks {key}: {result}");
    }
    assert_eq!(result["optimiser"]["seed"], 3);
    assert_eq!(result["resolution_mm"], 5.0);
    assert!(v["progress"]["evaluations"].as_u64().unwrap() > 0);
    assert!(result["mu_v"].as_f64().unwrap() >= result["baseline"]["mu_v"].as_f64().unwrap() - 1e-9);
    assert_eq!(last.data["result"], *result);
    // The list, the figure and a late event stream (one `end` at once).
    let list = get(a, "/v1/jobs").json();
    assert_eq!(list["jobs"][0]["id"], id.as_str());
    let fig = get(a, &format!("/v1/jobs/{id}/figure"));
    assert_eq!(fig.status, 200, "{}", fig.text());
    assert_eq!(&fig.body[..4], b"\x89PNG");
    let (_, late) = events(a, &format!("/v1/jobs/{id}/events"));
    assert_eq!(late.len(), 1);
    assert_eq!(late[0].event, "end");
    // A finished job cannot be cancelled.
    delete(a, &format!("/v1/jobs/{id}")).assert_error(409, "job_finished");
    server.assert_healthy();
}

#[test]
fn a_cancelled_job_ends_as_cancelled() {
    let server = Server::default();
    let a = server.addr;
    let id = submit(a, LONG_JOB, LONG_SPEC);
    wait_job(a, &id, Duration::from_secs(60), |v| {
        v["status"] == "running" && v["progress"]["evaluations"].as_u64() > Some(0)
    });
    let r = delete(a, &format!("/v1/jobs/{id}"));
    assert_eq!(r.status, 200, "{}", r.text());
    let v = wait_job(a, &id, Duration::from_secs(30), is_terminal);
    assert_eq!(v["status"], "cancelled", "{v}");
    assert_eq!(v["cancel_requested"], true);
    // The best placement so far is kept, marked as not converged.
    assert_eq!(v["result"]["optimiser"]["converged"], false);
    // Cancelling again is harmless; the events of a cancelled job end at once.
    assert_eq!(delete(a, &format!("/v1/jobs/{id}")).json()["status"], "cancelled");
    let (_, evs) = events(a, &format!("/v1/jobs/{id}/events"));
    assert_eq!(evs.last().unwrap().data["status"], "cancelled");
    get(a, "/v1/jobs/nosuchjob").assert_error(404, "not_found");
    delete(a, "/v1/jobs/nosuchjob").assert_error(404, "not_found");
    server.assert_healthy();
    assert_eq!(post_toml(a, "/v1/evaluate", SHOULDER).status, 200);
}

#[test]
fn a_full_queue_gives_429_and_frees_up() {
    let server = Server::start(ServiceConfig { workers: 1, max_queued_jobs: 2, ..ServiceConfig::default() });
    let a = server.addr;
    let running = submit(a, LONG_JOB, LONG_SPEC);
    wait_job(a, &running, Duration::from_secs(60), |v| v["status"] == "running");
    let q1 = submit(a, LONG_JOB, LONG_SPEC);
    let q2 = submit(a, LONG_JOB, LONG_SPEC);
    assert_eq!(get(a, &format!("/v1/jobs/{q1}")).json()["status"], "queued");
    let r = post_toml(a, LONG_JOB, LONG_SPEC);
    let d = r.assert_error(429, "queue_full");
    assert!(d.contains("2 jobs are waiting"), "{d}");
    assert_eq!(r.header("retry-after"), Some("5"));
    let health = get(a, "/healthz").json();
    assert_eq!(health["jobs"]["queued"], 2);
    assert_eq!(health["jobs"]["running"], 1);
    // Evaluations still answer while the queue is full.
    assert_eq!(post_toml(a, "/v1/evaluate", SHOULDER).status, 200);
    // A queued job cancelled ends at once and frees its place.
    let v = delete(a, &format!("/v1/jobs/{q2}")).json();
    assert_eq!(v["status"], "cancelled");
    assert_eq!(v["result"], serde_json::Value::Null);
    let q3 = submit(a, LONG_JOB, LONG_SPEC);
    for id in [&running, &q1, &q3] {
        delete(a, &format!("/v1/jobs/{id}"));
    }
    for id in [&running, &q1, &q3] {
        assert_eq!(wait_job(a, id, Duration::from_secs(30), is_terminal)["status"], "cancelled");
    }
    server.assert_healthy();
}

#[test]
fn a_job_past_the_time_limit_fails_with_its_best_so_far() {
    // A limit of 1 ns has passed by the end of the first generation on any machine: the stop is certain.
    let limit = Duration::from_nanos(1);
    let server = Server::start(ServiceConfig { job_time_limit: limit, ..ServiceConfig::default() });
    let a = server.addr;
    let id = submit(a, LONG_JOB, LONG_SPEC);
    let v = wait_job(a, &id, Duration::from_secs(60), is_terminal);
    assert_eq!(v["status"], "failed", "{v}");
    assert_eq!(v["error"]["error"], "time_limit");
    let limit_text = format!("time limit of {} s", limit.as_secs_f64());
    assert!(v["error"]["detail"].as_str().unwrap().contains(&limit_text), "{v}");
    assert_eq!(v["result"]["optimiser"]["converged"], false);
    assert!(v["result"]["mu_v"].is_number(), "the best so far is kept: {v}");
    server.assert_healthy();
}

#[test]
fn a_job_that_fails_on_its_spec_reports_why() {
    let server = Server::default();
    let a = server.addr;
    // Bounds beyond the device's reach: valid TOML, refused by the optimiser.
    let spec = "[[part]]\nshape = \"box\"\nsize = [50.0, 50.0, 50.0]\n[optimise]\nbounds = { x = [5000.0, 6000.0] }\n";
    let id = submit(a, "/v1/optimise?resolution=5", spec);
    let v = wait_job(a, &id, Duration::from_secs(60), is_terminal);
    assert_eq!(v["status"], "failed");
    assert_eq!(v["error"]["error"], "bad_spec");
    assert!(v["error"]["detail"].as_str().unwrap().contains("optimise.bounds.x"), "{v}");
    get(a, &format!("/v1/jobs/{id}/figure")).assert_error(409, "no_result");
    server.assert_healthy();
}

/// The janitor is wired to the store: with no retention a finished job goes at its next sweep. (The window itself
/// is tested without a clock in `jobs.rs`.)
#[test]
fn finished_jobs_are_forgotten_by_the_janitor() {
    let server = Server::start(ServiceConfig { job_retention: Duration::ZERO, ..ServiceConfig::default() });
    let a = server.addr;
    let id = submit(a, QUICK, EXAMPLES[1].1);
    wait_job(a, &id, Duration::from_secs(120), is_terminal);
    let start = std::time::Instant::now();
    while get(a, &format!("/v1/jobs/{id}")).status == 200 {
        assert!(start.elapsed() < Duration::from_secs(10), "the job was never forgotten");
        std::thread::sleep(Duration::from_millis(100));
    }
    get(a, &format!("/v1/jobs/{id}")).assert_error(404, "not_found");
    server.assert_healthy();
}

#[test]
fn at_most_max_retained_jobs_are_kept() {
    let server = Server::start(ServiceConfig { max_retained_jobs: 1, ..ServiceConfig::default() });
    let a = server.addr;
    let first = submit(a, LONG_JOB, LONG_SPEC);
    delete(a, &format!("/v1/jobs/{first}"));
    wait_job(a, &first, Duration::from_secs(30), is_terminal);
    let second = submit(a, LONG_JOB, LONG_SPEC);
    delete(a, &format!("/v1/jobs/{second}"));
    wait_job(a, &second, Duration::from_secs(30), is_terminal);
    let start = std::time::Instant::now();
    while get(a, &format!("/v1/jobs/{first}")).status == 200 {
        assert!(start.elapsed() < Duration::from_secs(10), "the older job was never dropped");
        std::thread::sleep(Duration::from_millis(100));
    }
    assert_eq!(get(a, &format!("/v1/jobs/{second}")).status, 200);
}

#[test]
fn a_compare_job_ranks_the_devices_it_is_given() {
    let server = Server::default();
    let a = server.addr;
    let sphere = "[[part]]\nshape = \"sphere\"\nradius = 15.0\n";
    let id = submit(a, "/v1/compare?devices=phantom-omni,novint-falcon&budget=300&resolution=5", sphere);
    let v = wait_job(a, &id, Duration::from_secs(300), is_terminal);
    assert_eq!(v["status"], "done", "{v}");
    let rows = v["result"]["devices"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["device"].as_str().unwrap()).collect();
    assert_eq!(rows.len(), 2, "{names:?}");
    assert!(names.contains(&"phantom-omni") && names.contains(&"novint-falcon"), "{names:?}");
    assert_eq!(rows[0]["rank"], 1);
    post_toml(a, "/v1/compare?devices=nope", sphere).assert_error(400, "bad_request");
    let listing = get(a, "/v1/devices").json();
    let listed: Vec<&str> =
        listing["devices"].as_array().unwrap().iter().map(|d| d["name"].as_str().unwrap()).collect();
    assert_eq!(listed, ["phantom-omni", "touch", "novint-falcon"]);
}
