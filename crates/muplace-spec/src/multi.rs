//! Several devices around one task: a spec's `[[device]]` entries (docs/spec-format.md#several-devices).
//!
//! The EW is fixed in the simulator's frame (it is the patient model); each device stands at a **mount**, a pose
//! in that frame, and works in the parts assigned to it (`devices = [...]` on a part, all devices when left out).
//! Device k sees its parts at the placement `mount_k⁻¹` ([`Placement::of_mount`]) and scores μ_v over them as a
//! one-device spec would; the devices' values combine by the spec's `objective` (the minimum, or a weighted sum).
//! The search ([`muplace_optim::optimise_mounts`]) moves every device's free mount coordinates together, with each
//! device's `min_reachable` as a constraint, and the clearance: between the devices' bodies and the obstacles
//! (`clearance`) and, with `[arm_clearance]`, of each device's arm posed at a coarse sampling of its parts
//! ([`ArmCheck`]).

use std::ops::{ControlFlow, Range};
use std::sync::Arc;
use std::time::Duration;

use muplace_core::{Device, DirectField, UserFrame};
use muplace_geometry::clearance::{ArmClearance, ArmQuery, Clearance, Scene};
use muplace_geometry::{EffectiveWorkspace, Mode, Part, Placement, Point, SampledWorkspace, evaluate};
use muplace_optim::{Combine, MountedDevice, MountsProblem, MountsRecord, optimise_mounts, sensitivity};
use nalgebra::{Isometry3, Translation3};
use serde::{Deserialize, Serialize};
use toml::Spanned;
use toml::de::DeValue;

use crate::raw::{RawArmClearance, RawMount, RawSpec, S};
use crate::run::Samplings;
use crate::spec::{DOF_NAMES, Reader};
use crate::{
    DEFAULT_POLISH_BUDGET, DEFAULT_REFINE_BUDGET, EvaluateOverrides, EvaluationReport, MountReport, OptimiseOverrides,
    OptimiserReport, SensitivityReport, Spec, SpecError,
};

/// The most devices a spec may place (each one multiplies the search's work).
pub const MAX_DEVICES: usize = 6;

/// EW points per device at which `[arm_clearance]` poses the arm, unless its `samples` says otherwise.
pub const DEFAULT_ARM_SAMPLES: usize = 64;

/// The most EW points per device `[arm_clearance] samples` may ask for: every evaluation of the search poses
/// the arm at each of them.
pub const MAX_ARM_SAMPLES: usize = 1000;

/// `[arm_clearance]`: each device's links, as capsules, at the inverse-kinematics pose of a coarse sampling of
/// its parts, must keep clear of the obstacles and the other devices' bodies (docs/model.md#clearance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmCheck {
    /// The capsules' radius, mm.
    pub radius_mm: f64,
    /// The distance the arms must keep, mm (0: they must only not intersect).
    pub required_mm: f64,
    /// EW points per device at which the arm is posed (at most).
    pub samples: usize,
}

/// One `[[device]]` entry: a device, where it stands and what the optimiser may change.
#[derive(Debug, Clone)]
pub struct SpecDevice {
    /// Its `name`, unique in the spec.
    pub name: String,
    /// The device (a catalogue device or a custom one of a family).
    pub device: Arc<dyn Device>,
    /// Its mount: device frame → simulator frame (`p_simulator = mount·p_device`, mm).
    pub mount: Isometry3<f64>,
    /// Which of x, y, z, rx, ry, rz the optimiser may change.
    pub free: [bool; 6],
    /// Bounds of the free coordinates: the mount's position (mm, simulator frame) and the extra turn's rotation
    /// vector (degrees); `None` = the default (see [`Spec::mount_bounds`]).
    pub bounds: [Option<[f64; 2]>; 6],
    /// Its weight in `objective = "sum"`.
    pub weight: f64,
    /// The reachable fraction of its parts it must reach.
    pub min_reachable: f64,
    /// Its EW: the parts it must work in.
    pub workspace: EffectiveWorkspace,
}

/// The devices of a spec with `[[device]]` entries, and how they combine.
#[derive(Debug, Clone)]
pub struct DeviceSet {
    /// The devices, in the order of the file.
    pub devices: Vec<SpecDevice>,
    /// How their μ_v combine.
    pub objective: Combine,
    /// The required clearance between device bodies and obstacles, mm (`clearance`).
    pub clearance_mm: Option<f64>,
    /// The obstacles (`[[obstacle]]`), in the simulator frame.
    pub obstacles: Vec<Part>,
    /// The devices' collision bodies at the spec's mounts and the obstacles, their shapes built once.
    pub scene: Scene,
    /// The check of the devices' arms (`[arm_clearance]`), if the spec asks for it.
    pub arm: Option<ArmCheck>,
}

/// The clearance scene of `devices` (each its collision body at its mount) and `obstacles`.
fn scene_of(devices: &[SpecDevice], obstacles: &[Part]) -> Result<Scene, muplace_geometry::GeometryError> {
    let mut scene = Scene::new();
    for d in devices {
        scene.add_device(&d.name, d.device.collision_body(), &d.mount)?;
    }
    for o in obstacles {
        scene.add_part_obstacle(o)?;
    }
    Ok(scene)
}

/// The name of an objective as a spec writes it.
#[must_use]
pub fn objective_name(objective: Combine) -> &'static str {
    match objective {
        Combine::WeightedSum => "sum",
        Combine::Min => "min",
    }
}

/// A `[[device]]` entry as read, before its parts are assigned.
struct Entry {
    name: String,
    device: Arc<dyn Device>,
    mount: Isometry3<f64>,
    free: [bool; 6],
    bounds: [Option<[f64; 2]>; 6],
    weight: f64,
    min_reachable: f64,
    /// Where its name is written, and its key (`device[N]`), for messages.
    name_span: Range<usize>,
    prefix: String,
}

