//! The catalogue of bad specs in `tests/bad-specs/` (shared with the CLI and Python tests): every file is refused
//! with a message that contains each of its `# expect:` lines — file, line, column, key and what would be right.
#![expect(clippy::float_cmp, reason = "tests compare floats exactly where bit-identical results are the claim")]

mod arms;
mod common;
mod conventions;
mod devices;
mod serial;

use std::path::{Path, PathBuf};

use muplace_spec::{EvaluateOverrides, OptimiseOverrides, Spec, SpecError};

fn catalogue() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-specs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| unreachable!("{}: {e}", dir.display()))
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

fn expectations(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| l.strip_prefix("# expect: "))
        .map(str::to_owned)
        .collect()
}

/// Parse, then evaluate (with a placement) or optimise briefly (without): the first error.
fn first_error(path: &Path) -> Option<SpecError> {
    // Name the file as the catalogue's own name, as a user passing a relative path would see it.
    let text = std::fs::read_to_string(path).ok()?;
    let name = path.file_name()?.to_string_lossy().into_owned();
    let spec = match Spec::from_toml(&text, &name, path.parent()?) {
        Ok(spec) => spec,
        Err(e) => return Some(e),
    };
    if spec.placement.is_some() {
        spec.evaluate(&EvaluateOverrides::default()).err()
    } else {
        let overrides = OptimiseOverrides { budget: Some(200), ..OptimiseOverrides::default() };
        spec.optimise(&overrides, &mut |_| std::ops::ControlFlow::Continue(())).err()
    }
}

#[test]
fn every_bad_spec_is_refused_with_its_location_and_a_remedy() {
    let files = catalogue();
    assert!(files.len() >= 30, "the catalogue has {} files", files.len());
    for path in files {
        let expected = expectations(&path);
        assert!(!expected.is_empty(), "{} has no `# expect:` line", path.display());
        let Some(error) = first_error(&path) else { unreachable!("{} was accepted", path.display()) };
        assert!(error.is_input_error(), "{}: {error} should be an input error", path.display());
        let message = error.to_string();
        for e in &expected {
            assert!(message.contains(e.as_str()), "{}:\n  message: {message}\n  lacks:   {e}", path.display());
        }
    }
}

#[test]
fn a_missing_file_and_a_directory_are_refused() {
    let missing = Spec::from_file(Path::new("no/such/spec.toml")).map(|_| ()).unwrap_err();
    assert!(missing.to_string().contains("no/such/spec.toml") && missing.to_string().contains("no such file"));
    let folder = Spec::from_file(Path::new(env!("CARGO_MANIFEST_DIR"))).map(|_| ()).unwrap_err();
    assert!(folder.to_string().contains("directory"));
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let binary = dir.path().join("binary.toml");
    std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x80]).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(Spec::from_file(&binary).map(|_| ()).unwrap_err().to_string().contains("not UTF-8"));
}
