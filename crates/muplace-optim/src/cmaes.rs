//! A small, deterministic CMA-ES with IPOP and BIPOP restarts.
//!
//! # Algorithm
//!
//! One run is the standard CMA-ES of Hansen's tutorial ("The CMA Evolution Strategy: A Tutorial",
//! arXiv:1604.00772, 2016): weighted recombination with positive weights
//! `w_i ∝ ln((λ+1)/2) − ln i` over the best `μ = ⌊λ/2⌋` points, cumulative step-size adaptation
//! (CSA) with the `h_σ` stall of the rank-one path, and the rank-one + rank-μ covariance update with
//! the tutorial's default learning rates. The eigendecomposition of `C` (nalgebra's
//! `SymmetricEigen`) is refreshed lazily, every `max(1, ⌊1 / (10 n (c_1 + c_μ))⌋)` generations.
//!
//! A run ends on the usual criteria (tutorial, appendix B.3): `TolFun`, `TolX`, `NoEffectAxis`,
//! `NoEffectCoord`, `EqualFunValues`, `Stagnation`, `MaxIter`, `ConditionCov` (condition number of
//! `C` above 1e14), `TolUpSigma`, and a guard against numerical breakdown (non-finite state or an
//! eigendecomposition that fails). After that it is restarted according to [`RestartStrategy`]:
//!
//! * **IPOP** (Auger & Hansen 2005): every restart doubles the population.
//! * **BIPOP** (Hansen 2009, "Benchmarking a BI-population CMA-ES on the BBOB-2009 function
//!   testbed"): two interleaved regimes. The *large* regime doubles the population like IPOP and
//!   starts with the initial step size; the *small* regime draws `λ_s = ⌊λ_def (λ_l / (2 λ_def))^(U²)⌋`
//!   and `σ_s = σ_0 · 10^(−2U')` (U, U' uniform in [0, 1], `λ_l` the latest large population) and
//!   is limited to half the evaluations of the latest large run. Each restart takes the regime that
//!   has used fewer evaluations so far (the first run counts for neither, so the first restart is a
//!   large one).
//!
//! Every restart starts from a fresh mean drawn uniformly in the box (a coordinate with an
//! infinite bound: the initial mean plus a normal perturbation of one initial standard deviation).
//!
//! # Boundaries: periodic reflection
//!
//! The box is handled by reflection, with no resampling and no penalty. CMA-ES runs unchanged on
//! the *mirrored extension* `g(x) = f(reflect(x))` of the objective, where `reflect` folds every
//! coordinate into `[lower, upper]` like a light ray between two mirrors (period `2·(upper −
//! lower)`; one-sided boxes mirror once). The objective only ever sees the reflected points, which
//! lie in the box exactly, and the distribution is updated with the unreflected samples, so the
//! algorithm's invariances and step-size control are not biased by the boundary. An optimum on the
//! boundary becomes an interior optimum (with a kink) of `g`, which CMA-ES handles well. The
//! distribution mean itself may lie outside the box; [`Progress::mean`] reports it reflected.
//!
//! # Determinism
//!
//! All randomness comes from one [`rand_chacha::ChaCha8Rng`] seeded with
//! [`CmaesSettings::seed`]; normal deviates are drawn with Marsaglia's polar method written here,
//! and uniform deviates from the top 53 bits of `next_u64`. The objective scores a whole population
//! per call, so it can be evaluated in parallel (e.g. with rayon's order-preserving `par_iter`)
//! without affecting the result: the same settings and seed give bit-identical results on the
//! same platform. (Across platforms, the last bits of `ln`/`exp`/`sqrt`-dependent values may in
//! principle differ with the system's libm.) Only a wall-clock [`CmaesSettings::deadline`] or
//! cancellation makes the *stopping point* depend on timing.
//!
//! # Why not the `cmaes` crate
//!
//! The `cmaes` crate (0.2) works, but it depends on nalgebra 0.33, rand 0.8 and statrs, i.e. a
//! second nalgebra and a second rand in a workspace pinned to nalgebra 0.35 and rand 0.10 (see the
//! project's DEPENDENCIES.md). A CMA-ES is a few hundred lines, and owning them keeps the details
//! that matter here under control: bit-for-bit determinism, population-at-once evaluation,
//! reflection at the bounds, a cancel flag and an evaluation budget that is never exceeded.

use std::fmt;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

use crate::error::OptimError;

/// Largest condition number of the covariance matrix before a run is stopped (`ConditionCov`).
const CONDITION_LIMIT: f64 = 1e14;
/// `TolUpSigma`: the run stops when `σ / σ_start > TOL_UP_SIGMA · sqrt(max eigenvalue of C)`.
const TOL_UP_SIGMA: f64 = 1e20;
/// The smallest population CMA-ES can work with (μ = 1).
const MIN_POPULATION: usize = 2;

/// What happens after a run of CMA-ES has converged (or stalled).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum RestartStrategy {
    /// A single run, no restarts.
    None,
    /// Restart with a doubled population each time (IPOP-CMA-ES).
    Ipop,
    /// Interleave large-population (IPOP-like) and small-population restarts with small random
    /// step sizes (BIPOP-CMA-ES). The default: the most robust on multimodal problems.
    #[default]
    Bipop,
}

/// The settings of a search. Build one with [`CmaesSettings::new`], [`CmaesSettings::in_box`] or
/// struct-update syntax over [`Default`], then pass it to [`maximise`] or [`maximise_with`].
///
/// The initial search distribution is `N(mean, σ² · diag(scale)²)`, i.e. coordinate `i` starts
/// with standard deviation `sigma · scale[i]`. CMA-ES works in the coordinates `x_i / scale_i`,
/// so `scale` is also what the covariance starts from and what `tol_x` is measured in.
///
/// [`Default`] gives an **empty mean** (and so a [`OptimError::ZeroDimension`] error): always set
/// `mean`.
#[derive(Debug, Clone)]
pub struct CmaesSettings {
    /// The initial mean, one entry per coordinate. Its length is the problem dimension. If it lies
    /// outside the box it is clamped into it. Default: empty.
    pub mean: Vec<f64>,
    /// The initial step size σ₀ (> 0), in units of `scale`. Default 1.0; a third of the range in
    /// which the optimum is expected is a good choice.
    pub sigma: f64,
    /// Per-coordinate scaling (each > 0), or empty for all ones. Default: empty.
    pub scale: Vec<f64>,
    /// Lower bounds, one per coordinate (−∞ allowed), or empty for no lower bounds.
    /// Default: empty.
    pub lower: Vec<f64>,
    /// Upper bounds, one per coordinate (+∞ allowed), or empty for no upper bounds. A coordinate
    /// with `lower == upper` is accepted and held fixed, but it still costs a dimension: prefer
    /// leaving it out of the problem. Default: empty.
    pub upper: Vec<f64>,
    /// The population size λ of the first run (≥ 2), or `None` for the default
    /// `4 + ⌊3 ln n⌋` (see [`CmaesSettings::default_population`]). Default `None`.
    pub population: Option<usize>,
    /// The restart strategy. Default [`RestartStrategy::Bipop`].
    pub restarts: RestartStrategy,
    /// The largest number of restarts. With BIPOP only the large-population restarts count (the
    /// interleaved small-population runs are limited by the budget balance of the two regimes), as
    /// in Hansen 2009. Default 9.
    pub max_restarts: usize,
    /// The total evaluation budget over all runs. It is never exceeded: the search stops when the
    /// next population would not fit. Default 100 000.
    pub max_evaluations: usize,
    /// An optional wall-clock deadline, checked after every generation. Default `None`.
    pub deadline: Option<Instant>,
    /// A cancellation flag, checked after every generation (after the observer has been called).
    /// Set it from any thread, or from the observer, to stop the search. Cloning the settings
    /// shares the flag. Default: a fresh flag that is not set.
    pub cancel: Arc<AtomicBool>,
    /// Stop as soon as the best value found is ≥ this. Default `None`.
    pub target: Option<f64>,
    /// `TolFun` (≥ 0): a run has converged when the best values of its last `10 + ⌈30 n / λ⌉`
    /// generations, and all values of the current generation, lie within a range below this.
    /// 0 disables it. Default 1e-12.
    pub tol_fun: f64,
    /// `TolX` (≥ 0), relative to `sigma`: a run has converged when, in every coordinate, the
    /// standard deviation and the evolution path are both below `tol_x · sigma · scale[i]`.
    /// 0 disables it. Default 1e-11.
    pub tol_x: f64,
    /// `Stagnation`: the base window, in generations, of the stagnation test (the window is
    /// `base + ⌈0.2 t + 30 n / λ⌉` after `t` generations; the run stops when neither the median
    /// nor the best of the latest 20 generations improved on the first 20 of the window). `None`
    /// disables the test. Default `Some(120)` (Hansen).
    pub stagnation: Option<usize>,
    /// The seed of the random number generator. Default 0.
    pub seed: u64,
}