impl Reader<'_> {
    /// A spec without `[[device]]`: the keys that only several devices take are refused.
    pub(crate) fn one_device_only(&self, raw: &RawSpec) -> Result<(), SpecError> {
        let why = "applies to a spec with several devices ([[device]] entries); a one-device spec has one [device]";
        if let Some(v) = &raw.objective {
            return Err(self.invalid(v.span(), "objective", format!("`objective` {why}")));
        }
        if let Some(v) = &raw.clearance {
            return Err(self.invalid(v.span(), "clearance", format!("`clearance` {why}")));
        }
        if let Some(v) = raw.obstacle.first() {
            return Err(self.invalid(v.span(), "obstacle[1]", format!("[[obstacle]] {why}")));
        }
        if let Some(v) = &raw.arm_clearance {
            return Err(self.invalid(v.span(), "arm_clearance", format!("[arm_clearance] {why}")));
        }
        for (i, part) in raw.part.iter().enumerate() {
            if let Some(v) = &part.get_ref().devices {
                return Err(self.invalid(v.span(), format!("part[{}].devices", i + 1), format!("`devices` {why}")));
            }
        }
        Ok(())
    }

    /// The `[[device]]` entries of `value` (an array of tables), the parts' assignments and the spec-level keys.
    #[expect(clippy::too_many_lines, reason = "the checks of the whole set read best in one place, in file order")]
    pub(crate) fn device_set(
        &self,
        value: Spanned<DeValue<'_>>,
        raw: &RawSpec,
        parts: &[Part],
    ) -> Result<DeviceSet, SpecError> {
        let span = value.span();
        let DeValue::Array(entries) = value.into_inner() else {
            return Err(self.invalid(span, "device", "must be [[device]] tables"));
        };
        if entries.len() > MAX_DEVICES {
            return Err(self.invalid(
                span,
                "device",
                format!("{} devices; a spec places at most {MAX_DEVICES}", entries.len()),
            ));
        }
        if let Some(p) = &raw.placement {
            return Err(self.invalid(
                p.span(),
                "placement",
                "[placement] is for a one-device spec; with [[device]] entries the EW stays fixed in the \
                 simulator's frame and each device's `mount` says where the device stands",
            ));
        }
        if let Some(o) = &raw.optimise {
            let per_device = [
                ("dof", o.dof.as_ref().map(S::span)),
                ("bounds", o.bounds.as_ref().map(S::span)),
                ("max_tilt_deg", o.max_tilt_deg.as_ref().map(S::span)),
            ];
            if let Some((key, Some(at))) = per_device.into_iter().find(|(_, s)| s.is_some()) {
                return Err(self.invalid(
                    at,
                    format!("optimise.{key}"),
                    format!(
                        "with [[device]] entries `{key}` belongs to each device's mount: write it under \
                         [device.mount] of the device it is for"
                    ),
                ));
            }
        }
        let default_reach = match raw.optimise.as_ref().and_then(|o| o.min_reachable.as_ref()) {
            Some(v) => self.checked(v.span(), crate::options::min_reachable(*v.get_ref()))?,
            None => 1.0,
        };
        let mut devices: Vec<Entry> = Vec::with_capacity(entries.len());
        for (i, entry) in entries.into_iter().enumerate() {
            let prefix = format!("device[{}]", i + 1);
            let entry_span = entry.span();
            let DeValue::Table(mut table) = entry.into_inner() else {
                return Err(self.invalid(entry_span, prefix, "must be a table"));
            };
            let Some(name) = table.remove("name") else {
                return Err(self.invalid(
                    entry_span,
                    prefix,
                    "needs a `name`, e.g. name = \"scope\" (parts name their devices with devices = [\"scope\"])",
                ));
            };
            let name = self.own::<String>(name, &format!("{prefix}.name"))?;
            if name.get_ref().trim().is_empty() {
                return Err(self.invalid(name.span(), format!("{prefix}.name"), "must not be empty"));
            }
            if let Some(first) = devices.iter().find(|d| d.name == *name.get_ref()) {
                let line = crate::Location::new("", self.source, first.name_span.clone()).line;
                return Err(self.invalid(
                    name.span(),
                    format!("{prefix}.name"),
                    format!(
                        "device name \"{}\" is used twice (first on line {line}); give every device its own name",
                        name.get_ref()
                    ),
                ));
            }
            let weight = match table.remove("weight") {
                Some(v) => {
                    self.positive(&self.own::<f64>(v, &format!("{prefix}.weight"))?, &format!("{prefix}.weight"))?
                }
                None => 1.0,
            };
            let min_reachable = match table.remove("min_reachable") {
                Some(v) => {
                    let v = self.own::<f64>(v, &format!("{prefix}.min_reachable"))?;
                    self.checked(v.span(), crate::options::min_reachable(*v.get_ref())).map_err(|e| match e {
                        SpecError::Invalid { location, message, source_text, cause, .. } => SpecError::Invalid {
                            location,
                            key: format!("{prefix}.min_reachable"),
                            message,
                            source_text,
                            cause,
                        },
                        other => other,
                    })?
                }
                None => default_reach,
            };
            let Some(mount) = table.remove("mount") else {
                return Err(self.invalid(
                    entry_span,
                    prefix,
                    "needs a mount: where the device stands in the simulator's frame, e.g. \
                     [device.mount] position = [0.0, -100.0, -150.0] (mm)",
                ));
            };
            let mount_key = format!("{prefix}.mount");
            let raw_mount = self.own::<RawMount>(mount, &mount_key)?;
            if let Some(origin) = table.get("origin") {
                return Err(self.invalid(
                    origin.span(),
                    format!("{prefix}.origin"),
                    "a [[device]] stands where its `mount` says (its own frame's origin at mount.position); \
                     `origin` is for a one-device spec",
                ));
            }
            let (device, _) = self.device_table(entry_span.clone(), table, &prefix)?;
            let (pose, free, bounds) = self.mount(raw_mount.get_ref(), &mount_key)?;
            devices.push(Entry {
                name: name.get_ref().clone(),
                device,
                mount: pose,
                free,
                bounds,
                weight,
                min_reachable,
                name_span: name.span(),
                prefix,
            });
        }
        if devices.is_empty() {
            return Err(self.invalid(span, "device", "lists no device; give one [[device]] table per device"));
        }
        // The parts' assignments.
        let names: Vec<&str> = devices.iter().map(|d| d.name.as_str()).collect();
        let mut assigned: Vec<Vec<usize>> = vec![Vec::new(); devices.len()];
        for (i, part) in raw.part.iter().enumerate() {
            match &part.get_ref().devices {
                None => assigned.iter_mut().for_each(|a| a.push(i)),
                Some(list) => {
                    let key = format!("part[{}].devices", i + 1);
                    if list.get_ref().is_empty() {
                        return Err(self.invalid(
                            list.span(),
                            key,
                            "names no device; name one or more of the spec's devices, or leave `devices` out \
                             (all devices)",
                        ));
                    }
                    for entry in list.get_ref() {
                        let Some(k) = names.iter().position(|n| *n == entry.get_ref()) else {
                            return Err(self.invalid(
                                entry.span(),
                                key,
                                format!(
                                    "unknown device \"{}\"; the spec's devices are {}",
                                    entry.get_ref(),
                                    names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ")
                                ),
                            ));
                        };
                        if !assigned[k].contains(&i) {
                            assigned[k].push(i);
                        }
                    }
                }
            }
        }
        let mut out = Vec::with_capacity(devices.len());
        for (d, parts_of) in devices.into_iter().zip(assigned) {
            if !parts_of.iter().any(|&i| parts[i].mode == Mode::Add) {
                return Err(self.invalid(
                    d.name_span,
                    format!("{}.name", d.prefix),
                    format!(
                        "device \"{}\" has no part to work in: name it in a part's `devices` list (or leave \
                         `devices` out of a part: it is then every device's)",
                        d.name
                    ),
                ));
            }
            let workspace = EffectiveWorkspace::new(parts_of.iter().map(|&i| parts[i].clone()).collect())
                .map_err(|e| self.spec_error(format!("the parts of device \"{}\": {e}", d.name)))?;
            out.push(SpecDevice {
                name: d.name,
                device: d.device,
                mount: d.mount,
                free: d.free,
                bounds: d.bounds,
                weight: d.weight,
                min_reachable: d.min_reachable,
                workspace,
            });
        }
        let objective = match &raw.objective {
            None => Combine::Min,
            Some(v) => match v.get_ref().as_str() {
                "min" => Combine::Min,
                "sum" => Combine::WeightedSum,
                other => {
                    return Err(self.invalid(
                        v.span(),
                        "objective",
                        format!(
                            "unknown objective \"{other}\"; use \"min\" (the worse device decides) or \"sum\" \
                             (Σ weight·μ_v)"
                        ),
                    ));
                }
            },
        };
        let clearance_mm = match &raw.clearance {
            None => None,
            Some(v) => {
                let c = *v.get_ref();
                if !(c.is_finite() && c >= 0.0) {
                    return Err(self.invalid(
                        v.span(),
                        "clearance",
                        format!("must be a finite distance ≥ 0 mm, found {c}"),
                    ));
                }
                Some(c)
            }
        };
        let mut obstacles = Vec::with_capacity(raw.obstacle.len());
        for (i, o) in raw.obstacle.iter().enumerate() {
            let key = format!("obstacle[{}]", i + 1);
            let r = o.get_ref();
            for (k, at) in [("mode", r.mode.as_ref().map(S::span)), ("devices", r.devices.as_ref().map(S::span))] {
                if let Some(at) = at {
                    return Err(self.invalid(
                        at,
                        format!("{key}.{k}"),
                        format!("`{k}` applies to parts; an obstacle is a solid every device keeps clear of"),
                    ));
                }
            }
            let shape = *r.shape.get_ref();
            if matches!(shape, crate::raw::RawShape::Trajectory | crate::raw::RawShape::PipeSector) {
                return Err(self.invalid(
                    r.shape.span(),
                    format!("{key}.shape"),
                    format!(
                        "an obstacle is a solid the clearance check can measure: \"{}\" is not one; use \"box\", \
                         \"sphere\", \"cylinder\", \"cone\", \"capsule\" or a closed \"mesh\"",
                        shape.name()
                    ),
                ));
            }
            let mut part = self.part("obstacle", i + 1, o)?;
            match &r.name {
                None => part.name.clone_from(&key),
                Some(name) => {
                    let clash = if out.iter().any(|d: &SpecDevice| d.name == *name.get_ref()) {
                        Some("a device")
                    } else if obstacles.iter().any(|p: &Part| p.name == *name.get_ref()) {
                        Some("another obstacle")
                    } else {
                        None
                    };
                    if let Some(what) = clash {
                        return Err(self.invalid(
                            name.span(),
                            format!("{key}.name"),
                            format!(
                                "obstacle name \"{}\" is already {what}'s; the clearance report names bodies \
                                 by name, so give every device and obstacle its own",
                                name.get_ref()
                            ),
                        ));
                    }
                }
            }
            obstacles.push(part);
        }
        let scene = scene_of(&out, &obstacles).map_err(|e| self.spec_error(format!("the clearance check: {e}")))?;
        let arm = raw.arm_clearance.as_ref().map(|a| self.arm_check(a)).transpose()?;
        Ok(DeviceSet { devices: out, objective, clearance_mm, obstacles, scene, arm })
    }

    /// `[arm_clearance]`: its radius (required), clearance and samples.
    fn arm_check(&self, raw: &S<RawArmClearance>) -> Result<ArmCheck, SpecError> {
        let a = raw.get_ref();
        let Some(radius) = &a.radius else {
            return Err(self.invalid(
                raw.span(),
                "arm_clearance",
                "needs `radius`: the radius, mm, of the capsules that stand for the devices' links (the \
                 catalogue gives no link thickness), e.g. [arm_clearance] radius = 10.0",
            ));
        };
        let radius_mm = self.positive(radius, "arm_clearance.radius")?;
        let required_mm = match &a.clearance {
            None => 0.0,
            Some(v) => {
                let c = *v.get_ref();
                if !(c.is_finite() && c >= 0.0) {
                    return Err(self.invalid(
                        v.span(),
                        "arm_clearance.clearance",
                        format!("must be a finite distance ≥ 0 mm, found {c}"),
                    ));
                }
                c
            }
        };
        let samples = match &a.samples {
            None => DEFAULT_ARM_SAMPLES,
            Some(v) => match usize::try_from(*v.get_ref()) {
                Ok(n) if (1..=MAX_ARM_SAMPLES).contains(&n) => n,
                _ => {
                    return Err(self.invalid(
                        v.span(),
                        "arm_clearance.samples",
                        format!(
                            "must be a whole number of EW points in [1, {MAX_ARM_SAMPLES}] (each evaluation of the \
                             search poses every device's arm at each), found {}",
                            v.get_ref()
                        ),
                    ));
                }
            },
        };
        Ok(ArmCheck { radius_mm, required_mm, samples })
    }

    /// A device's `mount` table: its pose, free degrees of freedom and bounds.
    #[expect(clippy::type_complexity, reason = "the three parts of a mount, named where they are used")]
    fn mount(
        &self,
        raw: &RawMount,
        key: &str,
    ) -> Result<(Isometry3<f64>, [bool; 6], [Option<[f64; 2]>; 6]), SpecError> {
        let position = self.finite(&raw.position, &format!("{key}.position"))?;
        let rotation = self.turns(&raw.rotate, &format!("{key}.rotate"))?;
        let free = match &raw.dof {
            Some(dof) => self.dof(dof, &format!("{key}.dof"))?,
            None => [true; 6],
        };
        let mut bounds = [None; 6];
        if let Some(b) = &raw.bounds {
            let b = b.get_ref();
            for (k, range) in [&b.x, &b.y, &b.z, &b.rx, &b.ry, &b.rz].into_iter().enumerate() {
                let Some(range) = range else { continue };
                let bound_key = format!("{key}.bounds.{}", DOF_NAMES[k]);
                let [lo, hi] = self.finite(range, &bound_key)?;
                if lo >= hi {
                    return Err(self.invalid(
                        range.span(),
                        bound_key,
                        format!("must be [min, max] with min < max, found [{lo}, {hi}]"),
                    ));
                }
                if !free[k] {
                    return Err(self.invalid(
                        range.span(),
                        bound_key,
                        format!(
                            "bounds a degree of freedom the mount's `dof` leaves locked; add \"{}\" to dof or \
                             remove the bound",
                            DOF_NAMES[k]
                        ),
                    ));
                }
                if k >= 3 && (lo < -180.0 || hi > 180.0) {
                    return Err(self.invalid(
                        range.span(),
                        bound_key,
                        format!("a turn's bounds lie within [-180, 180] degrees, found [{lo}, {hi}]"),
                    ));
                }
                bounds[k] = Some([lo, hi]);
            }
        }
        Ok((Isometry3::from_parts(Translation3::from(position), rotation), free, bounds))
    }
}

