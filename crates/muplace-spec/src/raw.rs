//! The spec file's structure as serde reads it (docs/spec-format.md). Values that are validated later keep their spans.

use serde::Deserialize;
use toml::Spanned;

pub(crate) type S<T> = Spanned<T>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSpec {
    /// Read by the device's family (`crate::device`), which keeps every value's span.
    #[expect(dead_code, reason = "only its presence is checked here")]
    pub device: Option<serde::de::IgnoredAny>,
    pub evaluate: Option<RawEvaluate>,
    #[serde(default)]
    pub part: Vec<S<RawPart>>,
    pub placement: Option<S<RawPlacement>>,
    pub optimise: Option<RawOptimise>,
    /// How several devices' μ_v combine: `"min"` or `"sum"` (specs with `[[device]]` only).
    pub objective: Option<S<String>>,
    /// The smallest distance between device bodies and obstacles, mm (specs with `[[device]]` only).
    pub clearance: Option<S<f64>>,
    /// Solids the devices must keep clear of (specs with `[[device]]` only).
    #[serde(default)]
    pub obstacle: Vec<S<RawPart>>,
    /// The check of the devices' arms against the obstacles and the other devices' bodies (specs with
    /// `[[device]]` only).
    pub arm_clearance: Option<S<RawArmClearance>>,
}

/// `[arm_clearance]`: the devices' links as capsules at the inverse-kinematics pose of EW samples.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawArmClearance {
    /// The capsules' radius, mm (required: the catalogue gives no link thickness).
    pub radius: Option<S<f64>>,
    /// The distance the arms must keep, mm (default 0: they must only not intersect).
    pub clearance: Option<S<f64>>,
    /// EW points per device at which the arm is posed (default [`crate::multi::DEFAULT_ARM_SAMPLES`]).
    pub samples: Option<S<i64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawEvaluate {
    pub index: Option<S<String>>,
    pub resolution: Option<S<f64>>,
    pub unreachable: Option<S<String>>,
    pub bands: Option<S<i64>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum RawShape {
    Box,
    Sphere,
    Cylinder,
    Cone,
    Capsule,
    PipeSector,
    Mesh,
    Trajectory,
}

impl RawShape {
    /// Every shape, in the order of docs/spec-format.md.
    pub const ALL: [Self; 8] = [
        Self::Box,
        Self::Sphere,
        Self::Cylinder,
        Self::Cone,
        Self::Capsule,
        Self::PipeSector,
        Self::Mesh,
        Self::Trajectory,
    ];

    /// Whether the shape reads a file (`path`).
    pub fn reads_file(self) -> bool {
        matches!(self, Self::Mesh | Self::Trajectory)
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Box => "box",
            Self::Sphere => "sphere",
            Self::Cylinder => "cylinder",
            Self::Cone => "cone",
            Self::Capsule => "capsule",
            Self::PipeSector => "pipe-sector",
            Self::Mesh => "mesh",
            Self::Trajectory => "trajectory",
        }
    }

    /// The keys this shape requires.
    pub fn needs(self) -> &'static [&'static str] {
        match self {
            Self::Box => &["size"],
            Self::Sphere => &["radius"],
            Self::Cylinder | Self::Cone | Self::Capsule => &["radius", "height"],
            Self::PipeSector => &["inner_radius", "outer_radius", "height", "angle"],
            Self::Mesh => &["path"],
            Self::Trajectory => &["path", "radius"],
        }
    }

    /// The keys this shape may take besides those it requires.
    pub fn optional(self) -> &'static [&'static str] {
        match self {
            Self::Mesh => &["scale"],
            Self::Trajectory => &["scale", "topic"],
            _ => &[],
        }
    }
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum RawMode {
    Add,
    Subtract,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPart {
    pub name: Option<S<String>>,
    pub shape: S<RawShape>,
    pub size: Option<S<[f64; 3]>>,
    pub radius: Option<S<f64>>,
    pub height: Option<S<f64>>,
    pub inner_radius: Option<S<f64>>,
    pub outer_radius: Option<S<f64>>,
    pub angle: Option<S<f64>>,
    pub path: Option<S<String>>,
    pub scale: Option<S<f64>>,
    pub topic: Option<S<String>>,
    pub position: Option<S<[f64; 3]>>,
    #[serde(default)]
    pub rotate: Vec<S<RawTurn>>,
    pub mode: Option<S<RawMode>>,
    /// The devices that must work in this part (specs with `[[device]]`; all when left out).
    pub devices: Option<S<Vec<S<String>>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTurn {
    pub axis: S<toml::Value>,
    pub deg: S<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPlacement {
    pub position: S<[f64; 3]>,
    #[serde(default)]
    pub rotate: Vec<S<RawTurn>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawOptimise {
    pub dof: Option<S<Vec<S<String>>>>,
    pub min_reachable: Option<S<f64>>,
    pub seed: Option<S<i64>>,
    pub budget: Option<S<i64>>,
    pub time_limit_s: Option<S<f64>>,
    pub max_tilt_deg: Option<S<f64>>,
    pub coarse_resolution: Option<S<f64>>,
    pub bounds: Option<S<RawBounds>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBounds {
    pub x: Option<S<[f64; 2]>>,
    pub y: Option<S<[f64; 2]>>,
    pub z: Option<S<[f64; 2]>>,
}

/// A `[[device]]` entry's `mount`: the device's pose in the simulator frame and what the optimiser may change.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMount {
    pub position: S<[f64; 3]>,
    #[serde(default)]
    pub rotate: Vec<S<RawTurn>>,
    pub dof: Option<S<Vec<S<String>>>>,
    pub bounds: Option<S<RawMountBounds>>,
}

/// Bounds of a mount's free degrees of freedom: mm for x, y, z; degrees for rx, ry, rz.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMountBounds {
    pub x: Option<S<[f64; 2]>>,
    pub y: Option<S<[f64; 2]>>,
    pub z: Option<S<[f64; 2]>>,
    pub rx: Option<S<[f64; 2]>>,
    pub ry: Option<S<[f64; 2]>>,
    pub rz: Option<S<[f64; 2]>>,
}
