//! Reading a sweep file and expanding it: the base spec, `[sweep]`, `[axes]` and `[[case]]`, each fault located in
//! the file, then one complete spec per case, validated as a spec file is.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::options::{self, Setting};
use crate::{Location, SpecError};

use super::keys::{KeyPath, Segment, is_custom_device_key, parse_key, set_path};
use super::ranges::{as_f64, is_range, looks_like_range, range_values};
use super::{Cell, Column, ColumnKind, DEFAULT_SWEEP_BUDGET, MAX_CASES, Sweep, SweepCase, SweepRun};

/// The version of the case identity: part of every [`SweepCase::id`], so a change of the scheme never reuses rows.
const CASE_ID_SCHEME: &str = "muplace-sweep-case-v1";

/// A varied key with where it was written.
#[derive(Debug, Clone)]
struct Assignment {
    key: KeyPath,
    span: Range<usize>,
}

/// An axis: a key and its values.
#[derive(Debug, Clone)]
struct Axis {
    at: Assignment,
    values: Vec<toml::Value>,
}

/// Reads a sweep file, locating every fault in it.
struct Reader<'a> {
    file: &'a str,
    text: &'a str,
    source: Arc<str>,
}

impl Reader<'_> {
    fn invalid(&self, span: Range<usize>, key: impl Into<String>, message: impl Into<String>) -> SpecError {
        SpecError::Invalid {
            location: Location::new(self.file, self.text, span),
            key: key.into(),
            message: message.into(),
            source_text: self.source.clone(),
            cause: None,
        }
    }

    fn syntax(&self, e: &toml::de::Error) -> SpecError {
        let span = e.span().unwrap_or(0..0);
        SpecError::Syntax {
            location: Location::new(self.file, self.text, span),
            message: e.message().trim().to_owned(),
            source_text: self.source.clone(),
        }
    }

    /// The leaf assignments of a table of varied keys (`[axes]` or a `[[case]]`), in the order written. A nested
    /// table (from bare dotted keys, `device.l1 = ...`) is a namespace, unless it is a range (`[axes]` only).
    fn leaves(
        &self,
        de: &DeTable<'_>,
        table: &toml::Table,
        prefix: &str,
        ranges: bool,
        out: &mut Vec<(Assignment, toml::Value)>,
    ) -> Result<(), SpecError> {
        let mut entries: Vec<(&Spanned<toml::de::DeString<'_>>, &Spanned<DeValue<'_>>)> = de.iter().collect();
        entries.sort_by_key(|(k, _)| k.span().start);
        for (key, de_value) in entries {
            let name = key.get_ref().as_ref();
            let full = if prefix.is_empty() { name.to_owned() } else { format!("{prefix}.{name}") };
            let Some(value) = table.get(name) else { continue };
            let nested = match (value, de_value.get_ref()) {
                (toml::Value::Table(t), DeValue::Table(d)) if !(ranges && looks_like_range(t)) => Some((t, d)),
                _ => None,
            };
            if let Some((t, d)) = nested {
                self.leaves(d, t, &full, ranges, out)?;
            } else {
                let span = key.span().start..de_value.span().end;
                let path = parse_key(&full).map_err(|m| self.invalid(key.span(), full.clone(), m))?;
                out.push((Assignment { key: path, span }, value.clone()));
            }
        }
        Ok(())
    }

    fn axis_values(&self, at: &Assignment, value: &toml::Value) -> Result<Vec<toml::Value>, SpecError> {
        let key = &at.key.name;
        let values = match value {
            toml::Value::Array(list) => list.clone(),
            toml::Value::Table(t) if is_range(t) => {
                range_values(t).map_err(|m| self.invalid(at.span.clone(), format!("axes.{key}"), m))?
            }
            toml::Value::Table(_) => {
                return Err(self.invalid(
                    at.span.clone(),
                    format!("axes.{key}"),
                    "a range takes `from`, `to` and either `steps` (how many values) or `step`, e.g. \
                     { from = 100.0, to = 140.0, steps = 5 }",
                ));
            }
            other => {
                return Err(self.invalid(
                    at.span.clone(),
                    format!("axes.{key}"),
                    format!(
                        "an axis is a list of values, e.g. [100.0, 120.0], or a range {{ from = 100.0, to = 140.0, \
                         steps = 5 }}, found {}; to give every case one value, set it in the base spec",
                        other.type_str()
                    ),
                ));
            }
        };
        if values.is_empty() {
            return Err(self.invalid(at.span.clone(), format!("axes.{key}"), "an axis needs at least one value"));
        }
        Ok(values)
    }
}