/// The smallest distance found between two bodies of the scene (device bodies, obstacles).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClearanceReport {
    /// The smallest distance, mm (negative when the bodies intersect: the depth of the overlap).
    pub smallest_mm: f64,
    /// The names of the two bodies.
    pub between: [String; 2],
    /// The spec's `clearance`, mm (0 without a `clearance` key: the bodies must only not intersect).
    pub required_mm: f64,
    /// Whether two bodies intersect.
    pub intersecting: bool,
}

impl ClearanceReport {
    /// The report of a scene's clearance against the required distance: `smallest_mm` is the depth of the
    /// deepest overlap, negative, when bodies intersect.
    #[must_use]
    pub fn new(c: &Clearance, required_mm: f64) -> Self {
        Self {
            smallest_mm: if c.intersecting { -c.penetration_mm } else { c.smallest_mm },
            between: [c.between.0.clone(), c.between.1.clone()],
            required_mm,
            intersecting: c.intersecting,
        }
    }
}

/// One device of a several-device report: its name and weight, then the keys of `muplace evaluate --json`
/// for its parts as it sees them (its `mount` is where it stands in the simulator's frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeviceReport {
    /// The device's name in the spec.
    pub name: String,
    /// Its weight in `objective = "sum"`.
    pub weight: f64,
    /// The reachable fraction it must reach.
    pub min_reachable: f64,
    /// The evaluation of its parts.
    #[serde(flatten)]
    pub evaluation: EvaluationReport,
}

