//! # muplace-py: the Python binding of muplace (`import muplace`)
//!
//! A thin pyo3 + numpy layer over the Rust library, built by maturin into the extension module
//! `muplace._muplace` (one abi3 wheel for CPython ≥ 3.9) and re-exported by the pure-Python package `muplace`.
//! Every number comes from the same code as the CLI, so results are identical to the last digit.
//!
//! ## Design
//! - `device`: `muplace.Device`, a PHANToM-family device (built-in or a spec's `[device]` table) with batch
//!   kinematics and manipulability on `(N, 3)` float64 arrays of any memory order and stride. Points are in the
//!   device's user frame (the `[device] origin` of its TOML; the kinematic frame for a built-in device).
//! - `spec`: `muplace.Spec`, a validated spec file, with `evaluate`, `optimise` and `samples`.
//! - `results`: the result objects. The parts of a result (`Placement`, `Mount`, `Part`, `Histogram`,
//!   `OptimiserInfo`, `Sensitivity`) are the reports of muplace-spec and muplace-geometry themselves, built with
//!   their `python` feature (`#[pyclass(get_all)]`: a field added there is an attribute at once). `Evaluation`
//!   and `Optimisation` keep the Rust report (`muplace_spec::EvaluationReport`, `OptimisationReport`) and what
//!   their sample arrays are made from; their attributes are the report's keys, installed at import from its
//!   serialisation. `to_dict()` is the report serialised by serde_json and parsed by Python's `json` module — the
//!   same text path as `muplace … --json`, so the dict equals `json.loads` of the CLI's output exactly.
//! - `calibrate`: `muplace.calibrate`, muplace-calibrate's fit on `(N, 3)` arrays, returning the report dict.
//! - `errors`: `muplace.MuplaceError` and its subclass `muplace.SpecError` (input faults, with the CLI's message
//!   and, where known, `file`, `line`, `column` and `key` attributes). Invalid arguments raise `ValueError`.
//! - Long calls run with the GIL released (`Python::detach`); `optimise` re-attaches between generations
//!   to call the progress callback and to check for Ctrl-C, which cancels the search and raises
//!   `KeyboardInterrupt`. Nothing unwraps: every failure becomes a Python exception.

mod arrays;
mod calibrate;
mod device;
mod errors;
mod results;
mod spec;
mod sweep;
mod sweep_store;

use pyo3::prelude::*;

/// The extension module `muplace._muplace`.
#[pymodule]
#[pyo3(name = "_muplace")]
fn muplace_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MuplaceError", py.get_type::<errors::MuplaceError>())?;
    let spec_error = py.get_type::<errors::SpecError>();
    for attribute in errors::SPEC_ERROR_ATTRIBUTES {
        spec_error.setattr(attribute, py.None())?;
    }
    m.add("SpecError", spec_error)?;
    m.add("CalibrationError", py.get_type::<errors::CalibrationError>())?;
    m.add_class::<device::Device>()?;
    m.add_class::<spec::Spec>()?;
    m.add_class::<results::Evaluation>()?;
    m.add_class::<results::Optimisation>()?;
    m.add_class::<muplace_spec::PlacementReport>()?;
    m.add_class::<muplace_spec::MountReport>()?;
    m.add_class::<muplace_spec::PartReport>()?;
    m.add_class::<muplace_spec::HistogramReport>()?;
    m.add_class::<muplace_spec::OptimiserReport>()?;
    m.add_class::<muplace_spec::SensitivityReport>()?;
    results::install_report_attributes(py)?;
    m.add_function(wrap_pyfunction!(device::builtin_devices, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::expand_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_sweep_case, m)?)?;
    m.add_class::<sweep_store::SweepStore>()?;
    m.add_function(wrap_pyfunction!(sweep_store::sweep_result_columns, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_store::sweep_journal_path, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::calibrate, m)?)?;
    Ok(())
}