/// A case's own keys (of one `[[case]]`), with their values.
type Fixed = Vec<(Assignment, toml::Value)>;

/// The sweep file's top level: its values and, for locating faults, its spans.
struct Top<'a> {
    doc: &'a toml::Table,
    de: &'a DeTable<'a>,
}

impl Top<'_> {
    /// Where `key = ...` is written (from the key to the end of its value); `0..0` when it is not.
    fn span_of(&self, key: &str) -> Range<usize> {
        self.de.iter().find(|(k, _)| k.get_ref().as_ref() == key).map_or(0..0, |(k, v)| k.span().start..v.span().end)
    }

    /// The spanned value of `key`.
    fn de_value(&self, key: &str) -> Option<&DeValue<'_>> {
        self.de.iter().find(|(k, _)| k.get_ref().as_ref() == key).map(|(_, v)| v.get_ref())
    }
}

impl Reader<'_> {
    /// `[sweep]`: what every case runs, and the budget of an optimisation whose spec sets none.
    fn settings(&self, top: &Top<'_>) -> Result<(SweepRun, u64), SpecError> {
        let mut run = SweepRun::Optimise;
        let mut budget = DEFAULT_SWEEP_BUDGET;
        let Some(settings) = top.doc.get("sweep") else { return Ok((run, budget)) };
        let toml::Value::Table(settings) = settings else {
            return Err(self.invalid(top.span_of("sweep"), "sweep", "must be a table: [sweep] run = \"optimise\""));
        };
        let inner = match top.de_value("sweep") {
            Some(DeValue::Table(t)) => Some(t),
            _ => None,
        };
        let at = |key: &str| -> Range<usize> {
            inner
                .and_then(|t| t.iter().find(|(k, _)| k.get_ref().as_ref() == key))
                .map_or_else(|| top.span_of("sweep"), |(k, v)| k.span().start..v.span().end)
        };
        for (key, value) in settings {
            match (key.as_str(), value) {
                ("run", toml::Value::String(s)) => {
                    run = s.parse().map_err(|m: String| self.invalid(at("run"), "sweep.run", m))?;
                }
                ("budget", value) => {
                    let checked = match value {
                        toml::Value::Integer(b) => options::budget(i128::from(*b)),
                        other => Err(SpecError::Value { setting: Setting::Budget, found: other.to_string() }),
                    };
                    budget = checked.map_err(|e| match e {
                        SpecError::Value { setting, found } => {
                            self.invalid(at("budget"), "sweep.budget", options::must_be(setting, &found))
                        }
                        other => other,
                    })?;
                }
                ("run", _) => return Err(self.invalid(at("run"), "sweep.run", "use \"optimise\" or \"evaluate\"")),
                (other, _) => {
                    return Err(self.invalid(
                        at(other),
                        format!("sweep.{other}"),
                        format!("unknown key `{other}`; [sweep] has `run` and `budget`"),
                    ));
                }
            }
        }
        Ok((run, budget))
    }

    /// `base`: the base spec as a TOML table, and the folder its relative paths are relative to.
    fn base(&self, top: &Top<'_>, base_dir: &Path) -> Result<(toml::Table, PathBuf), SpecError> {
        match top.doc.get("base") {
            None => Err(self.invalid(
                0..0,
                "base",
                "a sweep needs a base spec: base = \"spec.toml\" (relative to this file) or an inline [base] table",
            )),
            Some(toml::Value::Table(t)) => Ok((t.clone(), base_dir.to_path_buf())),
            Some(toml::Value::String(path)) => {
                let resolved = if Path::new(path).is_absolute() { PathBuf::from(path) } else { base_dir.join(path) };
                let base_text = std::fs::read_to_string(&resolved).map_err(|e| {
                    self.invalid(top.span_of("base"), "base", format!("cannot read `{}`: {e}", resolved.display()))
                })?;
                let base_file = resolved.display().to_string();
                let table: toml::Table = toml::from_str(&base_text).map_err(|e| {
                    let span = e.span().unwrap_or(0..0);
                    SpecError::Syntax {
                        location: Location::new(&base_file, &base_text, span),
                        message: e.message().trim().to_owned(),
                        source_text: Arc::from(base_text.as_str()),
                    }
                })?;
                let dir = resolved.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
                Ok((table, dir))
            }
            Some(other) => Err(self.invalid(
                top.span_of("base"),
                "base",
                format!("must be a spec file's path or an inline [base] table, found {}", other.type_str()),
            )),
        }
    }

    /// `[axes]`: each key with its values, in the order written.
    fn axes(&self, top: &Top<'_>) -> Result<Vec<Axis>, SpecError> {
        let mut axes: Vec<Axis> = Vec::new();
        let Some(value) = top.doc.get("axes") else { return Ok(axes) };
        let (toml::Value::Table(table), Some(DeValue::Table(de_axes))) = (value, top.de_value("axes")) else {
            return Err(self.invalid(top.span_of("axes"), "axes", "must be a table of keys and their values"));
        };
        let mut leaves = Vec::new();
        self.leaves(de_axes, table, "", true, &mut leaves)?;
        for (at, value) in leaves {
            if let Some(first) = axes.iter().find(|a| a.at.key.name == at.key.name) {
                let line = Location::new(self.file, self.text, first.at.span.clone()).line;
                return Err(self.invalid(
                    at.span,
                    format!("axes.{}", at.key.name),
                    format!("`{}` is already an axis (line {line})", at.key.name),
                ));
            }
            let values = self.axis_values(&at, &value)?;
            axes.push(Axis { at, values });
        }
        Ok(axes)
    }

    /// `[[case]]`: each explicit case's keys and values; a key set twice, or also an axis, is a fault.
    fn cases(&self, top: &Top<'_>, axes: &[Axis]) -> Result<Vec<Fixed>, SpecError> {
        let mut explicit: Vec<Fixed> = Vec::new();
        let Some(value) = top.doc.get("case") else { return Ok(explicit) };
        let (toml::Value::Array(list), Some(DeValue::Array(de_list))) = (value, top.de_value("case")) else {
            return Err(self.invalid(top.span_of("case"), "case", "must be an array of tables: [[case]]"));
        };
        for (i, (case, de_case)) in list.iter().zip(de_list.iter()).enumerate() {
            let (toml::Value::Table(table), DeValue::Table(de_table)) = (case, de_case.get_ref()) else {
                return Err(self.invalid(de_case.span(), format!("case[{}]", i + 1), "must be a table"));
            };
            let mut leaves = Vec::new();
            self.leaves(de_table, table, "", false, &mut leaves)?;
            for (k, (at, _)) in leaves.iter().enumerate() {
                let key = &at.key.name;
                if leaves[..k].iter().any(|(a, _)| a.key.name == *key) {
                    return Err(self.invalid(
                        at.span.clone(),
                        format!("case[{}].{key}", i + 1),
                        format!("`{key}` is set twice in this case"),
                    ));
                }
                if axes.iter().any(|a| a.at.key.name == *key) {
                    return Err(self.invalid(
                        at.span.clone(),
                        format!("case[{}].{key}", i + 1),
                        format!("`{key}` is an axis too; vary it in [axes] or in the cases, not both"),
                    ));
                }
            }
            explicit.push(leaves);
        }
        Ok(explicit)
    }
}

