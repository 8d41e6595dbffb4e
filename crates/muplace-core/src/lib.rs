//! # muplace-core: kinematics and manipulability
//!
//! The bottom layer of muplace. It knows positional manipulators and nothing about effective workspaces.
//!
//! ## Design
//! - [`Device`] is the trait of a 3-joint positional manipulator: forward and inverse kinematics, the 3×3
//!   translational Jacobian, joint limits and reachability. Its default methods compute every manipulability
//!   index from the Jacobian's singular values (nalgebra's SVD), so a new device only has to supply kinematics.
//! - [`PhantomDevice`] is the PHANToM family (docs/model.md#the-phantom-family): the built-in `phantom-omni` and custom
//!   devices with other link lengths and limit tables. It overrides the defaults with the closed form of the singular
//!   values (`H` and the two singular values of the planar block), which needs no trigonometry: σ depends only on the
//!   horizontal reach `H` and the distance `L = |p|` through the law of cosines.
//! - Units: millimetres and degrees at every interface; [`JointAngles`] stores radians and converts at its
//!   constructors and accessors, so radians never leak out by accident.
//! - The user frame of a spec ([`UserFrame`]) is applied in exactly one place: every user-facing evaluator in this
//!   crate ([`evaluate_points`], [`ManipulabilityMap`], [`RealWorkspace`]) takes and returns user-frame points and
//!   converts through [`UserFrame::to_device`].
//! - A device's collision body ([`Device::collision_body`], [`BodySolid`]) is plain data: boxes, cylinders
//!   and balls in the kinematic frame, read from the catalogue's `[[body]]` tables with their sources. The
//!   distance queries on it belong to muplace-geometry.
//! - [`ManipulabilityMap`] samples μ on a grid once and interpolates. Devices whose μ does not depend on the yaw
//!   joint (the PHANToM family, paper §4.2) get a 2-D map over horizontal reach and height; others a 3-D map.
//!   Reachability is never interpolated: it is decided exactly, so the real-workspace boundary stays sharp.
//! - Batch evaluation is parallel with rayon and deterministic: each point's result depends on that point only.
//!   The PHANToM batch kernel is compiled for the target's baseline and once more for AVX2, and picks the widest
//!   the processor has at run time (`pulp`, no `unsafe` here), with the same bits at every level.
//! - A family that can be calibrated owns its [`calibration::Model`] (the fit's parameter vector, the tip as a
//!   function of it and its Jacobian) beside its kinematics; the registry exposes it
//!   ([`Family::calibration`]), so muplace-calibrate fits any such family without naming one.

mod angles;
mod batch;
mod body;
pub mod calibration;
mod catalogue;
mod delta;
mod delta_family;
mod description;
mod device;
mod error;
mod field;
mod frame;
mod index;
mod limits;
mod map;
mod phantom;
mod phantom_family;
mod quadrature;
mod reach;
mod registry;
mod serial;
mod simd;
mod workspace;

pub use angles::JointAngles;
pub use batch::{PointManipulability, evaluate_points};
pub use body::{
    BodyAxisKey, BodyShape, BodySolid, BodySolidKeys, BodyTurnKeys, MAX_BODY_MM, body_from_keys, with_body,
};
pub use catalogue::{CatalogueEntry, CatalogueFrame, CatalogueSource, PhantomKeys, catalogue_files, entries};
pub use delta::{DeltaDevice, DeltaKinematics, DeltaParams, MAX_DELTA_MM};
pub use description::{Axis, BoxMm, DeviceDescription, ParameterValue, Parameters, Provenance, Symmetry};
pub use device::{Device, JointRange};
pub use error::CoreError;
pub use field::{DirectField, ManipulabilityField};
pub use frame::UserFrame;
pub use index::ManipulabilityIndex;
pub use limits::LimitTable;
pub use map::{MAX_MAP_NODES, ManipulabilityMap, MapKind};
pub use phantom::{MAX_LINK_MM, PhantomDevice, PhantomParams};
pub use registry::{
    CatalogueCheck, DEFAULT_DEVICE, FAMILIES, Family, catalogue, catalogue_check, catalogue_descriptions,
    catalogue_device, catalogue_names, family,
};
pub use serial::{
    CacheMiss, ChainJoint, CoupledLimit, CoupledLimitKeys, DEFAULT_VOXEL_MM, DhConvention, JointKind,
    MAP_FORMAT_VERSION, MAX_SAMPLES, MAX_SERIAL_JOINTS, MAX_VOXELS, MapSource, SAMPLES_PER_BOX_VOXEL,
    SAMPLES_PER_TABLE_CELL, SAMPLES_PER_VOXEL, SerialChain, SerialDevice, SerialKeys, TABLE_CELLS_PER_VOXEL, VoxelMap,
    VoxelPlan, map_cache_dir, set_map_cache_dir,
};
pub use workspace::RealWorkspace;

/// A point or vector in millimetres.
pub type Point = nalgebra::Point3<f64>;
/// A 3-vector in millimetres.
pub type Vector = nalgebra::Vector3<f64>;
