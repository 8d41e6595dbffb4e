//! The 6-DoF placement search: CMA-ES with restarts on a coarse sampling, then a local polish at the spec's
//! resolution.
//!
//! ## Parametrisation
//! A candidate is `[x, y, z, δx, δy, δz]`: the CG position (user frame, mm) and a rotation vector δ (radians
//! inside, the axis times the angle) of an extra turn about the device axes through the CG, applied on top of
//! the start rotation: `R = exp(δ)·R₀`. A rotation vector has no gimbal lock; each component lies in [−π, π],
//! which covers every rotation. A locked degree of freedom is left out of the search vector and keeps its start
//! value (0 for a rotation component: no extra turn about that axis).
//!
//! ## Symmetry
//! For a device whose μ and reachability do not depend on the yaw about its Y axis (the PHANToM family), with
//! every degree of freedom free and [`PlacementProblem::yaw_axis`] given, the CG's `x` is fixed in the plane
//! through the yaw axis (the start turned onto it first): the objective is flat along a turn about that axis, so
//! a local stage's spread would never shrink along it. Five coordinates are searched.
//!
//! ## Objective
//! `μ_v − [v > 0]·(STEP + SLOPE·v)` with the violation `v = max(0, min_reachable − reachable_fraction) +
//! max(0, tilt − max_tilt)/π`: a placement that misses the constraint by even one sample ranks below every
//! feasible one within `STEP` of its μ_v (a near-hard constraint), and the slope pulls far-off candidates back. At the spec's resolution a
//! violation costs a further 1 000 times its size, so that the polish restores feasibility first. Feasibility is judged at the spec's resolution at the end; when no feasible placement is found, the
//! placement with the highest reachable fraction seen is returned with `feasible = false`.
//!
//! ## Determinism
//! The population of each generation is scored in parallel, each score itself deterministic (ordered chunk
//! sums), and CMA-ES's randomness comes from its seed: the same problem and seed give the same result bit for bit
//! whatever the thread count, unless a deadline or cancellation stops the search.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use muplace_core::ManipulabilityField;
use muplace_geometry::{EvaluationOptions, Placement, SampledWorkspace, Score, score};
use nalgebra::{UnitQuaternion, Vector3};

use crate::OptimError;
use crate::staged::{Judged, Level, StageSettings, Staged, run_stages};

/// One of the six degrees of freedom of a placement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    /// CG position along X.
    X,
    /// CG position along Y.
    Y,
    /// CG position along Z.
    Z,
    /// Turn about the device X axis through the CG.
    Rx,
    /// Turn about the device Y axis through the CG.
    Ry,
    /// Turn about the device Z axis through the CG.
    Rz,
}

impl Dof {
    /// All six, in the order of a spec's `dof` list (docs/spec-format.md).
    pub const ALL: [Self; 6] = [Self::X, Self::Y, Self::Z, Self::Rx, Self::Ry, Self::Rz];
}

/// What to search.
#[derive(Clone)]
pub struct PlacementProblem<'a> {
    /// The EW at the spec's resolution (final polish and reported value).
    pub fine: &'a SampledWorkspace,
    /// The EW at an intermediate resolution, for refining the global search's candidates.
    pub medium: &'a SampledWorkspace,
    /// The EW sampled coarsely for exploration.
    pub coarse: &'a SampledWorkspace,
    /// μ and reachability.
    pub field: &'a dyn ManipulabilityField,
    /// Unreachable policy and bands.
    pub options: EvaluationOptions,
    /// Start placement: locked degrees of freedom keep its values.
    pub start: Placement,
    /// Which degrees of freedom are free, in [`Dof::ALL`] order.
    pub free: [bool; 6],
    /// Where the device's yaw axis (its Y axis, through its origin) crosses the user frame's x-z plane (`[x, z]`,
    /// mm), when the search may use the yaw symmetry of a device whose μ and reachability do not depend on the yaw
    /// ([`muplace_core::Symmetry::Yaw`] about Y, within its yaw range): with every degree of freedom free, each
    /// placement has a twin turned about that axis with the CG in the plane through it along z, so the search
    /// fixes the CG's `x` there and searches five coordinates. `None` searches all six; the bounds must leave
    /// every twin inside (the device's RW bounding box does).
    pub yaw_axis: Option<[f64; 2]>,
    /// CG bounds per axis, user frame, mm.
    pub bounds: [[f64; 2]; 3],
    /// Largest tilt of the EW's up axis from the device's ([`muplace_core::Device::up_axis`]), degrees.
    pub max_tilt_deg: Option<f64>,
    /// Required reachable fraction.
    pub min_reachable: f64,
    /// Seed of the search.
    pub seed: u64,
    /// Evaluations of the global search.
    pub budget: usize,
    /// Evaluations of the medium-resolution refinement, shared by its candidates.
    pub refine_budget: usize,
    /// Evaluations of the local polish at the fine resolution.
    pub polish_budget: usize,
    /// Wall-clock limit of the whole search.
    pub time_limit: Option<Duration>,
    /// Set to stop the search; the best so far is returned with `converged = false`.
    pub cancel: Arc<AtomicBool>,
}