/// The varied columns: the axes first, then keys that only explicit cases set, in the order first written; each
/// typed to hold all its values.
fn value_columns(axes: &[Axis], explicit: &[Fixed]) -> Vec<Column> {
    let mut names: Vec<&Assignment> = axes.iter().map(|a| &a.at).collect();
    for case in explicit {
        for (at, _) in case {
            if !names.iter().any(|n| n.key.name == at.key.name) {
                names.push(at);
            }
        }
    }
    names
        .iter()
        .map(|at| {
            let kind = match axes.iter().find(|a| a.at.key.name == at.key.name) {
                Some(axis) => kind_of(axis.values.iter()),
                None => kind_of(
                    explicit.iter().filter_map(|c| c.iter().find(|(a, _)| a.key.name == at.key.name).map(|(_, v)| v)),
                ),
            };
            Column { name: at.key.name.clone(), kind }
        })
        .collect()
}

/// FNV-1a, 64 bits: a stable hash (std's hasher may change between Rust releases).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
}

/// The column type that holds all of `values`.
fn kind_of<'a>(values: impl Iterator<Item = &'a toml::Value>) -> ColumnKind {
    let mut kind: Option<ColumnKind> = None;
    for v in values {
        let k = match v {
            toml::Value::Integer(_) => ColumnKind::Int,
            toml::Value::Float(_) => ColumnKind::Float,
            toml::Value::Boolean(_) => ColumnKind::Bool,
            _ => ColumnKind::Text,
        };
        kind = Some(match (kind, k) {
            (None, k) => k,
            (Some(a), b) if a == b => a,
            (Some(ColumnKind::Int | ColumnKind::Float), ColumnKind::Int | ColumnKind::Float) => ColumnKind::Float,
            _ => ColumnKind::Text,
        });
    }
    kind.unwrap_or(ColumnKind::Text)
}

