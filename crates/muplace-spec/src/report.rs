//! The result objects of docs/model.md#reports, serialised exactly as `--json` prints them.

use std::fmt::Write as _;

use muplace_geometry::{Evaluation, Placement};
use serde::{Deserialize, Serialize};

use crate::MountReport;

/// A placement as reported: CG position, quaternion and rotation matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "python", derive(Default))]
#[cfg_attr(feature = "python", pyo3::pyclass(get_all, frozen, eq, name = "Placement", module = "muplace._muplace"))]
#[cfg_attr(
    feature = "python",
    expect(
        clippy::unsafe_derive_deserialize,
        reason = "the unsafe methods are pyo3's generated getters; the data has no invariant"
    )
)]
pub struct PlacementReport {
    /// CG position, user frame, mm.
    pub position_mm: [f64; 3],
    /// Rotation as a unit quaternion `[w, x, y, z]`, w ≥ 0.
    pub quaternion_wxyz: [f64; 4],
    /// Rotation matrix, rows.
    pub rotation_matrix: [[f64; 3]; 3],
}

impl From<&Placement> for PlacementReport {
    fn from(p: &Placement) -> Self {
        Self {
            position_mm: p.position_mm(),
            quaternion_wxyz: p.quaternion_wxyz(),
            rotation_matrix: p.rotation_matrix(),
        }
    }
}

impl PlacementReport {
    /// The placement as a `[placement]` table ready to paste into a spec (a single turn about the rotation's axis).
    #[must_use]
    pub fn to_toml(&self) -> String {
        let [w, x, y, z] = self.quaternion_wxyz;
        let [px, py, pz] = self.position_mm;
        let angle = 2.0 * w.clamp(-1.0, 1.0).acos().to_degrees();
        let norm = (x * x + y * y + z * z).sqrt();
        let mut out = format!("[placement]\nposition = [{px:.3}, {py:.3}, {pz:.3}]\n");
        if norm > 1e-12 && angle.abs() > 1e-9 {
            let _ = writeln!(
                out,
                "rotate = [{{ axis = [{:.6}, {:.6}, {:.6}], deg = {angle:.4} }}]",
                x / norm,
                y / norm,
                z / norm
            );
        }
        out
    }
}

/// One named sub-workspace: muplace-geometry's own type, serialised as it is.
pub type PartReport = muplace_geometry::PartEvaluation;

/// Volume fractions by μ band: muplace-geometry's own type, serialised as it is.
pub type HistogramReport = muplace_geometry::Histogram;

/// The object of `muplace evaluate --json` (docs/model.md#reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "python", derive(Default))]
pub struct EvaluationReport {
    /// Device model.
    pub device: String,
    /// Index name.
    pub index: String,
    /// `zero` or `exclude`.
    pub unreachable: String,
    /// Sample cell size, mm.
    pub resolution_mm: f64,
    /// Where the EW sits.
    pub placement: PlacementReport,
    /// The same placement seen from the EW: where the device's origin lies and how the device is turned.
    pub mount: MountReport,
    /// What was measured: μ_v, its error estimate, the reachable fraction, the volume, the samples, the μ
    /// percentiles, the parts and the histogram (muplace-geometry's [`Evaluation`], its keys written at this
    /// level: a field added there is in every report, `--json`, HTTP and `to_dict()`, at once). The report
    /// dereferences to it, so `report.mu_v` reads it.
    #[serde(flatten)]
    pub evaluation: Evaluation,
}

impl std::ops::Deref for EvaluationReport {
    type Target = Evaluation;

    fn deref(&self) -> &Evaluation {
        &self.evaluation
    }
}

impl EvaluationReport {
    pub(crate) fn new(
        device: &str,
        index: &str,
        unreachable: &str,
        resolution_mm: f64,
        placement: &Placement,
        mount: MountReport,
        evaluation: Evaluation,
    ) -> Self {
        Self {
            device: device.to_owned(),
            index: index.to_owned(),
            unreachable: unreachable.to_owned(),
            resolution_mm,
            placement: placement.into(),
            mount,
            evaluation,
        }
    }
}

/// How the optimiser ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "python", derive(Default))]
#[cfg_attr(feature = "python", pyo3::pyclass(get_all, frozen, eq, name = "OptimiserInfo", module = "muplace._muplace"))]
#[cfg_attr(
    feature = "python",
    expect(
        clippy::unsafe_derive_deserialize,
        reason = "the unsafe methods are pyo3's generated getters; the data has no invariant"
    )
)]
pub struct OptimiserReport {
    /// Method name.
    pub method: String,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Restarts of the global search.
    pub restarts: usize,
    /// Seed.
    pub seed: u64,
    /// Whether the search ended on its own convergence (false when stopped by budget, deadline or Ctrl-C).
    pub converged: bool,
}

/// μ_v after a small move of the optimum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "python", pyo3::pyclass(get_all, frozen, eq, name = "Sensitivity", module = "muplace._muplace"))]
#[cfg_attr(
    feature = "python",
    expect(
        clippy::unsafe_derive_deserialize,
        reason = "the unsafe methods are pyo3's generated getters; the data has no invariant"
    )
)]
pub struct SensitivityReport {
    /// `x`, `y`, `z`, `rx`, `ry` or `rz`.
    pub axis: String,
    /// Signed step.
    pub step: f64,
    /// `mm` or `deg`.
    pub unit: String,
    /// μ_v after the step.
    pub mu_v: f64,
    /// μ_v(optimum) − μ_v(after).
    pub drop: f64,
}

impl From<muplace_optim::Sensitivity> for SensitivityReport {
    fn from(s: muplace_optim::Sensitivity) -> Self {
        Self { axis: s.axis.to_owned(), step: s.step, unit: s.unit.to_owned(), mu_v: s.mu_v, drop: s.drop }
    }
}

/// The object of `muplace optimise --json` (docs/model.md#reports): the evaluation keys of the best placement, plus
/// more.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "python", derive(Default))]
pub struct OptimisationReport {
    /// The evaluation of the best placement.
    #[serde(flatten)]
    pub best: EvaluationReport,
    /// Whether the best placement meets `min_reachable` (and the tilt limit).
    pub feasible: bool,
    /// The evaluation of the spec's own `[placement]`, if it has one.
    pub baseline: Option<EvaluationReport>,
    /// How the search ran.
    pub optimiser: OptimiserReport,
    /// Robustness: μ_v after ±5 mm and ±5° moves of the optimum.
    pub sensitivity: Vec<SensitivityReport>,
}