/// The best candidate after one generation, for progress display and for replaying the search: a
/// [`Placement`] for the one-device search, the devices' mounts for [`crate::optimise_mounts`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GenerationRecord<P = Placement> {
    /// Evaluations so far (coarse and fine).
    pub evaluations: usize,
    /// Best penalised objective so far.
    pub best_objective: f64,
    /// The best placement so far.
    pub placement: P,
    /// Whether this generation belongs to the fine polish.
    pub polish: bool,
}

/// The outcome of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacementResult {
    /// The best placement.
    pub placement: Placement,
    /// Its score at the fine resolution.
    pub score: Score,
    /// Whether it meets `min_reachable` (and the tilt limit).
    pub feasible: bool,
    /// Evaluations used, coarse and fine.
    pub evaluations: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Restarts of the global search.
    pub restarts: usize,
    /// False when stopped by the budget's end with a run unfinished, a deadline or cancellation.
    pub converged: bool,
    /// The best-so-far placement after every generation.
    pub history: Vec<GenerationRecord>,
}

/// μ_v after a small move of the optimum, for the robustness report.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// `x`, `y`, `z`, `rx`, `ry` or `rz`.
    pub axis: &'static str,
    /// The signed step (mm or degrees).
    pub step: f64,
    /// `mm` or `deg`.
    pub unit: &'static str,
    /// μ_v after the step.
    pub mu_v: f64,
    /// μ_v(optimum) − μ_v(after the step).
    pub drop: f64,
}

/// Maps a search vector (the free coordinates of `[x, y, z, δx, δy, δz]`) to a position and a rotation
/// `exp(δ)·R₀`, and a full six-vector back to the free coordinates.
pub(crate) struct Decoder {
    pub(crate) free: [bool; 6],
    pub(crate) start: [f64; 6],
    pub(crate) start_rotation: UnitQuaternion<f64>,
}

impl Decoder {
    /// The free coordinates this decoder reads from a search vector.
    pub(crate) fn dims(&self) -> usize {
        self.free.iter().filter(|f| **f).count()
    }

    /// The position and rotation of search vector `x` (its first [`Decoder::dims`] entries).
    pub(crate) fn pose(&self, x: &[f64]) -> ([f64; 3], UnitQuaternion<f64>) {
        let mut full = self.start;
        let mut k = 0;
        for (i, free) in self.free.iter().enumerate() {
            if *free {
                full[i] = x[k];
                k += 1;
            }
        }
        let turn = UnitQuaternion::from_scaled_axis(Vector3::new(full[3], full[4], full[5]));
        ([full[0], full[1], full[2]], turn * self.start_rotation)
    }

    fn decode(&self, x: &[f64]) -> Placement {
        let (position, rotation) = self.pose(x);
        Placement::new(position, rotation)
    }

    pub(crate) fn encode(&self, full: [f64; 6]) -> Vec<f64> {
        full.iter().zip(self.free).filter(|(_, f)| *f).map(|(v, _)| *v).collect()
    }
}

/// The angle between the device's up axis `up` (a unit vector) and the placed EW's, radians: the EW is written
/// in the device's axes, so its own up axis is `up` before the turn.
fn tilt(placement: &Placement, up: &Vector3<f64>) -> f64 {
    (placement.rotation * up).dot(up).clamp(-1.0, 1.0).acos()
}

/// Large-population restarts in a row without a gain before the one-device global search ends.
const RESTART_PATIENCE: usize = 2;

/// The objective's drop for any violation of the constraints.
pub(crate) const PENALTY_STEP: f64 = 0.05;
/// The objective's drop per unit of violation.
pub(crate) const PENALTY_SLOPE: f64 = 2.0;

