//! Writing results: JSON on stdout, files written atomically.

use std::io::Write;
use std::path::Path;

use super::Failure;

/// Print one JSON object on stdout, keys in the order of the result object.
pub fn print_json(value: &impl serde::Serialize) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(value).map_err(Failure::internal)?;
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{text}").map_err(Failure::internal)
}

/// Write `bytes` to `path` atomically (temporary file, then rename): an interrupted run leaves the old file or none.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    muplace_viz::write_file_atomically(path, bytes).map_err(|e| Failure::write(&e))
}

/// Write a JSON object to `path` atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), Failure> {
    let mut text = serde_json::to_string_pretty(value).map_err(Failure::internal)?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