/// The object of `muplace evaluate --json` for a spec with `[[device]]` entries (docs/model.md#several-devices).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DevicesEvaluationReport {
    /// `min` or `sum`.
    pub objective: String,
    /// The devices' μ_v combined by the objective.
    pub value: f64,
    /// Whether every device reaches its `min_reachable` (and the clearance holds).
    pub feasible: bool,
    /// Why the placement is not feasible (null when it is).
    pub message: Option<String>,
    /// The smallest clearance found and between which bodies (null without bodies to check).
    pub clearance: Option<ClearanceReport>,
    /// The check of the devices' arms (null without `[arm_clearance]`).
    pub arm_clearance: Option<ArmClearanceReport>,
    /// Per device.
    pub devices: Vec<DeviceReport>,
}

/// The check of the devices' arms (`[arm_clearance]`): their links as capsules at the inverse-kinematics pose
/// of each EW sample point a device reaches, against the obstacles and the other devices' bodies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmClearanceReport {
    /// The capsules' radius, mm.
    pub radius_mm: f64,
    /// The distance the arms must keep, mm.
    pub required_mm: f64,
    /// The smallest distance from an arm to an obstacle or another device's body, mm (0 when one overlaps;
    /// null when no point was checked or there is nothing to measure against).
    pub smallest_mm: Option<f64>,
    /// The device whose arm gave it (null with `smallest_mm`).
    pub device: Option<String>,
    /// The obstacle or device it was measured to.
    pub against: Option<String>,
    /// The EW point (simulator frame, mm) whose pose gave it.
    pub point_mm: Option<[f64; 3]>,
    /// Whether some arm overlaps something at some point.
    pub intersecting: bool,
    /// Points, over all devices, at which an arm comes closer than `required_mm` (or overlaps).
    pub blocked: usize,
    /// Points, over all devices, that their device reaches and so were checked.
    pub points_checked: usize,
    /// Points posed, over all devices (the check's samples of each device's parts, reached or not).
    pub samples: usize,
}

