//! The report types of this crate as Python classes (feature `python`, enabled by the Python binding only).
//!
//! [`PlacementReport`], [`MountReport`], [`OptimiserReport`] and [`SensitivityReport`] are
//! `#[pyclass(get_all)]` (Python's `Placement`, `Mount`, `OptimiserInfo`, `Sensitivity`): every field is an
//! attribute, so that a field added to the struct is in Python at once. Their methods are here: `to_dict()`
//! (the report as `--json` prints it, parsed by Python's `json`), `repr()`, and the placement's `to_toml()`.

use muplace_geometry::report_methods;

use crate::{MountReport, OptimiserReport, PlacementReport, SensitivityReport};

report_methods!(
    PlacementReport,
    "Placement",
    /// The placement as a `[placement]` table to paste into a spec.
    #[pyo3(name = "to_toml")]
    fn toml_table(&self) -> String {
        PlacementReport::to_toml(self)
    }
);
report_methods!(MountReport, "Mount");
report_methods!(OptimiserReport, "OptimiserInfo");
report_methods!(SensitivityReport, "Sensitivity");
