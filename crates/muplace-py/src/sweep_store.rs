//! `muplace._muplace.SweepStore`: the library's sweep store (`muplace_spec::SweepStore`) for Python's executors.
//! The journal, the resume and the table are the CLI's own code, so any executor resumes any other's output.

use std::collections::HashMap;
use std::path::PathBuf;

use muplace_spec::{Cell, ColumnKind, Sweep, SweepRun, SweepStore as Store, result_columns};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use crate::errors::spec_error;
use crate::sweep::cell_object;

/// A sweep's stored rows in `out` (a `.parquet`, `.pq` or `.csv` table and its journal `out.journal.jsonl`).
#[pyclass(module = "muplace._muplace")]
pub struct SweepStore {
    sweep: Sweep,
    store: Store,
    by_id: HashMap<String, usize>,
}

/// A Python value as a cell of `kind`: None is null (a NaN float for a float column), else by its type.
fn cell_of(kind: ColumnKind, value: &Bound<'_, PyAny>, column: &str) -> PyResult<Cell> {
    let wrong = || PyValueError::new_err(format!("column `{column}`: {value} is not a {kind:?} value"));
    if value.is_none() {
        return Ok(if kind == ColumnKind::Float { Cell::Float(f64::NAN) } else { Cell::Null });
    }
    Ok(match kind {
        ColumnKind::Bool if value.is_instance_of::<PyBool>() => Cell::Bool(value.extract()?),
        ColumnKind::Int if value.is_instance_of::<PyInt>() && !value.is_instance_of::<PyBool>() => {
            Cell::Int(value.extract()?)
        }
        ColumnKind::Float if value.is_instance_of::<PyFloat>() || value.is_instance_of::<PyInt>() => {
            Cell::Float(value.extract()?)
        }
        ColumnKind::Text if value.is_instance_of::<PyString>() => Cell::Text(value.extract()?),
        _ => return Err(wrong()),
    })
}

impl SweepStore {
    fn case_of(&self, case_id: &str) -> PyResult<usize> {
        self.by_id.get(case_id).copied().ok_or_else(|| {
            PyKeyError::new_err(format!(
                "case_id `{case_id}` is no case of this sweep; pass a row of this sweep's cases"
            ))
        })
    }

    fn row_dict(&self, py: Python<'_>, row: &[Cell]) -> PyResult<Py<PyDict>> {
        let d = PyDict::new(py);
        for (column, cell) in self.store.columns().iter().zip(row) {
            d.set_item(&column.name, cell_object(py, cell)?)?;
        }
        Ok(d.unbind())
    }

    fn table(&self, py: Python<'_>, rows: &[Vec<Cell>]) -> PyResult<Py<PyDict>> {
        let d = PyDict::new(py);
        for (k, column) in self.store.columns().iter().enumerate() {
            let values =
                rows.iter().map(|r| cell_object(py, r.get(k).unwrap_or(&Cell::Null))).collect::<PyResult<Vec<_>>>()?;
            d.set_item(&column.name, values)?;
        }
        Ok(d.unbind())
    }
}

#[pymethods]
impl SweepStore {
    /// Open the output `out` of the sweep text `text` (`base_dir` as in `expand_sweep`): read the table and its
    /// journal and keep the finished rows of the sweep's cases.
    #[new]
    #[expect(clippy::needless_pass_by_value, reason = "pyo3 extracts the arguments by value")]
    #[pyo3(signature = (text, out, base_dir = None, name = "<string>"))]
    fn new(py: Python<'_>, text: &str, out: PathBuf, base_dir: Option<PathBuf>, name: &str) -> PyResult<Self> {
        let base = base_dir.unwrap_or_else(|| PathBuf::from("."));
        let (sweep, store) = py
            .detach(|| {
                let sweep = Sweep::from_toml(text, name, &base)?;
                let store = Store::open(&sweep, &out)?;
                Ok((sweep, store))
            })
            .map_err(|e| spec_error(py, &e))?;
        let by_id = sweep.cases.iter().enumerate().map(|(i, c)| (c.id.clone(), i)).collect();
        Ok(Self { sweep, store, by_id })
    }

    /// The table's path.
    #[getter]
    fn out(&self) -> String {
        self.store.out().display().to_string()
    }

    /// The journal's path.
    #[getter]
    fn journal(&self) -> String {
        self.store.journal().display().to_string()
    }