impl Default for CmaesSettings {
    fn default() -> Self {
        Self {
            mean: Vec::new(),
            sigma: 1.0,
            scale: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
            population: None,
            restarts: RestartStrategy::default(),
            max_restarts: 9,
            max_evaluations: 100_000,
            deadline: None,
            cancel: Arc::new(AtomicBool::new(false)),
            target: None,
            tol_fun: 1e-12,
            tol_x: 1e-11,
            stagnation: Some(120),
            seed: 0,
        }
    }
}

impl CmaesSettings {
    /// Unbounded settings with the given initial mean and step size; everything else default.
    ///
    /// ```
    /// use muplace_optim::{CmaesSettings, RestartStrategy};
    ///
    /// let settings = CmaesSettings {
    ///     restarts: RestartStrategy::Ipop,
    ///     seed: 7,
    ///     ..CmaesSettings::new(vec![1.0, 2.0, 3.0], 0.5)
    /// };
    /// assert_eq!(settings.mean.len(), 3);
    /// assert!(settings.validate().is_ok());
    /// ```
    #[must_use]
    pub fn new(mean: Vec<f64>, sigma: f64) -> Self {
        Self { mean, sigma, ..Self::default() }
    }

    /// Settings for a search in the box `[lower, upper]`: the mean starts at the centre, `scale`
    /// is the width of each interval and `sigma` is 0.3, so each coordinate starts with a standard
    /// deviation of 30 % of its interval. Every interval must be finite and non-empty (this is
    /// checked when the search starts, or by [`CmaesSettings::validate`]).
    ///
    /// ```
    /// use muplace_optim::CmaesSettings;
    ///
    /// let settings = CmaesSettings::in_box(vec![-1.0, 0.0], vec![1.0, 10.0]);
    /// assert_eq!(settings.mean, vec![0.0, 5.0]);
    /// assert_eq!(settings.scale, vec![2.0, 10.0]);
    /// assert!(settings.validate().is_ok());
    /// ```
    #[must_use]
    pub fn in_box(lower: Vec<f64>, upper: Vec<f64>) -> Self {
        let mean = lower.iter().zip(&upper).map(|(&l, &u)| l + 0.5 * (u - l)).collect();
        let scale = lower.iter().zip(&upper).map(|(&l, &u)| u - l).collect();
        Self { mean, sigma: 0.3, scale, lower, upper, ..Self::default() }
    }

    /// The default population size `4 + ⌊3 ln n⌋` for an `n`-dimensional problem (4 for `n ≤ 1`).
    ///
    /// ```
    /// use muplace_optim::CmaesSettings;
    ///
    /// assert_eq!(CmaesSettings::default_population(1), 4);
    /// assert_eq!(CmaesSettings::default_population(6), 9);
    /// assert_eq!(CmaesSettings::default_population(10), 10);
    /// ```
    #[must_use]
    pub fn default_population(n: usize) -> usize {
        if n <= 1 { 4 } else { 4 + (3.0 * (n as f64).ln()).floor() as usize }
    }

    /// Checks the settings without running anything.
    ///
    /// # Errors
    ///
    /// The same errors [`maximise`] reports before its first evaluation: an empty mean, vectors
    /// of the wrong length, non-finite or non-positive entries, inverted bounds, an invalid
    /// scalar setting, a population below 2, or a budget smaller than one population.
    pub fn validate(&self) -> Result<(), OptimError> {
        Problem::new(self).map(|_| ())
    }
}

/// What the observer sees after every generation.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// The index of this generation over the whole search (0 for the first one).
    pub generation: usize,
    /// The evaluations made so far, this generation included.
    pub evaluations: usize,
    /// The index of the current run: 0 for the first run, `k` for the `k`-th restart.
    pub restart: usize,
    /// The regime of the current run.
    pub regime: Regime,
    /// The best point found so far (inside the box).
    pub best_x: &'a [f64],
    /// Its value.
    pub best_value: f64,
    /// The points evaluated in this generation (all inside the box).
    pub points: &'a [Vec<f64>],
    /// Their values, as returned by the objective (NaN shown as −∞).
    pub values: &'a [f64],
    /// The distribution mean after this generation's update, reflected into the box.
    pub mean: &'a [f64],
    /// The current global step size σ (in units of `scale`).
    pub sigma: f64,
}

/// The regime of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Regime {
    /// The first run, with the initial mean, step size and population.
    Initial,
    /// An IPOP restart, or a large-population BIPOP restart.
    Large,
    /// A small-population BIPOP restart.
    Small,
}

/// Why a single run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum RunStop {
    /// `TolFun`: the recent values lie within `tol_fun`.
    TolFun,
    /// `TolX`: the distribution has shrunk below `tol_x`.
    TolX,
    /// A step of 0.1 standard deviations along a principal axis no longer changes the mean.
    NoEffectAxis,
    /// A step of 0.2 standard deviations in a coordinate no longer changes the mean.
    NoEffectCoord,
    /// In more than a third of the last `n` generations the best and the `⌈0.1 + λ/4⌉`-th best
    /// value (at least the second best) were equal (a plateau).
    EqualFunValues,
    /// No improvement of the median and the best value over the stagnation window.
    Stagnation,
    /// The run's generation limit (`100 + 150 (n+3)² / √λ`, or the small-regime budget).
    MaxIterations,
    /// The condition number of the covariance matrix exceeded 1e14.
    ConditionNumber,
    /// σ grew by more than 1e20 times the largest standard deviation of `C` (divergence).
    TolUpSigma,
    /// The internal state became non-finite, or the eigendecomposition failed.
    NumericalBreakdown,
    /// The best value reached [`CmaesSettings::target`].
    TargetReached,
    /// The next generation would have exceeded the evaluation budget.
    MaxEvaluations,
    /// The deadline passed.
    Deadline,
    /// The cancel flag was set.
    Cancelled,
    /// The observer returned [`ControlFlow::Break`].
    StoppedByObserver,
}

impl RunStop {
    /// Whether this ends only the run (and a restart may follow) rather than the whole search.
    fn is_local(self) -> bool {
        !matches!(
            self,
            Self::TargetReached | Self::MaxEvaluations | Self::Deadline | Self::Cancelled | Self::StoppedByObserver
        )
    }
}

/// Why the whole search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Termination {
    /// The final run converged (`TolFun`, `TolX`, or the step size reached the floating-point
    /// resolution of the mean) and no restart was left.
    Converged,
    /// The best value reached [`CmaesSettings::target`].
    TargetReached,
    /// The final run stalled (stagnation, a plateau or its generation limit) and no restart was
    /// left.
    Stagnated,
    /// The final run hit a numerical limit (ill-conditioned covariance, divergence or non-finite
    /// state) and no restart was left.
    NumericalLimit,
    /// The evaluation budget would have been exceeded by the next generation or restart.
    MaxEvaluations,
    /// The deadline passed.
    Deadline,
    /// The cancel flag was set.
    Cancelled,
    /// The observer returned [`ControlFlow::Break`].
    StoppedByObserver,
}

impl Termination {
    /// A short kebab-case name, for logs and JSON.
    ///
    /// ```
    /// use muplace_optim::Termination;
    ///
    /// assert_eq!(Termination::MaxEvaluations.as_str(), "max-evaluations");
    /// assert_eq!(Termination::Converged.to_string(), "converged");
    /// ```
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::TargetReached => "target-reached",
            Self::Stagnated => "stagnated",
            Self::NumericalLimit => "numerical-limit",
            Self::MaxEvaluations => "max-evaluations",
            Self::Deadline => "deadline",
            Self::Cancelled => "cancelled",
            Self::StoppedByObserver => "stopped-by-observer",
        }
    }

    /// Whether the search ended on its own criteria rather than being cut short.
    fn is_converged(self) -> bool {
        matches!(self, Self::Converged | Self::TargetReached)
    }
}

