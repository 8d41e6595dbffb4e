//! Several devices around one fixed task: the search over all their mounts together.
//!
//! ## Parametrisation
//! The task (the EW) is fixed in its own frame; each device has a **mount**, the rigid transform from its frame
//! to the task frame (`p_task = mount·p_device`, mm). A device's search coordinates are `[x, y, z, δx, δy, δz]`:
//! the mount's translation (mm) and a rotation vector δ (radians inside) of an extra turn of the device about
//! the task's axes through its origin, on top of the start rotation: `R = exp(δ)·R₀`. Its locked coordinates
//! keep their start values; the search vector is the devices' free coordinates one after another.
//!
//! ## Objective
//! Device k scores μ_v,k over its own EW (its parts) placed at `mount_k⁻¹` ([`Placement::of_mount`]); the
//! devices' values are combined by [`Combine`]. The violation is the sum of every device's shortfall of
//! `min_reachable` plus the problem's extra [`MountsProblem::constraint`] (e.g. a clearance between bodies),
//! penalised as in the one-device search (`crate::placement_search`). The stages (coarse, medium, fine),
//! determinism, the deadline and cancellation are those of the one-device search.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use muplace_core::{Axis, ManipulabilityField, Symmetry};
use muplace_geometry::{EvaluationOptions, Placement, SampledWorkspace, Score, score};
use nalgebra::{Isometry3, Translation3};

use crate::placement_search::{Decoder, penalised};
use crate::staged::{Judged, Level, StageSettings, Staged, run_stages};
use crate::{GenerationRecord, OptimError};

/// How the devices' μ_v combine into the value the search maximises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Combine {
    /// The lowest μ_v of the devices (the worse hand decides).
    #[default]
    Min,
    /// Σ weight_k · μ_v,k.
    WeightedSum,
}

impl Combine {
    /// The combined value of per-device μ_v `values` with `weights`.
    ///
    /// ```
    /// use muplace_optim::Combine;
    /// assert_eq!(Combine::Min.combine(&[0.7, 0.5], &[1.0, 3.0]), 0.5);
    /// assert_eq!(Combine::WeightedSum.combine(&[0.5, 0.25], &[1.0, 2.0]), 1.0);
    /// ```
    #[must_use]
    pub fn combine(self, values: &[f64], weights: &[f64]) -> f64 {
        match self {
            Self::Min => values.iter().copied().fold(f64::INFINITY, f64::min),
            Self::WeightedSum => values.iter().zip(weights).map(|(v, w)| v * w).sum(),
        }
    }
}

/// One device of a [`MountsProblem`].
#[derive(Clone)]
pub struct MountedDevice<'a> {
    /// Its EW (the parts it must work in) at the spec's resolution, sampled in the task frame.
    pub fine: &'a SampledWorkspace,
    /// The same at the refinement's resolution.
    pub medium: &'a SampledWorkspace,
    /// The same at the exploration's resolution.
    pub coarse: &'a SampledWorkspace,
    /// Its μ and reachability, in its own frame.
    pub field: &'a dyn ManipulabilityField,
    /// Unreachable policy and bands.
    pub options: EvaluationOptions,
    /// Start mount (device frame → task frame): locked degrees of freedom keep its values.
    pub start: Isometry3<f64>,
    /// Which of x, y, z, rx, ry, rz are free.
    pub free: [bool; 6],
    /// Bounds of x, y, z (mm, the mount's translation) and of δx, δy, δz (degrees, the extra turn's rotation
    /// vector), in that order.
    pub bounds: [[f64; 2]; 6],
    /// Required reachable fraction of its EW.
    pub min_reachable: f64,
    /// Its weight in [`Combine::WeightedSum`].
    pub weight: f64,
}

/// The best mounts after one generation of [`optimise_mounts`].
pub type MountsRecord = GenerationRecord<Vec<Isometry3<f64>>>;

/// An extra constraint on the mounts: its violation (0 when met, growing with the miss).
pub type MountConstraint<'a> = &'a (dyn Fn(&[Isometry3<f64>]) -> f64 + Sync);

