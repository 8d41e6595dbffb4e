//! MCAP recordings of `map`, `evaluate` and `optimise` (`--mcap FILE`): muplace-spec composes them
//! (`muplace_spec::recording`, where the frames and topics are listed), muplace-viz writes them; this module only
//! opens the file and finishes it (atomically: a temporary file, then a rename).

use std::path::Path;

use muplace_core::{Device, ManipulabilityIndex, UserFrame};
use muplace_spec::recording::{device_scene_recording, evaluation_recording, map_recording, optimisation_recording};
use muplace_spec::{EvaluationReport, MapReport, Optimised, Placed, SpecError};
use muplace_viz::Recording;

use super::Failure;

/// A recording opened at `path`, composed by `compose` and finished.
fn write(path: &Path, compose: impl FnOnce(&mut Recording) -> Result<(), SpecError>) -> Result<(), Failure> {
    let mut rec = Recording::create(path).map_err(Failure::internal)?;
    compose(&mut rec).map_err(Failure::from)?;
    rec.finish().map_err(Failure::internal)?;
    Ok(())
}

/// `muplace map --mcap`: the RW cloud, the frames and the summary object.
///
/// # Errors
/// A [`Failure`] (exit 1) when the recording cannot be written.
pub fn map_mcap(
    path: &Path,
    device: &dyn Device,
    frame: &UserFrame,
    index: ManipulabilityIndex,
    report: &MapReport,
) -> Result<(), Failure> {
    write(path, |rec| map_recording(rec, device, frame, index, report))
}

/// `muplace evaluate --mcap`: the RW, the EW at its placement coloured by μ, the frames and the report.
///
/// # Errors
/// A [`Failure`] (exit 1) when the recording cannot be written.
pub fn evaluation_mcap(path: &Path, placed: &Placed<'_>, report: &EvaluationReport) -> Result<(), Failure> {
    write(path, |rec| evaluation_recording(rec, placed, report))
}

/// `muplace optimise --mcap`: as `evaluate` at the best placement, with the search and the optimisation report.
///
/// # Errors
/// A [`Failure`] (exit 1) when the recording cannot be written.
pub fn optimisation_mcap(path: &Path, placed: &Placed<'_>, optimised: &Optimised) -> Result<(), Failure> {
    write(path, |rec| optimisation_recording(rec, placed, optimised))
}

/// `muplace evaluate|optimise --mcap` on a spec with several devices: the devices' scene.
///
/// # Errors
/// A [`Failure`] (exit 1) when the recording cannot be written.
pub fn device_scene_mcap(path: &Path, scene: &muplace_viz::DeviceScene) -> Result<(), Failure> {
    write(path, |rec| device_scene_recording(rec, scene))
}
