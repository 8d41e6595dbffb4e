//! Reading `(N, 3)` float64 arguments and building numpy results.

use numpy::ndarray::{Array2, Array3, ArrayView2};
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayDescr, PyReadonlyArray2, PyUntypedArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::internal;

/// The argument `obj` as a read-only `(N, 3)` float64 array. A numpy array must already have that shape and
/// dtype (any memory order or stride); anything else (a list of triples, …) is converted with
/// `numpy.asarray(obj, dtype=numpy.float64)` first.
///
/// # Errors
/// `ValueError` naming the argument, the expected `(N, 3) float64` and what was found.
pub(crate) fn triples<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let py = obj.py();
    let array: Bound<'py, PyUntypedArray> = if let Ok(array) = obj.cast::<PyUntypedArray>() {
        array.clone()
    } else {
        let numpy = py.import("numpy")?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("dtype", numpy.getattr("float64")?)?;
        let converted = numpy.call_method("asarray", (obj,), Some(&kwargs)).map_err(|e| {
            PyValueError::new_err(format!("`{name}` must be an (N, 3) float64 array: cannot convert it ({e})"))
        })?;
        converted.cast_into::<PyUntypedArray>().map_err(|_| {
            PyValueError::new_err(format!(
                "`{name}` must be an (N, 3) float64 array: numpy.asarray did not give an array"
            ))
        })?
    };
    let dtype: Bound<'py, PyArrayDescr> = array.dtype();
    let shape = array.shape().to_vec();
    let ok_dtype = dtype.is_equiv_to(&numpy::dtype::<f64>(py));
    if !ok_dtype || shape.len() != 2 || shape[1] != 3 {
        let shape_text = match shape.as_slice() {
            [n] => format!("({n},)"),
            dims => format!("({})", dims.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")),
        };
        return Err(PyValueError::new_err(format!(
            "`{name}` must be an (N, 3) float64 array, found shape {shape_text} and dtype {dtype}"
        )));
    }
    let typed = array
        .cast::<PyArray2<f64>>()
        .map_err(|_| PyValueError::new_err(format!("`{name}` must be an (N, 3) float64 array, found dtype {dtype}")))?;
    typed.try_readonly().map_err(|e| PyValueError::new_err(format!("`{name}` cannot be read: {e}")))
}

/// The rows of an `(N, 3)` view, whatever its strides.
pub(crate) fn rows(view: &ArrayView2<'_, f64>) -> Vec<[f64; 3]> {
    view.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect()
}

/// An `(N,)` float64 array.
pub(crate) fn vector(py: Python<'_>, values: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_vec(py, values)
}

/// An `(N,)` bool array.
pub(crate) fn flags(py: Python<'_>, values: Vec<bool>) -> Bound<'_, PyArray1<bool>> {
    PyArray1::from_vec(py, values)
}

/// An `(N, 3)` float64 array from rows.
pub(crate) fn matrix<'py>(py: Python<'py>, values: &[[f64; 3]]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = values.iter().flatten().copied().collect();
    Array2::from_shape_vec((values.len(), 3), flat).map(|a| a.into_pyarray(py)).map_err(internal)
}

/// An `(N, 3, 3)` float64 array from row-major 3×3 blocks.
pub(crate) fn matrices<'py>(py: Python<'py>, values: &[[[f64; 3]; 3]]) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let flat: Vec<f64> = values.iter().flatten().flatten().copied().collect();
    Array3::from_shape_vec((values.len(), 3, 3), flat).map(|a| a.into_pyarray(py)).map_err(internal)
}

/// Mark an array read-only (for arrays that an object caches and hands out).
pub(crate) fn freeze(array: &Bound<'_, PyAny>) -> PyResult<()> {
    let kwargs = PyDict::new(array.py());
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(())
}