impl fmt::Display for Termination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl From<RunStop> for Termination {
    fn from(stop: RunStop) -> Self {
        match stop {
            RunStop::TolFun | RunStop::TolX | RunStop::NoEffectAxis | RunStop::NoEffectCoord => Self::Converged,
            RunStop::EqualFunValues | RunStop::Stagnation | RunStop::MaxIterations => Self::Stagnated,
            RunStop::ConditionNumber | RunStop::TolUpSigma | RunStop::NumericalBreakdown => Self::NumericalLimit,
            RunStop::TargetReached => Self::TargetReached,
            RunStop::MaxEvaluations => Self::MaxEvaluations,
            RunStop::Deadline => Self::Deadline,
            RunStop::Cancelled => Self::Cancelled,
            RunStop::StoppedByObserver => Self::StoppedByObserver,
        }
    }
}

/// A summary of one run (the first run or a restart).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// The regime of the run.
    pub regime: Regime,
    /// Its population size λ.
    pub population: usize,
    /// Its initial step size σ.
    pub sigma0: f64,
    /// The generations it ran.
    pub generations: usize,
    /// The evaluations it made.
    pub evaluations: usize,
    /// The best value it found.
    pub best_value: f64,
    /// Why it ended.
    pub stop: RunStop,
}

/// The outcome of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct CmaesResult {
    /// The best point evaluated (inside the box).
    pub best_x: Vec<f64>,
    /// Its value (the maximum found; a NaN from the objective counts as −∞).
    pub best_value: f64,
    /// The total number of evaluations (never more than `max_evaluations`).
    pub evaluations: usize,
    /// The total number of generations over all runs.
    pub generations: usize,
    /// The number of restarts performed (runs − 1).
    pub restarts: usize,
    /// Why the search ended.
    pub termination: Termination,
    /// `true` when the search ended on its own criteria ([`Termination::Converged`] or
    /// [`Termination::TargetReached`]), `false` when it was cut short (budget, deadline,
    /// cancellation, observer) or its final run stalled.
    pub converged: bool,
    /// One summary per run, in order.
    pub runs: Vec<RunSummary>,
}

/// Maximises `objective` with CMA-ES and restarts; see [`maximise_with`] (this is it without an
/// observer).
///
/// ```
/// use muplace_optim::{maximise, CmaesSettings, RestartStrategy};
///
/// // Maximise −|x − (1, 2)|² in the box [−5, 5]²; the whole population is scored at once.
/// let settings = CmaesSettings {
///     restarts: RestartStrategy::None,
///     ..CmaesSettings::in_box(vec![-5.0, -5.0], vec![5.0, 5.0])
/// };
/// let result = maximise(&settings, |points: &[Vec<f64>]| {
///     points
///         .iter()
///         .map(|p| -((p[0] - 1.0).powi(2) + (p[1] - 2.0).powi(2)))
///         .collect()
/// })?;
/// assert!(result.converged);
/// assert!((result.best_x[0] - 1.0).abs() < 1e-5 && (result.best_x[1] - 2.0).abs() < 1e-5);
/// # Ok::<(), muplace_optim::OptimError>(())
/// ```
///
/// # Errors
///
/// As [`maximise_with`].
pub fn maximise<F>(settings: &CmaesSettings, objective: F) -> Result<CmaesResult, OptimError>
where
    F: FnMut(&[Vec<f64>]) -> Vec<f64>,
{
    maximise_with(settings, objective, |_: &Progress<'_>| ControlFlow::Continue(()))
}

/// Maximises `objective` with CMA-ES and restarts, calling `observer` after every generation.
///
/// The search **maximises**. `objective` receives one whole population (λ points, each of the
/// problem's dimension and inside the box) and must return one value per point, in order; higher
/// is better, and a NaN counts as −∞ (the worst). Because it sees the population at once, it may
/// evaluate the points in parallel; as long as each value depends only on its point, the result
/// does not depend on how.
///
/// `observer` gets a [`Progress`] after every generation (for progress bars and for recording the
/// search) and stops the search by returning [`ControlFlow::Break`]. The cancel flag, the target
/// and the deadline are checked after it, in that order, then the run's own stopping criteria.
///
/// ```
/// use std::ops::ControlFlow;
/// use muplace_optim::{maximise_with, CmaesSettings, Termination};
///
/// let settings = CmaesSettings::new(vec![3.0; 4], 1.0);
/// let mut seen = 0;
/// let result = maximise_with(
///     &settings,
///     |points: &[Vec<f64>]| points.iter().map(|p| -p.iter().map(|v| v * v).sum::<f64>()).collect(),
///     |progress| {
///         seen = progress.generation + 1;
///         if progress.generation == 9 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
///     },
/// )?;
/// assert_eq!((seen, result.generations), (10, 10));
/// assert_eq!(result.termination, Termination::StoppedByObserver);
/// assert!(!result.converged);
/// # Ok::<(), muplace_optim::OptimError>(())
/// ```
///
/// # Errors
///
/// Invalid settings (see [`CmaesSettings::validate`]), before anything is evaluated, and
/// [`OptimError::ObjectiveLength`] if the objective returns the wrong number of values.
pub fn maximise_with<F, O>(settings: &CmaesSettings, objective: F, observer: O) -> Result<CmaesResult, OptimError>
where
    F: FnMut(&[Vec<f64>]) -> Vec<f64>,
    O: FnMut(&Progress<'_>) -> ControlFlow<()>,
{
    let problem = Problem::new(settings)?;
    let mut driver = Driver {
        settings,
        sampler: Sampler::new(settings.seed),
        objective,
        observer,
        evaluations: 0,
        generations: 0,
        best_x: problem.mean0.clone(),
        best_value: f64::NEG_INFINITY,
        runs: Vec::new(),
        problem,
    };
    let termination = driver.search()?;
    Ok(CmaesResult {
        best_x: driver.best_x,
        best_value: driver.best_value,
        evaluations: driver.evaluations,
        generations: driver.generations,
        restarts: driver.runs.len().saturating_sub(1),
        termination,
        converged: termination.is_converged(),
        runs: driver.runs,
    })
}

/// The validated problem: bounds with infinities filled in, the clamped initial mean.
#[derive(Debug, Clone)]
struct Problem {
    n: usize,
    mean0: Vec<f64>,
    scale: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    sigma0: f64,
    lambda0: usize,
}

impl Problem {
    fn new(s: &CmaesSettings) -> Result<Self, OptimError> {
        let n = s.mean.len();
        if n == 0 {
            return Err(OptimError::ZeroDimension);
        }
        for (field, v) in [("scale", &s.scale), ("lower", &s.lower), ("upper", &s.upper)] {
            if !v.is_empty() && v.len() != n {
                return Err(OptimError::DimensionMismatch { field, expected: n, found: v.len() });
            }
        }
        finite_entries("mean", &s.mean)?;
        let scale = if s.scale.is_empty() {
            vec![1.0; n]
        } else {
            finite_entries("scale", &s.scale)?;
            if let Some((index, &value)) = s.scale.iter().enumerate().find(|(_, v)| **v <= 0.0) {
                return Err(OptimError::NotPositive { field: "scale", index, value });
            }
            s.scale.clone()
        };
        let lower = bounds("lower", &s.lower, n, f64::NEG_INFINITY)?;
        let upper = bounds("upper", &s.upper, n, f64::INFINITY)?;
        for (index, (&l, &u)) in lower.iter().zip(&upper).enumerate() {
            if l > u {
                return Err(OptimError::InvertedBounds { index, lower: l, upper: u });
            }
        }
        if !(s.sigma.is_finite() && s.sigma > 0.0) {
            return Err(invalid("sigma", s.sigma, "a finite number > 0"));
        }
        for (field, value) in [("tol_fun", s.tol_fun), ("tol_x", s.tol_x)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(invalid(field, value, "a finite number >= 0"));
            }
        }
        if let Some(t) = s.target.filter(|t| t.is_nan()) {
            return Err(invalid("target", t, "a number (not NaN)"));
        }
        let lambda0 = s.population.unwrap_or_else(|| CmaesSettings::default_population(n));
        if lambda0 < MIN_POPULATION {
            return Err(OptimError::PopulationTooSmall { population: lambda0, minimum: MIN_POPULATION });
        }
        if s.max_evaluations < lambda0 {
            return Err(OptimError::BudgetTooSmall { budget: s.max_evaluations, population: lambda0 });
        }
        let mean0 = s.mean.iter().zip(lower.iter().zip(&upper)).map(|(&m, (&l, &u))| m.clamp(l, u)).collect();
        Ok(Self { n, mean0, scale, lower, upper, sigma0: s.sigma, lambda0 })
    }

    /// Maps internal coordinates `u` (x / scale) to the point the objective sees.
    fn to_x(&self, u: &DVector<f64>, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = reflect(u[i] * self.scale[i], self.lower[i], self.upper[i]);
        }
    }
}

