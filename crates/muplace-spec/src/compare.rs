//! `muplace compare`: the spec's effective workspace optimised on each of several devices, ranked by μ_v. The
//! one implementation behind the CLI's `compare`, the service's `POST /v1/compare` and `muplace.compare`.
//!
//! The devices' searches run in parallel. The overrides' cancel flag (Ctrl-C, a cancelled job) and the spec's
//! `[optimise] time_limit_s` stop the whole comparison: the running searches end with their best placement so
//! far (their rows are marked `interrupted`), and the devices not yet started are listed in `not_run`. The time
//! limit counts from the comparison's start: a device that starts late gets what is left of it.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use muplace_core::{Device, UserFrame, catalogue, catalogue_device};
use muplace_optim::GenerationRecord;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{OptimiseOverrides, PlacementReport, Spec, SpecError};

/// One device's row of a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    /// 1 for the device with the highest μ_v.
    pub rank: usize,
    /// The device's catalogue name.
    pub device: String,
    /// Its family.
    pub family: String,
    /// Its title.
    pub title: String,
    /// The best placement's μ_v.
    pub mu_v: f64,
    /// Its reachable fraction.
    pub reachable_fraction: f64,
    /// Whether it meets `min_reachable` (and the tilt limit).
    pub feasible: bool,
    /// The placement, in that device's kinematic frame.
    pub placement: PlacementReport,
    /// The search's evaluations.
    pub evaluations: usize,
    /// The search's wall-clock time, seconds.
    pub seconds: f64,
    /// Whether the search was stopped before it finished (Ctrl-C, a cancelled job, the time limit): the row
    /// holds the best placement found until then.
    #[serde(default)]
    pub interrupted: bool,
}

/// `muplace compare --json`: the rows ranked by μ_v (feasible placements first).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// The spec's file name.
    pub spec: String,
    /// The index.
    pub index: String,
    /// One row a device that ran, best first.
    pub devices: Vec<ComparisonRow>,
    /// Whether the comparison was stopped (cancel flag or time limit) before every search finished.
    #[serde(default)]
    pub interrupted: bool,
    /// The devices whose search had not started when the comparison was stopped, in the order asked for.
    #[serde(default)]
    pub not_run: Vec<String>,
}

/// What a running comparison reports (see [`Spec::compare_with`]); searches run in parallel, so the events of
/// different devices interleave.
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub enum CompareProgress<'a> {
    /// A device's search finished a generation.
    Generation {
        /// The device's catalogue name.
        device: &'a str,
        /// The generation's number in this device's search, from 1.
        generation: usize,
        /// The search's best so far.
        record: &'a GenerationRecord,
    },
    /// A device's search ended: its row (ranked once every device is done).
    Done(&'a ComparisonRow),
}

impl Spec {
    /// The spec with another device, in that device's kinematic frame. The spec's `[placement]` and
    /// `[optimise] bounds` are in its own device's frame, so they are dropped: the search starts at the centre
    /// of the new device's reach and is bounded by it.
    #[must_use]
    pub fn with_device(&self, device: Arc<dyn Device>) -> Self {
        let mut spec = self.clone();
        spec.device = device;
        spec.frame = UserFrame::default();
        spec.placement = None;
        spec.optimise.bounds = [None; 3];
        spec
    }

    /// The evaluations a comparison of `devices` (catalogue names; all when `None`) plans in all: each device's
    /// [`Spec::planned_evaluations`], the length of a progress bar. The searches may stop before.
    ///
    /// # Errors
    /// As [`Spec::global_budget`].
    pub fn planned_comparison_evaluations(
        &self,
        devices: Option<&[String]>,
        overrides: &OptimiseOverrides,
    ) -> Result<usize, SpecError> {
        Ok(devices.map_or_else(|| catalogue().len(), <[String]>::len) * self.planned_evaluations(overrides)?)
    }

