//! `muplace.Spec`: a validated spec file, evaluated and optimised as the CLI does.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use muplace_geometry::Unreachable;
use muplace_spec::options;
use muplace_spec::{EvaluateOverrides, GenerationRecord, OptimiseOverrides, PlacementReport};
use numpy::PyArray2;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::arrays::matrix;
use crate::device::{Device, parse_index};
use crate::errors::{argument, spec_error};
use crate::results::{Evaluation, Optimisation, quoted};

/// How often `optimise` re-attaches to Python between generations, to call `progress` and check for Ctrl-C.
const ATTACH_INTERVAL: Duration = Duration::from_millis(50);

fn parse_unreachable(name: &str) -> PyResult<Unreachable> {
    name.parse().map_err(|e: muplace_geometry::GeometryError| PyValueError::new_err(e.to_string()))
}

/// Run `search` without the GIL, handing it an observer of `(evaluations, best_objective)` that calls
/// `progress` between generations (after the first, at most every [`ATTACH_INTERVAL`]) and checks for Ctrl-C; an
/// exception in `progress` (or Ctrl-C) sets `cancel`, stops the search and is returned.
fn with_progress<T: Send>(
    py: Python<'_>,
    progress: Option<&Py<PyAny>>,
    cancel: &AtomicBool,
    search: impl FnOnce(&mut dyn FnMut(usize, f64) -> ControlFlow<()>) -> Result<T, muplace_spec::SpecError> + Send,
) -> PyResult<T> {
    let mut failure: Option<PyErr> = None;
    let mut last_attach: Option<Instant> = None;
    let outcome = py.detach(|| {
        let mut observe = |evaluations: usize, best_objective: f64| -> ControlFlow<()> {
            // Generations take well under a millisecond, and attaching waits for any other busy Python thread to
            // yield the GIL (up to its switch interval, 5 ms): re-attach after the first generation only once per
            // ATTACH_INTERVAL.
            if last_attach.is_some_and(|t| t.elapsed() < ATTACH_INTERVAL) {
                return ControlFlow::Continue(());
            }
            last_attach = Some(Instant::now());
            Python::attach(|py| {
                let step = py.check_signals().and_then(|()| match progress {
                    Some(callback) => callback.call1(py, (evaluations, best_objective)).map(drop),
                    None => Ok(()),
                });
                match step {
                    Ok(()) => ControlFlow::Continue(()),
                    Err(e) => {
                        cancel.store(true, Ordering::SeqCst);
                        failure = Some(e);
                        ControlFlow::Break(())
                    }
                }
            })
        };
        search(&mut observe)
    });
    if let Some(e) = failure {
        return Err(e);
    }
    outcome.map_err(|e| spec_error(py, &e))
}

/// A spec file (docs/spec-format.md), parsed and validated: an effective workspace, a device and settings.
#[pyclass(frozen, module = "muplace._muplace")]
pub struct Spec {
    inner: Arc<muplace_spec::Spec>,
}

impl Spec {
    /// The overrides of an `optimise` call (one device or several), the progress callback checked, and the flag
    /// that cancels the search.
    fn optimise_overrides(
        &self,
        seed: Option<u64>,
        budget: Option<u64>,
        resolution: Option<f64>,
        progress: Option<&Bound<'_, PyAny>>,
        unreachable: Option<&str>,
        index: Option<&str>,
    ) -> PyResult<(OptimiseOverrides, Option<Py<PyAny>>, Arc<AtomicBool>)> {
        if progress.is_some_and(|callback| !callback.is_callable()) {
            return Err(PyTypeError::new_err("`progress` must be callable(evaluations, best_objective) or None"));
        }
        let budget = budget.map(|b| argument(options::budget(i128::from(b)))).transpose()?;
        let progress = progress.map(|callback| callback.clone().unbind());
        let evaluate = self.overrides(None, None, resolution, unreachable, index)?;
        let cancel = Arc::new(AtomicBool::new(false));
        Ok((OptimiseOverrides { evaluate, seed, budget, cancel: Some(cancel.clone()) }, progress, cancel))
    }

