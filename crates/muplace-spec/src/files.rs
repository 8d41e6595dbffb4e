//! The places where a spec names a file on the machine that runs it: parts and obstacles whose shape reads one
//! (`mesh`, `trajectory`) and serial devices read from a URDF (`urdf`). A front end that must not read its host's
//! files (the HTTP service) refuses these before the spec is built, with a located [`SpecError`].

use std::sync::Arc;

use toml::de::{DeTable, DeValue};

use crate::error::{Location, SpecError};
use crate::raw::RawShape;

/// What a [`FileReference`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FileKind {
    /// A part's or obstacle's shape that reads a file (`"mesh"` or `"trajectory"`).
    Shape(&'static str),
    /// A serial device's URDF (`urdf = "..."`).
    Urdf,
}

/// One place where a spec names a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileReference {
    /// The dotted key, e.g. `part[2].shape` or `device[1].urdf`.
    pub key: String,
    /// Where the value sits in the text.
    pub location: Location,
    /// What it reads.
    pub kind: FileKind,
}

impl FileReference {
    /// The located refusal of this reference: `reason` says why files are not read (e.g. "the service does not
    /// read files on the server"); the message adds what to write instead.
    ///
    /// ```
    /// let text = "[[part]]\nshape = \"mesh\"\npath = \"part.stl\"\n";
    /// let files = muplace_spec::file_references(text, "s.toml");
    /// let e = files[0].refusal(text, "this front end reads no files");
    /// assert!(e.to_string().starts_with("s.toml:2:9: `part[1].shape`: shape = \"mesh\" reads a file"), "{e}");
    /// ```
    #[must_use]
    pub fn refusal(&self, text: &str, reason: &str) -> SpecError {
        let message = match self.kind {
            FileKind::Shape(name) => {
                format!("shape = \"{name}\" reads a file, and {reason}; describe the part with {}", file_free_shapes())
            }
            FileKind::Urdf => format!(
                "a serial device's `urdf` reads a file, and {reason}; describe the chain with a DH table \
                 (`dh = [[a, alpha, d, theta], ...]`)"
            ),
        };
        SpecError::Invalid {
            location: self.location.clone(),
            key: self.key.clone(),
            message,
            source_text: Arc::from(text),
            cause: None,
        }
    }
}

/// The shapes that read no file, for messages: "box, sphere, …, capsule or pipe-sector".
fn file_free_shapes() -> String {
    let names: Vec<&str> = RawShape::ALL.iter().filter(|s| !s.reads_file()).map(|s| s.name()).collect();
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        Some((last, _)) => (*last).to_owned(),
        None => String::new(),
    }
}

/// Every place where the spec text `text` (named `file` in locations) names a file, in the order parts,
/// obstacles, devices. Text that does not parse as TOML, or lacks the structure, names none here: the spec
/// reader refuses it and says why.
///
/// ```
/// let text = "[device]\nfamily = \"serial\"\nurdf = \"arm.urdf\"\n[[part]]\nshape = \"sphere\"\nradius = 3.0\n";
/// let files = muplace_spec::file_references(text, "s.toml");
/// assert_eq!(files.len(), 1);
/// assert_eq!((files[0].key.as_str(), files[0].location.line, files[0].location.column), ("device.urdf", 3, 8));
/// assert!(muplace_spec::file_references("[[part]]\nshape = \"box\"\nsize = [1.0, 1.0, 1.0]\n", "s.toml").is_empty());
/// ```
#[must_use]
pub fn file_references(text: &str, file: &str) -> Vec<FileReference> {
    let Ok(root) = DeTable::parse(text) else { return Vec::new() };
    let root = root.into_inner();
    let mut found = Vec::new();
    for table in ["part", "obstacle"] {
        let Some(DeValue::Array(items)) = root.get(table).map(toml::Spanned::get_ref) else { continue };
        for (i, item) in items.iter().enumerate() {
            let DeValue::Table(t) = item.get_ref() else { continue };
            let Some(shape) = t.get("shape") else { continue };
            let DeValue::String(name) = shape.get_ref() else { continue };
            if let Some(s) = RawShape::ALL.iter().find(|s| s.name() == name.as_ref() && s.reads_file()) {
                found.push(FileReference {
                    key: format!("{table}[{}].shape", i + 1),
                    location: Location::new(file, text, shape.span()),
                    kind: FileKind::Shape(s.name()),
                });
            }
        }
    }
    let mut urdf = |key: String, t: &DeTable<'_>| {
        if let Some(value) = t.get("urdf") {
            found.push(FileReference { key, location: Location::new(file, text, value.span()), kind: FileKind::Urdf });
        }
    };
    match root.get("device").map(toml::Spanned::get_ref) {
        Some(DeValue::Table(t)) => urdf("device.urdf".to_owned(), t),
        Some(DeValue::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                if let DeValue::Table(t) = item.get_ref() {
                    urdf(format!("device[{}].urdf", i + 1), t);
                }
            }
        }
        _ => {}
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_obstacles_and_devices_are_found_in_order() {
        let text = "[[device]]\nname = \"a\"\nmodel = \"phantom-omni\"\n[[device]]\nname = \"b\"\nfamily = \"serial\"\n\
                    urdf = \"x.urdf\"\n[[part]]\nshape = \"box\"\nsize = [1.0, 1.0, 1.0]\n[[part]]\nshape = \"trajectory\"\n\
                    [[obstacle]]\nshape = \"mesh\"\n";
        let found = file_references(text, "t.toml");
        let keys: Vec<(&str, u32)> = found.iter().map(|f| (f.key.as_str(), f.location.line)).collect();
        assert_eq!(keys, [("part[2].shape", 12), ("obstacle[1].shape", 14), ("device[2].urdf", 7)]);
        assert_eq!(found[0].kind, FileKind::Shape("trajectory"));
        assert_eq!(found[2].kind, FileKind::Urdf);
    }

    #[test]
    fn the_alternatives_are_the_shapes_that_read_no_file() {
        assert_eq!(file_free_shapes(), "box, sphere, cylinder, cone, capsule or pipe-sector");
        assert!(file_references("not toml [", "t.toml").is_empty());
    }
}
