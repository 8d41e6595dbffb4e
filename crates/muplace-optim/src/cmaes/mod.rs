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
//! second nalgebra and a second rand in a workspace pinned to nalgebra 0.35 and rand 0.10 (see
//! `[workspace.dependencies]` in the root `Cargo.toml`). A CMA-ES is a few hundred lines, and owning them keeps the details
//! that matter here under control: bit-for-bit determinism, population-at-once evaluation,
//! reflection at the bounds, a cancel flag and an evaluation budget that is never exceeded.

mod driver;
mod run;
mod sampler;
mod settings;
#[cfg(test)]
mod tests;

pub use driver::{maximise, maximise_with};
pub use settings::{CmaesResult, CmaesSettings, Progress, Regime, RestartStrategy, RunStop, RunSummary, Termination};
