//! Sweep files: a base spec and the values to vary, expanded into one validated spec per case (docs/sweeps.md).
//!
//! ```toml
//! base = "shoulder.toml"            # a spec file, relative to this file; or an inline [base] table
//! [sweep]
//! run = "optimise"                  # | "evaluate"
//! budget = 2000                     # optimise.budget of every case that sets none
//! [axes]                            # the Cartesian product of these (first axis slowest)
//! "device.l1" = { from = 90.3, to = 167.7, steps = 5 }
//! "optimise.seed" = [0, 1]
//! [[case]]                          # optional explicit cases, each crossed with the product of [axes]
//! "part[1].radius" = 25.0
//! ```
//!
//! Each case is the base spec as a TOML table with the case's keys set, serialised and read by
//! [`Spec::from_toml`]: every case is validated with the same located messages as a spec file. The CLI
//! (`muplace sweep`) and Python (`muplace.sweep`) both expand a sweep here and run each case with
//! [`SweepCase::run`], so they produce the same rows: the same case gives a bit-identical μ_v.
//!
//! The modules, in the order a sweep goes through them:
//!
//! - `keys`: the dotted spec keys that axes and cases name, their aliases, and setting one in a TOML table;
//! - `ranges`: an axis written as a range, expanded into its values;
//! - `expand`: reading the sweep file and expanding it into [`Sweep::cases`];
//! - `table`: the result table in memory ([`Column`], [`Cell`], [`result_columns`], [`Sweep::row`]);
//! - `store`: the stored results ([`SweepStore`]: the journal, resuming, writing the table), with
//!   `parquet` and `csv` for the two table formats.

mod csv;
mod expand;
mod keys;
mod parquet;
mod ranges;
mod store;
mod table;

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::{OptimiseOverrides, Spec, SpecError};

pub use self::csv::{csv_text, read_csv};
pub use self::parquet::{parquet_bytes, read_parquet};
pub use store::{ERROR_COLUMN, JsonRow, SweepStore, TableFormat, journal_path, row_json, table_columns, table_row};
pub use table::{Cell, Column, ColumnKind, objective_column, result_columns};
use table::{count, devices_report_cells, report_cells};

/// `optimise.budget` of every case whose spec sets none: modest, so that a sweep of many cases stays quick
/// (the optimiser's own default, used by `muplace optimise`, is [`crate::DEFAULT_BUDGET`]).
pub const DEFAULT_SWEEP_BUDGET: u64 = 2000;
/// The most cases one sweep may define.
pub const MAX_CASES: usize = 100_000;

/// What each case runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepRun {
    /// `Spec::optimise` (as `muplace optimise`).
    Optimise,
    /// `Spec::evaluate` of the spec's `[placement]` (as `muplace evaluate`).
    Evaluate,
}

impl SweepRun {
    /// `"optimise"` or `"evaluate"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Optimise => "optimise",
            Self::Evaluate => "evaluate",
        }
    }
}

impl std::str::FromStr for SweepRun {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "optimise" | "optimize" => Ok(Self::Optimise),
            "evaluate" => Ok(Self::Evaluate),
            other => Err(format!("unknown run \"{other}\"; use \"optimise\" or \"evaluate\"")),
        }
    }
}

/// One case of a sweep: a complete spec and the values it varies.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCase {
    /// Its number, from 0, in the sweep's order.
    pub index: usize,
    /// A stable identity: a hash of what the case runs (`run` and the spec text), 16 hex digits. A rerun reuses a
    /// stored row only when its id matches, so editing a case's spec reruns it.
    pub id: String,
    /// Its name in messages, e.g. `examples/sweep-links.toml case 3`.
    pub name: String,
    /// What it runs.
    pub run: SweepRun,
    /// One cell per varied column ([`Sweep::value_columns`]).
    pub values: Vec<Cell>,
    /// The case's spec, as TOML.
    pub spec_toml: String,
    /// The folder that mesh and trajectory paths of the spec are relative to.
    pub base_dir: PathBuf,
    /// The names of its spec's `[[device]]` entries, in order; empty for a one-device spec. They decide the
    /// case's result columns ([`result_columns`]).
    pub devices: Vec<String>,
}

