//! The three-stage search that every placement problem of this crate runs: a global BIPOP-CMA-ES on a coarse
//! sampling, the best few of its runs refined locally on a medium sampling, the winner polished at the fine
//! resolution; the candidate nearest to feasibility kept for the infeasible case.
//!
//! A problem ([`Staged`]) says how a search vector becomes a candidate and how a candidate is judged at each
//! sampling level; everything else (budgets, deadline, cancellation, the observer, the history, determinism)
//! lives here once, for the one-device search ([`crate::optimise_placement`]) and the several-device one
//! ([`crate::optimise_mounts`]) alike.
//!
//! Every stage ends on its own rule in cells of its sampling; the budgets are ceilings: the global runs on their
//! spread (`TolX`) and the restarts after [`StageSettings::restart_patience`] large restarts in a row that gain
//! less than about the coarse sampling's error, the medium refinement on a spread of a fifth of a coarse cell,
//! the polish on a quarter of a fine cell. `converged` says that the global search ended by its rules or its
//! ceiling and the polish on its spread.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use rayon::prelude::*;

use crate::{CmaesSettings, GenerationRecord, OptimError, RestartStrategy, Termination, maximise_with};

/// The sampling a candidate is judged on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    /// Exploration (the global search).
    Coarse,
    /// Refinement of the global search's candidates.
    Medium,
    /// The spec's resolution (polish and the reported value).
    Fine,
}

/// A candidate's judgement at one level.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Judged {
    /// The penalised objective (higher is better).
    pub objective: f64,
    /// How near the candidate comes to feasibility, higher is nearer (the infeasible case keeps the highest).
    pub reach: f64,
    /// The constraints' violation, 0 when feasible.
    pub violation: f64,
}

/// A placement problem as the stages see it.
pub(crate) trait Staged: Sync {
    /// What a search vector decodes to (a placement, or the mounts of several devices).
    type Candidate: Clone + Send + Sync;
    /// The candidate of search vector `x`.
    fn decode(&self, x: &[f64]) -> Self::Candidate;
    /// The candidate judged on the sampling of `level`.
    fn judge(&self, level: Level, candidate: &Self::Candidate) -> Judged;
}

/// The search vector's box, start, scales and budgets.
pub(crate) struct StageSettings {
    /// The start, inside the box.
    pub start: Vec<f64>,
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
    /// Per-coordinate scale of the global search (the box's widths).
    pub widths: Vec<f64>,
    /// Per-coordinate steps of the medium refinement.
    pub medium_step: Vec<f64>,
    /// Per-coordinate steps of the fine polish.
    pub fine_step: Vec<f64>,
    /// The most evaluations of the global search.
    pub budget: usize,
    /// End the global search once this many large-population restarts in a row have each gained less than
    /// about the coarse sampling's error ([`CmaesSettings::restart_patience`]); `None` restarts until the budget
    /// (or the restart limit) ends it.
    pub restart_patience: Option<usize>,
    /// The most evaluations of the refinement, shared by its candidates.
    pub refine_budget: usize,
    /// The most evaluations of the polish.
    pub polish_budget: usize,
    /// Seed.
    pub seed: u64,
    /// Deadline of the whole search.
    pub deadline: Option<Instant>,
    /// Cancellation flag.
    pub cancel: Arc<AtomicBool>,
}

/// The stages' outcome.
pub(crate) struct StagedResult<C> {
    /// The best candidate (or, when none is feasible, the one nearest to feasibility).
    pub best: C,
    /// Whether it is feasible at the fine level.
    pub feasible: bool,
    /// Evaluations used.
    pub evaluations: usize,
    /// Restarts of the global search.
    pub restarts: usize,
    /// Whether every stage ended on its own.
    pub converged: bool,
    /// The best so far after every generation.
    pub history: Vec<GenerationRecord<C>>,
}

/// The candidate nearest to feasibility seen, for the infeasible case.
struct Nearest<C> {
    reach: f64,
    objective: f64,
    candidate: Option<C>,
}

impl<C: Clone> Nearest<C> {
    #[expect(
        clippy::float_cmp,
        reason = "equal reaches are common (whole samples): ties are broken by the objective, exactly"
    )]
    fn offer(&mut self, j: &Judged, candidate: &C) {
        if j.reach > self.reach || (j.reach == self.reach && j.objective > self.objective) {
            *self = Self { reach: j.reach, objective: j.objective, candidate: Some(candidate.clone()) };
        }
    }
}

