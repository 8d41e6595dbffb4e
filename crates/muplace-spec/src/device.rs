//! The spec's `[device]` table: a catalogue device by name (`model = "touch"`), or a custom device of a family
//! (`family = "phantom"` with that family's keys; `model = "phantom"` is a synonym). The family reads and
//! validates its own keys; this module only locates its errors in the file.

use std::borrow::Cow;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use muplace_core::{CoreError, DEFAULT_DEVICE, Device, Family, UserFrame, catalogue_device, catalogue_names, family};
use serde::Deserialize;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use crate::device_cache::DeviceKey;
use crate::error::SpecError;
use crate::spec::Reader;

/// A key of `[device]`, the span of the key and the span of its value.
type KeySpans = (String, Range<usize>, Range<usize>);

/// The catalogue's names and the families, for messages.
fn known() -> String {
    let names = catalogue_names().iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ");
    let families =
        muplace_core::FAMILIES.iter().map(|f| format!("family = \"{}\"", f.name())).collect::<Vec<_>>().join(" or ");
    format!("the catalogue has {names}; or define a custom device with {families} and its keys")
}

impl Reader<'_> {
    /// A TOML reader's error at its span (or `fallback`), under `key`.
    fn toml_error(&self, e: &toml::de::Error, fallback: Range<usize>, key: &str) -> SpecError {
        self.invalid(e.span().unwrap_or(fallback), key, e.message().to_owned())
    }

    /// One of `[device]`'s own values, read as `T`.
    pub(crate) fn own<T: for<'de> Deserialize<'de>>(
        &self,
        value: Spanned<DeValue<'_>>,
        key: &str,
    ) -> Result<Spanned<T>, SpecError> {
        let span = value.span();
        T::deserialize(ValueDeserializer::from(value))
            .map(|v| Spanned::new(span.clone(), v))
            .map_err(|e| self.toml_error(&e, span, key))
    }

    /// A family's error located in the file: a structural fault at its key (or `named`, the `family`/`model`
    /// value, when it is the whole table's), a validation fault at the value of the key it names.
    fn family_error(
        &self,
        e: &CoreError,
        fam: &Family,
        spans: &[KeySpans],
        table: &Range<usize>,
        named: Range<usize>,
        prefix: &str,
    ) -> SpecError {
        if let CoreError::Parameters { source, .. } = e {
            let at = source.span().unwrap_or_else(|| table.clone());
            let inside = |r: &Range<usize>| r.start <= at.start && at.end <= r.end;
            let key = spans
                .iter()
                .find(|(_, k, v)| inside(k) || inside(v))
                .map_or_else(|| prefix.to_owned(), |(k, _, _)| format!("{prefix}.{k}"));
            let hint = format!(
                "; a {} device takes {}",
                fam.name(),
                fam.keys().iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ")
            );
            let at = if key == prefix && at == *table { named } else { at };
            return self.invalid(at, key, format!("{}{hint}", source.message()));
        }
        let key = e.key();
        let at = key.and_then(|k| spans.iter().find(|(name, _, _)| name == k)).map_or(named, |(_, _, v)| v.clone());
        self.invalid_because(at, key.map_or_else(|| prefix.to_owned(), |k| format!("{prefix}.{k}")), e.clone())
    }

    /// The catalogue device `name` (asked for at `at`); `first_key`, the table's first key besides `model` and
    /// `origin`, is refused: a catalogue device takes no family key.
    fn catalogue_entry(
        &self,
        name: &str,
        at: Range<usize>,
        first_key: Option<KeySpans>,
        prefix: &str,
    ) -> Result<Arc<dyn Device>, SpecError> {
        let device = catalogue_device(name).map_err(|e| {
            let message = match e {
                CoreError::UnknownDevice { name, .. } => format!("unknown device model `{name}`; {}", known()),
                other => other.to_string(),
            };
            self.invalid(at, format!("{prefix}.model"), message)
        })?;
        let Some((key, key_span, value)) = first_key else { return Ok(device) };
        if !muplace_core::FAMILIES.iter().any(|f| f.keys().contains(&key.as_str())) {
            return Err(self.invalid(
                key_span,
                format!("{prefix}.{key}"),
                format!(
                    "unknown field `{key}`: [device] takes `model` (a catalogue device), or `family` and that \
                     family's keys (a custom device), and `origin`"
                ),
            ));
        }
        let fam = device.family();
        Err(self.invalid(
            value,
            format!("{prefix}.{key}"),
            format!(
                "`{key}` is only for a custom device: set family = \"{fam}\" (or model = \"{fam}\") to define one \
                 with {fam}'s keys, or remove `{key}` to use the catalogue's \"{name}\""
            ),
        ))
    }

    /// A serial device's `urdf` path made relative to the spec's folder (the family reads the file).
    fn resolve_urdf(&self, fam: &Family, table: &mut DeTable<'_>) {
        if fam.name() != "serial" {
            return;
        }
        if let Some(value) = table.get_mut("urdf")
            && let DeValue::String(path) = value.get_mut()
        {
            let resolved = if Path::new(path.as_ref()).is_absolute() {
                PathBuf::from(path.as_ref())
            } else {
                self.base.join(path.as_ref())
            };
            *path = Cow::Owned(resolved.to_string_lossy().into_owned());
        }
    }

    /// The spec text's `device` entry: a `[device]` table, an array of `[[device]]` tables, or none.
    pub(crate) fn device_value<'t>(&self, text: &'t str) -> Result<Option<Spanned<DeValue<'t>>>, SpecError> {
        let mut root = DeTable::parse(text).map_err(|e| self.toml_error(&e, 0..0, "device"))?.into_inner();
        Ok(root.remove("device"))
    }

    /// The device and user frame of a `[device]` table (the catalogue's default without one).
    pub(crate) fn device(
        &self,
        entry: Option<Spanned<DeValue<'_>>>,
    ) -> Result<(Arc<dyn Device>, UserFrame), SpecError> {
        let default = || catalogue_device(DEFAULT_DEVICE).map_err(|source| SpecError::Device { source });
        let Some(entry) = entry else { return Ok((default()?, UserFrame::default())) };
        let span = entry.span();
        let DeValue::Table(table) = entry.into_inner() else {
            return Err(self.invalid(span, "device", "must be a table, e.g. [device] model = \"phantom-omni\""));
        };
        for key in ["name", "mount", "weight", "min_reachable"] {
            if let Some(v) = table.get(key) {
                return Err(self.invalid(
                    v.span(),
                    format!("device.{key}"),
                    format!(
                        "`{key}` belongs to a [[device]] entry of a spec with several devices; a one-device spec's \
                         [device] takes `model` or `family` and `origin` (and places the EW with [placement])"
                    ),
                ));
            }
        }
        self.device_table(span, table, "device")
    }

    /// The device and user frame of one device table at `span`, whose keys are named `prefix.KEY` in messages.
    pub(crate) fn device_table(
        &self,
        span: Range<usize>,
        mut table: DeTable<'_>,
        prefix: &str,
    ) -> Result<(Arc<dyn Device>, UserFrame), SpecError> {
        let origin = match table.remove("origin") {
            Some(v) => {
                let key = format!("{prefix}.origin");
                self.finite(&self.own::<[f64; 3]>(v, &key)?, &key)?
            }
            None => [0.0; 3],
        };
        let model = table.remove("model").map(|v| self.own::<String>(v, &format!("{prefix}.model"))).transpose()?;
        let family_name =
            table.remove("family").map(|v| self.own::<String>(v, &format!("{prefix}.family"))).transpose()?;
        // The family's keys with the spans of their values, to locate its errors.
        let spans: Vec<KeySpans> = table.iter().map(|(k, v)| (k.get_ref().to_string(), k.span(), v.span())).collect();
        let first_key = spans.first().cloned();
        let family_of_model = model.as_ref().and_then(|m| family(m.get_ref()).ok());
        let chosen = match (&family_name, &model) {
            (Some(f), Some(m)) => {
                return Err(self.invalid(
                    m.span(),
                    format!("{prefix}.model"),
                    format!(
                        "give either `model` (a catalogue device) or `family` (a custom device of family \"{}\"), not both",
                        f.get_ref()
                    ),
                ));
            }
            (Some(f), None) => Some((
                family(f.get_ref()).map_err(|e| self.invalid_because(f.span(), format!("{prefix}.family"), e))?,
                f,
            )),
            (None, Some(m)) => family_of_model.map(|fam| (fam, m)),
            (None, None) => None,
        };
        let device = if let Some((fam, named)) = chosen {
            self.resolve_urdf(fam, &mut table);
            let from_file = table.contains_key("urdf");
            let build = |table: DeTable<'_>| {
                let table = Spanned::new(span.clone(), table);
                fam.build(fam.name(), toml::de::Deserializer::from(table))
                    .map_err(|e| self.family_error(&e, fam, &spans, &span, named.span(), prefix))
            };
            if from_file {
                // A chain read from a file is built anew: the file may have changed since it was cached.
                build(table)?
            } else {
                // Built once per distinct table in the process (crate::device_cache).
                let key = DeviceKey::new(fam, &table);
                crate::device_cache::get_or_build(key, || build(table))?
            }
        } else {
            let name = model.as_ref().map_or(DEFAULT_DEVICE, |m| m.get_ref().as_str());
            let at = model.as_ref().map_or_else(|| span.clone(), Spanned::span);
            self.catalogue_entry(name, at, first_key, prefix)?
        };
        Ok((device, UserFrame::new(origin)))
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use crate::Spec;

    const PART: &str = "[[part]]\nshape = \"sphere\"\nradius = 3.0\n";

    fn err(device: &str) -> String {
        let text = format!("{device}\n{PART}");
        match Spec::from_toml(&text, "t.toml", Path::new(".")) {
            Ok(_) => unreachable!("accepted: {device}"),
            Err(e) => e.to_string(),
        }
    }

    fn ok(device: &str) -> Spec {
        let text = format!("{device}\n{PART}");
        Spec::from_toml(&text, "t.toml", Path::new(".")).unwrap_or_else(|e| unreachable!("{e}"))
    }

    const CUSTOM: &str = "l1 = 129.0\nl2 = 133.0\ntheta1 = [-50.0, 55.0]\ntheta2 = [0.0, 105.0]\n";

    #[test]
    fn family_and_the_model_synonym_build_the_same_device() {
        let a = ok(&format!("[device]\nfamily = \"phantom\"\n{CUSTOM}elbow = [-20.0, 10.0]\n"));
        let b = ok(&format!("[device]\nmodel = \"phantom\"\n{CUSTOM}elbow = [-20.0, 10.0]\n"));
        assert_eq!(a.device.parameters(), b.device.parameters());
        assert_eq!((a.device.family(), a.device.name()), ("phantom", "phantom"));
        assert_eq!(ok("").device.name(), "phantom-omni");
        assert_eq!(ok("[device]\norigin = [0.0, 1.0, 2.0]\n").frame, muplace_core::UserFrame::new([0.0, 1.0, 2.0]));
        for (name, family) in [("touch", "phantom"), ("novint-falcon", "delta")] {
            let spec = ok(&format!("[device]\nmodel = \"{name}\"\n"));
            assert_eq!((spec.device.name(), spec.device.family()), (name, family));
        }
        let falcon = ok("[device]\nmodel = \"novint-falcon\"\n").device;
        let custom = ok(&format!("[device]\nfamily = \"delta\"\n{}", falcon.parameters().to_toml()));
        assert_eq!((custom.device.family(), custom.device.parameters()), ("delta", falcon.parameters()));
    }

    #[test]
    fn bad_devices_are_located_by_key() {
        let e = err("[device]\nfamily = \"seriall\"\n");
        assert!(e.starts_with("t.toml:2:10") && e.contains("unknown device family `seriall`"), "{e}");
        let e = err("[device]\nmodel = \"nope\"\n");
        assert!(
            e.starts_with("t.toml:2:9")
                && e.contains("the catalogue has \"phantom-omni\", \"touch\", \"novint-falcon\""),
            "{e}"
        );
        let e = err(&format!("[device]\nfamily = \"phantom\"\n{CUSTOM}elbow = [-20.0, 10.0]\nl3 = 4.0\n"));
        assert!(e.starts_with("t.toml:8:1") && e.contains("`device.l3`") && e.contains("unknown field"), "{e}");
        let e = err("[device]\nfamily = \"phantom\"\nl1 = 129.0\n");
        assert!(e.contains("missing field") && e.contains("a phantom device takes"), "{e}");
        let e = err(&format!("[device]\nfamily = \"phantom\"\n{CUSTOM}elbow = [10.0, 10.0]\n"));
        assert!(e.starts_with("t.toml:7:9") && e.contains("`device.elbow`") && e.contains("min < max"), "{e}");
        let e = err(&format!("[device]\nfamily = \"phantom\"\n{CUSTOM}"));
        assert!(e.contains("`device.theta3_min`") && e.contains("`elbow`"), "{e}");
        let e = err("[device]\nfamily = \"phantom\"\nmodel = \"phantom-omni\"\n");
        assert!(e.contains("not both"), "{e}");
        let e = err("[device]\nlenght = 3.0\n");
        assert!(e.starts_with("t.toml:2:1") && e.contains("unknown field `lenght`"), "{e}");
        let e = err("[device]\nl1 = 3.0\n");
        assert!(e.contains("`l1` is only for a custom device"), "{e}");
        let e = err("[device]\norigin = [0.0, \"a\", 0.0]\n");
        assert!(e.contains("device.origin"), "{e}");
    }
}
