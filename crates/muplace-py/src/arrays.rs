//! Reading `(N, 3)` float64 arguments and building numpy results.

use numpy::ndarray::{Array2, ArrayView2, Axis, Slice};
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayDescr, PyReadonlyArray2, PyReadwriteArray, PyUntypedArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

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

/// Rows per block of the batch methods: a block's three input columns (96 kB) stay in the core's cache while
/// the kernel runs over them, and a million rows still split into enough blocks for every thread.
pub(crate) const BLOCK_ROWS: usize = 4096;

/// The three columns of an `(N, 3)` view as its memory holds them.
#[derive(Clone, Copy)]
enum Layout<'a> {
    /// Fortran order: the columns are three contiguous runs, read in place.
    Columns([&'a [f64]; 3]),
    /// C order (numpy's default): three consecutive values per row.
    Rows(&'a [f64]),
    /// Any other strides (a view of every other row, negative strides, …).
    Strided(&'a ArrayView2<'a, f64>),
}

impl<'a> Layout<'a> {
    fn of(view: &'a ArrayView2<'a, f64>) -> Self {
        if let Some(flat) = view.as_slice() {
            return Self::Rows(flat);
        }
        let n = view.nrows();
        match view.t().to_slice() {
            Some(flat) if flat.len() == 3 * n => {
                let (x, rest) = flat.split_at(n);
                let (y, z) = rest.split_at(n);
                Self::Columns([x, y, z])
            }
            _ => Self::Strided(view),
        }
    }

    /// Rows `start .. start + n` as three columns: borrowed in Fortran order, otherwise copied into `buffer`.
    fn block<'b>(self, start: usize, n: usize, buffer: &'b mut [Vec<f64>; 3]) -> [&'b [f64]; 3]
    where
        'a: 'b,
    {
        match self {
            Self::Columns([x, y, z]) => return [&x[start..start + n], &y[start..start + n], &z[start..start + n]],
            Self::Rows(flat) => {
                // One pass per column over the block's rows (in cache): exact-size iterators, no bounds or
                // capacity checks per value.
                let rows = &flat[3 * start..3 * (start + n)];
                for (column, out) in buffer.iter_mut().enumerate() {
                    out.clear();
                    out.extend(rows.chunks_exact(3).map(|row| row[column]));
                }
            }
            Self::Strided(view) => {
                let rows = view.slice_axis(Axis(0), Slice::from(start..start + n));
                for (column, out) in buffer.iter_mut().enumerate() {
                    out.clear();
                    out.extend(rows.column(column).iter());
                }
            }
        }
        let [x, y, z] = &*buffer;
        [x.as_slice(), y.as_slice(), z.as_slice()]
    }
}

/// Runs `kernel` over the rows of `view` block by block ([`BLOCK_ROWS`] rows, in parallel when there is more
/// than one block) with each block's input as three columns (read in place in Fortran order, copied
/// otherwise), its rows of `out` (`width` values per row) and its rows of `flags` (one per row; empty
/// without flags). The outputs are preallocated arrays written in place; the caller releases the GIL around
/// it. Each row's output depends on that row only, so the result does not depend on the thread count.
pub(crate) fn for_blocks<T: Send>(
    view: &ArrayView2<'_, f64>,
    (out, width): (&mut [T], usize),
    flags: Option<&mut [bool]>,
    kernel: impl Fn([&[f64]; 3], &mut [T], &mut [bool]) + Sync,
) {
    let rows = view.nrows();
    let layout = Layout::of(view);
    // Each worker thread keeps its three column buffers from block to block.
    let buffers = || [Vec::with_capacity(BLOCK_ROWS), Vec::with_capacity(BLOCK_ROWS), Vec::with_capacity(BLOCK_ROWS)];
    let run = |buffer: &mut [Vec<f64>; 3], block: usize, out: &mut [T], flags: &mut [bool]| {
        let start = block * BLOCK_ROWS;
        let n = (rows - start).min(BLOCK_ROWS);
        kernel(layout.block(start, n, buffer), out, flags);
    };
    if rows <= BLOCK_ROWS {
        return run(&mut buffers(), 0, out, flags.unwrap_or_default());
    }
    let block_len = BLOCK_ROWS * width;
    match flags {
        Some(flags) => out
            .par_chunks_mut(block_len)
            .zip(flags.par_chunks_mut(BLOCK_ROWS))
            .enumerate()
            .for_each_init(buffers, |buffer, (block, (out, flags))| run(buffer, block, out, flags)),
        None => out
            .par_chunks_mut(block_len)
            .enumerate()
            .for_each_init(buffers, |buffer, (block, out)| run(buffer, block, out, &mut [])),
    }
}

/// The buffer of an array this binding has just created, to be written in place.
///
/// # Errors
/// Never in practice (new arrays are contiguous); an internal error otherwise.
pub(crate) fn writable<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    array: &'a mut PyReadwriteArray<'_, T, D>,
) -> PyResult<&'a mut [T]> {
    array.as_slice_mut().map_err(internal)
}

/// A new `(N,)` array of zeros, to be written in place.
pub(crate) fn zeros1<T: numpy::Element>(py: Python<'_>, n: usize) -> Bound<'_, PyArray1<T>> {
    PyArray1::zeros(py, n, false)
}

/// A new `(N, 3)` float64 array of zeros, to be written in place.
pub(crate) fn zeros2(py: Python<'_>, n: usize) -> Bound<'_, PyArray2<f64>> {
    PyArray2::zeros(py, [n, 3], false)
}

/// A new `(N, 3, 3)` float64 array of zeros, to be written in place.
pub(crate) fn zeros3(py: Python<'_>, n: usize) -> Bound<'_, PyArray3<f64>> {
    PyArray3::zeros(py, [n, 3, 3], false)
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

/// Mark an array read-only (for arrays that an object caches and hands out).
pub(crate) fn freeze(array: &Bound<'_, PyAny>) -> PyResult<()> {
    let kwargs = PyDict::new(array.py());
    kwargs.set_item("write", false)?;
    array.call_method("setflags", (), Some(&kwargs))?;
    Ok(())
}
