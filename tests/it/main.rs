//! Integration tests of the muplace package: the CLI end to end, the optimiser's quality, and the paper
//! reproduction table in docs/.

mod cli;
mod figures;
mod optimise;
mod reproduction;
mod sweep;

use std::path::PathBuf;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A spec from the examples folder.
pub fn example(name: &str) -> muplace::spec::Spec {
    muplace::spec::Spec::from_file(&root().join("examples").join(name)).unwrap_or_else(|e| unreachable!("{e}"))
}
