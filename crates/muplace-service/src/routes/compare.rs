//! `POST /v1/compare`: a job that optimises the spec's EW on several devices and ranks them
//! (`Spec::compare`, the same as `muplace compare`).

use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::Response;
use muplace_spec::{OptimiseOverrides, Spec};

use super::{Shared, SpecRequest, pretty};
use crate::body;
use crate::error::{ApiError, ErrorBody, spec_error_kind};
use crate::jobs::{Job, JobKind, Status};

/// Queue a comparison: the spec in the body, `devices=a,b,...` (catalogue names; all when left out) and the
/// optimise query parameters (`seed`, `budget`, `resolution`, `index`, `unreachable`).
pub(crate) async fn submit(
    State(state): Shared,
    Query(mut query): Query<HashMap<String, String>>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    state.refuse_when_closing()?;
    let devices: Option<Vec<String>> =
        query.remove("devices").map(|d| d.split(',').map(|n| n.trim().to_owned()).filter(|n| !n.is_empty()).collect());
    // `devices=` with no name: said in the query's words here; the names themselves are checked below.
    if devices.as_ref().is_some_and(Vec::is_empty) {
        return Err(ApiError::bad_request(
            "query parameter `devices`: list at least one catalogue device (GET /v1/devices), or leave it out to \
             compare them all"
                .to_owned(),
        ));
    }
    let o = body::overrides(&query, true)?;
    let request = SpecRequest::new(&state, &headers, body)?;
    let cap = state.config.max_samples;
    let evaluate = o.evaluate;
    let spec = state.gate.run(move || request.spec(&evaluate, cap)).await?;
    // The names are muplace-spec's to check (the same check as `muplace compare --devices`).
    spec.compared_devices(devices.as_deref())
        .map_err(|e| ApiError::bad_request(format!("query parameter `devices`: {e}")))?;
    let overrides = o.optimise(Arc::new(AtomicBool::new(false)));
    let budget = spec.planned_comparison_evaluations(devices.as_deref(), &overrides)?;
    let job = state.jobs.submit(Arc::new(spec), overrides, budget, JobKind::Compare(devices))?;
    let mut response = pretty(StatusCode::ACCEPTED, &job.snapshot());
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/jobs/{}", job.id)) {
        response.headers_mut().insert(header::LOCATION, v);
    }
    Ok(response)
}

/// Run a comparison job on a worker thread: its result is the object of `muplace compare --json`.
pub(crate) fn run(job: &Job, spec: &Spec, devices: Option<&[String]>, overrides: &OptimiseOverrides) {
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| spec.compare(devices, overrides)));
    let failed = |error: &str, detail: String| Some(ErrorBody { error: error.to_owned(), detail });
    match outcome {
        Err(_) => job.finish(Status::Failed, None, failed("internal", "the comparison panicked".to_owned())),
        Ok(Err(e)) => job.finish(Status::Failed, None, failed(spec_error_kind(&e), e.to_string())),
        Ok(Ok(comparison)) => match serde_json::to_value(&comparison) {
            Ok(result) => {
                let cancelled = overrides.cancel.as_ref().is_some_and(|c| c.load(Ordering::SeqCst));
                job.finish(if cancelled { Status::Cancelled } else { Status::Done }, Some(result), None);
            }
            Err(e) => job.finish(Status::Failed, None, failed("internal", format!("cannot serialise the result: {e}"))),
        },
    }
}
