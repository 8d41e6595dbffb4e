//! Settings and results: what a search is asked ([`CmaesSettings`], validated into a `Problem`, with
//! the box's reflection) and what it reports ([`Progress`], [`RunSummary`], [`CmaesResult`] and the
//! reasons a run or the search ended).

use std::fmt;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use nalgebra::DVector;

use crate::error::OptimError;

/// The smallest population CMA-ES can work with (μ = 1).
pub(super) const MIN_POPULATION: usize = 2;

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
/// struct-update syntax over [`Default`], then pass it to [`maximise`](super::maximise) or [`maximise_with`](super::maximise_with).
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
    /// Restart patience: end the search (as converged) once this many restarts in a row have each
    /// raised the best value by less than [`restart_min_gain`](Self::restart_min_gain), rather than
    /// spend the rest of the budget on more. The first run counts for nothing. `None` (the default)
    /// restarts until the strategy, `max_restarts` or the budget ends it.
    pub restart_patience: Option<usize>,
    /// The gain a restart must bring to reset the restart patience (≥ 0). Default 0.
    pub restart_min_gain: f64,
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
            restart_patience: None,
            restart_min_gain: 0.0,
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
    /// The same errors [`maximise`](super::maximise) reports before its first evaluation: an empty mean, vectors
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
    /// The observer returned [`ControlFlow::Break`](std::ops::ControlFlow::Break).
    StoppedByObserver,
}

impl RunStop {
    /// Whether this ends only the run (and a restart may follow) rather than the whole search.
    pub(super) fn is_local(self) -> bool {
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
    /// resolution of the mean) and no restart was left, or the restarts stopped gaining (see
    /// [`CmaesSettings::restart_patience`]).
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
    /// The observer returned [`ControlFlow::Break`](std::ops::ControlFlow::Break).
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
    pub(super) fn is_converged(self) -> bool {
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

/// The validated problem: bounds with infinities filled in, the clamped initial mean.
#[derive(Debug, Clone)]
pub(super) struct Problem {
    pub(super) n: usize,
    pub(super) mean0: Vec<f64>,
    pub(super) scale: Vec<f64>,
    pub(super) lower: Vec<f64>,
    pub(super) upper: Vec<f64>,
    pub(super) sigma0: f64,
    pub(super) lambda0: usize,
}

impl Problem {
    pub(super) fn new(s: &CmaesSettings) -> Result<Self, OptimError> {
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
        for (field, value) in [("tol_fun", s.tol_fun), ("tol_x", s.tol_x), ("restart_min_gain", s.restart_min_gain)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(invalid(field, value, "a finite number >= 0"));
            }
        }
        if s.restart_patience == Some(0) {
            return Err(invalid("restart_patience", 0.0, "at least 1 (or None)"));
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
    pub(super) fn to_x(&self, u: &DVector<f64>, out: &mut [f64]) {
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
pub(super) fn reflect(x: f64, lo: f64, hi: f64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::reflect;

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
}
