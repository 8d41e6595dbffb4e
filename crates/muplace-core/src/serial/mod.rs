//! The serial family: any chain of revolute, continuous and prismatic joints, from a URDF file or a
//! Denavit–Hartenberg table, driven through a linear actuation map, with μ and reachability from a voxel map
//! sampled in joint space (docs/devices.md#the-serial-family).

mod cache;
mod chain;
mod source;
mod voxel;

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use nalgebra::{Matrix3, Point3};
use serde::{Deserialize, Serialize};

pub use cache::{CacheMiss, MAP_FORMAT_VERSION, map_cache_dir, set_map_cache_dir};
pub use chain::{ChainJoint, CoupledLimit, JointKind, MAX_SERIAL_JOINTS, SerialChain};
pub use source::DhConvention;
pub use voxel::{
    MAX_SAMPLES, MAX_VOXELS, SAMPLES_PER_BOX_VOXEL, SAMPLES_PER_TABLE_CELL, SAMPLES_PER_VOXEL, TABLE_CELLS_PER_VOXEL,
    VoxelMap, VoxelPlan,
};

use crate::{CoreError, Device, JointAngles, JointRange, ManipulabilityIndex, Parameters, Point, UserFrame, Vector};

/// The keys a `family = "serial"` table takes.
pub(crate) const KEYS: &[&str] = &[
    "urdf",
    "base_link",
    "tip_link",
    "tip",
    "dh",
    "dh_convention",
    "dh_joints",
    "limits",
    "actuation",
    "coupled_limits",
    "voxel",
    "up",
];

/// The default voxel edge, mm.
pub const DEFAULT_VOXEL_MM: f64 = 2.0;

/// One coupled limit as a spec writes it: `{ coefficients = [...], max = ... }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoupledLimitKeys {
    /// One coefficient per motor.
    pub coefficients: Vec<f64>,
    /// The bound, degrees (mm for prismatic motors).
    pub max: f64,
}

/// The keys of a serial-family device, as a spec's `[device]` table writes them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialKeys {
    /// The URDF file (a path the caller has resolved; a spec resolves it relative to the spec's folder).
    pub urdf: Option<String>,
    /// The URDF link the chain starts from (its frame is the device's kinematic frame).
    pub base_link: Option<String>,
    /// The URDF link the chain ends on.
    pub tip_link: Option<String>,
    /// The tip point in the tip link's (or the last DH frame's) coordinates, mm.
    pub tip: Option<[f64; 3]>,
    /// A DH table, one row `[a mm, alpha deg, d mm, theta deg]` per joint.
    pub dh: Option<Vec<[f64; 4]>>,
    /// The DH table's convention: `classic` or `modified`.
    pub dh_convention: Option<DhConvention>,
    /// The kind of each DH row's joint, `revolute` (the default: the joint variable adds to θ) or `prismatic`
    /// (it adds to d).
    pub dh_joints: Option<Vec<JointKind>>,
    /// Joint ranges `[min, max]` (deg, or mm for prismatic joints), one per movable joint, replacing the URDF's.
    pub limits: Option<Vec<[f64; 2]>>,
    /// The actuation map, joint = actuation · motor: one row per movable joint, one column per motor.
    pub actuation: Option<Vec<Vec<f64>>>,
    /// Linear inequalities on the motor coordinates.
    pub coupled_limits: Option<Vec<CoupledLimitKeys>>,
    /// The voxel edge, mm.
    pub voxel: Option<f64>,
    /// The device's up direction in the base frame (default +z, the URDF and DH convention).
    pub up: Option<[f64; 3]>,
}

/// Radians (or mm) per interface unit of joint `j`.
fn to_internal(kind: JointKind) -> f64 {
    match kind {
        JointKind::Revolute => std::f64::consts::PI / 180.0,
        JointKind::Prismatic => 1.0,
    }
}

