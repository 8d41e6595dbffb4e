//! # muplace-spec: spec files and result objects
//!
//! The library that the CLI, the service and the Python binding share, so that each of them only converts:
//!
//! - [`Spec`] reads a TOML spec (docs/spec-format.md) with serde, unknown keys refused, and validates every value.
//!   Values are read as `toml::Spanned`, so every fault — of the TOML itself or of a value — becomes a [`SpecError`]
//!   with the file, line, column and dotted key, and says what would be right. The CLI renders these with miette;
//!   Python raises them as `muplace.SpecError` with the same text.
//! - [`Spec::evaluate`] and [`Spec::optimise`] run the spec through muplace-geometry and muplace-optim and return
//!   the result objects of docs/model.md#reports ([`EvaluationReport`], [`OptimisationReport`]), which serialise to
//!   exactly the keys of `--json`.
//! - [`file_references`] lists the places where a spec's text names a file on the machine that runs it (`mesh`
//!   and `trajectory` parts, a serial device's `urdf`), located, so that a front end that reads no files (the
//!   service) refuses them with [`FileReference::refusal`].
//! - A spec with `[[device]]` entries places several devices around one fixed EW ([`DeviceSet`], the `multi`
//!   module): [`Spec::evaluate_devices`] and [`Spec::optimise_devices`] return per-device and combined reports
//!   ([`DevicesEvaluationReport`], [`DevicesOptimisationReport`]); the one-device runs refuse such a spec.
//! - Custom devices are built once per distinct parameter set in the process and shared (the device cache,
//!   [`DEVICE_CACHE_CAPACITY`] devices at most): a service, a sweep or a Python session that parses the same
//!   device again reuses it and its reachability grid.
//! - EW samplings are kept the same way, per parts, resolution and caps (the sampling cache,
//!   [`SAMPLE_CACHE_CAPACITY`] samplings and [`SAMPLE_CACHE_MAX_SAMPLES`] samples at most): a service that
//!   evaluates the same EW at many placements, or a sweep over devices, samples it once.
//! - Feature `python` (enabled by the Python binding only): the report structs the binding returns as they are
//!   (`PlacementReport`, `MountReport`, `OptimiserReport`, `SensitivityReport`, and muplace-geometry's part and
//!   histogram) are `#[pyclass(get_all)]`, so a field added to one is a Python attribute without a change to the
//!   binding; their `to_dict()`, `__repr__` and `to_toml()` are in the `python` module. The composite reports derive
//!   `Default` under it, whose serialisation names the keys the binding turns into attributes.
//! - Feature `figure` (the CLI and the service): a result's PNG figures as muplace-viz's plain data (the `figure`
//!   and `scene_figure` modules), and its MCAP recordings composed into a muplace-viz `Recording` (the `recording`
//!   module: frames, the real workspace and the EW as point clouds by μ, the search, the report); the edges only
//!   choose the file and write it.
//! - Nothing here prints, reads the terminal or installs signal handlers: progress comes out through a callback,
//!   cancellation goes in through an `AtomicBool`.

mod compare;
mod device;
mod device_cache;
mod device_score;
mod devices;
mod error;
#[cfg(feature = "figure")]
pub mod figure;
mod files;
mod map;
mod mount;
mod multi;
pub mod options;
mod placed;
#[cfg(feature = "python")]
mod python;
mod raw;
#[cfg(feature = "figure")]
pub mod recording;
mod report;
mod run;
mod sample_cache;
#[cfg(feature = "figure")]
pub mod scene_figure;
mod spec;
mod sweep;

pub use compare::{CompareProgress, Comparison, ComparisonRow};
pub use device_cache::CAPACITY as DEVICE_CACHE_CAPACITY;
pub use device_score::{CalibrationComparison, DeviceScore, ScoredGeometry};
pub use devices::{DeviceListing, ListedDevice, device_listing};
pub use error::{Cause, Location, SpecError};
pub use files::{FileKind, FileReference, file_references};
pub use map::{BoundsReport, MapReport, MuDistribution};
pub use mount::MountReport;
pub use multi::{
    ArmCheck, ArmClearanceReport, ClearanceReport, DEFAULT_ARM_SAMPLES, DeviceReport, DeviceSensitivity, DeviceSet,
    DevicesEvaluationReport, DevicesOptimisationReport, DevicesOptimised, MAX_ARM_SAMPLES, MAX_DEVICES, SpecDevice,
    objective_name,
};
pub use muplace_optim::{GenerationRecord, MountsRecord};
pub use options::{MAX_BANDS, MAX_BUDGET, Setting};
pub use placed::Placed;
pub use report::{
    EvaluationReport, HistogramReport, OptimisationReport, OptimiserReport, PartReport, PlacementReport,
    SensitivityReport,
};
pub use run::{
    COARSE_SAMPLES, DEFAULT_BUDGET, DEFAULT_POLISH_BUDGET, DEFAULT_REFINE_BUDGET, EvaluateOverrides, MEDIUM_SAMPLES,
    OptimiseOverrides, Optimised, SpecField,
};
pub use sample_cache::{CAPACITY as SAMPLE_CACHE_CAPACITY, MAX_SAMPLES as SAMPLE_CACHE_MAX_SAMPLES};
pub use spec::{DOF_NAMES, EvaluateSettings, OptimiseSettings, Spec};
pub use sweep::{
    Cell, Column, ColumnKind, DEFAULT_SWEEP_BUDGET, ERROR_COLUMN, JsonRow, MAX_CASES, Sweep, SweepCase, SweepRun,
    SweepStore, TableFormat, csv_text, journal_path, objective_column, parquet_bytes, read_csv, read_parquet,
    result_columns, row_json, table_columns, table_row,
};
