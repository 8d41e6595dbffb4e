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

/// Write `bytes` to `path` atomically: a temporary file in the same folder, then a rename, so that an
/// interrupted run leaves the old file or none.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let fail = |e: std::io::Error| Failure::io(path, &e);
    let mut file = tempfile::NamedTempFile::new_in(&folder).map_err(fail)?;
    file.write_all(bytes).map_err(fail)?;
    file.as_file().sync_all().map_err(fail)?;
    file.persist(path).map_err(|e| fail(e.error))?;
    Ok(())
}

/// Write a JSON object to `path` atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), Failure> {
    let mut text = serde_json::to_string_pretty(value).map_err(Failure::internal)?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