/// How many of the global runs' bests are refined at the medium resolution.
const CANDIDATES: usize = 2;
/// `TolX` of the global runs, relative to their initial spread (0.3 of the box): about a third of a coarse cell
/// on the device's RW box (and a few degrees of turn), where the coarse sampling stops telling candidates apart.
const GLOBAL_TOL_X: f64 = 0.03;
/// `TolFun` of the global runs.
const GLOBAL_TOL_FUN: f64 = 1e-6;
/// The gain a large-population restart must bring to count: about the coarse sampling's error of μ_v (μ_v at
/// about 1 000 samples against the spec's resolution differs by 1e-3 to 1e-2 on the examples).
const RESTART_MIN_GAIN: f64 = 1e-3;
/// `TolFun` of the local runs.
const LOCAL_TOL_FUN: f64 = 1e-9;
/// The medium refinement ends when its spread is below this fraction of its initial step (two coarse cells):
/// a fifth of a coarse cell.
const MEDIUM_TOL_STEPS: f64 = 0.1;
/// The polish ends when its spread is below this fraction of its initial step (half a fine cell): a quarter of a
/// cell of the spec's resolution, below which μ_v changes less than its sampling error.
const POLISH_TOL_STEPS: f64 = 0.5;

struct Search<'a, 'o, P: Staged> {
    problem: &'a P,
    settings: &'a StageSettings,
    history: Vec<GenerationRecord<P::Candidate>>,
    evaluations: usize,
    stopped: bool,
    observer: &'o mut dyn FnMut(&GenerationRecord<P::Candidate>) -> ControlFlow<()>,
}

