//! # muplace-service: the HTTP interface (docs/service.md)
//!
//! `muplace serve --addr 127.0.0.1:8080` runs this crate. It only converts: every spec is parsed, validated,
//! evaluated and optimised by muplace-spec, exactly as the CLI does it, so `POST /v1/evaluate` answers with the
//! same object as `muplace evaluate --json`, byte for byte.
//!
//! | endpoint | answer |
//! |---|---|
//! | `GET /` | the web page (plain HTML, `/app.js` and `/app.css`, no build step) |
//! | `GET /healthz` | `{status, version, jobs: {queued, running, retained}}` |
//! | `GET /v1/openapi.json` | the OpenAPI 3.1 document of all of this |
//! | `GET /v1/devices` | `{devices: [..]}`, the object of `muplace devices --json` |
//! | `GET /v1/examples` | the paper's example specs, `{name: toml}` |
//! | `POST /v1/evaluate` | the `evaluate --json` object |
//! | `POST /v1/figure` | the placement figure (PNG) of the spec's placement |
//! | `POST /v1/optimise` | `202 {id, status, ..}`: a job on the bounded worker pool |
//! | `GET /v1/jobs` | `{jobs: [{id, status, progress}]}`, newest first |
//! | `GET /v1/jobs/{id}` | `{id, status, progress, result, error}` |
//! | `GET /v1/jobs/{id}/events` | server-sent events: `progress` while it runs, then one `end` |
//! | `GET /v1/jobs/{id}/figure` | the placement figure of the job's best placement |
//! | `DELETE /v1/jobs/{id}` | cancels the job |
//!
//! Spec bodies are TOML (`application/toml`) or the same structure as JSON (`application/json`). Every error
//! is `4xx`/`5xx {error, detail}` with the CLI's message as `detail`. CPU work never runs on the async runtime:
//! evaluations run on tokio's blocking pool behind a semaphore, optimisations on a fixed pool of worker
//! threads fed by a bounded queue.
//!
//! Every response carries a Content-Security-Policy ([`CONTENT_SECURITY_POLICY`]: the page's script and style are
//! separate assets, no inline script) and `X-Content-Type-Options: nosniff`. The service binds loopback
//! addresses freely; any other address needs a [`ServiceConfig::token`], which every `/v1/` request must then
//! carry as `Authorization: Bearer TOKEN` (compared in constant time; `401 unauthorized` otherwise).
//!
//! Specs from the network must not read the server's files: parts with `shape = "mesh"` or
//! `shape = "trajectory"` and serial devices with `urdf` (which name a file; found by
//! `muplace_spec::file_references`) are refused with `400 {error: "file_not_allowed"}`.

mod access;
mod body;
mod config;
mod devices;
mod error;
mod figure;
mod gate;
mod jobs;
mod page;
mod routes;

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;

pub use access::CONTENT_SECURITY_POLICY;
pub use config::{AccessToken, ServiceConfig};
pub use error::ServiceError;

/// The OpenAPI 3.1 document served at `GET /v1/openapi.json`.
pub const OPENAPI_JSON: &str = include_str!("../assets/openapi.json");

/// Serve the API on `listener` until `shutdown` completes, then shut down gracefully: new requests are refused,
/// queued jobs end as `cancelled`, running jobs are cancelled (they stop at their next generation), event
/// streams end, open connections are drained and the worker threads are joined. The listener is dropped
/// (the port released) before this returns.
///
/// # Errors
/// [`ServiceError::Config`] for an invalid configuration or a non-loopback listener without a token
/// ([`ServiceConfig::check_bind`]), [`ServiceError::Io`] when serving fails.
pub async fn serve(
    listener: tokio::net::TcpListener,
    config: ServiceConfig,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServiceError> {
    config.validate()?;
    let local = listener
        .local_addr()
        .map_err(|e| ServiceError::Io { what: "reading the bound address".to_owned(), source: e })?;
    config.check_bind(&local)?;
    let state = Arc::new(routes::AppState::new(config));
    let app = routes::router(state.clone());
    let janitor = tokio::spawn(jobs::janitor(state.jobs.clone()));
    let closing = state.clone();
    let served = axum::serve(listener, app)
        .with_graceful_shutdown(async move {
            shutdown.await;
            closing.begin_shutdown();
        })
        .await;
    // Also when serving failed: stop the jobs and join the workers before returning.
    state.begin_shutdown();
    janitor.abort();
    let jobs = state.jobs.clone();
    let joined = tokio::task::spawn_blocking(move || jobs.join_workers()).await;
    served.map_err(|e| ServiceError::Io { what: "serving HTTP".to_owned(), source: e })?;
    joined.map_err(|e| ServiceError::Runtime(format!("a worker thread could not be joined: {e}")))?;
    Ok(())
}

/// Bind `addr`, serve until SIGTERM or Ctrl-C (SIGINT), then shut down gracefully as [`serve`] does. Builds its
/// own multi-threaded tokio runtime; prints `muplace serve: listening on http://ADDR` (the bound address, also
/// for port 0) and a line at shutdown on stderr.
///
/// # Errors
/// [`ServiceError::Io`] when the address cannot be bound or serving fails, [`ServiceError::Config`] for an
/// invalid configuration or a non-loopback address without a token, [`ServiceError::Runtime`] when the runtime or the signal handlers cannot be set up.
pub fn run(addr: SocketAddr, config: ServiceConfig) -> Result<(), ServiceError> {
    config.validate()?;
    config.check_bind(&addr)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("muplace-serve")
        .build()
        .map_err(|e| ServiceError::Runtime(format!("cannot start the async runtime: {e}")))?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|e| ServiceError::Io { what: format!("binding {addr}"), source: e })?;
        let local = listener
            .local_addr()
            .map_err(|e| ServiceError::Io { what: format!("reading the bound address of {addr}"), source: e })?;
        let signal = shutdown_signal()?;
        eprintln!("muplace serve: listening on http://{local}");
        let result = serve(listener, config, signal).await;
        eprintln!("muplace serve: stopped");
        result
    })
}

/// A future that completes at the first SIGTERM or SIGINT (Ctrl-C).
fn shutdown_signal() -> Result<impl Future<Output = ()> + Send + 'static, ServiceError> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let mut term = signal(SignalKind::terminate())
            .map_err(|e| ServiceError::Runtime(format!("cannot listen for SIGTERM: {e}")))?;
        let mut int = signal(SignalKind::interrupt())
            .map_err(|e| ServiceError::Runtime(format!("cannot listen for SIGINT: {e}")))?;
        Ok(async move {
            tokio::select! {
                _ = term.recv() => eprintln!("muplace serve: SIGTERM, shutting down"),
                _ = int.recv() => eprintln!("muplace serve: SIGINT, shutting down"),
            }
        })
    }
    #[cfg(not(unix))]
    {
        Ok(async move {
            let _ = tokio::signal::ctrl_c().await;
            eprintln!("muplace serve: Ctrl-C, shutting down");
        })
    }
}
