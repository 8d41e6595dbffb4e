//! The result objects: `Evaluation`, `Optimisation` and their parts.
//!
//! The parts are the reports of muplace-spec and muplace-geometry themselves, built with their `python`
//! feature: `Placement` is `muplace_spec::PlacementReport`, `Mount` is `MountReport`, `Part` and `Histogram`
//! are muplace-geometry's `PartEvaluation` and `Histogram`, `OptimiserInfo` is `OptimiserReport`, `Sensitivity`
//! is `SensitivityReport`, each a `#[pyclass(get_all)]`: a field added to one of them is an attribute at once.
//!
//! `Evaluation` and `Optimisation` keep the Rust report and what their sample arrays are computed from. Their
//! attributes are the keys of the report's serialisation ([`install_report_attributes`], at import): the
//! nested reports (`placement`, `mount`, `parts`, `histogram`, `baseline`, `optimiser`, `sensitivity`) are
//! getters returning the classes above; every other key is a property that reads the same value `to_dict()`
//! has, so that a field added to `EvaluationReport`, muplace-geometry's `Evaluation` or `OptimisationReport` is
//! an attribute without a change here. `to_dict()` serialises the report with serde_json, as `--json` does, and
//! parses the text with Python's `json` module, so it equals `json.loads` of the CLI's output exactly.

use std::sync::{Arc, OnceLock};

use muplace_geometry::Placement as GeometryPlacement;
pub(crate) use muplace_geometry::python::{quoted, to_python};
use muplace_spec::{
    EvaluateOverrides, EvaluationReport, HistogramReport, MountReport, OptimisationReport, OptimiserReport, PartReport,
    PlacementReport, SensitivityReport, Spec,
};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyCFunction, PyTuple};
use pyo3::{PyClass, PyTypeInfo};
use serde_json::Value;

use crate::arrays::{flags, freeze, matrix, vector};
use crate::errors::{internal, spec_error};

/// A report's serialisation, made on first use: the values of the attributes that are not nested reports.
#[derive(Default)]
struct Serialised(OnceLock<Value>);

impl Serialised {
    /// The value of `key` in the serialisation of `report`, as the Python object `to_dict()` has for it.
    fn field<'py>(&self, py: Python<'py>, report: &impl serde::Serialize, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let value = if let Some(value) = self.0.get() {
            value
        } else {
            let value = serde_json::to_value(report).map_err(internal)?;
            self.0.get_or_init(|| value)
        };
        to_python(py, value.get(key).unwrap_or(&Value::Null))
    }
}

/// Per-sample arrays of an evaluation, computed on first use.
struct SampleArrays {
    points: Py<PyArray2<f64>>,
    mu: Py<PyArray1<f64>>,
    reachable: Py<PyArray1<bool>>,
}

/// The evaluation of one placement: the object of `muplace evaluate --json` (docs/model.md#reports).
#[pyclass(frozen, subclass, module = "muplace._muplace")]
pub struct Evaluation {
    report: EvaluationReport,
    serialised: Serialised,
    spec: Arc<Spec>,
    placement: GeometryPlacement,
    overrides: EvaluateOverrides,
    samples: PyOnceLock<SampleArrays>,
}

impl Evaluation {
    /// The evaluation `report` of `placement` under `overrides` (whose placement is ignored).
    pub(crate) fn new(
        report: EvaluationReport,
        spec: Arc<Spec>,
        placement: GeometryPlacement,
        overrides: EvaluateOverrides,
    ) -> Self {
        let overrides = EvaluateOverrides { placement: None, ..overrides };
        Self { report, serialised: Serialised::default(), spec, placement, overrides, samples: PyOnceLock::new() }
    }

    fn sample_arrays(&self, py: Python<'_>) -> PyResult<&SampleArrays> {
        self.samples.get_or_try_init(py, || {
            let (spec, placement, overrides) = (&self.spec, self.placement, self.overrides);
            let computed = py.detach(|| {
                let placed = spec.placed(&overrides, placement)?;
                let (mu, reachable): (Vec<f64>, Vec<bool>) = placed.values().into_iter().unzip();
                Ok::<_, muplace_spec::SpecError>((placed.points(), mu, reachable))
            });
            let (points, mu, reachable) = computed.map_err(|e| spec_error(py, &e))?;
            let points = matrix(py, &points)?;
            let mu = vector(py, mu);
            let reachable = flags(py, reachable);
            for array in [points.as_any(), mu.as_any(), reachable.as_any()] {
                freeze(array)?;
            }
            Ok::<_, PyErr>(SampleArrays { points: points.unbind(), mu: mu.unbind(), reachable: reachable.unbind() })
        })
    }

