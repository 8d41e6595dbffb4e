//! One run of CMA-ES: the strategy parameters, the distribution's state and its update, the run's
//! stopping criteria, and the generation loop that asks the objective and the observer.

use std::ops::ControlFlow;
use std::sync::atomic::Ordering;
use std::time::Instant;

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::driver::Driver;
use super::sampler::Sampler;
use super::settings::{Problem, Progress, Regime, RunStop, RunSummary};
use crate::error::OptimError;

/// Largest condition number of the covariance matrix before a run is stopped (`ConditionCov`).
const CONDITION_LIMIT: f64 = 1e14;
/// `TolUpSigma`: the run stops when `σ / σ_start > TOL_UP_SIGMA · sqrt(max eigenvalue of C)`.
const TOL_UP_SIGMA: f64 = 1e20;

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
pub(super) struct RunPlan {
    pub(super) regime: Regime,
    pub(super) lambda: usize,
    pub(super) sigma: f64,
    /// The initial mean, in the objective's coordinates.
    pub(super) mean_x: Vec<f64>,
    pub(super) max_iter: usize,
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
    #[expect(clippy::float_cmp, reason = "the no-effect tests compare exactly on purpose")]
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
#[expect(clippy::float_cmp, reason = "equal values, infinite ones included, have no spread")]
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

impl<F, O> Driver<'_, F, O>
where
    F: FnMut(&[Vec<f64>]) -> Vec<f64>,
    O: FnMut(&Progress<'_>) -> ControlFlow<()>,
{
    /// One run of CMA-ES until a stopping criterion.
    pub(super) fn run(&mut self, plan: &RunPlan) -> Result<RunStop, OptimError> {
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
    use super::Params;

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