impl SerialKeys {
    /// The chain the keys describe.
    ///
    /// # Errors
    /// [`CoreError::BadKey`] naming the key at fault.
    #[expect(clippy::too_many_lines, reason = "one check of the keys after the other, each with its message")]
    pub fn chain(&self) -> Result<SerialChain, CoreError> {
        let bad = |key: &'static str, message: String| CoreError::BadKey { key, message };
        let (mut joints, tail) = match (&self.urdf, &self.dh) {
            (Some(_), Some(_)) => return Err(bad("dh", "give either `urdf` or `dh`, not both".into())),
            (None, None) => {
                return Err(bad(
                    "urdf",
                    "a serial device needs `urdf = \"robot.urdf\"` with `base_link` and `tip_link`, or a DH table \
                     `dh = [[a, alpha, d, theta], ...]` with `dh_convention`"
                        .into(),
                ));
            }
            (Some(path), None) => {
                for (key, given) in
                    [("dh_convention", self.dh_convention.is_some()), ("dh_joints", self.dh_joints.is_some())]
                {
                    if given {
                        return Err(bad(key, "is for a DH table; a URDF gives its own frames and joint types".into()));
                    }
                }
                let (Some(base), Some(tip)) = (&self.base_link, &self.tip_link) else {
                    let key = if self.base_link.is_none() { "base_link" } else { "tip_link" };
                    return Err(bad(
                        key,
                        format!("a URDF chain needs `{key}`: the link the chain starts (or ends) on"),
                    ));
                };
                let text = std::fs::read_to_string(path)
                    .map_err(|e| bad("urdf", format!("cannot read the URDF file {path}: {e}")))?;
                let file = std::path::Path::new(path).file_name().map_or(path.clone(), |f| f.to_string_lossy().into());
                source::from_urdf(&text, &file, base, tip)?
            }
            (None, Some(rows)) => {
                for key in [("base_link", &self.base_link), ("tip_link", &self.tip_link)] {
                    if key.1.is_some() {
                        return Err(bad(key.0, "is for a URDF chain; a DH table starts at frame 0".into()));
                    }
                }
                let Some(convention) = self.dh_convention else {
                    return Err(bad(
                        "dh_convention",
                        "a DH table needs `dh_convention = \"classic\"` or `\"modified\"` (Craig's)".into(),
                    ));
                };
                if self.limits.is_none() {
                    return Err(bad(
                        "limits",
                        "a DH table has no joint ranges: give `limits = [[min, max], ...]`".into(),
                    ));
                }
                let kinds = self.dh_joints.as_deref().unwrap_or(&[]);
                if self.dh_joints.is_some() && kinds.len() != rows.len() {
                    return Err(bad(
                        "dh_joints",
                        format!(
                            "has {} joint types, the DH table has {} rows: one type a row",
                            kinds.len(),
                            rows.len()
                        ),
                    ));
                }
                source::from_dh(rows, convention, kinds)?
            }
        };
        if let Some(limits) = &self.limits {
            if limits.len() != joints.len() {
                return Err(bad(
                    "limits",
                    format!("has {} ranges, the chain has {} movable joints", limits.len(), joints.len()),
                ));
            }
            for (j, [lo, hi]) in joints.iter_mut().zip(limits) {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(bad(
                        "limits",
                        format!("joint `{}` has the range [{lo}, {hi}]: a range needs min < max", j.name),
                    ));
                }
                let unit = to_internal(j.kind);
                j.range = [lo * unit, hi * unit];
            }
        }
        if !joints.is_empty() && joints.len() < 3 {
            return Err(bad(
                "tip_link",
                format!(
                    "the chain has {} movable joint(s); a positional device needs at least three to fill a volume",
                    joints.len()
                ),
            ));
        }
        let tip = self.tip.unwrap_or([0.0; 3]);
        if tip.iter().any(|v| !v.is_finite()) {
            return Err(bad("tip", "every coordinate must be a finite number (mm)".into()));
        }
        let coupled = self
            .coupled_limits
            .iter()
            .flatten()
            .map(|c| CoupledLimit { coefficients: c.coefficients.clone(), max: c.max })
            .collect();
        SerialChain::new(joints, tail, Point3::from(tip), self.actuation.clone(), coupled)
    }
}

/// A serial-family device: a [`SerialChain`] with voxel maps of μ, one per index, built on first use.
#[derive(Debug)]
pub struct SerialDevice {
    name: String,
    chain: SerialChain,
    voxel_mm: f64,
    plan: VoxelPlan,
    up: Vector,
    cache: Option<PathBuf>,
    map: OnceLock<(VoxelMap, MapSource)>,
}

/// Where a [`SerialDevice`]'s voxel map came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MapSource {
    /// Built, with the cache off.
    Built,
    /// Read from the cache.
    Cached,
    /// Built because the cache had no usable file (why not), then written to it.
    Rebuilt(CacheMiss),
}

