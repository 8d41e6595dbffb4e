//! Commands of the `muplace` tool.

mod calibrate;
mod diagnostics;
mod figures;
mod output;
mod recording;
mod sweep;
mod tables;

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand};
use muplace_core::{DEFAULT_DEVICE, Device, ManipulabilityIndex, UserFrame, catalogue_device};
use muplace_geometry::Unreachable;
use muplace_spec::options::{self, Setting};
use muplace_spec::{EvaluateOverrides, OptimiseOverrides, Spec, SpecError};

pub use diagnostics::Failure;

/// Placement optimiser for haptic devices: where should the effective workspace sit so that its volumetric
/// average manipulability μ_v is highest? Units: mm and degrees.
#[derive(Debug, Parser)]
#[command(name = "muplace", version, about, long_about = None)]
pub struct Args {
    /// The folder voxel maps of serial chains are cached in, or `off` (default: the MUPLACE_CACHE variable,
    /// else the user cache folder; `serve` caches nothing unless given one). See docs/devices.md#the-map-cache.
    #[arg(long, global = true, value_name = "DIR")]
    cache: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

/// clap's parser of a flag: its text read as `T` and checked by the option's one function in
/// `muplace_spec::options`, so that a refused value exits 2 naming the flag, in the words of the spec key.
fn checked<T: std::str::FromStr + 'static, U: 'static>(
    setting: Setting,
    check: fn(T) -> Result<U, SpecError>,
) -> impl Fn(&str) -> Result<U, SpecError> + Clone + Send + Sync + 'static {
    move |text| options::parse(setting, text, check)
}

