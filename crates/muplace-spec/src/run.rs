//! Running a spec: evaluate a placement, optimise one.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use muplace_core::{Device, DirectField, ManipulabilityIndex};
use muplace_geometry::{
    EffectiveWorkspace, EvaluationOptions, Placement, SampleEstimate, SampledWorkspace, Unreachable, evaluate,
};
use muplace_optim::{GenerationRecord, PlacementProblem, optimise_placement, sensitivity};

use crate::sample_cache::{self, SampleKey};
use crate::{EvaluationReport, MountReport, OptimisationReport, OptimiserReport, SensitivityReport, Spec, SpecError};

/// Samples the coarse exploration sampling aims at when the spec does not set `coarse_resolution`.
pub const COARSE_SAMPLES: f64 = 1000.0;
/// Samples of the medium sampling on which the global search's candidates are refined.
pub const MEDIUM_SAMPLES: f64 = 8000.0;
/// Default evaluations of the global search, at most (the one-device search ends its restarts once they stop
/// gaining; the several-device one spends them).
pub const DEFAULT_BUDGET: usize = 12_000;
/// Default evaluations of the medium-resolution refinement, at most (each candidate ends on its spread).
pub const DEFAULT_REFINE_BUDGET: usize = 1200;
/// Default evaluations of the local polish at the spec's resolution, at most (it ends on its spread).
pub const DEFAULT_POLISH_BUDGET: usize = 450;

/// Overrides of a spec's `[evaluate]` and `[placement]` for one run (command-line flags, Python keywords).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EvaluateOverrides {
    /// Cell size, mm.
    pub resolution_mm: Option<f64>,
    /// Unreachable policy.
    pub unreachable: Option<Unreachable>,
    /// Index.
    pub index: Option<ManipulabilityIndex>,
    /// Placement instead of `[placement]`.
    pub placement: Option<Placement>,
}

/// Overrides of `[optimise]` for one run.
#[derive(Clone, Default)]
pub struct OptimiseOverrides {
    /// The evaluate overrides (resolution, policy, index; a placement override replaces the start).
    pub evaluate: EvaluateOverrides,
    /// Seed.
    pub seed: Option<u64>,
    /// Evaluations of the global search.
    pub budget: Option<u64>,
    /// Set to stop the search early (Ctrl-C); the best so far is reported with `converged = false`.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// An optimisation's report and the search's history (for recordings).
#[derive(Debug, Clone)]
pub struct Optimised {
    /// The report object (docs/model.md#reports).
    pub report: OptimisationReport,
    /// The best placement after every generation.
    pub history: Vec<GenerationRecord>,
    /// The best placement.
    pub placement: Placement,
}

/// The samplings of one search: exploration, refinement and the spec's resolution.
pub(crate) struct Samplings {
    pub fine: Arc<SampledWorkspace>,
    pub medium: Arc<SampledWorkspace>,
    pub coarse: Arc<SampledWorkspace>,
}

/// The field a spec evaluates: the device's closed form in the spec's user frame.
pub type SpecField = DirectField<Arc<dyn Device>>;

impl Spec {
    /// The evaluation settings after overrides.
    #[must_use]
    pub fn settings(&self, o: &EvaluateOverrides) -> (ManipulabilityIndex, f64, EvaluationOptions) {
        let index = o.index.unwrap_or(self.evaluate.index);
        let resolution = o.resolution_mm.unwrap_or(self.evaluate.resolution_mm);
        let bands = if index == ManipulabilityIndex::InverseCondition { self.evaluate.bands } else { 0 };
        (
            index,
            resolution,
            EvaluationOptions { unreachable: o.unreachable.unwrap_or(self.evaluate.unreachable), bands },
        )
    }

    /// The μ field of the spec's device, user frame and `index`.
    #[must_use]
    pub fn field(&self, index: ManipulabilityIndex) -> SpecField {
        DirectField::new(self.device.clone(), self.frame, index)
    }

    /// The EW sampled at `resolution_mm` (with its coarse companion for the error estimate), under the spec's
    /// [`sample_caps`](Spec::sample_caps).
    ///
    /// # Errors
    /// [`SpecError::Value`] for a resolution out of range, [`SpecError::Sampling`] when the sampling is refused
    /// (caps, empty EW).
    pub fn sample(&self, resolution_mm: f64) -> Result<SampledWorkspace, SpecError> {
        Ok(Arc::unwrap_or_clone(self.sampled(resolution_mm, true)?))
    }