fn finite_entries(field: &'static str, v: &[f64]) -> Result<(), OptimError> {
    match v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        Some((index, &value)) => Err(OptimError::NonFinite { field, index, value }),
        None => Ok(()),
    }
}

fn bounds(field: &'static str, v: &[f64], n: usize, unbounded: f64) -> Result<Vec<f64>, OptimError> {
    if v.is_empty() {
        return Ok(vec![unbounded; n]);
    }
    // A bound may be infinite only in the "unbounded" direction.
    match v.iter().enumerate().find(|(_, b)| b.is_nan() || (b.is_infinite() && b.signum() != unbounded.signum())) {
        Some((index, &value)) => Err(OptimError::InvalidBound { field, index, value }),
        None => Ok(v.to_vec()),
    }
}

fn invalid(field: &'static str, value: f64, expected: &'static str) -> OptimError {
    OptimError::InvalidSetting { field, value, expected }
}

/// Folds `x` into `[lo, hi]` by mirror reflection at the bounds (periodic with period
/// `2 (hi − lo)` for a finite interval, a single mirror for a one-sided one). Points inside are
/// returned unchanged; the result always lies in `[lo, hi]`.
fn reflect(x: f64, lo: f64, hi: f64) -> f64 {
    if (lo..=hi).contains(&x) {
        return x;
    }
    let folded = match (lo.is_finite(), hi.is_finite()) {
        (true, true) => {
            let width = hi - lo;
            let period = 2.0 * width;
            let mut t = (x - lo).rem_euclid(period);
            if t > width {
                t = period - t;
            }
            lo + t
        }
        (true, false) => 2.0 * lo - x,
        (false, true) => 2.0 * hi - x,
        (false, false) => x,
    };
    // Rounding (or an overflowing width) must never put a point outside the box.
    if folded.is_finite() { folded.clamp(lo, hi) } else { x.clamp(lo, hi) }
}

/// Uniform and normal deviates from one ChaCha8 stream.
struct Sampler {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Sampler {
    fn new(seed: u64) -> Self {
        Self { rng: ChaCha8Rng::seed_from_u64(seed), spare: None }
    }

    /// Uniform in [0, 1), with 53 random bits.
    fn uniform(&mut self) -> f64 {
        const INV_2_53: f64 = 1.0 / 9_007_199_254_740_992.0;
        (self.rng.next_u64() >> 11) as f64 * INV_2_53
    }

    /// Standard normal, by Marsaglia's polar method (pairs; the second one is kept for next time).
    fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        loop {
            let a = 2.0 * self.uniform() - 1.0;
            let b = 2.0 * self.uniform() - 1.0;
            let s = a * a + b * b;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare = Some(b * f);
                return a * f;
            }
        }
    }
}

/// The strategy parameters of one run (Hansen's tutorial, table 1, positive weights only).
#[derive(Debug, Clone)]
struct Params {
    lambda: usize,
    weights: Vec<f64>,
    mueff: f64,
    cs: f64,
    ds: f64,
    cc: f64,
    c1: f64,
    cmu: f64,
    chi_n: f64,
    eigen_interval: usize,
}

impl Params {
    fn new(n: usize, lambda: usize) -> Self {
        let nf = n as f64;
        let mu = (lambda / 2).max(1);
        let half = f64::midpoint(lambda as f64, 1.0);
        let raw: Vec<f64> = (1..=mu).map(|i| half.ln() - (i as f64).ln()).collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let ds = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        let eigen_interval = ((1.0 / ((c1 + cmu) * nf * 10.0)).floor() as usize).max(1);
        Self { lambda, weights, mueff, cs, ds, cc, c1, cmu, chi_n, eigen_interval }
    }
}

/// How the next run is set up.
#[derive(Debug, Clone)]
struct RunPlan {
    regime: Regime,
    lambda: usize,
    sigma: f64,
    /// The initial mean, in the objective's coordinates.
    mean_x: Vec<f64>,
    max_iter: usize,
}

/// The state of one CMA-ES run, in internal coordinates `u = x / scale`.
struct Run {
    p: Params,
    n: usize,
    mean: DVector<f64>,
    sigma: f64,
    sigma_start: f64,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    inv_sqrt_c: DMatrix<f64>,
    ps: DVector<f64>,
    pc: DVector<f64>,
    t: usize,
    last_eigen: usize,
    cond: f64,
    broken: bool,
    max_iter: usize,
    best_hist: Vec<f64>,
    median_hist: Vec<f64>,
    flat_hist: Vec<bool>,
}

/// The tolerances a run is checked against.
struct Tolerances {
    tol_fun: f64,
    /// `tol_x · σ₀` (internal units).
    tol_x: f64,
    stagnation: Option<usize>,
}

impl Run {
    fn new(problem: &Problem, plan: &RunPlan) -> Self {
        let n = problem.n;
        let mean = DVector::from_iterator(n, plan.mean_x.iter().zip(&problem.scale).map(|(&x, &s)| x / s));
        Self {
            p: Params::new(n, plan.lambda),
            n,
            mean,
            sigma: plan.sigma,
            sigma_start: plan.sigma,
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            inv_sqrt_c: DMatrix::identity(n, n),
            ps: DVector::zeros(n),
            pc: DVector::zeros(n),
            t: 0,
            last_eigen: 0,
            cond: 1.0,
            broken: false,
            max_iter: plan.max_iter,
            best_hist: Vec::new(),
            median_hist: Vec::new(),
            flat_hist: Vec::new(),
        }
    }

    /// Samples λ steps `y_k = B D z_k` and the points `reflect(scale ⊙ (m + σ y_k))`. Returns
    /// `false` (and evaluates nothing) if a sample is not finite.
    fn sample(
        &self,
        sampler: &mut Sampler,
        problem: &Problem,
        ys: &mut Vec<DVector<f64>>,
        points: &mut [Vec<f64>],
    ) -> bool {
        ys.clear();
        for point in points.iter_mut() {
            let z = DVector::from_fn(self.n, |_, _| sampler.normal());
            let y = &self.b * z.component_mul(&self.d);
            let u = &self.mean + &y * self.sigma;
            if u.iter().any(|v| !v.is_finite()) {
                return false;
            }
            problem.to_x(&u, point);
            if point.iter().any(|v| !v.is_finite()) {
                return false;
            }
            ys.push(y);
        }
        true
    }

    /// The CMA update from the ranked steps (`order` best first).
    fn tell(&mut self, ys: &[DVector<f64>], values: &[f64], order: &[usize]) {
        let p = &self.p;
        let n = self.n as f64;
        let mut y_w = DVector::zeros(self.n);
        for (w, &k) in p.weights.iter().zip(order) {
            y_w.axpy(*w, &ys[k], 1.0);
        }
        self.mean.axpy(self.sigma, &y_w, 1.0);

        let cs_factor = (p.cs * (2.0 - p.cs) * p.mueff).sqrt();
        self.ps *= 1.0 - p.cs;
        self.ps.axpy(cs_factor, &(&self.inv_sqrt_c * &y_w), 1.0);
        let gens = 2.0 * (self.t + 1) as f64;
        let ps_norm = self.ps.norm();
        let hsig = ps_norm / (1.0 - (1.0 - p.cs).powf(gens)).sqrt() / p.chi_n < 1.4 + 2.0 / (n + 1.0);
        let cc_factor = (p.cc * (2.0 - p.cc) * p.mueff).sqrt();
        self.pc *= 1.0 - p.cc;
        if hsig {
            self.pc.axpy(cc_factor, &y_w, 1.0);
        }
        let delta = if hsig { 0.0 } else { p.c1 * p.cc * (2.0 - p.cc) };
        self.c *= 1.0 - p.c1 - p.cmu + delta;
        self.c.ger(p.c1, &self.pc, &self.pc, 1.0);
        for (w, &k) in p.weights.iter().zip(order) {
            self.c.ger(p.cmu * w, &ys[k], &ys[k], 1.0);
        }

        self.sigma *= ((p.cs / p.ds) * (ps_norm / p.chi_n - 1.0)).min(1.0).exp();
        // Flat fitness: the best and the ⌈0.1 + λ/4⌉-th best (at least the second best) are
        // equal; widen the search.
        let k = ((0.1 + p.lambda as f64 / 4.0).ceil() as usize).clamp(2, p.lambda) - 1;
        let flat = values[order[0]].to_bits() == values[order[k]].to_bits();
        if flat {
            self.sigma *= (0.2 + p.cs / p.ds).exp();
        }

        self.best_hist.push(values[order[0]]);
        self.median_hist.push(values[order[order.len() / 2]]);
        self.flat_hist.push(flat);
        self.t += 1;

        let finite = self.sigma.is_finite()
            && self.sigma > 0.0
            && self.mean.iter().all(|v| v.is_finite())
            && self.ps.iter().all(|v| v.is_finite())
            && self.pc.iter().all(|v| v.is_finite())
            && self.c.iter().all(|v| v.is_finite());
        if !finite {
            self.broken = true;
            return;
        }
        if self.t - self.last_eigen >= p.eigen_interval {
            self.decompose();
        }
    }