/// clap's parser of a name list: the possible values (shown by `--help`) are the type's names, and the chosen
/// one is parsed by the type's own `FromStr` (the one the spec reader, the service and Python use).
fn named<T>(names: impl IntoIterator<Item = &'static str>) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: std::str::FromStr + Clone + Send + Sync + 'static,
    T::Err: std::error::Error + Send + Sync + 'static,
{
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(names).try_map(|name| name.parse::<T>())
}

fn index_names() -> impl clap::builder::TypedValueParser<Value = ManipulabilityIndex> {
    named(ManipulabilityIndex::ALL.map(ManipulabilityIndex::name))
}

fn policy_names() -> impl clap::builder::TypedValueParser<Value = Unreachable> {
    named(Unreachable::ALL.map(Unreachable::name))
}

#[derive(Debug, clap::Args)]
struct EvaluateFlags {
    /// Print exactly one JSON object on stdout (its keys: docs/model.md#reports).
    #[arg(long)]
    json: bool,
    /// Sample cell size, mm (overrides `[evaluate] resolution`).
    #[arg(long, value_name = "MM", value_parser = checked(Setting::Resolution, options::resolution_mm))]
    resolution: Option<f64>,
    /// How unreachable EW points count (overrides `[evaluate] unreachable`).
    #[arg(long, value_parser = policy_names())]
    unreachable: Option<Unreachable>,
    /// Manipulability index (overrides `[evaluate] index`).
    #[arg(long, value_parser = index_names())]
    index: Option<ManipulabilityIndex>,
    /// Also write the JSON object to FILE (atomically).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Draw the EW at its placement to a PNG: three μ slices through its CG, its μ histogram and the numbers.
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,
    /// Write an MCAP recording (Foxglove schemas): RW and EW point clouds by μ, frames, the search, the result.
    #[arg(long, value_name = "FILE")]
    mcap: Option<PathBuf>,
}

impl EvaluateFlags {
    fn overrides(&self) -> EvaluateOverrides {
        EvaluateOverrides {
            resolution_mm: self.resolution,
            unreachable: self.unreachable,
            index: self.index,
            placement: None,
        }
    }
}

#[derive(Debug, Subcommand)]
#[expect(clippy::large_enum_variant, reason = "one command is parsed per process: its size does not matter")]
enum Command {
    /// List the catalogue's devices: family, parameters, frame, sources, RW volume and bounding box.
    Devices {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Summarise the real workspace and its μ distribution.
    Map {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// A spec whose [device] to map (default: the catalogue's phantom-omni).
        #[arg(long, value_name = "SPEC", conflicts_with = "device")]
        spec: Option<PathBuf>,
        /// A catalogue device to map (see `muplace devices`).
        #[arg(long, value_name = "NAME")]
        device: Option<String>,
        /// Manipulability index.
        #[arg(long, value_parser = index_names(), default_value_t = ManipulabilityIndex::default())]
        index: ManipulabilityIndex,
        /// Sample spacing of the summary, mm.
        #[arg(long, value_name = "MM", default_value_t = 1.0, value_parser = checked(Setting::Spacing, options::spacing_mm))]
        spacing: f64,
        /// Draw the μ map of a plane to a PNG (iso-μ contours, RW boundary, colour bar).
        #[arg(long, value_name = "FILE")]
        png: Option<PathBuf>,
        /// The plane of the PNG, user frame: `x=0` (the paper's Fig. 2–3), or `y=MM`, `z=MM`.
        #[arg(long, value_name = "AXIS=MM", default_value = "x=0")]
        plane: figures::Plane,
        /// Write an MCAP recording (Foxglove schemas): the RW as a point cloud coloured by μ.
        #[arg(long, value_name = "FILE")]
        mcap: Option<PathBuf>,
    },
    /// Score the placement of a spec's effective workspace.
    Evaluate {
        /// The spec file (TOML).
        spec: PathBuf,
        #[command(flatten)]
        flags: EvaluateFlags,
    },
    /// Find the placement with the highest μ_v (with no spec: the built-in shoulder example).
    #[command(alias = "optimize")]
    Optimise {
        /// The spec file (TOML); the built-in shoulder (docs/model.md#the-papers-cases) when left out.
        spec: Option<PathBuf>,
        #[command(flatten)]
        flags: EvaluateFlags,
        /// Random seed (overrides `[optimise] seed`).
        #[arg(long, value_parser = checked(Setting::Seed, options::seed))]
        seed: Option<u64>,
        /// Evaluations of the global search (overrides `[optimise] budget`).
        #[arg(long, value_parser = checked(Setting::Budget, options::budget))]
        budget: Option<u64>,
    },
    /// Optimise the spec's EW on each device (all catalogue devices by default) and rank them by μ_v.
    Compare {
        /// The spec file (TOML); the built-in shoulder when left out.
        spec: Option<PathBuf>,
        /// Catalogue devices to compare, comma separated (default: every catalogue device).
        #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
        devices: Option<Vec<String>>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Random seed (overrides `[optimise] seed`).
        #[arg(long, value_parser = checked(Setting::Seed, options::seed))]
        seed: Option<u64>,
        /// Evaluations of each device's global search (overrides `[optimise] budget`).
        #[arg(long, value_parser = checked(Setting::Budget, options::budget))]
        budget: Option<u64>,
        /// Sample cell size, mm (overrides `[evaluate] resolution`).
        #[arg(long, value_name = "MM", value_parser = checked(Setting::Resolution, options::resolution_mm))]
        resolution: Option<f64>,
    },
    /// Run every case of a sweep file (a base spec and keys to vary) and write one row per case (docs/sweeps.md).
    Sweep(sweep::SweepArgs),
    /// Fit a device's kinematic parameters to a recording of its joints and tip (docs/calibration.md).
    Calibrate(calibrate::CalibrateArgs),
    /// Serve the HTTP JSON API and the web page (docs/service.md).
    Serve {
        /// Address to listen on.
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: std::net::SocketAddr,
        /// Bearer token that every /v1/ request must carry (default: the MUPLACE_TOKEN variable); needed to bind
        /// an address other than loopback.
        #[arg(long, value_name = "TOKEN")]
        token: Option<String>,
    },
}

fn serve(addr: std::net::SocketAddr, token: Option<String>) -> Result<(), Failure> {
    let token = token.or_else(|| std::env::var("MUPLACE_TOKEN").ok().filter(|t| !t.is_empty()));
    let config = muplace_service::ServiceConfig {
        token: token.map(muplace_service::AccessToken::new),
        ..muplace_service::ServiceConfig::default()
    };
    muplace_service::run(addr, config).map_err(Failure::internal)
}

/// Run the parsed command.
///
/// # Errors
/// A [`Failure`] with the exit code and the rendered report.
pub fn run(args: Args) -> Result<(), Failure> {
    match args.cache {
        Some(dir) if dir.as_os_str() == "off" => muplace_core::set_map_cache_dir(None),
        Some(dir) => muplace_core::set_map_cache_dir(Some(dir)),
        // The service's clients choose the chains: their maps are not kept on the server's disk by default.
        None if matches!(args.command, Command::Serve { .. }) => muplace_core::set_map_cache_dir(None),
        None => {}
    }
    match args.command {
        Command::Devices { json } => devices(json),
        Command::Map { json, spec, device, index, spacing, png, plane, mcap } => {
            let outputs = MapOutputs { png, plane, mcap };
            map(json, spec.as_deref(), device.as_deref(), index, spacing, &outputs)
        }
        Command::Evaluate { spec, flags } => evaluate(&spec, &flags),
        Command::Optimise { spec, flags, seed, budget } => optimise(spec.as_deref(), &flags, seed, budget),
        Command::Compare { spec, devices, json, seed, budget, resolution } => {
            compare(spec.as_deref(), devices.as_deref(), json, seed, budget, resolution)
        }
        Command::Sweep(args) => sweep::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Serve { addr, token } => serve(addr, token),
    }
}

fn load(path: &Path) -> Result<Spec, Failure> {
    Spec::from_file(path).map_err(Failure::from)
}

fn devices(json: bool) -> Result<(), Failure> {
    let listing = muplace_spec::device_listing();
    if json {
        output::print_json(&listing)
    } else {
        for d in &listing.devices {
            print!("{}", tables::device_table(d));
        }
        Ok(())
    }
}

struct MapOutputs {
    png: Option<PathBuf>,
    plane: figures::Plane,
    mcap: Option<PathBuf>,
}

fn map(
    json: bool,
    spec: Option<&Path>,
    device: Option<&str>,
    index: ManipulabilityIndex,
    spacing: f64,
    outputs: &MapOutputs,
) -> Result<(), Failure> {
    let (device, frame): (Arc<dyn Device>, UserFrame) = match spec {
        Some(path) => {
            let spec = load(path)?;
            (spec.device.clone(), spec.frame)
        }
        None => (
            catalogue_device(device.unwrap_or(DEFAULT_DEVICE)).map_err(|e| Failure::usage(e.to_string()))?,
            UserFrame::default(),
        ),
    };
    let report = muplace_spec::MapReport::analyse(device.as_ref(), &frame, index, spacing);
    if let Some(png) = &outputs.png {
        figures::map_png(png, device.as_ref(), &frame, index, outputs.plane)?;
    }
    if let Some(mcap) = &outputs.mcap {
        recording::map_mcap(mcap, device.as_ref(), &frame, index, &report)?;
    }
    if json {
        output::print_json(&report)
    } else {
        print!("{}", tables::map_table(&report));
        Ok(())
    }
}

/// `--png` and `--mcap` draw one device; refused for a spec with several.
/// The sampling of the EW drawn in a several-device figure or recording, mm.
const SCENE_RESOLUTION_MM: f64 = 4.0;

/// `--png` / `--mcap` of a spec with several devices: the devices at the optimised mounts, or at the spec's own
/// (`report`) when `optimised` is `None`.
fn device_scene_outputs(
    spec: &Spec,
    flags: &EvaluateFlags,
    optimised: Option<&muplace_spec::DevicesOptimised>,
    report: &muplace_spec::DevicesEvaluationReport,
) -> Result<(), Failure> {
    let mounts = optimised.map(|o| o.mounts.as_slice());
    if flags.png.is_none() && flags.mcap.is_none() {
        return Ok(());
    }
    let scene = spec.device_scene(mounts, report, SCENE_RESOLUTION_MM).map_err(Failure::from)?;
    if let Some(png) = &flags.png {
        figures::device_scene_png(png, &scene)?;
    }
    if let Some(mcap) = &flags.mcap {
        recording::device_scene_mcap(mcap, &scene)?;
    }
    Ok(())
}

/// `muplace evaluate` on a spec with several devices.
fn evaluate_devices(spec: &Spec, flags: &EvaluateFlags) -> Result<(), Failure> {
    figures::check_target(flags.png.as_deref())?;
    figures::check_target(flags.mcap.as_deref())?;
    let report = spec.evaluate_devices(&flags.overrides()).map_err(Failure::from)?;
    if let Some(out) = &flags.out {
        output::write_json(out, &report)?;
    }
    device_scene_outputs(spec, flags, None, &report)?;
    if flags.json {
        output::print_json(&report)
    } else {
        print!("{}", tables::devices_evaluation_table(&spec.file, &report));
        Ok(())
    }
}

fn evaluate(path: &Path, flags: &EvaluateFlags) -> Result<(), Failure> {
    let spec = load(path)?;
    if spec.devices.is_some() {
        return evaluate_devices(&spec, flags);
    }
    let report = spec.evaluate(&flags.overrides()).map_err(Failure::from)?;
    if let Some(out) = &flags.out {
        output::write_json(out, &report)?;
    }
    if let (Some(placement), true) = (spec.placement, flags.png.is_some() || flags.mcap.is_some()) {
        let placed = spec.placed(&flags.overrides(), placement).map_err(Failure::from)?;
        if let Some(png) = &flags.png {
            figures::placement_png(png, &placed, &report, None)?;
        }
        if let Some(mcap) = &flags.mcap {
            recording::evaluation_mcap(mcap, &placed, &report)?;
        }
    }
    if flags.json {
        output::print_json(&report)
    } else {
        print!("{}", tables::evaluation_table(&spec.file, &report));
        Ok(())
    }
}

/// The spec at `path`, or the built-in shoulder.
fn load_or_shoulder(path: Option<&Path>) -> Result<Spec, Failure> {
    match path {
        Some(path) => load(path),
        None => {
            Spec::from_toml(muplace::BUILTIN_SHOULDER, "<built-in shoulder>", Path::new(".")).map_err(Failure::from)
        }
    }
}

/// A flag that a first Ctrl-C sets (the running searches stop and report their best so far); a second Ctrl-C
/// ends the process at once with exit code 130.
fn interrupt_flag() -> Arc<AtomicBool> {
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    cancel
}

fn compare(
    path: Option<&Path>,
    devices: Option<&[String]>,
    json: bool,
    seed: Option<u64>,
    budget: Option<u64>,
    resolution: Option<f64>,
) -> Result<(), Failure> {
    let spec = load_or_shoulder(path)?;
    let evaluate = EvaluateOverrides { resolution_mm: resolution, ..EvaluateOverrides::default() };
    let overrides = OptimiseOverrides { evaluate, seed, budget, cancel: Some(interrupt_flag()) };
    // On stderr: each device's generations 1, 2, 4, 8, … and its end, so that a log shows the searches alive
    // and a supervisor sees when there is a best placement for Ctrl-C to print.
    let progress = |event: muplace_spec::CompareProgress<'_>| match event {
        muplace_spec::CompareProgress::Generation { device, generation, record } if generation.is_power_of_two() => {
            eprintln!(
                "muplace compare: {device}: generation {generation}, {} evaluations, best μ_v {:.4}",
                record.evaluations, record.best_objective
            );
        }
        muplace_spec::CompareProgress::Done(row) => eprintln!(
            "muplace compare: {}: {} after {:.2} s, μ_v {:.4}",
            row.device,
            if row.interrupted { "interrupted" } else { "done" },
            row.seconds,
            row.mu_v
        ),
        _ => {}
    };
    let comparison = spec.compare_with(devices, &overrides, &progress).map_err(Failure::from)?;
    if json {
        output::print_json(&comparison)
    } else {
        print!("{}", tables::comparison_table(&comparison));
        Ok(())
    }
}

fn optimise(path: Option<&Path>, flags: &EvaluateFlags, seed: Option<u64>, budget: Option<u64>) -> Result<(), Failure> {
    let spec = load_or_shoulder(path)?;
    // A first Ctrl-C stops the search and prints the best so far; a second one ends the process.
    let cancel = interrupt_flag();
    figures::check_target(flags.png.as_deref())?;
    figures::check_target(flags.mcap.as_deref())?;
    let overrides = OptimiseOverrides { evaluate: flags.overrides(), seed, budget, cancel: Some(cancel) };
    let total = spec.planned_evaluations(&overrides).map_err(Failure::from)?;
    let bar = indicatif::ProgressBar::with_draw_target(Some(total as u64), indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} evaluations  best μ_v {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut generations = 0u64;
    let mut progress = |evaluations: usize, best_objective: f64| {
        bar.set_position(evaluations as u64);
        bar.set_message(format!("{best_objective:.4}"));
        generations += 1;
        // Off a terminal (a log, a pipe) the bar is hidden: a line at generations 1, 2, 4, 8, … instead, so that a
        // log shows the search alive and a supervisor sees when there is a best placement for Ctrl-C to print.
        if bar.is_hidden() && generations.is_power_of_two() {
            eprintln!(
                "muplace optimise: generation {generations}, {evaluations} evaluations, best μ_v {best_objective:.4}"
            );
        }
        ControlFlow::Continue(())
    };
    if spec.devices.is_some() {
        let outcome =
            spec.optimise_devices(&overrides, &mut |record| progress(record.evaluations, record.best_objective));
        bar.finish_and_clear();
        let optimised = outcome.map_err(Failure::from)?;
        if let Some(out) = &flags.out {
            output::write_json(out, &optimised.report)?;
        }
        device_scene_outputs(&spec, flags, Some(&optimised), &optimised.report.best)?;
        return if flags.json {
            output::print_json(&optimised.report)
        } else {
            print!("{}", tables::devices_optimisation_table(&spec.file, &optimised.report));
            Ok(())
        };
    }
    let outcome = spec.optimise(&overrides, &mut |record| progress(record.evaluations, record.best_objective));
    bar.finish_and_clear();
    let optimised = outcome.map_err(Failure::from)?;
    if let Some(out) = &flags.out {
        output::write_json(out, &optimised.report)?;
    }
    if flags.png.is_some() || flags.mcap.is_some() {
        let placed = spec.placed(&flags.overrides(), optimised.placement).map_err(Failure::from)?;
        if let Some(png) = &flags.png {
            figures::placement_png(png, &placed, &optimised.report.best, Some(&optimised.report))?;
        }
        if let Some(mcap) = &flags.mcap {
            recording::optimisation_mcap(mcap, &placed, &optimised)?;
        }
    }
    if flags.json {
        output::print_json(&optimised.report)
    } else {
        print!("{}", tables::optimisation_table(&spec.file, &optimised.report));
        Ok(())
    }
}