    /// The catalogue devices that [`Spec::compare`] runs for `devices` (names, trimmed; every catalogue device
    /// when `None`): the check of the names that the CLI's `--devices` and the service's `?devices=` share.
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml("[[part]]\nshape = \"sphere\"\nradius = 20.0\n", "s.toml", ".".as_ref())?;
    /// assert_eq!(spec.compared_devices(Some(&[" touch ".to_owned()]))?[0].name(), "touch");
    /// assert_eq!(spec.compared_devices(None)?.len(), muplace_core::catalogue().len());
    /// let e = spec.compared_devices(Some(&["nope".to_owned()])).err().map(|e| e.to_string()).unwrap_or_default();
    /// assert!(e.contains("unknown device model `nope`"), "{e}");
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Device`] for a name that is not in the catalogue, [`SpecError::Spec`] for an empty list.
    pub fn compared_devices(&self, devices: Option<&[String]>) -> Result<Vec<Arc<dyn Device>>, SpecError> {
        match devices {
            None => Ok(catalogue().to_vec()),
            Some([]) => Err(SpecError::Spec {
                file: self.file.clone(),
                message: "compare needs at least one device; see `muplace devices` for the catalogue".to_owned(),
            }),
            Some(names) => names
                .iter()
                .map(|n| catalogue_device(n.trim()).map_err(|source| SpecError::Device { source }))
                .collect(),
        }
    }

    /// Optimise the spec's EW on each of `devices` (catalogue names; every catalogue device when `None`), in
    /// parallel, and rank them by μ_v.
    ///
    /// ```
    /// let spec = muplace_spec::Spec::from_toml("[[part]]\nshape = \"sphere\"\nradius = 20.0\n", "s.toml", ".".as_ref())?;
    /// let overrides = muplace_spec::OptimiseOverrides { budget: Some(300), ..Default::default() };
    /// let table = spec.compare(Some(&["phantom-omni".to_owned()]), &overrides)?;
    /// assert_eq!(table.devices[0].device, "phantom-omni");
    /// assert!(table.devices[0].mu_v > 0.5 && !table.interrupted);
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// [`SpecError::Device`] for an unknown device name, [`SpecError::Spec`] for an empty list; the errors of
    /// [`Spec::optimise`].
    pub fn compare(&self, devices: Option<&[String]>, overrides: &OptimiseOverrides) -> Result<Comparison, SpecError> {
        self.compare_with(devices, overrides, &|_| {})
    }

