//! A validated spec: device, evaluation settings, EW, placement and optimiser settings.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use muplace_core::{CoreError, Device, ManipulabilityIndex, UserFrame};
use muplace_geometry::{
    EffectiveWorkspace, GeometryError, Mode, Part, Placement, SampleCaps, Shape, TrajectoryError, TrajectorySolid,
    Turn, Unreachable, load_mesh, load_trajectory, rotation_from_turns,
};
use nalgebra::UnitQuaternion;

use crate::error::{Location, SpecError};
use crate::options;
use crate::raw::{RawMode, RawOptimise, RawPart, RawShape, RawSpec, RawTurn, S};

/// Evaluation settings of `[evaluate]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvaluateSettings {
    /// The manipulability index.
    pub index: ManipulabilityIndex,
    /// Sample cell size, mm.
    pub resolution_mm: f64,
    /// The unreachable policy.
    pub unreachable: Unreachable,
    /// 0 for continuous μ, else the number of bands.
    pub bands: u32,
}

impl Default for EvaluateSettings {
    fn default() -> Self {
        Self {
            index: ManipulabilityIndex::InverseCondition,
            resolution_mm: 2.0,
            unreachable: Unreachable::Zero,
            bands: 0,
        }
    }
}

/// The degrees of freedom of a placement, in the order of the `dof` list (docs/spec-format.md).
pub const DOF_NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// Optimiser settings of `[optimise]`.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimiseSettings {
    /// Which of x, y, z, rx, ry, rz are free (the others stay at the `[placement]` value).
    pub free: [bool; 6],
    /// Required reachable fraction.
    pub min_reachable: f64,
    /// Random seed.
    pub seed: u64,
    /// Evaluation budget of the global search (`None`: the optimiser's default).
    pub budget: Option<u64>,
    /// Wall-clock limit, seconds.
    pub time_limit_s: Option<f64>,
    /// Largest allowed tilt of the EW's up axis (Y) from vertical, degrees.
    pub max_tilt_deg: Option<f64>,
    /// Cell size while exploring, mm (`None`: chosen from the EW's size).
    pub coarse_resolution_mm: Option<f64>,
    /// Bounds of the CG position per axis, mm (user frame); `None` = the device's RW bounding box.
    pub bounds: [Option<[f64; 2]>; 3],
}

impl Default for OptimiseSettings {
    fn default() -> Self {
        Self {
            free: [true; 6],
            min_reachable: 1.0,
            seed: 0,
            budget: None,
            time_limit_s: None,
            max_tilt_deg: None,
            coarse_resolution_mm: None,
            bounds: [None; 3],
        }
    }
}

/// A spec file, parsed and validated.
#[derive(Debug, Clone)]
pub struct Spec {
    /// The file's name for messages.
    pub file: String,
    /// The device (a catalogue device or a custom one of a family).
    pub device: Arc<dyn Device>,
    /// The user frame (`[device] origin`).
    pub frame: UserFrame,
    /// `[evaluate]`.
    pub evaluate: EvaluateSettings,
    /// The effective workspace.
    pub workspace: EffectiveWorkspace,
    /// `[placement]`, if given.
    pub placement: Option<Placement>,
    /// `[optimise]`.
    pub optimise: OptimiseSettings,
    /// The devices of a spec with `[[device]]` entries (docs/spec-format.md#several-devices), placed around the
    /// EW, which is then fixed in the simulator's frame; `None` for a one-device spec. With several devices,
    /// [`Spec::device`] is the first of them and [`Spec::workspace`] holds every part;
    /// [`Spec::evaluate_devices`] and [`Spec::optimise_devices`] run them.
    pub devices: Option<Arc<crate::DeviceSet>>,
    /// The source text.
    pub source: Arc<str>,
    /// The caps every sampling of this spec stays under (default: muplace-geometry's; a service sets its own).
    pub sample_caps: SampleCaps,
}

/// Reads a spec and builds error locations from spans.
pub(crate) struct Reader<'a> {
    file: &'a str,
    pub(crate) source: &'a Arc<str>,
    pub(crate) base: &'a Path,
}