    /// The EW sampled at `resolution_mm` (with its coarse companion for the error estimate when `companion`),
    /// under the spec's [`sample_caps`](Spec::sample_caps), shared through the process's sampling cache: a spec
    /// with the same parts sampled at the same resolution again, in this process, gets the same sampling
    /// without scanning the grid again (at most [`SAMPLE_CACHE_CAPACITY`] samplings and
    /// [`SAMPLE_CACHE_MAX_SAMPLES`] samples are kept; parts read from files are sampled every time).
    ///
    /// ```
    /// let text = "[[part]]\nshape = \"sphere\"\nradius = 20.0\n";
    /// let (a, b) = (muplace_spec::Spec::from_toml(text, "a.toml", ".".as_ref())?, muplace_spec::Spec::from_toml(text, "b.toml", ".".as_ref())?);
    /// let (one, two) = (a.sampled(2.0, true)?, b.sampled(2.0, true)?);
    /// assert!(std::sync::Arc::ptr_eq(&one, &two));
    /// assert!(one.coarse().is_some());
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// As [`Spec::sample`].
    ///
    /// [`SAMPLE_CACHE_CAPACITY`]: crate::SAMPLE_CACHE_CAPACITY
    /// [`SAMPLE_CACHE_MAX_SAMPLES`]: crate::SAMPLE_CACHE_MAX_SAMPLES
    pub fn sampled(&self, resolution_mm: f64, companion: bool) -> Result<Arc<SampledWorkspace>, SpecError> {
        self.sampled_of(&self.workspace, resolution_mm, companion)
    }

    /// `workspace` (the spec's, or the parts of one of its devices) sampled as [`Spec::sampled`] does.
    pub(crate) fn sampled_of(
        &self,
        workspace: &EffectiveWorkspace,
        resolution_mm: f64,
        companion: bool,
    ) -> Result<Arc<SampledWorkspace>, SpecError> {
        let resolution = crate::options::resolution_mm(resolution_mm)?;
        self.sampled_unchecked(workspace, resolution, companion)
    }

    /// [`Spec::sampled_of`] at a resolution already known to be valid.
    fn sampled_unchecked(
        &self,
        workspace: &EffectiveWorkspace,
        resolution: f64,
        companion: bool,
    ) -> Result<Arc<SampledWorkspace>, SpecError> {
        let key = SampleKey::new(workspace, resolution, companion, &self.sample_caps);
        sample_cache::global()
            .get_or_sample(key, || {
                if companion {
                    SampledWorkspace::new_within(workspace, resolution, &self.sample_caps)
                } else {
                    SampledWorkspace::sample_within(workspace, resolution, &self.sample_caps)
                }
            })
            .map_err(|e| self.sampling(e))
    }

    /// The three samplings of a search over `workspace`: the spec's resolution, and the coarser exploration
    /// (`[optimise] coarse_resolution`, or about [`COARSE_SAMPLES`] samples) and refinement ([`MEDIUM_SAMPLES`])
    /// samplings, all through the sampling cache.
    pub(crate) fn samplings(&self, workspace: &EffectiveWorkspace, resolution: f64) -> Result<Samplings, SpecError> {
        let fine = self.sampled_of(workspace, resolution, true)?;
        let coarse_resolution = self
            .optimise
            .coarse_resolution_mm
            .unwrap_or_else(|| (fine.volume_mm3() / COARSE_SAMPLES).cbrt())
            .max(resolution);
        let medium_resolution = (fine.volume_mm3() / MEDIUM_SAMPLES).cbrt().clamp(resolution, coarse_resolution);
        let sample_at = |h: f64| -> Result<Arc<SampledWorkspace>, SpecError> {
            if h > resolution { self.sampled_unchecked(workspace, h, false) } else { Ok(Arc::clone(&fine)) }
        };
        Ok(Samplings { coarse: sample_at(coarse_resolution)?, medium: sample_at(medium_resolution)?, fine })
    }