fn cell(kind: ColumnKind, value: Option<&toml::Value>) -> Cell {
    match (kind, value) {
        (_, None) => Cell::Null,
        (ColumnKind::Int, Some(toml::Value::Integer(n))) => Cell::Int(*n),
        (ColumnKind::Float, Some(v @ (toml::Value::Integer(_) | toml::Value::Float(_)))) => Cell::Float(as_f64(v)),
        (ColumnKind::Bool, Some(toml::Value::Boolean(b))) => Cell::Bool(*b),
        (_, Some(toml::Value::String(s))) => Cell::Text(s.clone()),
        (_, Some(v)) => Cell::Text(serde_json::to_string(v).unwrap_or_else(|_| v.to_string())),
    }
}

impl Sweep {
    /// Read and expand a sweep file; a `base` path is relative to its folder.
    ///
    /// # Errors
    /// [`SpecError::Io`] when the file cannot be read; otherwise as [`Sweep::from_toml`].
    pub fn from_file(path: &Path) -> Result<Self, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SpecError::Io {
            file: file.clone(),
            reason: match e.kind() {
                std::io::ErrorKind::NotFound => "no such file; check the path".to_owned(),
                _ => e.to_string(),
            },
        })?;
        let base = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        Self::from_toml(&text, &file, &base)
    }

    /// Expand sweep text. `file` names it in messages; `base_dir` is the folder a `base` path (and an inline base's
    /// mesh paths) are relative to. Every case's spec is validated.
    ///
    /// ```
    /// let sweep = muplace_spec::Sweep::from_toml(r#"
    ///     [base.placement]
    ///     position = [0.0, 0.0, 150.0]
    ///     [[base.part]]
    ///     shape = "sphere"
    ///     radius = 20.0
    ///     [sweep]
    ///     run = "evaluate"
    ///     [axes]
    ///     "part[1].radius" = [10.0, 20.0]
    ///     resolution = { from = 2, to = 4, step = 2 }
    /// "#, "s.toml", ".".as_ref())?;
    /// assert_eq!(sweep.cases.len(), 4);
    /// assert_eq!(sweep.value_columns[1].name, "evaluate.resolution");
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// A located [`SpecError`] for a fault of the sweep file, of the base spec file, or of any case's spec.
    pub fn from_toml(text: &str, file: &str, base_dir: &Path) -> Result<Self, SpecError> {
        let reader = Reader { file, text, source: Arc::from(text) };
        let doc: toml::Table = toml::from_str(text).map_err(|e| reader.syntax(&e))?;
        let de = DeTable::parse(text).map_err(|e| reader.syntax(&e))?;
        let top = Top { doc: &doc, de: de.get_ref() };
        if let Some(unknown) = doc.keys().find(|k| !["base", "sweep", "axes", "case"].contains(&k.as_str())) {
            return Err(reader.invalid(
                top.span_of(unknown),
                unknown.clone(),
                format!("unknown key `{unknown}`; a sweep file has `base`, [sweep], [axes] and [[case]]"),
            ));
        }
        let (run, budget) = reader.settings(&top)?;
        let (base, case_dir) = reader.base(&top, base_dir)?;
        let axes = reader.axes(&top)?;
        let explicit = reader.cases(&top, &axes)?;

        let combos: usize =
            axes.iter().map(|a| a.values.len()).try_fold(1usize, usize::checked_mul).unwrap_or(usize::MAX);
        let total = combos.saturating_mul(explicit.len().max(1));
        if total > MAX_CASES {
            return Err(reader.invalid(
                top.span_of("axes"),
                "axes",
                format!("the sweep defines {total} cases, more than {MAX_CASES}; split it into several sweeps"),
            ));
        }

        let value_columns = value_columns(&axes, &explicit);
        let no_cases = vec![Vec::new()];
        let explicit_or_one = if explicit.is_empty() { &no_cases } else { &explicit };
        let mut cases: Vec<SweepCase> = Vec::with_capacity(total);
        for fixed in explicit_or_one {
            for combo in 0..combos {
                // The axes' values of this combination, first axis slowest.
                let mut rest = combo;
                let mut chosen: Vec<(&Assignment, &toml::Value)> = vec![];
                for axis in axes.iter().rev() {
                    let n = axis.values.len();
                    chosen.push((&axis.at, &axis.values[rest % n]));
                    rest /= n;
                }
                chosen.reverse();
                chosen.extend(fixed.iter().map(|(a, v)| (a, v)));
                let index = cases.len();
                let name = format!("{file} case {index}");
                let spec_toml = build_case(&base, &chosen, run, budget).map_err(|(at, m)| {
                    reader.invalid(at.span.clone(), at.key.name.clone(), format!("case {index}: {m}"))
                })?;
                let values = value_columns
                    .iter()
                    .map(|c| cell(c.kind, chosen.iter().find(|(a, _)| a.key.name == c.name).map(|(_, v)| *v)))
                    .collect();
                let id = format!("{:016x}", fnv1a(format!("{CASE_ID_SCHEME}\n{}\n{spec_toml}", run.name()).as_bytes()));
                let mut case =
                    SweepCase { index, id, name, run, values, spec_toml, base_dir: case_dir.clone(), devices: vec![] };
                case.devices = case.spec()?.device_names();
                if let Some(first) = cases.first()
                    && first.devices != case.devices
                {
                    let at = chosen.first().map_or(0..0, |(a, _)| a.span.clone());
                    return Err(reader.invalid(
                        at,
                        chosen.first().map_or_else(String::new, |(a, _)| a.key.name.clone()),
                        format!(
                            "case {index} places the devices [{}] but case 0 places [{}]: the table has columns \
                             per device, so every case must place the same devices under the same names",
                            case.devices.join(", "),
                            first.devices.join(", ")
                        ),
                    ));
                }
                cases.push(case);
            }
        }
        let devices = cases.first().map(|c| c.devices.clone()).unwrap_or_default();
        Ok(Self { file: file.to_owned(), run, budget, value_columns, devices, cases })
    }
}

