//! Sweeps (docs/sweeps.md): `expand_sweep` turns a sweep file into case dicts, `run_sweep_case` runs one case into
//! a row dict. Both call the same Rust code as `muplace sweep`, so the rows are the CLI's rows.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use muplace_spec::{Cell, Sweep, SweepCase, SweepRun};
use pyo3::exceptions::{PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::spec_error;

/// How often a running case re-attaches to Python to check for Ctrl-C.
const ATTACH_INTERVAL: Duration = Duration::from_millis(50);

pub(crate) fn cell_object(py: Python<'_>, cell: &Cell) -> PyResult<Py<PyAny>> {
    Ok(match cell {
        Cell::Null => py.None(),
        Cell::Int(v) => v.into_pyobject(py)?.into_any().unbind(),
        Cell::Float(v) => v.into_pyobject(py)?.into_any().unbind(),
        Cell::Bool(v) => v.into_pyobject(py)?.to_owned().into_any().unbind(),
        Cell::Text(v) => v.into_pyobject(py)?.into_any().unbind(),
    })
}

/// The cases of a sweep file's text as dicts: `case` (number from 0), `case_id`, `name`, `run`, `values` (the
/// varied keys, in column order, None where a case does not set one), `spec` (the case's spec TOML), `base_dir`
/// and `devices` (the names of its `[[device]]` entries; empty for one device). `base_dir` is the folder that a `base` path is relative to (default: the current folder).
#[pyfunction]
#[pyo3(signature = (text, base_dir = None, name = "<string>"))]
pub fn expand_sweep(py: Python<'_>, text: &str, base_dir: Option<PathBuf>, name: &str) -> PyResult<Vec<Py<PyDict>>> {
    let base = base_dir.unwrap_or_else(|| PathBuf::from("."));
    let sweep = py.detach(|| Sweep::from_toml(text, name, &base)).map_err(|e| spec_error(py, &e))?;
    sweep
        .cases
        .iter()
        .map(|case| {
            let values = PyDict::new(py);
            for (column, cell) in sweep.value_columns.iter().zip(&case.values) {
                values.set_item(&column.name, cell_object(py, cell)?)?;
            }
            let d = PyDict::new(py);
            d.set_item("case", case.index)?;
            d.set_item("case_id", &case.id)?;
            d.set_item("name", &case.name)?;
            d.set_item("run", case.run.name())?;
            d.set_item("values", values)?;
            d.set_item("spec", &case.spec_toml)?;
            d.set_item("base_dir", case.base_dir.display().to_string())?;
            d.set_item("devices", &case.devices)?;
            Ok(d.unbind())
        })
        .collect()
}

fn item<'py>(case: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    case.get_item(key)?.ok_or_else(|| {
        PyKeyError::new_err(format!("the case has no `{key}`: pass a dict from muplace.sweep_cases / expand_sweep"))
    })
}

/// Run one case of `expand_sweep` and return its row: `case`, `case_id`, the case's `values`, then the results
/// (`mu_v`, `reachable_fraction`, the placement, `feasible`, `evaluations`, `seconds`, ...), the columns of
/// `muplace sweep`'s table. The GIL is released while the case runs.
#[pyfunction]
pub fn run_sweep_case(py: Python<'_>, case: &Bound<'_, PyDict>) -> PyResult<Py<PyDict>> {
    let index: usize = item(case, "case")?.extract()?;
    let id: String = item(case, "case_id")?.extract()?;
    let name: String = item(case, "name")?.extract()?;
    let run: String = item(case, "run")?.extract()?;
    let run: SweepRun = run.parse().map_err(PyValueError::new_err)?;
    let spec_toml: String = item(case, "spec")?.extract()?;
    let base_dir: PathBuf = item(case, "base_dir")?.extract()?;
    let values = item(case, "values")?;
    let values = values.cast::<PyDict>().map_err(|_| PyTypeError::new_err("the case's `values` must be a dict"))?;
    // A case dict of an older muplace has no `devices`: a one-device case (a spec with several is refused by run).
    let devices: Vec<String> = match case.get_item("devices")? {
        Some(d) => d.extract()?,
        None => Vec::new(),
    };
    let sweep_case = SweepCase { index, id: id.clone(), name, run, values: Vec::new(), spec_toml, base_dir, devices };
    let cancel = Arc::new(AtomicBool::new(false));
    let mut failure: Option<PyErr> = None;
    let mut last_attach = Instant::now();
    let outcome = py.detach(|| {
        let mut observe = |_: usize| -> ControlFlow<()> {
            if last_attach.elapsed() < ATTACH_INTERVAL {
                return ControlFlow::Continue(());
            }
            last_attach = Instant::now();
            Python::attach(|py| match py.check_signals() {
                Ok(()) => ControlFlow::Continue(()),
                Err(e) => {
                    cancel.store(true, Ordering::SeqCst);
                    failure = Some(e);
                    ControlFlow::Break(())
                }
            })
        };
        sweep_case.run(Some(cancel.clone()), &mut observe)
    });
    if let Some(e) = failure {
        return Err(e);
    }
    let cells = outcome.map_err(|e| spec_error(py, &e))?;
    let row = PyDict::new(py);
    row.set_item("case", index)?;
    row.set_item("case_id", id)?;
    for (key, value) in values.iter() {
        row.set_item(key, value)?;
    }
    for (column, cell) in sweep_case.result_columns().iter().zip(&cells) {
        row.set_item(&column.name, cell_object(py, cell)?)?;
    }
    row.set_item(muplace_spec::ERROR_COLUMN, py.None())?;
    Ok(row.unbind())
}
