//! A spec scored with another device in its place: what a change of the device (a calibrated unit, a
//! different model) does to μ_v at the spec's placement and to the optimum.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::Arc;

use muplace_core::Device;
use serde::{Deserialize, Serialize};

use crate::{OptimiseOverrides, Spec, SpecError};

/// The spec's scores with one device: μ_v at its own placement and the optimised placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeviceScore {
    /// The device's name.
    pub device: String,
    /// μ_v at the spec's own `[placement]`, if it has one.
    pub mu_v_at_placement: Option<f64>,
    /// The optimised μ_v.
    pub optimised_mu_v: f64,
    /// The optimised placement's reachable fraction.
    pub optimised_reachable_fraction: f64,
    /// The optimised placement's CG position, user frame, mm.
    pub optimised_position_mm: [f64; 3],
    /// The optimised placement's rotation, `[w, x, y, z]`.
    pub optimised_quaternion_wxyz: [f64; 4],
}

/// One device of a [`CalibrationComparison`]: its geometry and the spec's scores with it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoredGeometry {
    /// The device's geometry keys (mm, degrees): `l1`, `l2` of a PHANToM; `a` … `s`, `phi1` … of a delta.
    pub geometry: BTreeMap<String, f64>,
    /// μ_v at the spec's placement and optimised.
    #[serde(flatten)]
    pub score: DeviceScore,
}

/// The spec scored with a device's nominal and its fitted (calibrated) parameters (`muplace calibrate --spec`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationComparison {
    /// The spec's file.
    pub file: String,
    /// The geometry keys that were fitted (the CLI's table shows these).
    pub fitted_geometry: Vec<String>,
    /// With the nominal device.
    pub nominal: ScoredGeometry,
    /// With the fitted device.
    pub fitted: ScoredGeometry,
}

impl Spec {
    /// The spec scored ([`Spec::score_device`], default overrides) with the `nominal` and the `fitted` device,
    /// each given with its geometry keys; `fitted_geometry` names the keys that the fit changed.
    ///
    /// ```
    /// use std::collections::BTreeMap;
    /// let spec = muplace_spec::Spec::from_toml(
    ///     "[[part]]\nshape = \"sphere\"\nradius = 20.0\n[optimise]\nbudget = 200\n", "s.toml", ".".as_ref())?;
    /// let omni = muplace_core::catalogue_device("phantom-omni")?;
    /// let c = spec.compare_calibration((omni.clone(), BTreeMap::new()), (omni, BTreeMap::new()), Vec::new())?;
    /// // The same device twice: the same scores.
    /// assert_eq!(c.nominal, c.fitted);
    /// assert!(c.nominal.score.mu_v_at_placement.is_none() && c.nominal.score.optimised_mu_v > 0.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// As [`Spec::score_device`].
    pub fn compare_calibration(
        &self,
        nominal: (Arc<dyn Device>, BTreeMap<String, f64>),
        fitted: (Arc<dyn Device>, BTreeMap<String, f64>),
        fitted_geometry: Vec<String>,
    ) -> Result<CalibrationComparison, SpecError> {
        let run = |(device, geometry): (Arc<dyn Device>, BTreeMap<String, f64>)| {
            self.score_device(device, &OptimiseOverrides::default()).map(|score| ScoredGeometry { geometry, score })
        };
        Ok(CalibrationComparison {
            file: self.file.clone(),
            fitted_geometry,
            nominal: run(nominal)?,
            fitted: run(fitted)?,
        })
    }

    /// The spec with `device` in its place, evaluated at its placement (if it has one) and optimised under
    /// `overrides`. The user frame, the placement and the bounds are kept: `device` is the same device
    /// measured again (a calibrated unit), in the same frame. (Another model is [`Spec::with_device`], which drops
    /// them.)
    ///
    /// # Errors
    /// As [`Spec::evaluate`] and [`Spec::optimise`].
    pub fn score_device(
        &self,
        device: Arc<dyn Device>,
        overrides: &OptimiseOverrides,
    ) -> Result<DeviceScore, SpecError> {
        let mut spec = self.clone();
        spec.device = device;
        let mu_v_at_placement = match spec.placement {
            Some(_) => Some(spec.evaluate(&overrides.evaluate)?.mu_v),
            None => None,
        };
        let optimised = spec.optimise(overrides, &mut |_| ControlFlow::Continue(()))?;
        let best = &optimised.report.best;
        Ok(DeviceScore {
            device: spec.device.name().to_owned(),
            mu_v_at_placement,
            optimised_mu_v: best.mu_v,
            optimised_reachable_fraction: best.reachable_fraction,
            optimised_position_mm: optimised.placement.position_mm(),
            optimised_quaternion_wxyz: optimised.placement.quaternion_wxyz(),
        })
    }
}