impl Reader<'_> {
    pub(crate) fn invalid(
        &self,
        span: std::ops::Range<usize>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> SpecError {
        SpecError::Invalid {
            location: Location::new(self.file, self.source, span),
            key: key.into(),
            message: message.into(),
            source_text: self.source.clone(),
            cause: None,
        }
    }

    /// [`Reader::invalid`] for a lower crate's error: its text is the message, and the error itself is kept as
    /// the source.
    pub(crate) fn invalid_because(
        &self,
        span: std::ops::Range<usize>,
        key: impl Into<String>,
        cause: impl std::error::Error + Send + Sync + 'static,
    ) -> SpecError {
        SpecError::Invalid {
            location: Location::new(self.file, self.source, span),
            key: key.into(),
            message: cause.to_string(),
            source_text: self.source.clone(),
            cause: Some(Arc::new(crate::error::Cause(Box::new(cause)))),
        }
    }

    /// The result of an option's check ([`crate::options`]) with its refusal located at `span` and the key.
    pub(crate) fn checked<T>(
        &self,
        span: std::ops::Range<usize>,
        result: Result<T, SpecError>,
    ) -> Result<T, SpecError> {
        result.map_err(|e| match e {
            SpecError::Value { setting, found } => {
                self.invalid(span, setting.key(), crate::options::must_be(setting, &found))
            }
            other => other,
        })
    }

    pub(crate) fn spec_error(&self, message: impl Into<String>) -> SpecError {
        SpecError::Spec { file: self.file.to_owned(), message: message.into() }
    }

    pub(crate) fn positive(&self, value: &S<f64>, key: &str) -> Result<f64, SpecError> {
        let v = *value.get_ref();
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.invalid(value.span(), key, format!("must be a finite number greater than 0, found {v}")))
        }
    }

    pub(crate) fn finite<const N: usize>(&self, value: &S<[f64; N]>, key: &str) -> Result<[f64; N], SpecError> {
        let v = *value.get_ref();
        match v.iter().position(|c| !c.is_finite()) {
            Some(i) => Err(self.invalid(
                value.span(),
                key,
                format!("entry {} is {}; every entry must be a finite number", i + 1, v[i]),
            )),
            None => Ok(v),
        }
    }

    pub(crate) fn turns(&self, turns: &[S<RawTurn>], key: &str) -> Result<UnitQuaternion<f64>, SpecError> {
        let mut list = Vec::with_capacity(turns.len());
        for (i, turn) in turns.iter().enumerate() {
            let key = format!("{key}[{}]", i + 1);
            let raw = turn.get_ref();
            let axis_span = raw.axis.span();
            let axis = match raw.axis.get_ref() {
                toml::Value::String(s) => match s.as_str() {
                    "x" | "X" => [1.0, 0.0, 0.0],
                    "y" | "Y" => [0.0, 1.0, 0.0],
                    "z" | "Z" => [0.0, 0.0, 1.0],
                    other => {
                        return Err(self.invalid(
                            axis_span,
                            format!("{key}.axis"),
                            format!("unknown axis \"{other}\"; use \"x\", \"y\", \"z\" or [ax, ay, az]"),
                        ));
                    }
                },
                toml::Value::Array(a) if a.len() == 3 => {
                    let mut v = [0.0; 3];
                    for (k, c) in a.iter().enumerate() {
                        v[k] = match c {
                            toml::Value::Float(f) => *f,
                            toml::Value::Integer(n) => *n as f64,
                            _ => {
                                return Err(self.invalid(
                                    axis_span.clone(),
                                    format!("{key}.axis"),
                                    "an axis vector holds three numbers",
                                ));
                            }
                        };
                    }
                    if v.iter().any(|c| !c.is_finite()) {
                        return Err(self.invalid(
                            axis_span,
                            format!("{key}.axis"),
                            "every entry of the axis must be a finite number",
                        ));
                    }
                    if v.iter().all(|c| *c == 0.0) {
                        return Err(self.invalid(
                            axis_span,
                            format!("{key}.axis"),
                            "the axis must not be the zero vector; use \"x\", \"y\", \"z\" or a non-zero [ax, ay, az]",
                        ));
                    }
                    v
                }
                _ => {
                    return Err(self.invalid(
                        axis_span,
                        format!("{key}.axis"),
                        "expected \"x\", \"y\", \"z\" or an array of three numbers [ax, ay, az]",
                    ));
                }
            };
            let deg = *raw.deg.get_ref();
            if !deg.is_finite() {
                return Err(self.invalid(
                    raw.deg.span(),
                    format!("{key}.deg"),
                    format!("must be a finite number of degrees, found {deg}"),
                ));
            }
            list.push(Turn { axis, deg });
        }
        rotation_from_turns(&list).map_err(|e| self.spec_error(format!("`{key}`: {e}")))
    }

    #[expect(clippy::too_many_lines, reason = "one arm per shape keeps each shape's keys and checks together")]
    pub(crate) fn part(&self, table: &str, index: usize, raw: &S<RawPart>) -> Result<Part, SpecError> {
        let key = format!("{table}[{index}]");
        let p = raw.get_ref();
        let shape = *p.shape.get_ref();
        let name = p.name.as_ref().map_or_else(|| "ew".to_owned(), |n| n.get_ref().clone());
        let all: [(&str, Option<std::ops::Range<usize>>); 9] = [
            ("size", p.size.as_ref().map(S::span)),
            ("radius", p.radius.as_ref().map(S::span)),
            ("height", p.height.as_ref().map(S::span)),
            ("inner_radius", p.inner_radius.as_ref().map(S::span)),
            ("outer_radius", p.outer_radius.as_ref().map(S::span)),
            ("angle", p.angle.as_ref().map(S::span)),
            ("path", p.path.as_ref().map(S::span)),
            ("scale", p.scale.as_ref().map(S::span)),
            ("topic", p.topic.as_ref().map(S::span)),
        ];
        let (needs, optional) = (shape.needs(), shape.optional());
        for (k, s) in &all {
            if let Some(s) = s
                && !needs.contains(k)
                && !optional.contains(k)
            {
                return Err(self.invalid(
                    s.clone(),
                    format!("{key}.{k}"),
                    format!(
                        "`{k}` does not apply to shape = \"{}\", which takes {}",
                        shape.name(),
                        needs.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
        }
        for need in needs {
            if all.iter().any(|(k, s)| k == need && s.is_none()) {
                return Err(self.invalid(
                    raw.span(),
                    key.clone(),
                    format!("shape = \"{}\" needs `{need}`", shape.name()),
                ));
            }
        }
        let num = |v: &Option<S<f64>>, k: &str| -> Result<f64, SpecError> {
            match v {
                Some(v) => self.positive(v, &format!("{key}.{k}")),
                None => Err(self.invalid(raw.span(), key.clone(), format!("shape = \"{}\" needs `{k}`", shape.name()))),
            }
        };
        let span_of = |v: &Option<S<f64>>| v.as_ref().map_or(raw.span(), S::span);
        let geometry = |r: Result<Shape, GeometryError>, s: std::ops::Range<usize>, k: &str| {
            r.map_err(|e| self.invalid_because(s, format!("{key}.{k}"), e))
        };
        let solid = match shape {
            RawShape::Box => {
                let size =
                    p.size.as_ref().map(|s| self.finite(s, &format!("{key}.size"))).transpose()?.unwrap_or_default();
                let s = p.size.as_ref().map_or(raw.span(), S::span);
                if let Some(bad) = size.iter().find(|v| **v <= 0.0) {
                    return Err(self.invalid(
                        s,
                        format!("{key}.size"),
                        format!("every side must be greater than 0, found {bad}"),
                    ));
                }
                geometry(Shape::cuboid(size), s, "size")?
            }
            RawShape::Sphere => geometry(Shape::sphere(num(&p.radius, "radius")?), span_of(&p.radius), "radius")?,
            RawShape::Cylinder => geometry(
                Shape::cylinder(num(&p.radius, "radius")?, num(&p.height, "height")?),
                span_of(&p.radius),
                "radius",
            )?,
            RawShape::Cone => geometry(
                Shape::cone(num(&p.radius, "radius")?, num(&p.height, "height")?),
                span_of(&p.radius),
                "radius",
            )?,
            RawShape::Capsule => geometry(
                Shape::capsule(num(&p.radius, "radius")?, num(&p.height, "height")?),
                span_of(&p.radius),
                "radius",
            )?,
            RawShape::PipeSector => {
                let inner = p.inner_radius.as_ref().map_or(0.0, |v| *v.get_ref());
                let inner_span = p.inner_radius.as_ref().map_or(raw.span(), S::span);
                if !(inner.is_finite() && inner >= 0.0) {
                    return Err(self.invalid(
                        inner_span,
                        format!("{key}.inner_radius"),
                        format!("must be a finite number ≥ 0, found {inner}"),
                    ));
                }
                let outer = num(&p.outer_radius, "outer_radius")?;
                if inner >= outer {
                    return Err(self.invalid(
                        inner_span,
                        format!("{key}.inner_radius"),
                        format!("must be smaller than `outer_radius` ({outer}), found {inner}"),
                    ));
                }
                let height = num(&p.height, "height")?;
                let angle = p.angle.as_ref().map_or(0.0, |v| *v.get_ref());
                let angle_span = p.angle.as_ref().map_or(raw.span(), S::span);
                geometry(Shape::pipe_sector(inner, outer, height, angle), angle_span, "angle")?
            }
            RawShape::Mesh => {
                let path = p.path.as_ref().map(|v| v.get_ref().clone()).unwrap_or_default();
                let path_span = p.path.as_ref().map_or(raw.span(), S::span);
                let scale =
                    p.scale.as_ref().map(|s| self.positive(s, &format!("{key}.scale"))).transpose()?.unwrap_or(1.0);
                let resolved =
                    if Path::new(&path).is_absolute() { PathBuf::from(&path) } else { self.base.join(&path) };
                let mesh = load_mesh(&resolved, scale)
                    .map_err(|e| self.invalid_because(path_span, format!("{key}.path"), e))?;
                Shape::Mesh(Box::new(mesh))
            }
            RawShape::Trajectory => self.trajectory(&key, raw)?,
        };
        let position =
            p.position.as_ref().map(|v| self.finite(v, &format!("{key}.position"))).transpose()?.unwrap_or([0.0; 3]);
        let rotation = self.turns(&p.rotate, &format!("{key}.rotate"))?;
        let mode = match p.mode.as_ref().map(|m| *m.get_ref()) {
            Some(RawMode::Subtract) => Mode::Subtract,
            _ => Mode::Add,
        };
        Ok(Part::new(&name, solid, position, rotation, mode))
    }

    /// A `shape = "trajectory"` part: positions read from `path` (CSV or MCAP `topic`), scaled, dilated by
    /// `radius`. Every fault names the key it comes from.
    fn trajectory(&self, key: &str, raw: &S<RawPart>) -> Result<Shape, SpecError> {
        let p = raw.get_ref();
        let path = p.path.as_ref().map(|v| v.get_ref().clone()).unwrap_or_default();
        let path_span = p.path.as_ref().map_or(raw.span(), S::span);
        let radius = match &p.radius {
            Some(v) => self.positive(v, &format!("{key}.radius"))?,
            None => return Err(self.invalid(raw.span(), key, "shape = \"trajectory\" needs `radius`")),
        };
        let scale = p.scale.as_ref().map(|s| self.positive(s, &format!("{key}.scale"))).transpose()?.unwrap_or(1.0);
        let topic = p.topic.as_ref().map(|t| t.get_ref().as_str());
        if path.trim().is_empty() {
            return Err(self.invalid(path_span, format!("{key}.path"), "must name a .csv or .mcap file"));
        }
        let resolved = if Path::new(&path).is_absolute() { PathBuf::from(&path) } else { self.base.join(&path) };
        let points = load_trajectory(&resolved, topic, scale).map_err(|e| {
            match (matches!(e, TrajectoryError::Topic { .. }), &p.topic) {
                (true, Some(t)) => self.invalid_because(t.span(), format!("{key}.topic"), e),
                _ => self.invalid_because(path_span.clone(), format!("{key}.path"), e),
            }
        })?;
        let solid = TrajectorySolid::new(points, radius).map_err(|e| match e {
            TrajectoryError::NotPositive { .. } => {
                let s = p.radius.as_ref().map_or(raw.span(), S::span);
                self.invalid_because(s, format!("{key}.radius"), e)
            }
            _ => self.invalid_because(path_span.clone(), format!("{key}.path"), e),
        })?;
        Ok(Shape::Trajectory(Box::new(solid)))
    }

    /// A `dof` list: which of x, y, z, rx, ry, rz it names.
    pub(crate) fn dof(&self, dof: &S<Vec<S<String>>>, key: &str) -> Result<[bool; 6], SpecError> {
        let mut free = [false; 6];
        for entry in dof.get_ref() {
            let name = entry.get_ref().as_str();
            let Some(k) = DOF_NAMES.iter().position(|d| *d == name) else {
                return Err(self.invalid(
                    entry.span(),
                    key,
                    format!(
                        "unknown degree of freedom \"{name}\"; use any of \"x\", \"y\", \"z\", \"rx\", \"ry\", \"rz\""
                    ),
                ));
            };
            free[k] = true;
        }
        Ok(free)
    }

    fn optimise(&self, raw: Option<&RawOptimise>) -> Result<OptimiseSettings, SpecError> {
        let mut settings = OptimiseSettings::default();
        let Some(o) = raw else { return Ok(settings) };
        if let Some(dof) = &o.dof {
            settings.free = self.dof(dof, "optimise.dof")?;
            if !settings.free.iter().any(|f| *f) {
                return Err(self.invalid(dof.span(), "optimise.dof", "lists no degree of freedom; leave one or more of \"x\", \"y\", \"z\", \"rx\", \"ry\", \"rz\" free (or use `muplace evaluate` for a fixed placement)"));
            }
        }
        if let Some(v) = &o.min_reachable {
            settings.min_reachable = self.checked(v.span(), options::min_reachable(*v.get_ref()))?;
        }
        if let Some(v) = &o.seed {
            settings.seed = self.checked(v.span(), options::seed(i128::from(*v.get_ref())))?;
        }
        if let Some(v) = &o.budget {
            settings.budget = Some(self.checked(v.span(), options::budget(i128::from(*v.get_ref())))?);
        }
        if let Some(v) = &o.time_limit_s {
            settings.time_limit_s = Some(self.checked(v.span(), options::time_limit_s(*v.get_ref()))?);
        }
        if let Some(v) = &o.max_tilt_deg {
            settings.max_tilt_deg = Some(self.checked(v.span(), options::max_tilt_deg(*v.get_ref()))?);
        }
        if let Some(v) = &o.coarse_resolution {
            settings.coarse_resolution_mm = Some(self.checked(v.span(), options::coarse_resolution_mm(*v.get_ref()))?);
        }
        if let Some(b) = &o.bounds {
            for (k, axis) in [&b.get_ref().x, &b.get_ref().y, &b.get_ref().z].into_iter().enumerate() {
                if let Some(range) = axis {
                    let key = format!("optimise.bounds.{}", DOF_NAMES[k]);
                    let [lo, hi] = self.finite(range, &key)?;
                    if lo > hi {
                        return Err(self.invalid(
                            range.span(),
                            key,
                            format!("must be [min, max] with min ≤ max, found [{lo}, {hi}]"),
                        ));
                    }
                    settings.bounds[k] = Some([lo, hi]);
                }
            }
        }
        Ok(settings)
    }
}

impl Spec {
    /// Read and validate a spec file. Mesh paths are relative to the file's folder.
    ///
    /// # Errors
    /// [`SpecError::Io`] when the file cannot be read; otherwise as [`Spec::from_toml`].
    pub fn from_file(path: &Path) -> Result<Self, SpecError> {
        let file = path.display().to_string();
        if path.is_dir() {
            return Err(SpecError::Io {
                file,
                reason: "it is a directory; give the path of a .toml spec file".to_owned(),
            });
        }
        let text = std::fs::read_to_string(path).map_err(|e| SpecError::Io {
            file: file.clone(),
            reason: match e.kind() {
                std::io::ErrorKind::NotFound => "no such file; check the path".to_owned(),
                std::io::ErrorKind::InvalidData => "it is not UTF-8 text; a spec is a TOML file".to_owned(),
                _ => e.to_string(),
            },
        })?;
        let base = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        Self::from_toml(&text, &file, &base)
    }

    /// Parse and validate spec text. `file` names it in messages; `base` is the folder mesh paths are relative to.
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml(r#"
    ///     [[part]]
    ///     shape = "box"
    ///     size = [100.0, 100.0, 100.0]
    ///     [placement]
    ///     position = [0.0, 0.0, 150.0]
    /// "#, "cube.toml", ".".as_ref())?;
    /// assert_eq!(spec.workspace.parts().len(), 1);
    /// let err = muplace_spec::Spec::from_toml("[[part]]\nshape = \"sphere\"\nradus = 3.0\n", "bad.toml", ".".as_ref()).unwrap_err();
    /// assert!(err.to_string().starts_with("bad.toml:3:1"), "{err}");
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Syntax`] for TOML and structure faults, [`SpecError::Invalid`] for bad values, both located;
    /// [`SpecError::Spec`] for faults of the whole spec.
    pub fn from_toml(text: &str, file: &str, base: &Path) -> Result<Self, SpecError> {
        let source: Arc<str> = Arc::from(text);
        let raw: RawSpec = toml::from_str(text).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            SpecError::Syntax {
                location: Location::new(file, text, span.clone()),
                message: readable_toml_message(e.message(), text, &span),
                source_text: source.clone(),
            }
        })?;
        let reader = Reader { file, source: &source, base };
        // One `[device]` table (or none), or several `[[device]]` entries (crate::multi).
        let (single, entries) = match reader.device_value(text)? {
            Some(v) if matches!(v.get_ref(), toml::de::DeValue::Array(_)) => (None, Some(v)),
            other => (Some(reader.device(other)?), None),
        };
        let mut evaluate = EvaluateSettings::default();
        if let Some(e) = &raw.evaluate {
            if let Some(index) = &e.index {
                evaluate.index = index
                    .get_ref()
                    .parse()
                    .map_err(|err: CoreError| reader.invalid_because(index.span(), "evaluate.index", err))?;
            }
            if let Some(r) = &e.resolution {
                evaluate.resolution_mm = reader.checked(r.span(), options::resolution_mm(*r.get_ref()))?;
            }
            if let Some(u) = &e.unreachable {
                evaluate.unreachable = u
                    .get_ref()
                    .parse()
                    .map_err(|err: GeometryError| reader.invalid_because(u.span(), "evaluate.unreachable", err))?;
            }
            if let Some(b) = &e.bands {
                let n = reader.checked(b.span(), options::bands(i128::from(*b.get_ref())))?;
                if n > 0 && evaluate.index != ManipulabilityIndex::InverseCondition {
                    return Err(reader.invalid(b.span(), "evaluate.bands", format!("bands split [0, 1] and so apply to index = \"inverse-condition\" only, not \"{}\"; set bands = 0", evaluate.index)));
                }
                evaluate.bands = n;
            }
        }
        if raw.part.is_empty() {
            return Err(reader.spec_error("the spec has no [[part]]: add at least one, e.g. [[part]] shape = \"box\" size = [100.0, 100.0, 100.0]"));
        }
        let parts =
            raw.part.iter().enumerate().map(|(i, p)| reader.part("part", i + 1, p)).collect::<Result<Vec<_>, _>>()?;
        let workspace = EffectiveWorkspace::new(parts.clone()).map_err(|e| reader.spec_error(e.to_string()))?;
        let devices = if let Some(entries) = entries {
            Some(Arc::new(reader.device_set(entries, &raw, &parts)?))
        } else {
            reader.one_device_only(&raw)?;
            None
        };
        let (device, frame) = match (single, &devices) {
            (Some(single), _) => single,
            (None, Some(set)) => (set.devices[0].device.clone(), UserFrame::default()),
            (None, None) => return Err(SpecError::Run { message: "a spec without a device".to_owned() }),
        };
        let placement = raw
            .placement
            .as_ref()
            .map(|p| -> Result<Placement, SpecError> {
                let position = reader.finite(&p.get_ref().position, "placement.position")?;
                let rotation = reader.turns(&p.get_ref().rotate, "placement.rotate")?;
                Ok(Placement::new(position, rotation))
            })
            .transpose()?;
        let optimise = reader.optimise(raw.optimise.as_ref())?;
        Ok(Self {
            file: file.to_owned(),
            device,
            frame,
            evaluate,
            workspace,
            placement,
            optimise,
            devices,
            source,
            sample_caps: SampleCaps::default(),
        })
    }
}

/// The TOML reader's message in the spec's words: Rust type names become what a user writes, and the key is
/// named when the message does not say it (type errors point at the value only).
fn readable_toml_message(message: &str, text: &str, span: &std::ops::Range<usize>) -> String {
    let mut out = message.trim().to_owned();
    for (rust, words) in [
        ("expected f64", "expected a number"),
        ("expected i64", "expected a whole number"),
        ("expected u32", "expected a whole number"),
        ("expected a string", "expected a quoted string"),
        ("expected an array of length 3", "expected an array of three numbers, e.g. [0.0, 0.0, 0.0]"),
        ("expected an array of length 2", "expected an array of two numbers, e.g. [-50.0, 55.0]"),
    ] {
        out = out.replace(rust, words);
    }
    let headers = |h: &str| text.lines().any(|l| l.split('#').next().is_some_and(|l| l.trim() == h));
    if headers("[device]") && headers("[[device]]") {
        out = format!(
            "{out}; a spec has either one [device] table or [[device]] entries (one per device, each with a \
             `name` and a `mount`), not both"
        );
    }
    if !out.contains('`') {
        let line_start = text.get(..span.start.min(text.len())).and_then(|t| t.rfind('\n')).map_or(0, |i| i + 1);
        let line = text.get(line_start..).and_then(|t| t.lines().next()).unwrap_or("");
        if let Some((key, _)) = line.split_once('=') {
            let key = key.trim().trim_start_matches('{').trim();
            if !key.is_empty() && key.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-' || c == '.') {
                out = format!("`{key}`: {out}");
            }
        }
    }
    out
}