impl SweepCase {
    /// The case's spec, parsed and validated.
    ///
    /// # Errors
    /// As [`Spec::from_toml`], located in the case's spec text.
    pub fn spec(&self) -> Result<Spec, SpecError> {
        Spec::from_toml(&self.spec_toml, &self.name, &self.base_dir)
    }

    /// The case's result columns: [`result_columns`] of its run and devices.
    #[must_use]
    pub fn result_columns(&self) -> Vec<Column> {
        result_columns(self.run, &self.devices)
    }

    /// Run the case: its result cells, in the order of [`SweepCase::result_columns`]. `progress` sees the
    /// evaluations so far after every generation of an optimisation and may stop it; `cancel` stops it early (the
    /// result then has `converged = false`: do not keep it).
    ///
    /// # Errors
    /// As [`Spec::optimise`] or [`Spec::evaluate`] (for a spec with several devices, [`Spec::optimise_devices`]
    /// or [`Spec::evaluate_devices`]); [`SpecError::Spec`] when the spec's devices are not the case's
    /// [`devices`](SweepCase::devices).
    pub fn run(
        &self,
        cancel: Option<Arc<AtomicBool>>,
        progress: &mut dyn FnMut(usize) -> ControlFlow<()>,
    ) -> Result<Vec<Cell>, SpecError> {
        let spec = self.spec()?;
        let names = spec.device_names();
        if names != self.devices {
            return Err(SpecError::Spec {
                file: self.name.clone(),
                message: format!(
                    "the case's spec places the devices [{}], but the case was expanded for [{}]: expand the \
                     sweep again",
                    names.join(", "),
                    self.devices.join(", ")
                ),
            });
        }
        let overrides = OptimiseOverrides { cancel, ..OptimiseOverrides::default() };
        let optimiser_cells = |o: &crate::OptimiserReport| {
            [
                Cell::Int(count(o.evaluations)),
                Cell::Float(o.seconds),
                Cell::Int(i64::try_from(o.seed).unwrap_or(i64::MAX)),
                Cell::Int(count(o.restarts)),
                Cell::Bool(o.converged),
            ]
        };
        let start = Instant::now();
        match (self.run, names.is_empty()) {
            (SweepRun::Optimise, true) => {
                let optimised = spec.optimise(&overrides, &mut |g| progress(g.evaluations))?;
                let r = &optimised.report;
                let mut cells = report_cells(&r.best, r.feasible);
                cells.extend(optimiser_cells(&r.optimiser));
                Ok(cells)
            }
            (SweepRun::Optimise, false) => {
                let optimised = spec.optimise_devices(&overrides, &mut |g| progress(g.evaluations))?;
                let r = &optimised.report;
                let mut cells = devices_report_cells(&r.best);
                cells.extend(optimiser_cells(&r.optimiser));
                Ok(cells)
            }
            (SweepRun::Evaluate, true) => {
                let report = spec.evaluate(&crate::EvaluateOverrides::default())?;
                let seconds = start.elapsed().as_secs_f64();
                let feasible = report.reachable_fraction >= spec.optimise.min_reachable;
                let mut cells = report_cells(&report, feasible);
                cells.extend([Cell::Int(1), Cell::Float(seconds)]);
                Ok(cells)
            }
            (SweepRun::Evaluate, false) => {
                let report = spec.evaluate_devices(&crate::EvaluateOverrides::default())?;
                let seconds = start.elapsed().as_secs_f64();
                let mut cells = devices_report_cells(&report);
                cells.extend([Cell::Int(1), Cell::Float(seconds)]);
                Ok(cells)
            }
        }
    }
}

/// A sweep file, expanded: every case's spec built and validated.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file's name for messages.
    pub file: String,
    /// What every case runs.
    pub run: SweepRun,
    /// `optimise.budget` of every case whose spec sets none.
    pub budget: u64,
    /// The varied keys, in order: the axes, then keys only explicit cases set.
    pub value_columns: Vec<Column>,
    /// The names of the base spec's `[[device]]` entries (every case places the same devices); empty for a
    /// one-device sweep.
    pub devices: Vec<String>,
    /// The cases, in order: for each explicit case (or once, without any), the axes' product, first axis slowest.
    pub cases: Vec<SweepCase>,
}