/// The extra drop per unit of violation at the spec's resolution (one-device search): one unreachable sample
/// of 125 000 costs 0.008, more than μ_v gains over a millimetre.
const FINE_PENALTY_SLOPE: f64 = 1000.0;

/// The factors by which `samples` is stretched so that its outermost samples stand where `fine`'s do
/// ([`SampledWorkspace::stretched`]): a coarse sampling's cell centres lie half a coarse cell inside the EW's
/// boundary, a fine one's half a fine cell, so an unstretched coarse candidate may reach every one of its samples
/// and still miss the fine EW's outermost ones. The factors are the ratios of the samplings' spans along the EW's
/// axes (between 1 and 1.5).
fn reaching_as(samples: &SampledWorkspace, fine: &SampledWorkspace) -> SampledWorkspace {
    let (outer, inner) = (fine.half_spans_mm(), samples.half_spans_mm());
    samples.stretched(std::array::from_fn(|k| if inner[k] > 0.0 { (outer[k] / inner[k]).clamp(1.0, 1.5) } else { 1.0 }))
}

/// `value` with the near-hard penalty of `violation`.
pub(crate) fn penalised(value: f64, violation: f64) -> f64 {
    let penalty = if violation > 0.0 { PENALTY_STEP + PENALTY_SLOPE * violation } else { 0.0 };
    value - penalty
}

struct Judge<'a> {
    problem: &'a PlacementProblem<'a>,
    decoder: Decoder,
    /// The device's up axis (what `max_tilt_deg` is measured from).
    up: Vector3<f64>,
    /// The coarse and medium samplings stretched to the fine one's extent ([`crate::staged::reaching_as`]).
    coarse: SampledWorkspace,
    medium: SampledWorkspace,
}

impl Judge<'_> {
    fn violation(&self, s: &Score, placement: &Placement) -> f64 {
        let reach = (self.problem.min_reachable - s.reachable_fraction).max(0.0);
        let tilt = self
            .problem
            .max_tilt_deg
            .map_or(0.0, |m| (tilt(placement, &self.up) - m.to_radians()).max(0.0) / std::f64::consts::PI);
        reach + tilt
    }
}

impl Staged for Judge<'_> {
    type Candidate = Placement;

    fn decode(&self, x: &[f64]) -> Placement {
        self.decoder.decode(x)
    }

    fn judge(&self, level: Level, placement: &Placement) -> Judged {
        let samples = match level {
            Level::Coarse => &self.coarse,
            Level::Medium => &self.medium,
            Level::Fine => self.problem.fine,
        };
        let s = score(samples, self.problem.field, placement, &self.problem.options);
        let violation = self.violation(&s, placement);
        // At the spec's resolution a miss costs more than any μ_v a step nearby gains: the polish, which may start
        // a little outside the fine EW's reach (a coarser sampling's cell centres lie further inside the EW),
        // walks back to feasibility first.
        let steep = if level == Level::Fine { FINE_PENALTY_SLOPE * violation } else { 0.0 };
        Judged { objective: penalised(s.mu_v, violation) - steep, reach: s.reachable_fraction, violation }
    }
}