/// μ_v of one device after small moves of its optimum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeviceSensitivity {
    /// The device's name.
    pub device: String,
    /// ±5 mm along and ±5° about its own axes (the EW moved in the device's frame, as for one device).
    pub moves: Vec<SensitivityReport>,
}

/// The object of `muplace optimise --json` for a spec with `[[device]]` entries: the evaluation keys of the best
/// mounts, plus more.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DevicesOptimisationReport {
    /// The evaluation of the best mounts.
    #[serde(flatten)]
    pub best: DevicesEvaluationReport,
    /// The evaluation of the spec's own mounts.
    pub baseline: DevicesEvaluationReport,
    /// How the search ran.
    pub optimiser: OptimiserReport,
    /// Robustness per device.
    pub sensitivity: Vec<DeviceSensitivity>,
}

/// A several-device optimisation's report and the search's history.
#[derive(Debug, Clone)]
pub struct DevicesOptimised {
    /// The report object.
    pub report: DevicesOptimisationReport,
    /// The best mounts after every generation.
    pub history: Vec<MountsRecord>,
    /// The best mounts, one per device.
    pub mounts: Vec<Isometry3<f64>>,
}

/// The distance, mm, by which a clearance shortfall counts as one unit of violation in the search's penalty.
const CLEARANCE_SCALE_MM: f64 = 100.0;

/// Measures the clearance of a set's bodies at given mounts (one per device).
type ClearanceCheck<'a> = Box<dyn Fn(&[Isometry3<f64>]) -> ClearanceReport + Sync + 'a>;

impl DeviceSet {
    /// The check of the set's clearance between the devices' collision bodies (each other's, never a device's
    /// own) and the obstacles at given mounts (the devices' kinematic frames in the simulator frame, mm), or
    /// `None` when the scene has no pair of bodies to check. Without a `clearance` key the bodies must only not
    /// intersect (0 mm).
    fn clearance_check(&self) -> Option<ClearanceCheck<'_>> {
        if !self.scene.clearance().smallest_mm.is_finite() {
            return None;
        }
        let required_mm = self.clearance_mm.unwrap_or(0.0);
        Some(Box::new(move |mounts: &[Isometry3<f64>]| match self.scene.clearance_at(mounts) {
            Ok(c) => ClearanceReport::new(&c, required_mm),
            Err(_) => ClearanceReport {
                smallest_mm: f64::NEG_INFINITY,
                between: ["a device".to_owned(), "a mount that is not finite".to_owned()],
                required_mm,
                intersecting: true,
            },
        }))
    }
}

/// The arms' check at `mounts`: each device's arm at its points (`points[k]`, simulator frame), measured as
/// `query_of` says for the set's check. `None` without `[arm_clearance]`.
fn arm_clearances(
    set: &DeviceSet,
    points: &[Vec<Point>],
    mounts: &[Isometry3<f64>],
    exact: bool,
) -> Option<Vec<Result<ArmClearance, muplace_geometry::GeometryError>>> {
    let arm = set.arm?;
    let query = ArmQuery {
        radius_mm: arm.radius_mm,
        required_mm: arm.required_mm,
        cutoff_mm: if exact { f64::INFINITY } else { arm.required_mm },
    };
    Some(
        set.devices
            .iter()
            .enumerate()
            .map(|(k, d)| set.scene.arm_clearance_at(k, d.device.as_ref(), mounts, &points[k], &query))
            .collect(),
    )
}

/// The violation of the arms' check: per device, the fraction of its checked points whose arm falls short of the
/// requirement plus the shortfall at the worst one (in [`CLEARANCE_SCALE_MM`]); a failed query (a mount that
/// is not finite) counts [`MAX_CLEARANCE_VIOLATION`].
fn arm_violation(arms: &[Result<ArmClearance, muplace_geometry::GeometryError>], required_mm: f64) -> f64 {
    arms.iter()
        .map(|a| match a {
            Ok(a) if a.blocked == 0 => 0.0,
            Ok(a) => {
                let fraction = a.blocked as f64 / a.points_checked.max(1) as f64;
                let shortfall = if a.smallest_mm.is_finite() { (required_mm - a.smallest_mm).max(0.0) } else { 0.0 };
                fraction + shortfall / CLEARANCE_SCALE_MM
            }
            Err(_) => MAX_CLEARANCE_VIOLATION,
        })
        .sum()
}