impl SerialDevice {
    /// A device named `name` from its keys. The voxel maps are built when first asked for.
    ///
    /// ```
    /// let keys: muplace_core::SerialKeys = toml::from_str(r#"
    ///     dh = [[0.0, 90.0, 0.0, 0.0], [100.0, 0.0, 0.0, 0.0], [100.0, 0.0, 0.0, 0.0]]
    ///     dh_convention = "classic"
    ///     limits = [[-90.0, 90.0], [0.0, 90.0], [-90.0, 0.0]]
    ///     voxel = 10.0
    /// "#).unwrap();
    /// let arm = muplace_core::SerialDevice::new("arm", &keys)?;
    /// assert_eq!(arm.chain().motor_count(), 3);
    /// # Ok::<(), muplace_core::CoreError>(())
    /// ```
    ///
    /// # Errors
    /// [`CoreError::BadKey`] naming the key at fault (see [`SerialKeys::chain`], [`VoxelPlan::new`]).
    pub fn new(name: &str, keys: &SerialKeys) -> Result<Self, CoreError> {
        let chain = keys.chain()?;
        let voxel_mm = keys.voxel.unwrap_or(DEFAULT_VOXEL_MM);
        if !(voxel_mm.is_finite() && voxel_mm >= 0.1) {
            return Err(CoreError::BadKey {
                key: "voxel",
                message: format!("must be a voxel edge of at least 0.1 mm, found {voxel_mm}"),
            });
        }
        let up = Vector::from(keys.up.unwrap_or([0.0, 0.0, 1.0]));
        let up = nalgebra::Unit::try_new(up, 1e-9)
            .filter(|_| up.iter().all(|v| v.is_finite()))
            .ok_or_else(|| CoreError::BadKey { key: "up", message: "must be a non-zero direction [x, y, z]".into() })?;
        let plan = VoxelPlan::new(&chain, voxel_mm)?;
        Ok(Self {
            name: name.to_owned(),
            chain,
            voxel_mm,
            plan,
            up: up.into_inner(),
            cache: cache::map_cache_dir(),
            map: OnceLock::new(),
        })
    }

    /// The chain.
    #[must_use]
    pub fn chain(&self) -> &SerialChain {
        &self.chain
    }

    /// The box and sample count of the maps.
    #[must_use]
    pub fn plan(&self) -> &VoxelPlan {
        &self.plan
    }

    /// The device with its map cached in `dir` (`None`: not cached) instead of the process's folder
    /// ([`map_cache_dir`]).
    #[must_use]
    pub fn with_map_cache(mut self, dir: Option<PathBuf>) -> Self {
        self.cache = dir;
        self
    }

    /// The file the map is cached in, when the cache is on.
    #[must_use]
    pub fn map_cache_file(&self) -> Option<PathBuf> {
        let key = cache::key(&self.chain, &self.plan, self.voxel_mm);
        self.cache.as_deref().map(|dir| cache::path_for(dir, &key))
    }

    /// The voxel map (every index): read from the cache, or built on first use (in parallel) and cached.
    pub fn map(&self) -> &VoxelMap {
        &self.map_and_source().0
    }

    /// Where the voxel map came from (building or reading it if that has not happened yet).
    pub fn map_source(&self) -> MapSource {
        self.map_and_source().1
    }

    fn map_and_source(&self) -> &(VoxelMap, MapSource) {
        self.map.get_or_init(|| {
            let build = || VoxelMap::build(&self.chain, &self.plan, self.voxel_mm);
            let Some(dir) = &self.cache else { return (build(), MapSource::Built) };
            let key = cache::key(&self.chain, &self.plan, self.voxel_mm);
            match cache::load(dir, &key, &self.plan, self.voxel_mm) {
                Ok(map) => (map, MapSource::Cached),
                Err(miss) => {
                    let map = build();
                    // A folder that cannot be written only means no cache.
                    let _ = cache::store(dir, &key, &map);
                    (map, MapSource::Rebuilt(miss))
                }
            }
        })
    }

    /// The motor coordinates (internal units) of three-angle joints: the first three motors, the others at the
    /// middle of their ranges.
    fn motors(&self, joints: &JointAngles) -> Vec<f64> {
        let (rad, deg) = (joints.radians(), joints.degrees());
        self.chain
            .joints()
            .iter()
            .zip(self.chain.motor_box())
            .enumerate()
            .map(|(k, (j, [lo, hi]))| match (k, j.kind) {
                (0..3, JointKind::Revolute) => rad[k],
                (0..3, JointKind::Prismatic) => deg[k],
                _ => 0.5 * (lo + hi),
            })
            .collect()
    }