    /// Refuse a sampling at `resolution_mm` past the spec's [`sample_caps`](Spec::sample_caps) before anything is
    /// sampled (the sampler's own estimate and check): what a service does before it queues a run.
    ///
    /// # Errors
    /// As [`Spec::sample`], without [`GeometryError::Empty`](muplace_geometry::GeometryError::Empty), which
    /// only sampling finds.
    pub fn check_sampling(&self, resolution_mm: f64) -> Result<SampleEstimate, SpecError> {
        let resolution = crate::options::resolution_mm(resolution_mm)?;
        SampledWorkspace::check(&self.workspace, resolution, &self.sample_caps).map_err(|e| self.sampling(e))
    }

    pub(crate) fn sampling(&self, e: muplace_geometry::GeometryError) -> SpecError {
        SpecError::Sampling { file: self.file.clone(), source: Arc::new(e) }
    }

    fn report(&self, sampled: &SampledWorkspace, placement: &Placement, o: &EvaluateOverrides) -> EvaluationReport {
        let (index, resolution, options) = self.settings(o);
        let evaluation = evaluate(sampled, &self.field(index), placement, &options);
        EvaluationReport::new(
            self.device.name(),
            index.name(),
            options.unreachable.name(),
            resolution,
            placement,
            MountReport::new(placement, &sampled.centroid(), &self.frame),
            evaluation,
        )
    }