/// The report of the arms' check (exact queries), and the message when it fails.
fn arm_report(
    set: &DeviceSet,
    points: &[Vec<Point>],
    arms: &[Result<ArmClearance, muplace_geometry::GeometryError>],
) -> (Option<ArmClearanceReport>, Option<String>) {
    let Some(arm) = set.arm else { return (None, None) };
    let mut report = ArmClearanceReport {
        radius_mm: arm.radius_mm,
        required_mm: arm.required_mm,
        smallest_mm: None,
        device: None,
        against: None,
        point_mm: None,
        intersecting: false,
        blocked: 0,
        points_checked: 0,
        samples: points.iter().map(Vec::len).sum(),
    };
    let mut failed = None;
    for (k, a) in arms.iter().enumerate() {
        let a = match a {
            Ok(a) => a,
            Err(e) => {
                failed = Some(format!("the arm of device \"{}\" could not be checked: {e}", set.devices[k].name));
                continue;
            }
        };
        report.intersecting |= a.intersecting;
        report.blocked += a.blocked;
        report.points_checked += a.points_checked;
        if a.smallest_mm.is_finite() && report.smallest_mm.is_none_or(|s| a.smallest_mm < s) {
            report.smallest_mm = Some(a.smallest_mm);
            report.device = Some(set.devices[k].name.clone());
            report.against = Some(a.against.clone());
            report.point_mm = a.point_index.and_then(|i| points[k].get(i)).map(|p| [p.x, p.y, p.z]);
        }
    }
    let message = failed.or_else(|| {
        (report.blocked > 0).then(|| {
            let what = if report.intersecting {
                "passes through".to_owned()
            } else {
                format!("comes within {:.1} mm of", report.smallest_mm.unwrap_or(0.0))
            };
            format!(
                "the arm of {} {what} {} (at {} of {} reached EW points), and must keep {:.1} mm clear \
                 ([arm_clearance])",
                report.device.as_deref().unwrap_or("a device"),
                report.against.as_deref().unwrap_or("something"),
                report.blocked,
                report.points_checked,
                report.required_mm
            )
        })
    });
    (Some(report), message)
}

/// The violation of a clearance report: the shortfall of the required distance, in [`CLEARANCE_SCALE_MM`];
/// intersecting bodies count at least [`MIN_OVERLAP_VIOLATION`] (a solid inside a mesh has no depth).
fn clearance_violation(c: &ClearanceReport) -> f64 {
    let shortfall = ((c.required_mm - c.smallest_mm).max(0.0) / CLEARANCE_SCALE_MM).min(MAX_CLEARANCE_VIOLATION);
    if c.intersecting { shortfall.max(MIN_OVERLAP_VIOLATION) } else { shortfall }
}

/// The violation of overlapping bodies whose overlap has no measured depth.
const MIN_OVERLAP_VIOLATION: f64 = 0.01;

/// The largest violation a clearance counts (keeps the penalty finite).
const MAX_CLEARANCE_VIOLATION: f64 = 1e6;

/// The devices' samplings and fields for one run.
struct Prepared {
    /// At the run's resolution, per device.
    fine: Vec<Arc<SampledWorkspace>>,
    /// The EW points of the arms' check, per device (simulator frame; empty without `[arm_clearance]`).
    arm_points: Vec<Vec<Point>>,
    /// The search's medium and coarse samplings, per device (empty for an evaluation).
    coarser: Vec<(Arc<SampledWorkspace>, Arc<SampledWorkspace>)>,
    fields: Vec<DirectField<Arc<dyn Device>>>,
}

impl Spec {
    /// The spec's devices, or the error that it has one.
    fn device_set(&self) -> Result<&DeviceSet, SpecError> {
        self.devices.as_deref().ok_or_else(|| SpecError::Spec {
            file: self.file.clone(),
            message: "this spec has one device; it takes `muplace evaluate` / `optimise` as one device \
                      (several devices are [[device]] entries, docs/spec-format.md#several-devices)"
                .to_owned(),
        })
    }

    /// The names of the spec's `[[device]]` entries, in order; empty for a one-device spec.
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml("[[part]]\nshape = \"sphere\"\nradius = 20.0\n", "s.toml", ".".as_ref())?;
    /// assert!(spec.device_names().is_empty());
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    #[must_use]
    pub fn device_names(&self) -> Vec<String> {
        self.devices.as_ref().map_or_else(Vec::new, |set| set.devices.iter().map(|d| d.name.clone()).collect())
    }

    /// The refusal of a one-device run on a spec with several devices.
    pub(crate) fn one_device_run(&self) -> Result<(), SpecError> {
        match &self.devices {
            None => Ok(()),
            Some(set) => Err(SpecError::Spec {
                file: self.file.clone(),
                message: format!(
                    "this spec places {} devices ([[device]] entries): run it as several devices (`muplace \
                     evaluate` / `optimise` do), not as one",
                    set.devices.len()
                ),
            }),
        }
    }

    /// The bounds of a device's six search coordinates: its own where given; else for x, y, z a box centred on
    /// its EW's centroid (`centroid`) that holds every mount from which the device can reach the centroid (the
    /// farthest corner of its RW box from its origin, in every direction); ±180° for the turns.
    #[must_use]
    pub fn mount_bounds(device: &SpecDevice, centroid: &muplace_geometry::Point) -> [[f64; 2]; 6] {
        let (lo, hi) = device.device.workspace_bounds();
        let reach = (0..8)
            .map(|c| {
                let corner = [0, 1, 2].map(|k| if (c >> k) & 1 == 0 { lo[k] } else { hi[k] });
                corner.iter().map(|v| v * v).sum::<f64>().sqrt()
            })
            .fold(0.0, f64::max);
        std::array::from_fn(|k| {
            device.bounds[k].unwrap_or(if k < 3 { [centroid[k] - reach, centroid[k] + reach] } else { [-180.0, 180.0] })
        })
    }