    fn summary(&self) -> String {
        let r = &self.report;
        format!(
            "mu_v={:?}, mu_v_error={:?}, reachable_fraction={:?}, samples={}, index={}, unreachable={}, \
             resolution_mm={:?}, position_mm={:?}, quaternion_wxyz={:?}",
            r.mu_v,
            r.mu_v_error,
            r.reachable_fraction,
            r.samples,
            quoted(&r.index),
            quoted(&r.unreachable),
            r.resolution_mm,
            r.placement.position_mm,
            r.placement.quaternion_wxyz
        )
    }
}

#[pymethods]
impl Evaluation {
    /// Where the EW sits.
    #[getter]
    fn placement(&self) -> PlacementReport {
        self.report.placement.clone()
    }

    /// The placement seen from the EW: the device's mount.
    #[getter]
    fn mount(&self) -> MountReport {
        self.report.mount.clone()
    }

    /// Named sub-workspaces.
    #[getter]
    fn parts(&self) -> Vec<PartReport> {
        self.report.parts.clone()
    }

    /// Volume fractions by μ band.
    #[getter]
    fn histogram(&self) -> HistogramReport {
        self.report.histogram.clone()
    }

    /// The sample points at this placement, user frame, mm: (samples, 3), read-only.
    #[getter]
    fn sample_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(self.sample_arrays(py)?.points.bind(py).clone())
    }

    /// μ at each sample (banded when the spec sets `bands`), NaN where the chain cannot reach: (samples,).
    #[getter]
    fn sample_mu<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.sample_arrays(py)?.mu.bind(py).clone())
    }

    /// Whether each sample lies in the real workspace: (samples,) bool.
    #[getter]
    fn sample_reachable<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        Ok(self.sample_arrays(py)?.reachable.bind(py).clone())
    }

    /// The JSON object of `muplace evaluate --json`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.report)
    }

    fn __repr__(&self) -> String {
        format!("Evaluation({})", self.summary())
    }
}

/// The best placement found: the object of `muplace optimise --json`. An `Evaluation` of the best placement
/// (its attributes and sample arrays) plus `feasible`, `baseline`, `optimiser` and `sensitivity`.
#[pyclass(frozen, extends = Evaluation, module = "muplace._muplace")]
pub struct Optimisation {
    report: OptimisationReport,
    serialised: Serialised,
    baseline: Option<Py<Evaluation>>,
}

impl Optimisation {
    /// The result object of an optimisation, with its baseline evaluation.
    pub(crate) fn create(
        py: Python<'_>,
        report: OptimisationReport,
        spec: &Arc<Spec>,
        best: GeometryPlacement,
        overrides: EvaluateOverrides,
    ) -> PyResult<Py<Self>> {
        let baseline = match (&report.baseline, spec.placement) {
            (Some(b), Some(p)) => Some(Py::new(py, Evaluation::new(b.clone(), spec.clone(), p, overrides))?),
            _ => None,
        };
        let base = Evaluation::new(report.best.clone(), spec.clone(), best, overrides);
        let optimisation = Self { report, serialised: Serialised::default(), baseline };
        Py::new(py, PyClassInitializer::from(base).add_subclass(optimisation))
    }
}

#[pymethods]
impl Optimisation {
    /// The evaluation of the spec's own `[placement]`, or None.
    #[getter]
    fn baseline(&self, py: Python<'_>) -> Option<Py<Evaluation>> {
        self.baseline.as_ref().map(|b| b.clone_ref(py))
    }

    /// How the search ran.
    #[getter]
    fn optimiser(&self) -> OptimiserReport {
        self.report.optimiser.clone()
    }

    /// μ_v after ±5 mm and ±5° moves of the optimum.
    #[getter]
    fn sensitivity(&self) -> Vec<SensitivityReport> {
        self.report.sensitivity.clone()
    }