impl<P: Staged> Search<'_, '_, P> {
    fn interrupted(&self) -> bool {
        self.stopped
            || self.settings.cancel.load(std::sync::atomic::Ordering::Relaxed)
            || self.settings.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// A local CMA-ES from `start` at `level` with per-coordinate steps `step`, ended when its spread is below
    /// `tol_x` steps in every coordinate (`TolX`); returns the best point, its value and whether the run ended
    /// on its own criteria.
    fn refine(
        &mut self,
        level: Level,
        start: &[f64],
        step: &[f64],
        budget: usize,
        seed: u64,
        tol_x: f64,
    ) -> Result<(Vec<f64>, f64, bool), OptimError> {
        let problem = self.problem;
        let start_value = problem.judge(level, &problem.decode(start)).objective;
        self.evaluations += 1;
        if budget == 0 || self.interrupted() {
            return Ok((start.to_vec(), start_value, false));
        }
        let dims = start.len();
        let settings = CmaesSettings {
            mean: start.to_vec(),
            sigma: 1.0,
            scale: step.to_vec(),
            lower: self.settings.lower.clone(),
            upper: self.settings.upper.clone(),
            restarts: RestartStrategy::None,
            max_evaluations: budget.max(CmaesSettings::default_population(dims)),
            deadline: self.settings.deadline,
            cancel: self.settings.cancel.clone(),
            seed,
            tol_fun: LOCAL_TOL_FUN,
            tol_x,
            ..CmaesSettings::default()
        };
        let offset = self.evaluations;
        let history = &mut self.history;
        let observer = &mut *self.observer;
        let mut stopped = false;
        let polish = level == Level::Fine;
        let result = maximise_with(
            &settings,
            |points: &[Vec<f64>]| {
                points.par_iter().map(|x| problem.judge(level, &problem.decode(x)).objective).collect()
            },
            |progress| {
                let better = progress.best_value > start_value;
                let record = GenerationRecord {
                    evaluations: offset + progress.evaluations,
                    best_objective: progress.best_value.max(start_value),
                    placement: problem.decode(if better { progress.best_x } else { start }),
                    polish,
                };
                let flow = observer(&record);
                history.push(record);
                stopped |= flow.is_break();
                flow
            },
        )?;
        self.stopped |= stopped;
        self.evaluations += result.evaluations;
        let converged = result.converged || matches!(result.termination, Termination::Stagnated);
        Ok(if result.best_value > start_value {
            (result.best_x, result.best_value, converged)
        } else {
            (start.to_vec(), start_value, converged)
        })
    }
}

/// Run the three stages on `problem`. `observer` sees every generation's best so far and may stop the search.
#[expect(
    clippy::too_many_lines,
    reason = "the three stages read best in sequence, each a few lines on the shared `Search`"
)]
pub(crate) fn run_stages<P: Staged>(
    problem: &P,
    settings: &StageSettings,
    observer: &mut dyn FnMut(&GenerationRecord<P::Candidate>) -> ControlFlow<()>,
) -> Result<StagedResult<P::Candidate>, OptimError> {
    let mut search = Search { problem, settings, history: Vec::new(), evaluations: 0, stopped: false, observer };
    let mut nearest = Nearest { reach: f64::NEG_INFINITY, objective: f64::NEG_INFINITY, candidate: None };

    // Stage 1: global, coarse. Keep the best point of every run for stage 2.
    let global = CmaesSettings {
        mean: settings.start.clone(),
        sigma: 0.3,
        scale: settings.widths.clone(),
        lower: settings.lower.clone(),
        upper: settings.upper.clone(),
        restarts: RestartStrategy::Bipop,
        max_restarts: 6,
        max_evaluations: settings.budget,
        deadline: settings.deadline,
        cancel: settings.cancel.clone(),
        seed: settings.seed,
        tol_fun: GLOBAL_TOL_FUN,
        tol_x: GLOBAL_TOL_X,
        restart_patience: settings.restart_patience,
        restart_min_gain: RESTART_MIN_GAIN,
        ..CmaesSettings::default()
    };
    let mut run_bests: Vec<(f64, Vec<f64>)> = Vec::new();
    let global_result = {
        let history = &mut search.history;
        let observer = &mut *search.observer;
        let mut stopped = false;
        let result = maximise_with(
            &global,
            |points: &[Vec<f64>]| {
                let scored: Vec<(Judged, P::Candidate)> = points
                    .par_iter()
                    .map(|x| {
                        let candidate = problem.decode(x);
                        (problem.judge(Level::Coarse, &candidate), candidate)
                    })
                    .collect();
                for (j, candidate) in &scored {
                    nearest.offer(j, candidate);
                }
                scored.into_iter().map(|(j, _)| j.objective).collect()
            },
            |progress| {
                if run_bests.len() <= progress.restart {
                    run_bests.resize(progress.restart + 1, (f64::NEG_INFINITY, Vec::new()));
                }
                for (x, v) in progress.points.iter().zip(progress.values) {
                    if *v > run_bests[progress.restart].0 {
                        run_bests[progress.restart] = (*v, x.clone());
                    }
                }
                let record = GenerationRecord {
                    evaluations: progress.evaluations,
                    best_objective: progress.best_value,
                    placement: problem.decode(progress.best_x),
                    polish: false,
                };
                let flow = observer(&record);
                history.push(record);
                stopped |= flow.is_break();
                flow
            },
        )?;
        search.stopped |= stopped;
        result
    };
    search.evaluations += global_result.evaluations;

    // Stage 2: the best few runs refined on the medium sampling.
    run_bests.retain(|(v, x)| v.is_finite() && !x.is_empty());
    run_bests.sort_by(|a, b| b.0.total_cmp(&a.0));
    run_bests.truncate(CANDIDATES);
    if run_bests.is_empty() {
        run_bests.push((global_result.best_value, global_result.best_x.clone()));
    }
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (k, (_, x)) in run_bests.iter().enumerate() {
        let per_candidate = settings.refine_budget / run_bests.len();
        let seed = settings.seed.wrapping_add(1 + k as u64);
        let (x, value, _) =
            search.refine(Level::Medium, x, &settings.medium_step, per_candidate, seed, MEDIUM_TOL_STEPS)?;
        if best.as_ref().is_none_or(|(b, _)| value > *b) {
            best = Some((value, x));
        }
    }
    let (_, best_x) = best.unwrap_or((global_result.best_value, global_result.best_x.clone()));

    // Stage 3: polish at the fine resolution, until its spread is a quarter of a cell.
    let (best_x, _, polish_converged) = search.refine(
        Level::Fine,
        &best_x,
        &settings.fine_step,
        settings.polish_budget,
        settings.seed.wrapping_add(100),
        POLISH_TOL_STEPS,
    )?;
    let mut best = problem.decode(&best_x);
    let mut judged = problem.judge(Level::Fine, &best);
    if judged.violation > 0.0
        && let Some(candidate) = nearest.candidate
    {
        let other = problem.judge(Level::Fine, &candidate);
        if other.reach > judged.reach {
            best = candidate;
            judged = other;
        }
    }
    let interrupted = search.interrupted();
    let global_finished = !matches!(
        global_result.termination,
        Termination::Cancelled | Termination::Deadline | Termination::StoppedByObserver
    );
    Ok(StagedResult {
        best,
        feasible: judged.violation <= 0.0,
        evaluations: search.evaluations,
        restarts: global_result.restarts,
        converged: global_finished && polish_converged && !interrupted,
        history: search.history,
    })
}