/// Search the placements of `problem` for the highest μ_v: a global IPOP-CMA-ES on the coarse sampling, the
/// best of its runs refined locally on the medium sampling, and the winner polished at the fine resolution.
/// `observer` sees every generation's best so far and may stop the search.
///
/// # Errors
/// [`OptimError`] when the problem is malformed (bounds reversed, nothing free, a budget smaller than one
/// generation).
pub fn optimise_placement(
    problem: &PlacementProblem<'_>,
    mut observer: impl FnMut(&GenerationRecord) -> ControlFlow<()>,
) -> Result<PlacementResult, OptimError> {
    let started = Instant::now();
    let pi = std::f64::consts::PI;
    let mut free = problem.free;
    let mut start_position = problem.start.position;
    let mut start_rotation = problem.start.rotation;
    if let Some([axis_x, axis_z]) = problem.yaw_axis.filter(|[x, z]| {
        problem.free.iter().all(|f| *f)
            && problem.field.device().symmetry() == muplace_core::Symmetry::Yaw { axis: muplace_core::Axis::Y }
            && z.is_finite()
            && (problem.bounds[0][0]..=problem.bounds[0][1]).contains(x)
    }) {
        // The start's twin with its CG in the plane x = axis_x, in front of the axis (z beyond it).
        let (dx, dz) = (start_position.x - axis_x, start_position.z - axis_z);
        let yaw = dx.atan2(dz);
        let turn = UnitQuaternion::from_scaled_axis(Vector3::y() * -yaw);
        let r = dx.hypot(dz);
        start_position = nalgebra::Point3::new(axis_x, start_position.y, axis_z + r);
        start_rotation = turn * start_rotation;
        free[0] = false;
    }
    let decoder =
        Decoder { free, start: [start_position.x, start_position.y, start_position.z, 0.0, 0.0, 0.0], start_rotation };
    let lower = [problem.bounds[0][0], problem.bounds[1][0], problem.bounds[2][0], -pi, -pi, -pi];
    let mut upper = [problem.bounds[0][1], problem.bounds[1][1], problem.bounds[2][1], pi, pi, pi];
    let mut start = decoder.start;
    for k in 0..3 {
        // A degenerate bound pins the coordinate; the start is moved into the box.
        if upper[k] - lower[k] < 1e-9 {
            upper[k] = lower[k] + 1e-9;
        }
        start[k] = start[k].clamp(lower[k], upper[k]);
    }
    let widths = [upper[0] - lower[0], upper[1] - lower[1], upper[2] - lower[2], 2.0 * pi, 2.0 * pi, 2.0 * pi];
    let medium = [2.0 * problem.coarse.resolution_mm(); 3].map(|v| v.max(problem.medium.resolution_mm()));
    let h = problem.fine.resolution_mm();
    let settings = StageSettings {
        start: decoder.encode(start),
        lower: decoder.encode(lower),
        upper: decoder.encode(upper),
        widths: decoder.encode(widths),
        medium_step: decoder.encode([medium[0], medium[1], medium[2], 0.1, 0.1, 0.1]),
        fine_step: decoder.encode([0.5 * h, 0.5 * h, 0.5 * h, 0.01, 0.01, 0.01]),
        budget: problem.budget,
        restart_patience: Some(RESTART_PATIENCE),
        refine_budget: problem.refine_budget,
        polish_budget: problem.polish_budget,
        seed: problem.seed,
        // A deadline past what an Instant can hold is no deadline.
        deadline: problem.time_limit.and_then(|t| started.checked_add(t)),
        cancel: problem.cancel.clone(),
    };
    let judge = Judge {
        problem,
        decoder,
        up: problem.field.device().up_axis().normalize(),
        coarse: reaching_as(problem.coarse, problem.fine),
        medium: reaching_as(problem.medium, problem.fine),
    };
    let outcome = run_stages(&judge, &settings, &mut observer)?;
    Ok(PlacementResult {
        placement: outcome.best,
        score: score(problem.fine, problem.field, &outcome.best, &problem.options),
        feasible: outcome.feasible,
        evaluations: outcome.evaluations,
        seconds: started.elapsed().as_secs_f64(),
        restarts: outcome.restarts,
        converged: outcome.converged,
        history: outcome.history,
    })
}

/// μ_v at ±`step_mm` along each device axis and ±`step_deg` about each device axis through the CG.
#[must_use]
pub fn sensitivity(
    sampled: &SampledWorkspace,
    field: &dyn ManipulabilityField,
    options: &EvaluationOptions,
    at: &Placement,
    step_mm: f64,
    step_deg: f64,
) -> Vec<Sensitivity> {
    let base = score(sampled, field, at, options).mu_v;
    let names = ["x", "y", "z", "rx", "ry", "rz"];
    let mut out = Vec::with_capacity(12);
    for (k, name) in names.iter().enumerate() {
        for sign in [-1.0, 1.0] {
            let mut moved = *at;
            let (step, unit) = if k < 3 {
                moved.position[k] += sign * step_mm;
                (sign * step_mm, "mm")
            } else {
                let mut axis = Vector3::zeros();
                axis[k - 3] = 1.0;
                moved.rotation = UnitQuaternion::from_scaled_axis(axis * (sign * step_deg).to_radians()) * at.rotation;
                (sign * step_deg, "deg")
            };
            let mu_v = score(sampled, field, &moved, options).mu_v;
            out.push(Sensitivity { axis: name, step, unit, mu_v, drop: base - mu_v });
        }
    }
    out
}
