//! A spec's EW sampled and placed under one run's overrides: what figures, recordings and sample arrays read.

use std::sync::Arc;

use muplace_core::ManipulabilityIndex;
use muplace_geometry::{EvaluationOptions, Placement, Point, SampledWorkspace, sample_values};

use crate::{EvaluateOverrides, Spec, SpecError, SpecField};

/// The EW of a spec sampled at the run's resolution and put at a placement, with the run's field: "spec +
/// overrides → sampling + field", composed once for the CLI's figures and recordings, the service's figure and
/// Python's per-sample arrays.
pub struct Placed<'a> {
    /// The spec.
    pub spec: &'a Spec,
    /// The EW's samples at the run's resolution (their CG is the placed point), shared through the sampling
    /// cache with the evaluation of the same run (which is why they carry the error estimate's coarse companion).
    pub sampled: Arc<SampledWorkspace>,
    /// Where the EW sits.
    pub placement: Placement,
    /// The index.
    pub index: ManipulabilityIndex,
    /// The evaluation options (policy, bands).
    pub options: EvaluationOptions,
    /// μ of the spec's device in its user frame, by the index.
    pub field: SpecField,
}

impl Spec {
    /// The placement of a call that gives a `position` (user frame, mm) and/or a rotation `quaternion_wxyz`
    /// over the spec's own `[placement]`: a missing part is the spec's (the identity rotation when the spec has
    /// none); a rotation alone turns the spec's own placement; neither gives `None` (the spec's own is used).
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml(
    ///     "[[part]]\nshape = \"box\"\nsize = [10.0, 10.0, 10.0]\n[placement]\nposition = [0.0, 90.0, 150.0]\n",
    ///     "s.toml", ".".as_ref())?;
    /// let moved = spec.placement_override(Some([1.0, 2.0, 3.0]), None)?.expect("a position");
    /// assert_eq!(moved.position_mm(), [1.0, 2.0, 3.0]);
    /// let turned = spec.placement_override(None, Some([0.0, 0.0, 1.0, 0.0]))?.expect("a turn of the spec's own");
    /// assert_eq!(turned.position_mm(), [0.0, 90.0, 150.0]);
    /// assert!(spec.placement_override(Some([f64::NAN, 0.0, 0.0]), None).is_err());
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Value`] for a position that is not finite or a quaternion that is zero or not finite.
    pub fn placement_override(
        &self,
        position: Option<[f64; 3]>,
        quaternion_wxyz: Option<[f64; 4]>,
    ) -> Result<Option<Placement>, SpecError> {
        let rotation = quaternion_wxyz.map(crate::options::quaternion_wxyz).transpose()?;
        let position = position.map(crate::options::position_mm).transpose()?;
        let own = self.placement;
        Ok(match (position, rotation) {
            (None, None) => None,
            (Some(p), r) => Some(Placement::new(
                p,
                r.or(own.map(|o| o.rotation)).unwrap_or_else(nalgebra::UnitQuaternion::identity),
            )),
            // A rotation alone turns the spec's own placement; without one, the spec's error says what is missing.
            (None, Some(r)) => own.map(|o| Placement { rotation: r, ..o }),
        })
    }

    /// The EW sampled with the overrides' settings and put at `placement` (the overrides' own placement is not
    /// read: pass the one to draw).
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml(
    ///     "[[part]]\nshape = \"box\"\nsize = [100.0, 100.0, 100.0]\n[placement]\nposition = [-10.0, 94.0, 151.0]\n",
    ///     "A2.toml", ".".as_ref())?;
    /// let o = muplace_spec::EvaluateOverrides { resolution_mm: Some(10.0), ..Default::default() };
    /// let placed = spec.placed(&o, spec.placement.expect("the spec has a [placement]"))?;
    /// assert_eq!(placed.sampled.len(), 1000);
    /// assert!(placed.contains(&placed.placement.position));
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Value`] for a resolution out of range, [`SpecError::Sampling`] when the sampling is refused.
    pub fn placed(&self, o: &EvaluateOverrides, placement: Placement) -> Result<Placed<'_>, SpecError> {
        self.one_device_run()?;
        let (index, resolution, options) = self.settings(o);
        let sampled = self.sampled(resolution, true)?;
        Ok(Placed { spec: self, sampled, placement, index, options, field: self.field(index) })
    }
}

impl Placed<'_> {
    /// Whether a user-frame point lies in the placed EW.
    #[must_use]
    pub fn contains(&self, p: &Point) -> bool {
        let relative = self.placement.rotation.inverse_transform_vector(&(p - self.placement.position));
        self.spec.workspace.contains(&(self.sampled.centroid() + relative))
    }

    /// The largest distance of a sample from the CG, mm.
    #[must_use]
    pub fn radius(&self) -> f64 {
        (0..self.sampled.len()).map(|i| self.sampled.relative(i).norm()).fold(0.0, f64::max)
    }

    /// The placed samples, user frame, mm, in sample order.
    #[must_use]
    pub fn points(&self) -> Vec<[f64; 3]> {
        (0..self.sampled.len()).map(|i| self.placement.apply(&self.sampled.relative(i)).coords.into()).collect()
    }

    /// μ (banded as the options say; NaN where the device cannot reach) and reachability of every sample.
    #[must_use]
    pub fn values(&self) -> Vec<(f64, bool)> {
        sample_values(&self.sampled, &self.field, &self.placement, &self.options)
    }
}