    /// The devices' fields and samplings at `resolution` (and the search's coarser ones when `search`).
    fn prepare(
        &self,
        set: &DeviceSet,
        resolution: f64,
        index: muplace_core::ManipulabilityIndex,
        search: bool,
    ) -> Result<Prepared, SpecError> {
        let mut prepared =
            Prepared { fine: Vec::new(), arm_points: Vec::new(), coarser: Vec::new(), fields: Vec::new() };
        for d in &set.devices {
            if search {
                let Samplings { fine, medium, coarse } = self.samplings(&d.workspace, resolution)?;
                prepared.fine.push(fine);
                prepared.coarser.push((medium, coarse));
            } else {
                prepared.fine.push(self.sampled_of(&d.workspace, resolution, true)?);
            }
            prepared.fields.push(DirectField::new(d.device.clone(), UserFrame::default(), index));
            let points = match (set.arm, prepared.fine.last()) {
                (Some(arm), Some(fine)) => self.arm_points(d, fine, arm),
                _ => Vec::new(),
            };
            prepared.arm_points.push(points);
        }
        Ok(prepared)
    }

    /// The EW points at which the arms' check poses device `d`'s arm: its parts sampled at the spacing that
    /// gives about `arm.samples` points (never finer than the run's sampling `fine`), thinned evenly to at most
    /// that many; simulator frame. A part too thin for that spacing (no cell centre inside) is thinned from
    /// `fine` instead.
    fn arm_points(&self, d: &SpecDevice, fine: &Arc<SampledWorkspace>, arm: ArmCheck) -> Vec<Point> {
        let spacing = (fine.volume_mm3() / arm.samples as f64).cbrt();
        let sampled = if spacing > fine.resolution_mm() {
            self.sampled_of(&d.workspace, spacing, false).ok().filter(|s| !s.is_empty())
        } else {
            None
        };
        let sampled = sampled.as_ref().unwrap_or(fine);
        let step = sampled.len().div_ceil(arm.samples).max(1);
        let centroid = sampled.centroid();
        (0..sampled.len()).step_by(step).map(|i| centroid + sampled.relative(i)).collect()
    }

    /// The report of the devices at `mounts`.
    fn devices_report(
        &self,
        set: &DeviceSet,
        prepared: &Prepared,
        mounts: &[Isometry3<f64>],
        o: &EvaluateOverrides,
    ) -> DevicesEvaluationReport {
        let (index, resolution, options) = self.settings(o);
        let mut devices = Vec::with_capacity(set.devices.len());
        let mut problems = Vec::new();
        for (k, d) in set.devices.iter().enumerate() {
            let fine = &prepared.fine[k];
            let centroid = fine.centroid();
            let placement = Placement::of_mount(&mounts[k], &centroid);
            let evaluation = evaluate(fine, &prepared.fields[k], &placement, &options);
            if evaluation.reachable_fraction < d.min_reachable {
                problems.push(format!(
                    "device \"{}\" reaches {:.1} % of its parts, and must reach {:.1} %",
                    d.name,
                    100.0 * evaluation.reachable_fraction,
                    100.0 * d.min_reachable
                ));
            }
            let report = EvaluationReport::new(
                d.device.name(),
                index.name(),
                options.unreachable.name(),
                resolution,
                &placement,
                MountReport::new(&placement, &centroid, &UserFrame::default()),
                evaluation,
            );
            devices.push(DeviceReport {
                name: d.name.clone(),
                weight: d.weight,
                min_reachable: d.min_reachable,
                evaluation: report,
            });
        }
        let clearance = set.clearance_check().map(|check| check(mounts));
        let arms = arm_clearances(set, &prepared.arm_points, mounts, true).unwrap_or_default();
        let (arm_clearance, arm_problem) = arm_report(set, &prepared.arm_points, &arms);
        if let Some(c) = &clearance
            && clearance_violation(c) > 0.0
        {
            problems.push(if c.intersecting {
                format!(
                    "the bodies of {} and {} intersect (by {:.1} mm), and must keep {:.1} mm apart",
                    c.between[0], c.between[1], -c.smallest_mm, c.required_mm
                )
            } else {
                format!(
                    "{} and {} are {:.1} mm apart, closer than the required clearance of {:.1} mm",
                    c.between[0], c.between[1], c.smallest_mm, c.required_mm
                )
            });
        }
        problems.extend(arm_problem);
        let values: Vec<f64> = devices.iter().map(|d| d.evaluation.mu_v).collect();
        let weights: Vec<f64> = devices.iter().map(|d| d.weight).collect();
        DevicesEvaluationReport {
            objective: objective_name(set.objective).to_owned(),
            value: set.objective.combine(&values, &weights),
            feasible: problems.is_empty(),
            message: if problems.is_empty() { None } else { Some(format!("not feasible: {}", problems.join("; "))) },
            clearance,
            arm_clearance,
            devices,
        }
    }

    /// The spec's own mounts.
    fn spec_mounts(set: &DeviceSet) -> Vec<Isometry3<f64>> {
        set.devices.iter().map(|d| d.mount).collect()
    }