    /// Newton's method from the sample the map started from in `point`'s voxel: the admissible configuration
    /// that puts the tip at `point`, for a three-motor chain whose map reaches the voxel.
    fn solve(&self, point: &Point) -> Option<[f64; 3]> {
        if self.chain.motor_count() != 3 {
            return None;
        }
        let index = self.map().start_sample(point)?;
        let mut m = [0.0; 3];
        voxel::sample(self.chain.motor_box(), index, &mut m);
        voxel::newton(&self.chain, m, point)
    }
}

impl Device for SerialDevice {
    fn name(&self) -> &str {
        &self.name
    }

    fn family(&self) -> &'static str {
        "serial"
    }

    fn parameters(&self) -> Parameters {
        let mut p = Parameters::default();
        p.push("voxel", self.voxel_mm);
        p
    }

    fn joint_count(&self) -> usize {
        self.chain.motor_count()
    }

    fn joint_ranges(&self) -> [JointRange; 3] {
        std::array::from_fn(|k| {
            let [lo, hi] = self.chain.motor_box()[k];
            let unit = to_internal(self.chain.joints()[k].kind);
            JointRange { min_deg: lo / unit, max_deg: hi / unit }
        })
    }

    fn forward(&self, joints: &JointAngles) -> Point {
        self.chain.forward(&self.motors(joints))
    }

    fn inverse(&self, point: &Point) -> Option<JointAngles> {
        let m = self.solve(point)?;
        Some(JointAngles::from_radians(std::array::from_fn(|k| match self.chain.joints()[k].kind {
            JointKind::Revolute => m[k],
            JointKind::Prismatic => m[k].to_radians(),
        })))
    }

    fn jacobian(&self, joints: &JointAngles) -> Matrix3<f64> {
        let (_, j) = self.chain.forward_and_jacobian(&self.motors(joints));
        j.fixed_columns::<3>(0).into_owned()
    }

    fn within_limits(&self, joints: &JointAngles) -> bool {
        self.chain.admissible(&self.motors(joints))
    }

    fn reachable(&self, point: &Point) -> bool {
        self.map().at(point, ManipulabilityIndex::InverseCondition).is_some()
    }

    fn singular_values(&self, joints: &JointAngles) -> [f64; 3] {
        let (_, gram, _) = self.chain.tip_and_gram(&self.motors(joints));
        voxel::singular_values_from_gram(&gram)
    }

    fn up_axis(&self) -> Vector {
        self.up
    }

    fn linkage(&self, joints: &JointAngles) -> Vec<[Point; 2]> {
        self.chain.skeleton(&self.motors(joints)).windows(2).map(|w| [w[0], w[1]]).collect()
    }

    fn manipulability(&self, point: &Point, index: ManipulabilityIndex) -> (Option<f64>, bool) {
        let mu = self.map().at(point, index);
        (mu, mu.is_some())
    }

    fn on_map_boundary(&self, point: &Point) -> bool {
        self.map().on_boundary(point)
    }

    fn manipulability_batch_user(
        &self,
        frame: &UserFrame,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        index: ManipulabilityIndex,
        mu: &mut [f64],
        reachable: &mut [bool],
    ) {
        let n = crate::batch::checked_batch_len(xs, ys, zs, mu, reachable);
        let map = self.map();
        let values = map.values(index);
        map.store_values(values, frame.origin_mm(), &xs[..n], &ys[..n], &zs[..n], &mut mu[..n], &mut reachable[..n]);
    }

    fn sum_reachable_user(
        &self,
        frame: &UserFrame,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        index: ManipulabilityIndex,
        sum: &mut f64,
    ) -> u64 {
        let n = crate::batch::checked_point_len(xs, ys, zs);
        let map = self.map();
        let values = map.values(index);
        map.sum_reached(values, frame.origin_mm(), &xs[..n], &ys[..n], &zs[..n], sum)
    }

    fn workspace_bounds(&self) -> (Point, Point) {
        let lo = self.plan.lo;
        let hi: [f64; 3] = std::array::from_fn(|a| lo[a] + self.plan.dims[a] as f64 * self.voxel_mm);
        (Point::from(lo), Point::from(hi))
    }

    fn workspace_volume(&self) -> f64 {
        self.map().reached() as f64 * self.voxel_mm.powi(3)
    }
}

/// The registry's builder: the keys read from `table`, validated, and the device built.
pub(crate) fn build(name: &str, table: toml::de::Deserializer<'_>) -> Result<Arc<dyn Device>, CoreError> {
    let keys = SerialKeys::deserialize(table).map_err(|source| CoreError::Parameters { family: "serial", source })?;
    Ok(Arc::new(SerialDevice::new(name, &keys)?))
}