    /// [`Spec::compare`], reporting every generation of every device's search and every finished row to
    /// `progress` (from the searches' threads). The overrides' cancel flag and the spec's time limit stop it
    /// as the module overview says.
    ///
    /// ```
    /// use std::sync::{Arc, atomic::AtomicBool};
    /// let spec = muplace_spec::Spec::from_toml("[[part]]\nshape = \"sphere\"\nradius = 20.0\n", "s.toml", ".".as_ref())?;
    /// // Stopped before it starts: nothing runs, and the table says so.
    /// let overrides = muplace_spec::OptimiseOverrides { cancel: Some(Arc::new(AtomicBool::new(true))), ..Default::default() };
    /// let table = spec.compare_with(None, &overrides, &|_| {})?;
    /// assert!(table.interrupted && table.devices.is_empty() && table.not_run.len() == muplace_core::catalogue().len());
    /// # Ok::<(), muplace_spec::SpecError>(())
    /// ```
    ///
    /// # Errors
    /// As [`Spec::compare`].
    pub fn compare_with(
        &self,
        devices: Option<&[String]>,
        overrides: &OptimiseOverrides,
        progress: &(dyn Fn(CompareProgress<'_>) + Sync),
    ) -> Result<Comparison, SpecError> {
        let started = Instant::now();
        let devices = self.compared_devices(devices)?;
        let mut overrides = overrides.clone();
        overrides.evaluate.placement = None;
        // Shared by every device's search: set on Ctrl-C, a cancelled job, or here when the time limit passes.
        let cancel = overrides.cancel.get_or_insert_with(Arc::default).clone();
        let deadline =
            self.optimise.time_limit_s.and_then(|s| started.checked_add(Duration::try_from_secs_f64(s).ok()?));
        let stopped = || cancel.load(Ordering::SeqCst) || deadline.is_some_and(|d| Instant::now() >= d);
        let rows = devices
            .par_iter()
            .map(|device| {
                if stopped() {
                    return Ok(None);
                }
                let mut spec = self.with_device(device.clone());
                if let Some(d) = deadline {
                    spec.optimise.time_limit_s = Some(d.saturating_duration_since(Instant::now()).as_secs_f64());
                }
                let name = device.name();
                let mut generation = 0;
                let optimised = spec.optimise(&overrides, &mut |record| {
                    generation += 1;
                    progress(CompareProgress::Generation { device: name, generation, record });
                    ControlFlow::Continue(())
                })?;
                let r = optimised.report;
                let row = ComparisonRow {
                    rank: 0,
                    device: name.to_owned(),
                    family: device.family().to_owned(),
                    title: device.title(),
                    mu_v: r.best.mu_v,
                    reachable_fraction: r.best.reachable_fraction,
                    feasible: r.feasible,
                    placement: r.best.placement,
                    evaluations: r.optimiser.evaluations,
                    seconds: r.optimiser.seconds,
                    interrupted: !r.optimiser.converged && stopped(),
                };
                progress(CompareProgress::Done(&row));
                Ok(Some(row))
            })
            .collect::<Result<Vec<_>, SpecError>>()?;
        let not_run: Vec<String> =
            devices.iter().zip(&rows).filter(|(_, r)| r.is_none()).map(|(d, _)| d.name().to_owned()).collect();
        let rows: Vec<ComparisonRow> = rows.into_iter().flatten().collect();
        let interrupted = !not_run.is_empty() || rows.iter().any(|r| r.interrupted);
        let index = self.settings(&overrides.evaluate).0.name().to_owned();
        Ok(Comparison { spec: self.file.clone(), index, devices: rank(rows), interrupted, not_run })
    }
}

/// Best first: feasible before infeasible, then by μ_v (ties by name); ranks from 1.
fn rank(mut rows: Vec<ComparisonRow>) -> Vec<ComparisonRow> {
    rows.sort_by(|a, b| b.feasible.cmp(&a.feasible).then(b.mu_v.total_cmp(&a.mu_v)).then(a.device.cmp(&b.device)));
    for (i, row) in rows.iter_mut().enumerate() {
        row.rank = i + 1;
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(device: &str, mu_v: f64, feasible: bool) -> ComparisonRow {
        ComparisonRow {
            rank: 0,
            device: device.to_owned(),
            family: "phantom".to_owned(),
            title: String::new(),
            mu_v,
            reachable_fraction: 1.0,
            feasible,
            placement: PlacementReport {
                position_mm: [0.0; 3],
                quaternion_wxyz: [1.0, 0.0, 0.0, 0.0],
                rotation_matrix: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            },
            evaluations: 1,
            seconds: 0.0,
            interrupted: false,
        }
    }

    #[test]
    fn feasible_rows_rank_first_then_by_mu_v() {
        let ranked = rank(vec![row("a", 0.9, false), row("b", 0.5, true), row("c", 0.7, true)]);
        let order: Vec<(&str, usize)> = ranked.iter().map(|r| (r.device.as_str(), r.rank)).collect();
        assert_eq!(order, [("c", 1), ("b", 2), ("a", 3)]);
    }

    #[test]
    fn unknown_and_empty_device_lists_are_refused() {
        let spec = Spec::from_toml("[[part]]\nshape = \"sphere\"\nradius = 20.0\n", "s.toml", ".".as_ref())
            .unwrap_or_else(|e| unreachable!("{e}"));
        let e = spec.compare(Some(&["nope".to_owned()]), &OptimiseOverrides::default()).unwrap_err();
        assert!(e.to_string().contains("unknown device model `nope`") && e.is_input_error(), "{e}");
        assert!(spec.compare(Some(&[]), &OptimiseOverrides::default()).is_err());
    }
}