    /// `"parquet"` or `"csv"`.
    #[getter]
    fn format(&self) -> &'static str {
        self.store.format().name()
    }

    /// The table's column names.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.store.columns().iter().map(|c| c.name.clone()).collect()
    }

    /// The sweep's number of cases.
    #[getter]
    fn total(&self) -> usize {
        self.sweep.cases.len()
    }

    /// Rows found finished when the store was opened, and kept.
    #[getter]
    fn reused(&self) -> usize {
        self.store.reused()
    }

    /// Failed rows found when the store was opened: their cases run again.
    #[getter]
    fn retried(&self) -> usize {
        self.store.retried()
    }

    /// Unreadable (torn) journal lines, ignored.
    #[getter]
    fn torn(&self) -> usize {
        self.store.torn()
    }

    /// Stored rows of cases no longer in the sweep, dropped.
    #[getter]
    fn stale(&self) -> usize {
        self.store.stale()
    }

    /// Cases recorded as run since the store was opened.
    #[getter]
    fn computed(&self) -> usize {
        self.store.computed()
    }

    /// Cases recorded as failed since the store was opened.
    #[getter]
    fn failed(&self) -> usize {
        self.store.failed()
    }

    /// Whether the case with `case_id` has a row (finished or failed since the store was opened).
    fn has(&self, case_id: &str) -> PyResult<bool> {
        let i = self.case_of(case_id)?;
        Ok(self.store.has(&self.sweep.cases[i]))
    }

    /// Record a row of `run_sweep_case` (its `error` None) in the journal at once; a row whose `error` is text
    /// records a failed case.
    fn record(&mut self, row: &Bound<'_, PyDict>) -> PyResult<()> {
        let py = row.py();
        let id: String =
            row.get_item("case_id")?.ok_or_else(|| PyKeyError::new_err("the row has no `case_id`"))?.extract()?;
        let i = self.case_of(&id)?;
        let case = &self.sweep.cases[i];
        let error = row.get_item(muplace_spec::ERROR_COLUMN)?.filter(|e| !e.is_none());
        let outcome = match error {
            Some(e) => Err(e.str()?.to_string()),
            None => Ok(case
                .result_columns()
                .iter()
                .map(|c| {
                    let value = row.get_item(&c.name)?.ok_or_else(|| {
                        PyKeyError::new_err(format!("the row has no `{}`: pass a row of run_sweep_case", c.name))
                    })?;
                    cell_of(c.kind, &value, &c.name)
                })
                .collect::<PyResult<Vec<_>>>()?),
        };
        self.store.record(case, outcome).map_err(|e| spec_error(py, &e))?;
        Ok(())
    }

    /// Record the case with `case_id` as failed with `message`; returns its row (results None, `error` set).
    fn record_error(&mut self, py: Python<'_>, case_id: &str, message: &str) -> PyResult<Py<PyDict>> {
        let i = self.case_of(case_id)?;
        let row = self.store.record(&self.sweep.cases[i], Err(message.to_owned())).map_err(|e| spec_error(py, &e))?;
        self.row_dict(py, &row)
    }

    /// The rows recorded so far (reused, run, failed), as a dict of column lists in case order.
    fn rows(&self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        self.table(py, &self.store.rows(&self.sweep))
    }

    /// Write the table (every case must have a row) atomically, remove the journal, and return the table as a
    /// dict of column lists. Raises `muplace.SpecError` when a case has no row yet.
    fn finish(&mut self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        let (sweep, store) = (&self.sweep, &mut self.store);
        let rows = py.detach(|| store.finish(sweep)).map_err(|e| spec_error(py, &e))?;
        self.table(py, &rows)
    }

    fn __repr__(&self) -> String {
        format!(
            "SweepStore({:?}, {} cases, {} reused, {} run, {} failed)",
            self.store.out().display().to_string(),
            self.sweep.cases.len(),
            self.store.reused(),
            self.store.computed(),
            self.store.failed()
        )
    }
}

/// The result columns of a case of `run` (`"optimise"` or `"evaluate"`) whose spec places `devices` (the names
/// of its `[[device]]` entries; none for a one-device spec), then `error`: the keys a row has after `case`,
/// `case_id` and the varied keys.
#[pyfunction]
#[pyo3(signature = (run, devices = None))]
pub fn sweep_result_columns(run: &str, devices: Option<Vec<String>>) -> PyResult<Vec<String>> {
    let run: SweepRun = run.parse().map_err(PyValueError::new_err)?;
    let mut names: Vec<String> =
        result_columns(run, &devices.unwrap_or_default()).into_iter().map(|c| c.name).collect();
    names.push(muplace_spec::ERROR_COLUMN.to_owned());
    Ok(names)
}

/// The journal of the table `out`: `out` + `.journal.jsonl`.
#[pyfunction]
#[expect(clippy::needless_pass_by_value, reason = "pyo3 extracts the argument by value")]
pub fn sweep_journal_path(out: PathBuf) -> String {
    muplace_spec::journal_path(&out).display().to_string()
}