/// Whether `segments` name a device's model: `device.model` or `device[N].model`.
fn is_model_key(segments: &[Segment]) -> bool {
    let model = Segment::Key("model".to_owned());
    match segments {
        [Segment::Key(d), m] | [Segment::Key(d), Segment::Index(_), m] => d == "device" && *m == model,
        _ => false,
    }
}

/// The segments of `key` with a device named in a base with `[[device]]` entries (`device.scope.mount`) turned
/// into its index (`device[1].mount`); errors name the base's devices.
fn device_segments(base: &toml::Table, key: &KeyPath) -> Result<Vec<Segment>, String> {
    let segments = key.segments.clone();
    let (Some(toml::Value::Array(entries)), [Segment::Key(first), rest @ ..]) = (base.get("device"), &segments[..])
    else {
        return Ok(segments);
    };
    if first != "device" {
        return Ok(segments);
    }
    let names: Vec<&str> =
        entries.iter().filter_map(|e| e.as_table().and_then(|t| t.get("name")).and_then(toml::Value::as_str)).collect();
    let listed = names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ");
    let example = names.first().unwrap_or(&"scope");
    let tail = |from: usize| {
        rest[from..]
            .iter()
            .map(|s| match s {
                Segment::Key(k) => format!(".{k}"),
                Segment::Index(i) => format!("[{i}]"),
            })
            .collect::<String>()
    };
    match rest.first() {
        Some(Segment::Key(name)) => match names.iter().position(|n| n == name) {
            Some(i) => Ok([Segment::Key(first.clone()), Segment::Index(i + 1)]
                .into_iter()
                .chain(rest[1..].iter().cloned())
                .collect()),
            None if rest.len() == 1 => Err(format!(
                "the base spec places several devices ({listed}): name the device whose `{name}` this sets, \
                 e.g. `device.{example}.{name}`, or give its number, `device[1].{name}`"
            )),
            None => Err(format!(
                "the base spec has no device \"{name}\"; its [[device]] entries are {listed}: name one, e.g. \
                 `device.{example}{}`, or give its number, `device[1]{}`",
                tail(1),
                tail(1)
            )),
        },
        Some(Segment::Index(_)) => Ok(segments),
        None => Err(format!(
            "the base spec places several devices ({listed}): a case sets one device's keys, e.g. \
             `device.{example}.model`, not the whole `device`"
        )),
    }
}