/// What to search: every device's mount together.
#[derive(Clone)]
pub struct MountsProblem<'a> {
    /// The devices.
    pub devices: Vec<MountedDevice<'a>>,
    /// How their μ_v combine.
    pub combine: Combine,
    /// An extra constraint on the mounts (e.g. the clearance between the devices' bodies), or none.
    pub constraint: Option<MountConstraint<'a>>,
    /// Seed of the search.
    pub seed: u64,
    /// Evaluations of the global search.
    pub budget: usize,
    /// Evaluations of the refinement.
    pub refine_budget: usize,
    /// Evaluations of the polish.
    pub polish_budget: usize,
    /// Wall-clock limit of the whole search.
    pub time_limit: Option<Duration>,
    /// Set to stop the search; the best so far is returned with `converged = false`.
    pub cancel: Arc<AtomicBool>,
}

/// The outcome of a [`MountsProblem`] search.
#[derive(Debug, Clone, PartialEq)]
pub struct MountsResult {
    /// The best mounts, one per device.
    pub mounts: Vec<Isometry3<f64>>,
    /// Each device's score at the fine resolution.
    pub scores: Vec<Score>,
    /// The combined value of the scores.
    pub value: f64,
    /// Whether every device meets its `min_reachable` and the extra constraint holds.
    pub feasible: bool,
    /// Evaluations used (each scores every device).
    pub evaluations: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Restarts of the global search.
    pub restarts: usize,
    /// False when stopped by the budget's end with a run unfinished, a deadline or cancellation.
    pub converged: bool,
    /// The best mounts after every generation.
    pub history: Vec<MountsRecord>,
}

/// The weight of the yaw tie-break: the objective loses this times the squared yaw (radians) at which each
/// yaw-symmetric device sees its EW's centroid. μ does not change with a device's yaw about its own axis
/// ([`Symmetry::Yaw`]), so without it the objective is flat along that turn (up to the yaw limits and the
/// bodies' clearance) and the local stages' spread never shrinks there; 1e-9 is far below any μ_v difference the
/// samplings resolve.
const YAW_TIE: f64 = 1e-9;

struct Judge<'a> {
    problem: &'a MountsProblem<'a>,
    decoders: Vec<Decoder>,
    weights: Vec<f64>,
}

impl Judge<'_> {
    fn scores(&self, level: Level, mounts: &[Isometry3<f64>]) -> Vec<Score> {
        self.problem
            .devices
            .iter()
            .zip(mounts)
            .map(|(d, mount)| {
                let samples = match level {
                    Level::Coarse => d.coarse,
                    Level::Medium => d.medium,
                    Level::Fine => d.fine,
                };
                score(samples, d.field, &Placement::of_mount(mount, &samples.centroid()), &d.options)
            })
            .collect()
    }
}

impl Staged for Judge<'_> {
    type Candidate = Vec<Isometry3<f64>>;

    fn decode(&self, x: &[f64]) -> Self::Candidate {
        let mut at = 0;
        self.decoders
            .iter()
            .map(|d| {
                let (t, r) = d.pose(&x[at..]);
                at += d.dims();
                Isometry3::from_parts(Translation3::from(t), r)
            })
            .collect()
    }

    fn judge(&self, level: Level, mounts: &Self::Candidate) -> Judged {
        let scores = self.scores(level, mounts);
        let values: Vec<f64> = scores.iter().map(|s| s.mu_v).collect();
        let reach: f64 = self
            .problem
            .devices
            .iter()
            .zip(&scores)
            .map(|(d, s)| (d.min_reachable - s.reachable_fraction).max(0.0))
            .sum();
        let extra = self.problem.constraint.map_or(0.0, |c| c(mounts).max(0.0));
        let violation = reach + extra;
        let value = self.problem.combine.combine(&values, &self.weights);
        let tie: f64 = self
            .problem
            .devices
            .iter()
            .zip(mounts)
            .filter(|(d, _)| d.field.device().symmetry() == Symmetry::Yaw { axis: Axis::Y })
            .map(|(d, mount)| {
                let at = Placement::of_mount(mount, &d.fine.centroid()).position;
                at.x.atan2(at.z).powi(2)
            })
            .sum();
        Judged { objective: penalised(value, violation) - YAW_TIE * tie, reach: -violation, violation }
    }
}

