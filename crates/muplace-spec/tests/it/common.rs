//! Helpers shared by the tests of this binary.

use muplace_spec::Spec;

/// The spec of TOML `text` (mesh paths relative to the current folder), which must be valid.
pub fn spec(text: &str) -> Spec {
    Spec::from_toml(text, "test.toml", ".".as_ref()).unwrap_or_else(|e| unreachable!("{e}\n{text}"))
}