/// The TOML of one case: the base with the case's keys set (a built-in `device.model` first, dropping the base's
/// custom-device keys), and `optimise.budget` when an optimisation sets none.
fn build_case<'a>(
    base: &toml::Table,
    chosen: &[(&'a Assignment, &toml::Value)],
    run: SweepRun,
    budget: u64,
) -> Result<String, (&'a Assignment, String)> {
    let mut root = toml::Value::Table(base.clone());
    // Device names resolved against the base (`device.scope.…` → `device[1].…`), a device's `model` first.
    let mut ordered = chosen
        .iter()
        .map(|(at, value)| Ok((*at, device_segments(base, &at.key).map_err(|m| (*at, m))?, *value)))
        .collect::<Result<Vec<_>, _>>()?;
    ordered.sort_by_key(|(_, segments, _)| !is_model_key(segments));
    for (at, segments, value) in ordered {
        if is_model_key(&segments) && value.as_str().is_some_and(|m| muplace_core::family(m).is_err()) {
            let entry = match (&mut root, segments.get(1)) {
                (toml::Value::Table(t), Some(Segment::Index(i))) => match t.get_mut("device") {
                    Some(toml::Value::Array(list)) => list.get_mut(i - 1),
                    _ => None,
                },
                (toml::Value::Table(t), _) => t.get_mut("device"),
                _ => None,
            };
            if let Some(toml::Value::Table(device)) = entry {
                device.retain(|k, _| !is_custom_device_key(k));
            }
        }
        set_path(&mut root, &segments, "", value.clone()).map_err(|m| (at, m))?;
    }
    if let toml::Value::Table(t) = &mut root
        && run == SweepRun::Optimise
    {
        let optimise = t.entry("optimise").or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(o) = optimise {
            o.entry("budget").or_insert(toml::Value::Integer(i64::try_from(budget).unwrap_or(i64::MAX)));
        }
    }
    toml::to_string(&root).map_err(|e| (chosen[0].0, format!("the case has no TOML form: {e}")))
}

#[cfg(test)]
mod tests {
    use std::ops::ControlFlow;

    use super::*;
    use crate::result_columns;

    /// The Omni as a custom phantom (the workspace's one fixture of its limit table), then the rest of a spec.
    const OMNI_BASE: &str = concat!(
        "\n[device]\n",
        include_str!("../../../../tests/fixtures/omni-limit-table.toml"),
        r#"
[evaluate]
resolution = 5.0
[[part]]
shape = "box"
size = [40.0, 40.0, 40.0]
[[part]]
shape = "sphere"
radius = 10.0
position = [0.0, 30.0, 0.0]
[placement]
position = [0.0, 100.0, 150.0]
"#
    );

    fn sweep(extra: &str) -> Result<Sweep, SpecError> {
        let base =
            OMNI_BASE.replace("\n[", "\n[base.").replace("[[part]]", "[[base.part]]").replace("[base.[", "[[base.");
        Sweep::from_toml(&format!("{base}\n{extra}"), "t.toml", Path::new("."))
    }

    fn ok(extra: &str) -> Sweep {
        sweep(extra).unwrap_or_else(|e| unreachable!("{e}"))
    }

    fn err(extra: &str) -> String {
        sweep(extra).map(|_| ()).err().map(|e| e.to_string()).unwrap_or_default()
    }

    #[test]
    fn the_product_runs_first_axis_slowest_with_typed_columns() {
        let s = ok("[axes]\n\"device.l1\" = [100.0, 120.0]\nseed = { from = 0, to = 2 }\n");
        assert_eq!(s.cases.len(), 6);
        assert_eq!(s.run, SweepRun::Optimise);
        let names: Vec<&str> = s.value_columns.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["device.l1", "optimise.seed"]);
        assert_eq!(s.value_columns[0].kind, ColumnKind::Float);
        assert_eq!(s.value_columns[1].kind, ColumnKind::Int);
        let values: Vec<_> = s.cases.iter().map(|c| c.values.clone()).collect();
        assert_eq!(values[0], [Cell::Float(100.0), Cell::Int(0)]);
        assert_eq!(values[1], [Cell::Float(100.0), Cell::Int(1)]);
        assert_eq!(values[5], [Cell::Float(120.0), Cell::Int(2)]);
        // Each case is a complete spec with its values set and the sweep's budget.
        let spec = s.cases[4].spec().unwrap_or_else(|e| unreachable!("{e}"));
        assert_eq!(spec.device.parameters().get("l1"), Some(&muplace_core::ParameterValue::Number(120.0)));
        assert_eq!(spec.optimise.seed, 1);
        assert_eq!(spec.optimise.budget, Some(DEFAULT_SWEEP_BUDGET));
        // Ids are distinct and stable.
        let mut ids: Vec<&str> = s.cases.iter().map(|c| c.id.as_str()).collect();
        ids.dedup();
        assert_eq!(ids.len(), 6);
        assert_eq!(
            ok("[axes]\n\"device.l1\" = [100.0, 120.0]\nseed = { from = 0, to = 2 }\n").cases[3].id,
            s.cases[3].id
        );
        assert_eq!(s.columns().len(), 2 + 2 + result_columns(SweepRun::Optimise, &[]).len());
    }

    #[test]
    fn bare_dotted_keys_and_indices_work_in_axes_and_cases() {
        let s = ok("[sweep]\nrun = \"evaluate\"\n[axes]\ndevice.l2 = [120.0, 140.0]\npart.2.radius = [5.0, 8.0]\n");
        let names: Vec<&str> = s.value_columns.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["device.l2", "part[2].radius"]);
        let spec = s.cases[3].spec().unwrap_or_else(|e| unreachable!("{e}"));
        assert_eq!(spec.device.parameters().get("l2"), Some(&muplace_core::ParameterValue::Number(140.0)));
        assert_eq!(spec.optimise.budget, None, "evaluate sweeps set no budget");
        let s = ok("[axes]\nseed = [0, 1]\n[[case]]\nl1 = 110.0\n[[case]]\n\"part[1].size\" = [30.0, 30.0, 30.0]\n");
        assert_eq!(s.cases.len(), 4);
        let names: Vec<&str> = s.value_columns.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["optimise.seed", "device.l1", "part[1].size"]);
        assert_eq!(s.cases[0].values, [Cell::Int(0), Cell::Float(110.0), Cell::Null]);
        assert_eq!(s.cases[3].values, [Cell::Int(1), Cell::Null, Cell::Text("[30.0,30.0,30.0]".to_owned())]);
    }

    #[test]
    fn a_builtin_model_drops_the_custom_keys() {
        let s = ok("[[case]]\nmodel = \"phantom-omni\"\n[[case]]\nl1 = 100.0\n");
        let omni = s.cases[0].spec().unwrap_or_else(|e| unreachable!("{e}"));
        assert_eq!(muplace_core::Device::name(omni.device.as_ref()), "phantom-omni");
        assert!(!s.cases[0].spec_toml.contains("theta3_min"));
        assert_eq!(s.value_columns[0].kind, ColumnKind::Text);
        assert_eq!(s.cases[1].values[0], Cell::Null);
    }

    #[test]
    fn faults_are_located_and_say_what_to_do() {
        assert!(
            err("[axes]\n\"device.l1\" = 100.0\n").contains("t.toml:"),
            "{}",
            err("[axes]\n\"device.l1\" = 100.0\n")
        );
        assert!(err("[axes]\n\"device.l1\" = 100.0\n").contains("a list of values"));
        assert!(err("[axes]\n\"device.l1\" = []\n").contains("at least one value"));
        assert!(err("[axes]\nl1 = [1.0]\n\"device.l1\" = [2.0]\n").contains("already an axis"));
        assert!(err("[axes]\nl1 = [1.0]\n[[case]]\nl1 = 3.0\n").contains("not both"));
        assert!(err("[axes]\n\"part[5].radius\" = [1.0]\n").contains("has 2 entries"));
        assert!(err("[axes]\n\"device.l1.x\" = [1.0]\n").contains("not a table"));
        assert!(err("[axes]\n\"device.l1\" = { from = 1.0, to = 2.0, count = 3 }\n").contains("a range takes"));
        assert!(err("[sweep]\nrun = \"fly\"\n").contains("use \"optimise\" or \"evaluate\""));
        // The one budget check: the same words as `[optimise] budget` and `--budget`.
        let e = err("[sweep]\nbudget = 0\n");
        assert!(
            e.contains("sweep.budget") && e.contains("must be a number of evaluations in [1, 10000000], found 0"),
            "{e}"
        );
        assert!(err("[sweep]\nbudget = 20000000\n").contains("found 20000000"));
        assert!(err("[sweep]\nbudget = \"many\"\n").contains("found \"many\""));
        assert!(err("[sweep]\njobs = 2\n").contains("unknown key `jobs`"));
        assert!(err("[extra]\n").contains("unknown key `extra`"));
        // A case's spec is validated as a spec file, located in the case's text and named by its case.
        let e = err("[axes]\n\"device.l1\" = [100.0, -3.0]\n");
        assert!(e.starts_with("t.toml case 1:") && e.contains("device.l1") && e.contains("greater than 0"), "{e}");
        let e = err("[axes]\n\"device.l3\" = [1.0]\n");
        assert!(e.contains("unknown field `l3`"), "{e}");
        let e = Sweep::from_toml("[axes]\nl1 = [1.0]\n", "n.toml", Path::new(".")).map(|_| ()).err();
        assert!(e.is_some_and(|e| e.to_string().contains("needs a base spec")));
    }

    #[test]
    fn evaluate_cases_run_and_give_result_cells() {
        let s = ok("[sweep]\nrun = \"evaluate\"\n[axes]\nresolution = [4.0, 5.0]\n");
        let columns = s.columns();
        for case in &s.cases {
            let cells = case.run(None, &mut |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
            let row = Sweep::row(case, &cells);
            assert_eq!(row.len(), columns.len());
            let at = |name: &str| columns.iter().position(|c| c.name == name).map(|i| row[i].clone());
            assert_eq!(at("evaluate.resolution"), at("resolution_mm"));
            assert_eq!(at("device"), Some(Cell::Text("phantom".to_owned())));
            assert!(matches!(at("mu_v"), Some(Cell::Float(v)) if v > 0.0 && v <= 1.0));
            assert_eq!(at("evaluations"), Some(Cell::Int(1)));
        }
    }

    /// Two Omnis, each with a sphere of its own, as an inline base.
    const TWO: &str = r#"
[base.evaluate]
resolution = 5.0
[[base.device]]
name = "a"
model = "phantom-omni"
[base.device.mount]
position = [-150.0, -100.0, -150.0]
[[base.device]]
name = "b"
model = "phantom-omni"
[base.device.mount]
position = [150.0, -100.0, -150.0]
[[base.part]]
shape = "sphere"
radius = 15.0
position = [-150.0, 0.0, 0.0]
devices = ["a"]
[[base.part]]
shape = "sphere"
radius = 15.0
position = [150.0, 0.0, 0.0]
devices = ["b"]
"#;

    fn two(extra: &str) -> Result<Sweep, SpecError> {
        Sweep::from_toml(&format!("{TWO}\n{extra}"), "two.toml", Path::new("."))
    }

    #[test]
    fn several_devices_are_named_by_name_or_number_and_get_columns_each() {
        let s = two("[sweep]\nrun = \"evaluate\"\n[axes]\n\"device.b.mount.position\" = [[150.0, -100.0, -150.0], \
                     [160.0, -100.0, -150.0]]\n\"device[1].model\" = [\"phantom-omni\", \"touch\"]\n")
        .unwrap_or_else(|e| unreachable!("{e}"));
        assert_eq!(s.devices, ["a", "b"]);
        assert!(s.cases.iter().all(|c| c.devices == s.devices));
        let names: Vec<&str> = s.value_columns.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["device.b.mount.position", "device[1].model"]);
        let spec = s.cases[3].spec().unwrap_or_else(|e| unreachable!("{e}"));
        let set = spec.devices.as_deref().unwrap_or_else(|| unreachable!("two devices"));
        assert!((set.devices[1].mount.translation.x - 160.0).abs() < 1e-12);
        assert_eq!(muplace_core::Device::name(set.devices[0].device.as_ref()), "touch");
        let columns = s.columns();
        for name in ["value", "feasible", "clearance_mm", "arm_clearance_mm", "a.mu_v", "b.reachable_fraction"] {
            assert!(columns.iter().any(|c| c.name == name), "{name}");
        }
        assert!(!columns.iter().any(|c| c.name == "mu_v" || c.name == "quaternion_w"));
        // A case's cells fill its columns; each device's μ_v is its own evaluation's.
        let cells = s.cases[0].run(None, &mut |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
        let row = Sweep::row(&s.cases[0], &cells);
        assert_eq!(row.len(), columns.len());
        let report = s.cases[0].spec().and_then(|spec| spec.evaluate_devices(&crate::EvaluateOverrides::default()));
        let report = report.unwrap_or_else(|e| unreachable!("{e}"));
        let at = |name: &str| columns.iter().position(|c| c.name == name).map(|i| row[i].clone());
        assert_eq!(at("a.mu_v"), Some(Cell::Float(report.devices[0].evaluation.mu_v)));
        assert_eq!(at("b.mu_v"), Some(Cell::Float(report.devices[1].evaluation.mu_v)));
        assert_eq!(at("value"), Some(Cell::Float(report.value)));
        assert_eq!(at("message"), Some(Cell::Null));
        assert!(matches!(at("arm_clearance_mm"), Some(Cell::Float(v)) if v.is_nan()));
    }

    #[test]
    fn device_keys_that_name_no_device_are_located_faults() {
        let e = two("[axes]\n\"device.c.mount.position\" = [[0.0, 0.0, 0.0]]\n").map(|_| ()).unwrap_err().to_string();
        assert!(e.starts_with("two.toml:") && e.contains("no device \"c\"") && e.contains("\"a\", \"b\""), "{e}");
        let e = two("[axes]\nl1 = [120.0]\n").map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("`device.a.l1`") && e.contains("`device[1].l1`"), "{e}");
        let renamed =
            "[[case]]\n\"device.a.name\" = \"a\"\n[[case]]\n\"device.a.name\" = \"c\"\n\"part[1].devices\" = [\"c\"]\n";
        let e = two(renamed).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("same devices under the same names"), "{e}");
    }
}