/// Search the mounts of every device of `problem` together for the highest combined μ_v (the stages of
/// [`crate::optimise_placement`]). `observer` sees every generation's best mounts and may stop the search.
///
/// # Errors
/// [`OptimError::ZeroDimension`] without a device or a free degree of freedom, [`OptimError::InvertedBounds`]
/// for reversed bounds, and as [`crate::maximise`] for a malformed search (a budget below one generation).
pub fn optimise_mounts(
    problem: &MountsProblem<'_>,
    mut observer: impl FnMut(&MountsRecord) -> ControlFlow<()>,
) -> Result<MountsResult, OptimError> {
    let started = Instant::now();
    if problem.devices.is_empty() {
        return Err(OptimError::ZeroDimension);
    }
    let mut settings = StageSettings {
        start: Vec::new(),
        lower: Vec::new(),
        upper: Vec::new(),
        widths: Vec::new(),
        medium_step: Vec::new(),
        fine_step: Vec::new(),
        budget: problem.budget,
        restart_patience: None,
        refine_budget: problem.refine_budget,
        polish_budget: problem.polish_budget,
        seed: problem.seed,
        deadline: problem.time_limit.and_then(|t| started.checked_add(t)),
        cancel: problem.cancel.clone(),
    };
    let mut decoders = Vec::with_capacity(problem.devices.len());
    for d in &problem.devices {
        let t = d.start.translation.vector;
        let decoder = Decoder { free: d.free, start: [t.x, t.y, t.z, 0.0, 0.0, 0.0], start_rotation: d.start.rotation };
        let mut lower = [0.0; 6];
        let mut upper = [0.0; 6];
        let mut start = decoder.start;
        for k in 0..6 {
            let unit = if k < 3 { 1.0 } else { std::f64::consts::PI / 180.0 };
            let [lo, hi] = d.bounds[k].map(|b| b * unit);
            if lo > hi || !lo.is_finite() || !hi.is_finite() {
                return Err(OptimError::InvertedBounds { index: settings.lower.len() + k, lower: lo, upper: hi });
            }
            lower[k] = lo;
            // A degenerate bound pins the coordinate; the start is moved into the box.
            upper[k] = if hi - lo < 1e-9 { lo + 1e-9 } else { hi };
            start[k] = start[k].clamp(lower[k], upper[k]);
        }
        let widths: [f64; 6] = std::array::from_fn(|k| upper[k] - lower[k]);
        let medium = (2.0 * d.coarse.resolution_mm()).max(d.medium.resolution_mm());
        let h = d.fine.resolution_mm();
        settings.start.extend(decoder.encode(start));
        settings.lower.extend(decoder.encode(lower));
        settings.upper.extend(decoder.encode(upper));
        settings.widths.extend(decoder.encode(widths));
        settings.medium_step.extend(decoder.encode([medium, medium, medium, 0.1, 0.1, 0.1]));
        settings.fine_step.extend(decoder.encode([0.5 * h, 0.5 * h, 0.5 * h, 0.01, 0.01, 0.01]));
        decoders.push(decoder);
    }
    if settings.start.is_empty() {
        return Err(OptimError::ZeroDimension);
    }
    let judge = Judge { problem, decoders, weights: problem.devices.iter().map(|d| d.weight).collect() };
    let outcome = run_stages(&judge, &settings, &mut observer)?;
    let scores = judge.scores(Level::Fine, &outcome.best);
    let values: Vec<f64> = scores.iter().map(|s| s.mu_v).collect();
    Ok(MountsResult {
        value: problem.combine.combine(&values, &judge.weights),
        mounts: outcome.best,
        scores,
        feasible: outcome.feasible,
        evaluations: outcome.evaluations,
        seconds: started.elapsed().as_secs_f64(),
        restarts: outcome.restarts,
        converged: outcome.converged,
        history: outcome.history,
    })
}