    /// Refreshes `B`, `D` and `C^(-1/2)` from `C`.
    fn decompose(&mut self) {
        self.last_eigen = self.t;
        // Symmetrise (rounding makes the two triangles drift apart).
        let c = (&self.c + self.c.transpose()) * 0.5;
        self.c.copy_from(&c);
        let max_iter = 10_000 + 100 * self.n * self.n;
        let Some(eig) = SymmetricEigen::try_new(c, f64::EPSILON, max_iter) else {
            self.broken = true;
            return;
        };
        let (lo, hi) =
            eig.eigenvalues.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        if !(lo > 0.0 && hi.is_finite()) {
            self.broken = true;
            return;
        }
        self.cond = hi / lo;
        self.d = eig.eigenvalues.map(f64::sqrt);
        self.b = eig.eigenvectors;
        let inv_d = DMatrix::from_diagonal(&self.d.map(|v| 1.0 / v));
        self.inv_sqrt_c = &self.b * inv_d * self.b.transpose();
    }

    /// The run's own stopping criteria, after `tell`.
    #[allow(clippy::float_cmp, reason = "the no-effect tests compare exactly on purpose")]
    fn check_stop(&self, tol: &Tolerances, values: &[f64], order: &[usize]) -> Option<RunStop> {
        let n = self.n;
        let lambda = self.p.lambda;
        if self.broken {
            return Some(RunStop::NumericalBreakdown);
        }
        if self.cond > CONDITION_LIMIT {
            return Some(RunStop::ConditionNumber);
        }
        if self.sigma / self.sigma_start > TOL_UP_SIGMA * self.d.max() {
            return Some(RunStop::TolUpSigma);
        }
        if (0..n).all(|i| self.sigma * self.pc[i].abs() < tol.tol_x && self.sigma * self.c[(i, i)].sqrt() < tol.tol_x) {
            return Some(RunStop::TolX);
        }
        let window = 10 + (30.0 * n as f64 / lambda as f64).ceil() as usize;
        if self.t >= window {
            let hist = spread(self.best_hist[self.t - window..].iter().copied());
            let current = spread([values[order[0]], values[order[lambda - 1]]].into_iter());
            if hist < tol.tol_fun && current < tol.tol_fun {
                return Some(RunStop::TolFun);
            }
        }
        let axis = self.t % n;
        let step = 0.1 * self.sigma * self.d[axis];
        if (0..n).all(|j| self.mean[j] + step * self.b[(j, axis)] == self.mean[j]) {
            return Some(RunStop::NoEffectAxis);
        }
        if (0..n).any(|i| self.mean[i] + 0.2 * self.sigma * self.c[(i, i)].sqrt() == self.mean[i]) {
            return Some(RunStop::NoEffectCoord);
        }
        if self.t > n && 3 * self.flat_hist[self.t - n..].iter().filter(|f| **f).count() > n {
            return Some(RunStop::EqualFunValues);
        }
        if let Some(base) = tol.stagnation {
            let t = self.t as f64;
            let window = base + (0.2 * t + 30.0 * n as f64 / lambda as f64).ceil() as usize;
            let len = window.min(20);
            if len > 0 && self.t > window {
                let start = self.t - window;
                let old_best = median(&self.best_hist[start..start + len]);
                let new_best = median(&self.best_hist[self.t - len..]);
                let old_median = median(&self.median_hist[start..start + len]);
                let new_median = median(&self.median_hist[self.t - len..]);
                if new_best <= old_best && new_median <= old_median {
                    return Some(RunStop::Stagnation);
                }
            }
        }
        if self.t >= self.max_iter {
            return Some(RunStop::MaxIterations);
        }
        None
    }
}

/// `max − min` of the values, 0 when they are all equal (also for equal infinities).
#[allow(clippy::float_cmp, reason = "equal values, infinite ones included, have no spread")]
fn spread(values: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo == hi { 0.0 } else { hi - lo }
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let mid = v.len() / 2;
    if v.len() % 2 == 1 { v[mid] } else { 0.5 * (v[mid - 1] + v[mid]) }
}

/// The indices of `values`, best (largest) first; ties keep the lower index first.
fn ranking(values: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    order
}

/// NaN counts as −∞ and −0 as +0, so that the ranking is a plain total order.
fn sanitise(v: f64) -> f64 {
    if v.is_nan() { f64::NEG_INFINITY } else { v + 0.0 }
}

/// The evaluation budgets of the two BIPOP regimes.
#[derive(Debug, Default)]
struct Budgets {
    large: usize,
    small: usize,
    last_large: usize,
    large_restarts: u32,
}

/// Runs the restarts and keeps the global state.
struct Driver<'s, F, O> {
    settings: &'s CmaesSettings,
    problem: Problem,
    sampler: Sampler,
    objective: F,
    observer: O,
    evaluations: usize,
    generations: usize,
    best_x: Vec<f64>,
    best_value: f64,
    runs: Vec<RunSummary>,
}

