//! # muplace-geometry: effective workspaces and μ_v
//!
//! The middle layer: it builds the effective workspace (EW) of a virtual task from shapes and meshes, samples it
//! once, and scores placements of it in a device's manipulability field (docs/model.md#effective-workspace).
//!
//! ## Design
//! - [`Shape`]s are solids in their own frame with an exact inside test: the primitives use parry3d-f64's
//!   `PointQuery::contains_local_point` (its `Cuboid`, `Ball`, `Cylinder`, `Cone`, `Capsule`); the pipe sector,
//!   which parry does not have, is tested analytically; meshes are parry `TriMesh`es built with
//!   `TriMeshFlags::ORIENTED` after this crate has checked that they are closed and consistently oriented;
//!   trajectories ([`TrajectorySolid`], recorded stylus positions dilated by a radius) are tested exactly
//!   ("nearest recorded position within the radius") through a spatial hash of the positions.
//! - An [`EffectiveWorkspace`] is the union of its `add` [`Part`]s minus the union of its `subtract` parts; parts
//!   that share a name form a named sub-workspace, reported on its own.
//! - [`SampledWorkspace`] samples the EW once at a resolution `h`: the centres of the cells of a grid of pitch
//!   `h` anchored at the EW's bounding-box corner (a box side of length `e` gets round(e/h) layers, so
//!   sides that are multiples of `h` are tiled exactly). The
//!   samples are stored relative to the sampled solid's volume centroid (CG), structure-of-arrays, so that every
//!   placement is a rotation and a translation of the same arrays. A coarser sampling at `2h` rides along for
//!   the discretisation-error estimate.
//! - [`score`] is the hot path used by the optimiser (μ_v and the reachable fraction only); [`evaluate`] is the
//!   full report of docs/model.md#reports (statistics, histogram, named parts, error estimate). Both sum in fixed-size
//!   chunks whose partial sums are added in order, so results are bit-identical whatever the thread count.
//! - [`clearance`] measures distances between devices' collision bodies and obstacles with parry's queries
//!   (a [`clearance::Scene`] builds every parry shape once), and the clearance of a device's arm, its links as
//!   capsules at the inverse-kinematics pose of each sample point.
//! - Feature `python` (enabled by the Python binding only): [`PartEvaluation`] and [`Histogram`] are
//!   `#[pyclass(get_all)]` Python classes, and `python` holds their methods and the helpers (`to_dict()`,
//!   `repr()`) the application crate's report classes share.
//! - Resources are bounded: a sampling that would exceed [`MAX_SAMPLES`] samples or scan more than
//!   [`MAX_GRID_CELLS`] grid cells is refused with the resolution that would fit.

pub mod clearance;
mod error;
mod evaluate;
mod mesh;
mod pose;
#[cfg(feature = "python")]
pub mod python;
mod sampling;
mod shape;
mod trajectory;
mod workspace;

pub use error::GeometryError;
pub use evaluate::{
    Evaluation, EvaluationOptions, Histogram, PartEvaluation, Score, Unreachable, evaluate, sample_values, score,
};
pub use mesh::{MeshSolid, load_mesh};
pub use pose::{Placement, Turn, rotation_from_turns};
pub use sampling::{MAX_GRID_CELLS, MAX_SAMPLES, SampleCaps, SampleEstimate, SampledWorkspace};
pub use shape::Shape;
pub use trajectory::{MAX_TRAJECTORY_POINTS, TrajectoryError, TrajectorySolid, load_trajectory};
pub use workspace::{EffectiveWorkspace, MAX_NAMES, Mode, Part};

/// A point in millimetres.
pub type Point = nalgebra::Point3<f64>;
/// A vector in millimetres.
pub type Vector = nalgebra::Vector3<f64>;
