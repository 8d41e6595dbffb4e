//! Helpers shared by the tests of this binary: the repository and its examples, the `muplace` binary, the fixture
//! files, and the report keys as the service's OpenAPI document lists them.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The keys of the PHANToM Omni's device table (its links and joint limit table) without a table header: the one
/// copy for every test that writes the Omni as a custom device, below a `[device]` or `[base.device]` line.
pub const OMNI_LIMIT_TABLE: &str = include_str!("../fixtures/omni-limit-table.toml");

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A spec from the examples folder.
pub fn example(name: &str) -> muplace::spec::Spec {
    muplace::spec::Spec::from_file(&root().join("examples").join(name)).unwrap_or_else(|e| unreachable!("{e}"))
}

/// `muplace ARGS` run in the repository root: its exit code (−1 for a signal), stdout and stderr.
pub fn muplace(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_muplace"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap_or_else(|e| unreachable!("cannot run muplace: {e}"));
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A path as a command-line argument.
pub fn s(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

/// `text` as JSON.
pub fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| unreachable!("not JSON ({e}): {text}"))
}

/// The keys of the report object `schema` (e.g. `"Evaluation"`) in the order of the service's OpenAPI document:
/// the one list of a report's keys that the CLI, HTTP and Python tests check against.
pub fn report_keys(schema: &str) -> Vec<String> {
    let document = json(muplace_service::OPENAPI_JSON);
    let properties = document["components"]["schemas"][schema]["properties"].as_object();
    properties.unwrap_or_else(|| unreachable!("the OpenAPI document has no schema {schema}")).keys().cloned().collect()
}

/// The catalogue's names, in order.
pub fn catalogue_names() -> Vec<String> {
    muplace::core::catalogue().iter().map(|d| muplace::core::Device::name(d.as_ref()).to_owned()).collect()
}

/// A spec whose optimisation certainly outlasts every test that interrupts it: `tests/fixtures/long-optimisation.toml`,
/// the shoulder scored and explored at 0.6 mm (about 40 s of search on two cores; a budget alone no longer makes a
/// search long, since every search converges after about ten thousand evaluations).
pub fn long_optimisation() -> PathBuf {
    root().join("tests/fixtures/long-optimisation.toml")
}