impl<F, O> Driver<'_, F, O>
where
    F: FnMut(&[Vec<f64>]) -> Vec<f64>,
    O: FnMut(&Progress<'_>) -> ControlFlow<()>,
{
    fn search(&mut self) -> Result<Termination, OptimError> {
        let lambda0 = self.problem.lambda0;
        let mut plan = RunPlan {
            regime: Regime::Initial,
            lambda: lambda0,
            sigma: self.problem.sigma0,
            mean_x: self.problem.mean0.clone(),
            max_iter: self.default_max_iter(lambda0),
        };
        let mut budgets = Budgets::default();
        loop {
            let before = self.evaluations;
            let stop = self.run(&plan)?;
            let used = self.evaluations - before;
            match plan.regime {
                Regime::Initial => budgets.last_large = used,
                Regime::Large => {
                    budgets.large += used;
                    budgets.last_large = used;
                }
                Regime::Small => budgets.small += used,
            }
            if !stop.is_local() {
                return Ok(stop.into());
            }
            let Some(next) = self.next_plan(&mut budgets) else {
                return Ok(stop.into());
            };
            if next.lambda > self.settings.max_evaluations - self.evaluations {
                return Ok(Termination::MaxEvaluations);
            }
            plan = next;
        }
    }

    /// `MaxIter` of the tutorial: `100 + 150 (n+3)² / √λ`.
    fn default_max_iter(&self, lambda: usize) -> usize {
        let n3 = self.problem.n as f64 + 3.0;
        100 + (150.0 * n3 * n3 / (lambda as f64).sqrt()) as usize
    }

    /// The next restart, or `None` when the strategy has none left.
    fn next_plan(&mut self, budgets: &mut Budgets) -> Option<RunPlan> {
        let lambda0 = self.problem.lambda0;
        let large_allowed = (budgets.large_restarts as usize) < self.settings.max_restarts;
        let small = match self.settings.restarts {
            RestartStrategy::None => return None,
            RestartStrategy::Ipop => false,
            RestartStrategy::Bipop => budgets.small < budgets.large,
        };
        if !small && !large_allowed {
            return None;
        }
        let mean_x = self.restart_mean();
        if small {
            let lambda_large = lambda0.checked_mul(2_usize.checked_pow(budgets.large_restarts)?)?;
            let ratio = lambda_large as f64 / (2.0 * lambda0 as f64);
            let u = self.sampler.uniform();
            let lambda = ((lambda0 as f64 * ratio.powf(u * u)).floor() as usize).max(MIN_POPULATION);
            let sigma = self.problem.sigma0 * 10f64.powf(-2.0 * self.sampler.uniform());
            let max_iter = ((0.5 * budgets.last_large as f64 / lambda as f64).ceil() as usize).max(1);
            Some(RunPlan { regime: Regime::Small, lambda, sigma, mean_x, max_iter })
        } else {
            budgets.large_restarts += 1;
            let lambda = lambda0.checked_mul(2_usize.checked_pow(budgets.large_restarts)?)?;
            Some(RunPlan {
                regime: Regime::Large,
                lambda,
                sigma: self.problem.sigma0,
                mean_x,
                max_iter: self.default_max_iter(lambda),
            })
        }
    }

    /// A fresh mean: uniform in the box; a coordinate with an infinite bound gets the initial
    /// mean plus a normal step of one initial standard deviation (reflected into its half-line).
    fn restart_mean(&mut self) -> Vec<f64> {
        let pr = &self.problem;
        (0..pr.n)
            .map(|i| {
                let (lo, hi) = (pr.lower[i], pr.upper[i]);
                if lo.is_finite() && hi.is_finite() {
                    (lo + self.sampler.uniform() * (hi - lo)).clamp(lo, hi)
                } else {
                    let step = pr.sigma0 * pr.scale[i] * self.sampler.normal();
                    reflect(pr.mean0[i] + step, lo, hi)
                }
            })
            .collect()
    }

    /// One run of CMA-ES until a stopping criterion.
    fn run(&mut self, plan: &RunPlan) -> Result<RunStop, OptimError> {
        let settings = self.settings;
        let lambda = plan.lambda;
        let n = self.problem.n;
        let tol = Tolerances {
            tol_fun: settings.tol_fun,
            tol_x: settings.tol_x * self.problem.sigma0,
            stagnation: settings.stagnation,
        };
        let restart = self.runs.len();
        let mut run = Run::new(&self.problem, plan);
        let mut ys = Vec::with_capacity(lambda);
        let mut points = vec![vec![0.0; n]; lambda];
        let mut mean_x = vec![0.0; n];
        let start_evaluations = self.evaluations;
        let mut run_best = f64::NEG_INFINITY;
        let stop = loop {
            if lambda > settings.max_evaluations - self.evaluations {
                break RunStop::MaxEvaluations;
            }
            if !run.sample(&mut self.sampler, &self.problem, &mut ys, &mut points) {
                break RunStop::NumericalBreakdown;
            }
            let raw = (self.objective)(&points);
            if raw.len() != lambda {
                return Err(OptimError::ObjectiveLength { expected: lambda, found: raw.len() });
            }
            let values: Vec<f64> = raw.into_iter().map(sanitise).collect();
            self.evaluations += lambda;
            let order = ranking(&values);
            let top = order[0];
            if self.generations == 0 || values[top] > self.best_value {
                self.best_value = values[top];
                self.best_x.clone_from(&points[top]);
            }
            run_best = run_best.max(values[top]);

            run.tell(&ys, &values, &order);
            let local = run.check_stop(&tol, &values, &order);
            self.problem.to_x(&run.mean, &mut mean_x);
            let progress = Progress {
                generation: self.generations,
                evaluations: self.evaluations,
                restart,
                regime: plan.regime,
                best_x: &self.best_x,
                best_value: self.best_value,
                points: &points,
                values: &values,
                mean: &mean_x,
                sigma: run.sigma,
            };
            self.generations += 1;
            if (self.observer)(&progress).is_break() {
                break RunStop::StoppedByObserver;
            }
            if settings.cancel.load(Ordering::Acquire) {
                break RunStop::Cancelled;
            }
            if settings.target.is_some_and(|t| self.best_value >= t) {
                break RunStop::TargetReached;
            }
            if settings.deadline.is_some_and(|d| Instant::now() >= d) {
                break RunStop::Deadline;
            }
            if let Some(stop) = local {
                break stop;
            }
        };
        self.runs.push(RunSummary {
            regime: plan.regime,
            population: lambda,
            sigma0: plan.sigma,
            generations: run.t,
            evaluations: self.evaluations - start_evaluations,
            best_value: run_best,
            stop,
        });
        Ok(stop)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;

    fn minimise_to_max(f: impl Fn(&[f64]) -> f64) -> impl FnMut(&[Vec<f64>]) -> Vec<f64> {
        move |points: &[Vec<f64>]| points.iter().map(|p| -f(p)).collect()
    }

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }

    fn rosenbrock(x: &[f64]) -> f64 {
        x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
    }

    fn rastrigin(x: &[f64]) -> f64 {
        10.0 * x.len() as f64 + x.iter().map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos()).sum::<f64>()
    }

    /// A fixed random rotation (QR of a seeded Gaussian matrix).
    fn rotation(n: usize, seed: u64) -> DMatrix<f64> {
        let mut s = Sampler::new(seed);
        DMatrix::from_fn(n, n, |_, _| s.normal()).qr().q()
    }

    #[test]
    fn sphere_converges() -> Result<(), OptimError> {
        let settings = CmaesSettings { restarts: RestartStrategy::None, ..CmaesSettings::new(vec![1.0; 5], 0.5) };
        let r = maximise(&settings, minimise_to_max(sphere))?;
        assert!(r.converged, "{r:?}");
        assert_eq!(r.termination, Termination::Converged);
        assert!(-r.best_value < 1e-10, "{}", r.best_value);
        assert!(r.best_x.iter().all(|v| v.abs() < 1e-5));
        assert_eq!(r.restarts, 0);
        assert_eq!(r.runs.len(), 1);
        Ok(())
    }

    #[test]
    fn rotated_ellipsoid_converges() -> Result<(), OptimError> {
        let n = 8;
        let r_mat = rotation(n, 42);
        let ellipsoid = move |x: &[f64]| {
            let y = &r_mat * DVector::from_column_slice(x);
            (0..n).map(|i| 1e4_f64.powf(i as f64 / (n - 1) as f64) * y[i] * y[i]).sum::<f64>()
        };
        let settings =
            CmaesSettings { restarts: RestartStrategy::None, seed: 3, ..CmaesSettings::new(vec![2.0; n], 1.0) };
        let r = maximise(&settings, minimise_to_max(ellipsoid))?;
        assert!(r.converged, "{r:?}");
        assert!(-r.best_value < 1e-10, "{}", r.best_value);
        Ok(())
    }

    #[test]
    fn rosenbrock_6d_reaches_global_optimum() -> Result<(), OptimError> {
        let settings = CmaesSettings {
            restarts: RestartStrategy::Ipop,
            target: Some(-1e-10),
            seed: 1,
            ..CmaesSettings::new(vec![0.0; 6], 0.5)
        };
        let r = maximise(&settings, minimise_to_max(rosenbrock))?;
        assert!(-r.best_value < 1e-8, "{r:?}");
        assert!(r.best_x.iter().all(|v| (v - 1.0).abs() < 1e-3), "{r:?}");
        // Also without a target: the first run alone converges to 0 (not the local minimum).
        let plain = CmaesSettings { restarts: RestartStrategy::None, seed: 1, ..CmaesSettings::new(vec![0.0; 6], 0.5) };
        let r = maximise(&plain, minimise_to_max(rosenbrock))?;
        assert!(-r.best_value < 1e-8, "{r:?}");
        Ok(())
    }

    #[test]
    fn rastrigin_4d_bipop_reaches_global_optimum() -> Result<(), OptimError> {
        let settings = CmaesSettings {
            restarts: RestartStrategy::Bipop,
            mean: vec![3.0, -2.0, 4.0, 1.5],
            sigma: 2.0,
            lower: vec![-5.12; 4],
            upper: vec![5.12; 4],
            max_evaluations: 200_000,
            seed: 11,
            ..CmaesSettings::default()
        };
        let r = maximise(&settings, minimise_to_max(rastrigin))?;
        assert!(-r.best_value < 1e-6, "{:?}", (r.best_value, r.restarts, r.termination));
        assert!(r.best_x.iter().all(|v| v.abs() < 1e-3));
        assert!(r.restarts > 0, "a single run should not solve it: {:?}", r.runs);
        assert!(r.runs.iter().any(|run| run.regime == Regime::Large));
        Ok(())
    }

    #[test]
    fn bounds_are_respected() -> Result<(), OptimError> {
        // The optimum (10, −10, 0.5) lies outside in the first two coordinates; the third
        // coordinate is bounded below only.
        let lower = vec![-1.0, -2.0, 0.0];
        let upper = vec![1.0, 3.0, f64::INFINITY];
        let outside = RefCell::new(0_usize);
        let count = RefCell::new(0_usize);
        let settings = CmaesSettings {
            restarts: RestartStrategy::Ipop,
            max_restarts: 2,
            lower: lower.clone(),
            upper: upper.clone(),
            mean: vec![5.0, 0.0, 3.0], // outside: clamped
            sigma: 3.0,
            max_evaluations: 20_000,
            ..CmaesSettings::default()
        };
        let r = maximise(&settings, |points: &[Vec<f64>]| {
            *count.borrow_mut() += points.len();
            points
                .iter()
                .map(|p| {
                    for i in 0..3 {
                        if !(lower[i] <= p[i] && p[i] <= upper[i]) {
                            *outside.borrow_mut() += 1;
                        }
                    }
                    -((p[0] - 10.0).powi(2) + (p[1] + 10.0).powi(2) + (p[2] - 0.5).powi(2))
                })
                .collect()
        })?;
        assert_eq!(*outside.borrow(), 0);
        assert_eq!(*count.borrow(), r.evaluations);
        assert!((r.best_x[0] - 1.0).abs() < 1e-6, "{r:?}");
        assert!((r.best_x[1] + 2.0).abs() < 1e-6, "{r:?}");
        assert!((r.best_x[2] - 0.5).abs() < 1e-6, "{r:?}");
        Ok(())
    }

    fn trace(settings: &CmaesSettings) -> Result<(CmaesResult, Vec<u64>), OptimError> {
        let mut bits = Vec::new();
        let r = maximise_with(settings, minimise_to_max(rastrigin), |p: &Progress<'_>| {
            bits.extend(p.points.iter().flatten().map(|v| v.to_bits()));
            bits.push(p.sigma.to_bits());
            ControlFlow::Continue(())
        })?;
        Ok((r, bits))
    }

    #[test]
    fn runs_are_bit_identical() -> Result<(), OptimError> {
        let settings =
            CmaesSettings { max_evaluations: 5_000, seed: 99, ..CmaesSettings::in_box(vec![-5.0; 3], vec![5.0; 3]) };
        let (a, trace_a) = trace(&settings)?;
        let (b, trace_b) = trace(&settings)?;
        assert_eq!(a, b);
        assert_eq!(a.best_value.to_bits(), b.best_value.to_bits());
        assert_eq!(trace_a, trace_b);
        assert!(a.restarts > 0);
        let other = CmaesSettings { seed: 100, ..settings.clone() };
        let (_, trace_c) = trace(&other)?;
        assert_ne!(trace_a, trace_c);
        Ok(())
    }

    #[test]
    fn parallel_objective_gives_the_same_result() -> Result<(), OptimError> {
        let settings =
            CmaesSettings { max_evaluations: 3_000, seed: 5, ..CmaesSettings::in_box(vec![-5.12; 3], vec![5.12; 3]) };
        let serial = maximise(&settings, minimise_to_max(rastrigin))?;
        let parallel = maximise(&settings, |points: &[Vec<f64>]| {
            std::thread::scope(|scope| {
                let handles: Vec<_> = points
                    .chunks(3)
                    .map(|chunk| scope.spawn(move || chunk.iter().map(|p| -rastrigin(p)).collect::<Vec<_>>()))
                    .collect();
                handles.into_iter().flat_map(|h| h.join().unwrap_or_default()).collect()
            })
        })?;
        assert_eq!(serial, parallel);
        Ok(())
    }

    #[test]
    fn scale_handles_very_different_units() -> Result<(), OptimError> {
        // Coordinates in micro-units and in kilo-units; optimum at (3e-6, 2000).
        let settings =
            CmaesSettings { restarts: RestartStrategy::None, ..CmaesSettings::in_box(vec![0.0, 0.0], vec![1e-5, 1e4]) };
        let r = maximise(
            &settings,
            minimise_to_max(|x: &[f64]| ((x[0] - 3e-6) / 1e-6).powi(2) + ((x[1] - 2e3) / 1e3).powi(2)),
        )?;
        assert!(r.converged, "{r:?}");
        assert!((r.best_x[0] - 3e-6).abs() < 1e-11 && (r.best_x[1] - 2e3).abs() < 1e-2, "{r:?}");
        Ok(())
    }

    #[test]
    fn cancel_flag_stops_after_that_generation() -> Result<(), OptimError> {
        let settings = CmaesSettings::new(vec![1.0; 4], 1.0);
        let flag = Arc::clone(&settings.cancel);
        let r = maximise_with(&settings, minimise_to_max(sphere), |p: &Progress<'_>| {
            if p.generation == 4 {
                flag.store(true, Ordering::Release);
            }
            ControlFlow::Continue(())
        })?;
        assert_eq!(r.termination, Termination::Cancelled);
        assert!(!r.converged);
        assert_eq!(r.generations, 5);
        assert_eq!(r.evaluations, 5 * CmaesSettings::default_population(4));
        Ok(())
    }

    #[test]
    fn cancel_flag_set_beforehand_still_runs_one_generation() -> Result<(), OptimError> {
        let settings = CmaesSettings::new(vec![1.0; 2], 1.0);
        settings.cancel.store(true, Ordering::Release);
        let r = maximise(&settings, minimise_to_max(sphere))?;
        assert_eq!((r.termination, r.generations), (Termination::Cancelled, 1));
        assert!(r.best_value.is_finite());
        Ok(())
    }

    #[test]
    fn budget_is_never_exceeded() -> Result<(), OptimError> {
        for budget in [6, 7, 100, 1_000, 2_345] {
            let calls = RefCell::new(0_usize);
            let settings =
                CmaesSettings { max_evaluations: budget, ..CmaesSettings::in_box(vec![-5.12; 2], vec![5.12; 2]) };
            let r = maximise(&settings, |points: &[Vec<f64>]| {
                *calls.borrow_mut() += points.len();
                points.iter().map(|p| -rastrigin(p)).collect()
            })?;
            assert_eq!(*calls.borrow(), r.evaluations);
            assert!(r.evaluations <= budget, "{budget}: {r:?}");
            let largest = r.runs.iter().map(|run| run.population).max().unwrap_or(0);
            assert!(r.evaluations + 2 * largest > budget, "{budget}: {r:?}");
            assert_eq!(r.termination, Termination::MaxEvaluations);
            assert!(!r.converged);
        }
        Ok(())
    }

    #[test]
    fn past_deadline_stops_after_first_generation() -> Result<(), OptimError> {
        let settings = CmaesSettings { deadline: Some(Instant::now()), ..CmaesSettings::new(vec![1.0; 3], 1.0) };
        let r = maximise(&settings, minimise_to_max(sphere))?;
        assert_eq!((r.termination, r.generations), (Termination::Deadline, 1));
        Ok(())
    }

    #[test]
    fn ipop_doubles_the_population() -> Result<(), OptimError> {
        let settings =
            CmaesSettings { restarts: RestartStrategy::Ipop, max_restarts: 3, ..CmaesSettings::new(vec![1.0; 3], 1.0) };
        let r = maximise(&settings, minimise_to_max(sphere))?;
        let pops: Vec<usize> = r.runs.iter().map(|run| run.population).collect();
        assert_eq!(pops, vec![7, 14, 28, 56]);
        assert_eq!(r.restarts, 3);
        assert_eq!(r.termination, Termination::Converged);
        assert!(r.converged);
        Ok(())
    }

    #[test]
    fn bipop_interleaves_regimes() -> Result<(), OptimError> {
        let settings = CmaesSettings {
            max_restarts: 4,
            max_evaluations: 1_000_000,
            ..CmaesSettings::in_box(vec![-5.12; 3], vec![5.12; 3])
        };
        let r = maximise(&settings, minimise_to_max(rastrigin))?;
        assert_eq!(r.runs[0].regime, Regime::Initial);
        assert_eq!(r.runs[1].regime, Regime::Large);
        let large: Vec<usize> =
            r.runs.iter().filter(|run| run.regime == Regime::Large).map(|run| run.population).collect();
        assert_eq!(large, vec![14, 28, 56, 112]);
        let small: Vec<&RunSummary> = r.runs.iter().filter(|run| run.regime == Regime::Small).collect();
        assert!(!small.is_empty());
        assert!(small.iter().all(|run| run.population >= 7 && run.population <= 56));
        assert!(small.iter().all(|run| run.sigma0 <= 0.3 && run.sigma0 >= 0.003));
        let small_evals: usize = small.iter().map(|run| run.evaluations).sum();
        let large_evals: usize =
            r.runs.iter().filter(|run| run.regime == Regime::Large).map(|run| run.evaluations).sum();
        // The small regime stops getting runs once it has used as much as the large one.
        let last_small = small.last().map_or(0, |run| run.evaluations);
        assert!(small_evals - last_small < large_evals);
        assert_eq!(r.restarts, r.runs.len() - 1);
        Ok(())
    }

    #[test]
    fn nan_values_rank_last() -> Result<(), OptimError> {
        // NaN wherever x0 < 0: the search must still find the optimum at (1, 1).
        let settings = CmaesSettings { restarts: RestartStrategy::None, ..CmaesSettings::new(vec![2.0, 2.0], 1.0) };
        let r = maximise(&settings, |points: &[Vec<f64>]| {
            points
                .iter()
                .map(|p| if p[0] < 0.0 { f64::NAN } else { -((p[0] - 1.0).powi(2) + (p[1] - 1.0).powi(2)) })
                .collect()
        })?;
        assert!(-r.best_value < 1e-10, "{r:?}");
        Ok(())
    }

    #[test]
    fn all_nan_objective_terminates() -> Result<(), OptimError> {
        let settings = CmaesSettings::new(vec![0.0; 2], 1.0);
        let r = maximise(&settings, |points: &[Vec<f64>]| vec![f64::NAN; points.len()])?;
        assert!(r.best_value.is_infinite() && r.best_value < 0.0);
        assert!(r.evaluations <= settings.max_evaluations);
        Ok(())
    }

    fn error_of(settings: &CmaesSettings) -> Option<OptimError> {
        maximise(settings, minimise_to_max(sphere)).err()
    }

    #[test]
    fn invalid_vectors_are_errors() {
        let ok = CmaesSettings::new(vec![0.0; 2], 1.0);
        let with = |f: fn(&mut CmaesSettings)| {
            let mut s = ok.clone();
            f(&mut s);
            error_of(&s)
        };
        assert_eq!(error_of(&CmaesSettings::default()), Some(OptimError::ZeroDimension));
        let e = with(|s| s.scale = vec![1.0]);
        assert!(matches!(e, Some(OptimError::DimensionMismatch { field: "scale", expected: 2, found: 1 })));
        let e = with(|s| s.upper = vec![1.0; 3]);
        assert!(matches!(e, Some(OptimError::DimensionMismatch { field: "upper", .. })));
        let e = with(|s| (s.lower, s.upper) = (vec![0.0, 2.0], vec![1.0, 1.0]));
        assert!(matches!(e, Some(OptimError::InvertedBounds { index: 1, .. })));
        let e = with(|s| s.mean = vec![0.0, f64::NAN]);
        assert!(matches!(e, Some(OptimError::NonFinite { field: "mean", index: 1, .. })));
        let e = with(|s| s.scale = vec![1.0, f64::INFINITY]);
        assert!(matches!(e, Some(OptimError::NonFinite { field: "scale", index: 1, .. })));
        let e = with(|s| s.scale = vec![1.0, 0.0]);
        assert!(matches!(e, Some(OptimError::NotPositive { field: "scale", index: 1, .. })));
        let e = with(|s| s.lower = vec![f64::INFINITY, 0.0]);
        assert!(matches!(e, Some(OptimError::InvalidBound { field: "lower", index: 0, .. })));
        let e = with(|s| s.upper = vec![f64::NAN, 0.0]);
        assert!(matches!(e, Some(OptimError::InvalidBound { field: "upper", index: 0, .. })));
        // Infinite bounds in the unbounded direction are fine.
        let open =
            CmaesSettings { lower: vec![f64::NEG_INFINITY, 0.0], upper: vec![f64::INFINITY, f64::INFINITY], ..ok };
        assert!(open.validate().is_ok());
    }

    #[test]
    fn invalid_scalars_are_errors() {
        let ok = CmaesSettings::new(vec![0.0; 2], 1.0);
        for sigma in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            let e = error_of(&CmaesSettings { sigma, ..ok.clone() });
            assert!(matches!(e, Some(OptimError::InvalidSetting { field: "sigma", .. })));
        }
        let e = error_of(&CmaesSettings { tol_x: -1.0, ..ok.clone() });
        assert!(matches!(e, Some(OptimError::InvalidSetting { field: "tol_x", .. })));
        let e = error_of(&CmaesSettings { tol_fun: f64::NAN, ..ok.clone() });
        assert!(matches!(e, Some(OptimError::InvalidSetting { field: "tol_fun", .. })));
        let e = error_of(&CmaesSettings { target: Some(f64::NAN), ..ok.clone() });
        assert!(matches!(e, Some(OptimError::InvalidSetting { field: "target", .. })));
        let e = error_of(&CmaesSettings { population: Some(1), ..ok.clone() });
        assert_eq!(e, Some(OptimError::PopulationTooSmall { population: 1, minimum: 2 }));
        let e = error_of(&CmaesSettings { max_evaluations: 5, ..ok });
        assert_eq!(e, Some(OptimError::BudgetTooSmall { budget: 5, population: 6 }));
    }

    #[test]
    fn wrong_objective_length_is_an_error() {
        let settings = CmaesSettings::new(vec![0.0; 2], 1.0);
        let err = maximise(&settings, |points: &[Vec<f64>]| vec![0.0; points.len() - 1]).err();
        assert_eq!(err, Some(OptimError::ObjectiveLength { expected: 6, found: 5 }));
    }

    #[test]
    fn one_dimensional_and_minimal_population() -> Result<(), OptimError> {
        let settings = CmaesSettings {
            population: Some(2),
            restarts: RestartStrategy::None,
            ..CmaesSettings::new(vec![3.0], 1.0)
        };
        let r = maximise(&settings, minimise_to_max(sphere))?;
        assert!(-r.best_value < 1e-10, "{r:?}");
        Ok(())
    }

    #[test]
    fn reflect_folds_into_the_box() {
        assert_eq!(reflect(0.3, 0.0, 1.0).to_bits(), 0.3_f64.to_bits());
        assert!((reflect(1.25, 0.0, 1.0) - 0.75).abs() < 1e-15);
        assert!((reflect(-0.25, 0.0, 1.0) - 0.25).abs() < 1e-15);
        assert!((reflect(2.25, 0.0, 1.0) - 0.25).abs() < 1e-15);
        assert!((reflect(-3.5, 0.0, 1.0) - 0.5).abs() < 1e-15);
        assert!((reflect(-1.0, 2.0, f64::INFINITY) - 5.0).abs() < 1e-15);
        assert!((reflect(4.0, f64::NEG_INFINITY, 1.0) + 2.0).abs() < 1e-15);
        assert_eq!(reflect(7.0, 2.0, 2.0).to_bits(), 2.0_f64.to_bits());
        assert_eq!(reflect(-1e300, f64::NEG_INFINITY, f64::INFINITY).to_bits(), (-1e300_f64).to_bits());
        for x in [1e300, -1e300, 1e17 + 0.1, -7.3e9] {
            let r = reflect(x, -0.1, 0.7);
            assert!((-0.1..=0.7).contains(&r), "{x} -> {r}");
        }
        let r = reflect(f64::MAX, -f64::MAX, f64::MAX / 2.0);
        assert!((-f64::MAX..=f64::MAX / 2.0).contains(&r));
    }

    #[test]
    fn normal_deviates_are_standard() {
        let mut s = Sampler::new(5);
        let n: u32 = 200_000;
        let z: Vec<f64> = (0..n).map(|_| s.normal()).collect();
        let mean = z.iter().sum::<f64>() / f64::from(n);
        let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / f64::from(n);
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.01, "{var}");
        let u: Vec<f64> = (0..n).map(|_| s.uniform()).collect();
        assert!(u.iter().all(|v| (0.0..1.0).contains(v)));
    }

    #[test]
    fn default_weights_and_rates_match_the_tutorial() {
        let p = Params::new(10, 10);
        assert_eq!(p.weights.len(), 5);
        assert!((p.weights.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(p.weights.windows(2).all(|w| w[0] > w[1]));
        assert!((p.mueff - 3.167_299).abs() < 1e-5, "{}", p.mueff);
        assert!(p.c1 + p.cmu <= 1.0 && p.cs < 1.0 && p.cc < 1.0);
    }
}
