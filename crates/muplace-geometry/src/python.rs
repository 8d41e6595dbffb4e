//! The report types of this crate as Python classes (feature `python`, enabled by the Python binding only).
//!
//! [`PartEvaluation`] and [`Histogram`] are `#[pyclass(get_all)]`: every field is an attribute, so that a field
//! added to the struct is in Python at once. Their methods, and the helpers that the report classes of the
//! application crate share, are here: `to_dict()` serialises the value with serde_json, as `--json` does, and
//! parses the text with Python's `json` module, so that it equals `json.loads` of the CLI's output exactly;
//! `repr()` writes the same keys, in the same order, as Python would write a call.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use serde::Serialize;
use serde_json::Value;

use crate::{Histogram, PartEvaluation};

/// A serialisable value as the Python object `json.loads(serde_json::to_string(value))`.
///
/// # Errors
/// A `RuntimeError` if the value cannot be serialised (a map with keys that are not strings), or the
/// exception of `json.loads`.
pub fn to_python<'py>(py: Python<'py>, value: &impl Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A string as Python's `repr` writes it (single quotes).
#[must_use]
pub fn quoted(text: &str) -> String {
    format!("'{}'", text.replace('\\', "\\\\").replace('\'', "\\'").replace('\n', "\\n"))
}

/// A JSON value as Python's `repr` writes the object `json.loads` makes of it.
fn python_repr(value: &Value) -> String {
    match value {
        Value::Null => "None".to_owned(),
        Value::Bool(b) => (if *b { "True" } else { "False" }).to_owned(),
        Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) if !n.is_f64() => u.to_string(),
            (_, Some(i), _) if !n.is_f64() => i.to_string(),
            (_, _, Some(f)) => format!("{f:?}"),
            _ => n.to_string(),
        },
        Value::String(s) => quoted(s),
        Value::Array(items) => format!("[{}]", items.iter().map(python_repr).collect::<Vec<_>>().join(", ")),
        Value::Object(map) => format!(
            "{{{}}}",
            map.iter().map(|(k, v)| format!("{}: {}", quoted(k), python_repr(v))).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// `Name(key=value, …)`: the keys of `value`'s serialisation in their order, the values as Python writes them.
#[must_use]
pub fn repr(name: &str, value: &impl Serialize) -> String {
    let fields = match serde_json::to_value(value) {
        Ok(Value::Object(map)) => map.iter().map(|(k, v)| format!("{k}={}", python_repr(v))).collect::<Vec<_>>(),
        Ok(other) => vec![python_repr(&other)],
        Err(e) => vec![format!("<{e}>")],
    };
    format!("{name}({})", fields.join(", "))
}

/// The `#[pymethods]` of a report class: `to_dict()` and `__repr__`, and any further methods given.
#[macro_export]
#[doc(hidden)]
macro_rules! report_methods {
    ($type:ty, $name:literal $(, $extra:item)* $(,)?) => {
        #[::pyo3::pymethods]
        impl $type {
            /// The JSON object of the report, as `--json` prints it.
            fn to_dict<'py>(&self, py: ::pyo3::Python<'py>) -> ::pyo3::PyResult<::pyo3::Bound<'py, ::pyo3::PyAny>> {
                $crate::python::to_python(py, self)
            }

            fn __repr__(&self) -> String {
                $crate::python::repr($name, self)
            }

            $($extra)*
        }
    };
}

report_methods!(PartEvaluation, "Part");
report_methods!(Histogram, "Histogram");