    /// Evaluate the spec's placement (or the override's), as `muplace evaluate` does.
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml(
    ///     "[[part]]\nshape = \"box\"\nsize = [100.0, 100.0, 100.0]\n[placement]\nposition = [-10.0, 94.0, 151.0]\n",
    ///     "A2.toml", ".".as_ref())?;
    /// let report = spec.evaluate(&Default::default())?;
    /// assert!(report.mu_v > 0.5 && report.samples == 125_000);
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Spec`] without a placement, or when the sampling is refused.
    pub fn evaluate(&self, o: &EvaluateOverrides) -> Result<EvaluationReport, SpecError> {
        self.one_device_run()?;
        let placement = o.placement.or(self.placement).ok_or_else(|| SpecError::Spec {
            file: self.file.clone(),
            message: "evaluate needs a placement: add a [placement] table with position = [x, y, z] (mm) and \
                      optionally rotate = [{ axis = \"z\", deg = 45.0 }], or run `muplace optimise` to find one"
                .to_owned(),
        })?;
        let (_, resolution, _) = self.settings(o);
        let sampled = self.sampled(resolution, true)?;
        Ok(self.report(&sampled, &placement, o))
    }

    /// The evaluations of the global search: the override's, the spec's `[optimise] budget`, or
    /// [`DEFAULT_BUDGET`] (times the number of devices whose mounts move, for a spec with several devices); an
    /// override is checked by [`crate::options::budget`].
    ///
    /// # Errors
    /// [`SpecError::Value`] for an override out of range.
    pub fn global_budget(&self, o: &OptimiseOverrides) -> Result<usize, SpecError> {
        let budget = o.budget.map(|b| crate::options::budget(i128::from(b))).transpose()?;
        // Several devices search more coordinates: the default grows with the devices that move.
        let moving =
            self.devices.as_ref().map_or(1, |set| set.devices.iter().filter(|d| d.free.contains(&true)).count());
        Ok(budget.or(self.optimise.budget).map_or(DEFAULT_BUDGET * moving.max(1), |b| b as usize))
    }

    /// The evaluations an optimisation plans in all (global search, refinement and polish): the length of a
    /// progress bar. The search may stop before.
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml("[[part]]\nshape = \"sphere\"\nradius = 20.0\n", "s.toml", ".".as_ref())?;
    /// let o = muplace_spec::OptimiseOverrides { budget: Some(1000), ..Default::default() };
    /// assert_eq!(spec.planned_evaluations(&o)?, 1000 + muplace_spec::DEFAULT_REFINE_BUDGET + muplace_spec::DEFAULT_POLISH_BUDGET);
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// As [`Spec::global_budget`].
    pub fn planned_evaluations(&self, o: &OptimiseOverrides) -> Result<usize, SpecError> {
        Ok(self.global_budget(o)? + DEFAULT_REFINE_BUDGET + DEFAULT_POLISH_BUDGET)
    }

    /// The CG bounds of the search: `[optimise.bounds]` where given, the device's RW bounding box elsewhere.
    #[must_use]
    pub fn search_bounds(&self) -> [[f64; 2]; 3] {
        let (lo, hi) = self.device.workspace_bounds();
        let (lo, hi) = (self.frame.to_user(&lo), self.frame.to_user(&hi));
        [0, 1, 2].map(|k| self.optimise.bounds[k].unwrap_or([lo[k], hi[k]]))
    }

    /// Optimise the placement, as `muplace optimise` does. `progress` sees every generation and may stop it.
    ///
    /// # Errors
    /// [`SpecError::Value`] for an override out of range, [`SpecError::Spec`] when the sampling is refused or
    /// the bounds exclude every placement,
    /// [`SpecError::Optimiser`] when the search fails.
    pub fn optimise(
        &self,
        o: &OptimiseOverrides,
        progress: &mut dyn FnMut(&GenerationRecord) -> ControlFlow<()>,
    ) -> Result<Optimised, SpecError> {
        self.one_device_run()?;
        let budget = self.global_budget(o)?;
        let (index, resolution, options) = self.settings(&o.evaluate);
        let Samplings { fine, medium, coarse } = self.samplings(&self.workspace, resolution)?;
        let bounds = self.search_bounds();
        let (lo, hi) = self.device.workspace_bounds();
        let (rw_lo, rw_hi) = (self.frame.to_user(&lo), self.frame.to_user(&hi));
        for k in 0..3 {
            if bounds[k][1] < rw_lo[k] || bounds[k][0] > rw_hi[k] {
                return Err(SpecError::Spec {
                    file: self.file.clone(),
                    message: format!(
                        "`optimise.bounds.{}` = [{}, {}] lies wholly outside the device's reach on that axis \
                         ([{:.1}, {:.1}] mm in this spec's frame): no placement can be feasible; widen or move the bounds",
                        crate::DOF_NAMES[k],
                        bounds[k][0],
                        bounds[k][1],
                        rw_lo[k],
                        rw_hi[k]
                    ),
                });
            }
        }
        let start = o.evaluate.placement.or(self.placement).unwrap_or_else(|| {
            Placement::new([0, 1, 2].map(|k| 0.5 * (bounds[k][0] + bounds[k][1])), nalgebra::UnitQuaternion::identity())
        });
        let field = self.field(index);
        let seed = o.seed.unwrap_or(self.optimise.seed);
        let problem = PlacementProblem {
            fine: &fine,
            medium: &medium,
            coarse: &coarse,
            field: &field,
            options,
            start,
            free: self.optimise.free,
            yaw_axis: self.optimise.bounds.iter().all(Option::is_none).then(|| {
                let axis = self.frame.to_user(&nalgebra::Point3::origin());
                [axis.x, axis.z]
            }),
            bounds,
            max_tilt_deg: self.optimise.max_tilt_deg,
            min_reachable: self.optimise.min_reachable,
            seed,
            budget,
            refine_budget: DEFAULT_REFINE_BUDGET,
            polish_budget: DEFAULT_POLISH_BUDGET,
            // A limit past Duration::MAX (about 5.8e11 years) is no limit.
            time_limit: self.optimise.time_limit_s.and_then(|s| Duration::try_from_secs_f64(s).ok()),
            cancel: o.cancel.clone().unwrap_or_default(),
        };
        let result = optimise_placement(&problem, progress).map_err(|source| SpecError::Optimiser { source })?;
        let best = self.report(&fine, &result.placement, &o.evaluate);
        let baseline = self.placement.map(|p| self.report(&fine, &p, &o.evaluate));
        let sensitivity = sensitivity(&fine, &field, &options, &result.placement, 5.0, 5.0)
            .into_iter()
            .map(SensitivityReport::from)
            .collect();
        let report = OptimisationReport {
            best,
            feasible: result.feasible,
            baseline,
            optimiser: OptimiserReport {
                method: "bipop-cma-es (coarse) + local cma-es refinement (medium, fine)".to_owned(),
                evaluations: result.evaluations,
                seconds: result.seconds,
                restarts: result.restarts,
                seed,
                converged: result.converged,
            },
            sensitivity,
        };
        Ok(Optimised { report, history: result.history, placement: result.placement })
    }
}
