//! The restart driver: [`maximise`] and [`maximise_with`], the IPOP / BIPOP restart plans and the
//! global state (best point, counts, run summaries) kept across runs.

use std::ops::ControlFlow;

use super::run::RunPlan;
use super::sampler::Sampler;
use super::settings::{
    CmaesResult, CmaesSettings, MIN_POPULATION, Problem, Progress, Regime, RestartStrategy, RunSummary, Termination,
    reflect,
};
use crate::error::OptimError;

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

/// The evaluation budgets of the two BIPOP regimes.
#[derive(Debug, Default)]
struct Budgets {
    large: usize,
    small: usize,
    last_large: usize,
    large_restarts: u32,
}

/// Runs the restarts and keeps the global state.
pub(super) struct Driver<'s, F, O> {
    pub(super) settings: &'s CmaesSettings,
    pub(super) problem: Problem,
    pub(super) sampler: Sampler,
    pub(super) objective: F,
    pub(super) observer: O,
    pub(super) evaluations: usize,
    pub(super) generations: usize,
    pub(super) best_x: Vec<f64>,
    pub(super) best_value: f64,
    pub(super) runs: Vec<RunSummary>,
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
        let mut stale_restarts = 0;
        loop {
            let before = self.evaluations;
            let best_before = self.best_value;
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
            if let Some(patience) = self.settings.restart_patience
                && plan.regime != Regime::Initial
            {
                // A gain from −∞ (no finite value before) counts as a gain; NaN never does.
                let gained = self.best_value - best_before >= self.settings.restart_min_gain
                    || (best_before.is_infinite() && self.best_value > best_before);
                // Only the large-population restarts count against the patience (BIPOP's small runs are local
                // searches near the best that rarely gain); a gain in either resets it.
                if gained {
                    stale_restarts = 0;
                } else if plan.regime == Regime::Large {
                    stale_restarts += 1;
                }
                if stale_restarts >= patience {
                    return Ok(Termination::Converged);
                }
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
}