    /// The JSON object of `muplace optimise --json`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.report)
    }

    fn __repr__(slf: &Bound<'_, Self>) -> String {
        let r = &slf.get().report;
        format!(
            "Optimisation({}, feasible={}, evaluations={}, converged={})",
            slf.as_super().get().summary(),
            if r.feasible { "True" } else { "False" },
            r.optimiser.evaluations,
            if r.optimiser.converged { "True" } else { "False" }
        )
    }
}

/// The top-level keys of a report's serialisation (of its `Default` value: the keys do not depend on the values).
fn report_keys<T: Default + serde::Serialize>() -> PyResult<Vec<String>> {
    match serde_json::to_value(T::default()).map_err(internal)? {
        Value::Object(map) => Ok(map.keys().cloned().collect()),
        _ => Err(internal("a report that does not serialise to an object")),
    }
}

/// The docstrings of the key properties (`help(Evaluation)`), in the words of the report fields' own docs. A key
/// that is not here still becomes a property, with a docstring that names the key: a field added to a report
/// needs no entry to be an attribute.
const KEY_DOCS: &[(&str, &str)] = &[
    ("device", "The device's name (catalogue or custom)."),
    ("index", "The manipulability index's name."),
    ("unreachable", "The unreachable policy: `zero` or `exclude`."),
    ("resolution_mm", "The sample cell size, mm."),
    ("mu_v", "μ_v, the volume mean of μ over the EW."),
    ("mu_v_error", "The estimate of μ_v's discretisation error: |μ_v(h) − μ_v(2h)|."),
    (
        "map_boundary_fraction",
        "The fraction of the EW's volume whose reachability a sampled map decides near its reach boundary (0 for a \
         device in closed form).",
    ),
    ("reachable_fraction", "The reachable volume over the EW's volume."),
    ("volume_mm3", "The volume of the sampled EW, mm³."),
    ("samples", "The number of samples."),
    ("mu_min", "The lowest μ over the EW."),
    ("mu_p05", "The 5th percentile of μ over the EW."),
    ("mu_p50", "The median μ over the EW."),
    ("feasible", "Whether the best placement meets `min_reachable` (and the tilt limit)."),
];

/// The docstring of the key property `key`.
fn key_doc(key: &str) -> String {
    KEY_DOCS.iter().find(|(k, _)| *k == key).map_or_else(
        || format!("The report's `{key}`, as `to_dict()[\"{key}\"]` (docs/model.md#reports)."),
        |(_, doc)| format!("{doc} As `to_dict()[\"{key}\"]`."),
    )
}

/// A read-only property on class `C` for each top-level key of the report `R` that the class does not have yet
/// (neither a getter of its own nor an inherited attribute): `read(object, key)` gives its value.
fn add_key_properties<C: PyClass + PyTypeInfo, R: Default + serde::Serialize>(
    py: Python<'_>,
    read: fn(&Bound<'_, C>, &str) -> PyResult<Py<PyAny>>,
) -> PyResult<()> {
    let class = C::type_object(py);
    let property = py.import("builtins")?.getattr("property")?;
    for key in report_keys::<R>()? {
        if class.hasattr(key.as_str())? {
            continue;
        }
        let name = key.clone();
        let getter = PyCFunction::new_closure(py, None, None, move |args: &Bound<'_, PyTuple>, _kwargs| {
            let object = args.get_item(0)?;
            read(object.cast::<C>()?, &name)
        })?;
        let none = py.None();
        class.setattr(key.as_str(), property.call1((getter, &none, &none, key_doc(&key)))?)?;
    }
    Ok(())
}

/// The report keys of `Evaluation` and `Optimisation` that are not nested reports, as read-only properties that
/// read the report's serialisation: a field added to a report is an attribute without a getter written here.
pub(crate) fn install_report_attributes(py: Python<'_>) -> PyResult<()> {
    add_key_properties::<Evaluation, EvaluationReport>(py, |object, key| {
        let evaluation = object.get();
        Ok(evaluation.serialised.field(object.py(), &evaluation.report, key)?.unbind())
    })?;
    add_key_properties::<Optimisation, OptimisationReport>(py, |object, key| {
        let optimisation = object.get();
        Ok(optimisation.serialised.field(object.py(), &optimisation.report, key)?.unbind())
    })
}