    /// The overrides of one call, the placement from `position` / `quaternion_wxyz` over the spec's own.
    fn overrides(
        &self,
        position: Option<[f64; 3]>,
        quaternion_wxyz: Option<[f64; 4]>,
        resolution: Option<f64>,
        unreachable: Option<&str>,
        index: Option<&str>,
    ) -> PyResult<EvaluateOverrides> {
        let placement = argument(self.inner.placement_override(position, quaternion_wxyz))?;
        Ok(EvaluateOverrides {
            resolution_mm: resolution.map(|r| argument(options::resolution_mm(r))).transpose()?,
            unreachable: unreachable.map(parse_unreachable).transpose()?,
            index: index.map(parse_index).transpose()?,
            placement,
        })
    }
}

#[pymethods]
impl Spec {
    /// Read and validate a spec file (mesh paths are relative to its folder).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let spec = py.detach(move || muplace_spec::Spec::from_file(&path)).map_err(|e| spec_error(py, &e))?;
        Ok(Self { inner: Arc::new(spec) })
    }

    /// Parse and validate spec text. `base_dir` is the folder mesh paths are relative to (default: the current
    /// folder); `name` names the text in messages.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir = None, name = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, base_dir: Option<PathBuf>, name: &str) -> PyResult<Self> {
        let base = base_dir.unwrap_or_else(|| PathBuf::from("."));
        let spec = py.detach(|| muplace_spec::Spec::from_toml(text, name, &base)).map_err(|e| spec_error(py, &e))?;
        Ok(Self { inner: Arc::new(spec) })
    }

    /// The file's name, as used in messages.
    #[getter]
    fn file(&self) -> &str {
        &self.inner.file
    }

    /// The spec's device, in the spec's user frame.
    #[getter]
    fn device(&self) -> Device {
        Device { inner: self.inner.device.clone(), frame: self.inner.frame }
    }

    /// The spec's own `[placement]`, or None.
    #[getter]
    fn placement(&self) -> Option<PlacementReport> {
        self.inner.placement.as_ref().map(PlacementReport::from)
    }

    /// `[evaluate] index`.
    #[getter]
    fn index(&self) -> &'static str {
        self.inner.evaluate.index.name()
    }

    /// `[evaluate] resolution`, mm.
    #[getter]
    fn resolution_mm(&self) -> f64 {
        self.inner.evaluate.resolution_mm
    }

    /// `[evaluate] unreachable`.
    #[getter]
    fn unreachable(&self) -> &'static str {
        self.inner.evaluate.unreachable.name()
    }

    /// `[evaluate] bands` (0: continuous).
    #[getter]
    fn bands(&self) -> u32 {
        self.inner.evaluate.bands
    }

    /// The source text.
    #[getter]
    fn source(&self) -> &str {
        &self.inner.source
    }

    /// Evaluate a placement, as `muplace evaluate` does. `position` (mm, user frame) and `quaternion_wxyz`
    /// override the spec's `[placement]` (a missing part is taken from it; identity rotation without one).
    #[pyo3(signature = (position = None, quaternion_wxyz = None, resolution = None, unreachable = None, index = None))]
    fn evaluate(
        &self,
        py: Python<'_>,
        position: Option<[f64; 3]>,
        quaternion_wxyz: Option<[f64; 4]>,
        resolution: Option<f64>,
        unreachable: Option<&str>,
        index: Option<&str>,
    ) -> PyResult<Evaluation> {
        let overrides = self.overrides(position, quaternion_wxyz, resolution, unreachable, index)?;
        let spec = &self.inner;
        let report = py.detach(|| spec.evaluate(&overrides)).map_err(|e| spec_error(py, &e))?;
        let placement =
            overrides.placement.or(spec.placement).ok_or_else(|| crate::errors::internal("no placement"))?;
        Ok(Evaluation::new(report, spec.clone(), placement, overrides))
    }

    /// Optimise the placement, as `muplace optimise` does. `progress(evaluations, best_objective)` is called
    /// between generations (after the first, at most every 50 ms); an exception in it (or Ctrl-C) stops the
    /// search and propagates.
    #[pyo3(signature = (seed = None, budget = None, resolution = None, progress = None, unreachable = None, index = None))]
    #[expect(clippy::too_many_arguments, reason = "one Python keyword argument each, as the signature lists them")]
    fn optimise(
        &self,
        py: Python<'_>,
        seed: Option<u64>,
        budget: Option<u64>,
        resolution: Option<f64>,
        progress: Option<&Bound<'_, PyAny>>,
        unreachable: Option<&str>,
        index: Option<&str>,
    ) -> PyResult<Py<Optimisation>> {
        let (overrides, progress, cancel) =
            self.optimise_overrides(seed, budget, resolution, progress, unreachable, index)?;
        let evaluate = overrides.evaluate;
        let spec = &self.inner;
        let optimised = with_progress(py, progress.as_ref(), &cancel, |observe| {
            spec.optimise(&overrides, &mut |record: &GenerationRecord| {
                observe(record.evaluations, record.best_objective)
            })
        })?;
        Optimisation::create(py, optimised.report, spec, optimised.placement, evaluate)
    }

    /// Evaluate a spec with several devices (`[[device]]` entries) at its own mounts, as `muplace evaluate`
    /// does: the object of its `--json` (per device and combined) as a dict.
    #[pyo3(signature = (resolution = None, unreachable = None, index = None))]
    fn evaluate_devices<'py>(
        &self,
        py: Python<'py>,
        resolution: Option<f64>,
        unreachable: Option<&str>,
        index: Option<&str>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let overrides = self.overrides(None, None, resolution, unreachable, index)?;
        let spec = &self.inner;
        let report = py.detach(|| spec.evaluate_devices(&overrides)).map_err(|e| spec_error(py, &e))?;
        crate::results::to_python(py, &report)
    }

    /// Optimise every device's mount of a spec with several devices together, as `muplace optimise` does: the
    /// object of its `--json` (per device and combined, baseline, optimiser, sensitivity) as a dict.
    /// `progress(evaluations, best_objective)` as for `optimise`.
    #[pyo3(signature = (seed = None, budget = None, resolution = None, progress = None, unreachable = None, index = None))]
    #[expect(clippy::too_many_arguments, reason = "one Python keyword argument each, as the signature lists them")]
    fn optimise_devices<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
        budget: Option<u64>,
        resolution: Option<f64>,
        progress: Option<&Bound<'_, PyAny>>,
        unreachable: Option<&str>,
        index: Option<&str>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (overrides, progress, cancel) =
            self.optimise_overrides(seed, budget, resolution, progress, unreachable, index)?;
        let spec = &self.inner;
        let optimised = with_progress(py, progress.as_ref(), &cancel, |observe| {
            spec.optimise_devices(&overrides, &mut |record| observe(record.evaluations, record.best_objective))
        })?;
        crate::results::to_python(py, &optimised.report)
    }

    /// Optimise the EW on each of `devices` (catalogue names; every catalogue device when None), in parallel,
    /// and rank them by μ_v: the object of `muplace compare --json` as a dict. Releases the GIL.
    #[pyo3(signature = (devices = None, seed = None, budget = None, resolution = None))]
    #[expect(clippy::needless_pass_by_value, reason = "pyo3 extracts a Python list into an owned Vec")]
    fn compare<'py>(
        &self,
        py: Python<'py>,
        devices: Option<Vec<String>>,
        seed: Option<u64>,
        budget: Option<u64>,
        resolution: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (overrides, _, _) = self.optimise_overrides(seed, budget, resolution, None, None, None)?;
        let spec = &self.inner;
        let comparison = py.detach(|| spec.compare(devices.as_deref(), &overrides)).map_err(|e| spec_error(py, &e))?;
        crate::results::to_python(py, &comparison)
    }

    /// The EW's sample points at `resolution` (default: the spec's), relative to the CG, EW axes, mm: (N, 3).
    #[pyo3(signature = (resolution = None))]
    fn samples<'py>(&self, py: Python<'py>, resolution: Option<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let spec = &self.inner;
        let resolution = argument(options::resolution_mm(resolution.unwrap_or(spec.evaluate.resolution_mm)))?;
        let points =
            py.detach(|| spec.sample(resolution).map(|s| s.relative_points())).map_err(|e| spec_error(py, &e))?;
        matrix(py, &points)
    }

    fn __repr__(&self) -> String {
        format!(
            "Spec(file={}, device={}, parts={}, placement={})",
            quoted(&self.inner.file),
            quoted(muplace_core::Device::name(self.inner.device.as_ref())),
            self.inner.workspace.parts().len(),
            if self.inner.placement.is_some() { "yes" } else { "None" }
        )
    }
}