    /// Evaluate a spec with `[[device]]` entries at its own mounts, as `muplace evaluate` does. An infeasible
    /// setup (a device that does not reach its parts) is a report with `feasible: false` and a message, not an
    /// error.
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml(r#"
    ///     [[device]]
    ///     name = "left"
    ///     model = "phantom-omni"
    ///     [device.mount]
    ///     position = [0.0, -100.0, -150.0]
    ///     [[device]]
    ///     name = "right"
    ///     model = "phantom-omni"
    ///     [device.mount]
    ///     position = [400.0, -100.0, -150.0]
    ///     [[part]]
    ///     shape = "sphere"
    ///     radius = 20.0
    ///     devices = ["left"]
    ///     [[part]]
    ///     shape = "sphere"
    ///     radius = 20.0
    ///     position = [400.0, 0.0, 0.0]
    ///     devices = ["right"]
    /// "#, "two.toml", ".".as_ref())?;
    /// let report = spec.evaluate_devices(&Default::default())?;
    /// assert_eq!(report.devices.len(), 2);
    /// // Both devices see their sphere at the same place in their own frames.
    /// assert!((report.devices[0].evaluation.mu_v - report.devices[1].evaluation.mu_v).abs() < 1e-12);
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Spec`] for a one-device spec; [`SpecError::Sampling`] when a sampling is refused.
    pub fn evaluate_devices(&self, o: &EvaluateOverrides) -> Result<DevicesEvaluationReport, SpecError> {
        let set = self.device_set()?;
        let (index, resolution, _) = self.settings(o);
        let prepared = self.prepare(set, resolution, index, false)?;
        Ok(self.devices_report(set, &prepared, &Self::spec_mounts(set), o))
    }

    /// Optimise every device's mount together, as `muplace optimise` does for a spec with `[[device]]` entries.
    /// `progress` sees every generation and may stop it.
    ///
    /// # Errors
    /// [`SpecError::Spec`] for a one-device spec or a spec whose mounts have no free degree of freedom;
    /// [`SpecError::Value`] for an override out of range, [`SpecError::Sampling`] when a sampling is refused,
    /// [`SpecError::Optimiser`] when the search fails.
    pub fn optimise_devices(
        &self,
        o: &OptimiseOverrides,
        progress: &mut dyn FnMut(&MountsRecord) -> ControlFlow<()>,
    ) -> Result<DevicesOptimised, SpecError> {
        let set = self.device_set()?;
        if set.devices.iter().all(|d| !d.free.iter().any(|f| *f)) {
            return Err(SpecError::Spec {
                file: self.file.clone(),
                message: "no device's mount has a free degree of freedom: give a mount a `dof` list, e.g. \
                          dof = [\"x\", \"y\", \"z\"], or use `muplace evaluate`"
                    .to_owned(),
            });
        }
        let budget = self.global_budget(o)?;
        let (index, resolution, options) = self.settings(&o.evaluate);
        let prepared = self.prepare(set, resolution, index, true)?;
        let seed = o.seed.unwrap_or(self.optimise.seed);
        let devices: Vec<MountedDevice<'_>> = set
            .devices
            .iter()
            .enumerate()
            .map(|(k, d)| {
                let (medium, coarse) = &prepared.coarser[k];
                MountedDevice {
                    fine: &prepared.fine[k],
                    medium,
                    coarse,
                    field: &prepared.fields[k],
                    options,
                    start: d.mount,
                    free: d.free,
                    bounds: Self::mount_bounds(d, &prepared.fine[k].centroid()),
                    min_reachable: d.min_reachable,
                    weight: d.weight,
                }
            })
            .collect();
        let check = set.clearance_check();
        let arm_points = &prepared.arm_points;
        let constraint = (check.is_some() || set.arm.is_some()).then(|| {
            let check = check.as_ref();
            move |mounts: &[Isometry3<f64>]| {
                let bodies = check.map_or(0.0, |check| clearance_violation(&check(mounts)));
                let arms = arm_clearances(set, arm_points, mounts, false)
                    .map_or(0.0, |arms| arm_violation(&arms, set.arm.map_or(0.0, |a| a.required_mm)));
                bodies + arms
            }
        });
        let problem = MountsProblem {
            devices,
            combine: set.objective,
            constraint: constraint.as_ref().map(|c| c as &(dyn Fn(&[Isometry3<f64>]) -> f64 + Sync)),
            seed,
            budget,
            refine_budget: DEFAULT_REFINE_BUDGET,
            polish_budget: DEFAULT_POLISH_BUDGET,
            time_limit: self.optimise.time_limit_s.and_then(|s| Duration::try_from_secs_f64(s).ok()),
            cancel: o.cancel.clone().unwrap_or_default(),
        };
        let result = optimise_mounts(&problem, progress).map_err(|source| SpecError::Optimiser { source })?;
        let best = self.devices_report(set, &prepared, &result.mounts, &o.evaluate);
        let baseline = self.devices_report(set, &prepared, &Self::spec_mounts(set), &o.evaluate);
        let sensitivity = set
            .devices
            .iter()
            .enumerate()
            .map(|(k, d)| {
                let fine = &prepared.fine[k];
                let at = Placement::of_mount(&result.mounts[k], &fine.centroid());
                DeviceSensitivity {
                    device: d.name.clone(),
                    moves: sensitivity(fine, &prepared.fields[k], &options, &at, 5.0, 5.0)
                        .into_iter()
                        .map(SensitivityReport::from)
                        .collect(),
                }
            })
            .collect();
        let report = DevicesOptimisationReport {
            best,
            baseline,
            optimiser: OptimiserReport {
                method: "bipop-cma-es (coarse) + local cma-es refinement (medium, fine), all mounts together"
                    .to_owned(),
                evaluations: result.evaluations,
                seconds: result.seconds,
                restarts: result.restarts,
                seed,
                converged: result.converged,
            },
            sensitivity,
        };
        Ok(DevicesOptimised { report, history: result.history, mounts: result.mounts })
    }
}
