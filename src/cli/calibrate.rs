//! `muplace calibrate RECORDING --family F`: fit a device's kinematic parameters to a recording
//! (docs/calibration.md). The fit is muplace-calibrate's; this module reads the flags, prints the report and,
//! with `--spec`, scores the spec with the nominal and the fitted device through muplace-spec.

use std::path::{Path, PathBuf};

use clap::ValueEnum;
use std::collections::BTreeMap;

use muplace_calibrate::{
    AngleUnit, Calibration, CalibrationError, CalibrationOptions, LengthUnit, ParameterReport, ReadOptions, Recording,
    SolverOptions, Start,
};
use muplace_spec::{CalibrationComparison, ScoredGeometry, Spec};
use serde::Serialize;

use super::{Failure, output};

#[derive(Debug, Clone, Copy, ValueEnum)]
enum AngleFlag {
    Deg,
    Rad,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum LengthFlag {
    Mm,
    M,
}

/// Fit a device's kinematic parameters (link lengths, base pose, joint offsets, encoder scales) to a recording
/// of its joint angles and tip positions (docs/calibration.md).
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// The recording: CSV with named columns (`theta1_deg`…, `x_mm`…; a delta's three motor angles as
    /// `theta1`…) or MCAP (`.mcap`, JSON topics).
    recording: PathBuf,
    /// The device family (one whose registry entry has a calibration model).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(muplace_calibrate::families()))]
    family: String,
    /// The starting model (a catalogue device of the family; default: `phantom-omni`, `novint-falcon`).
    #[arg(long, value_name = "NAME")]
    model: Option<String>,
    /// The parameters to fit, comma separated: keys (`l1`, `a`, `theta2_offset`, …), groups (PHANToM: `links`;
    /// delta: `lengths`, `legs`; both: `offsets`, `scales`, `base_offset`, `base_rotation`) or `all`. Default:
    /// the family's identifiable selection.
    #[arg(long, value_name = "KEYS", value_delimiter = ',')]
    fit: Option<Vec<String>>,
    /// A starting value other than the model's, interface units (repeatable), e.g. `--start base_ry=180`.
    #[arg(long = "start", value_name = "KEY=VALUE")]
    start_values: Vec<String>,
    /// Robust fit: the Huber threshold on a sample's residual distance, mm (for tracker outliers).
    #[arg(long, value_name = "MM")]
    huber: Option<f64>,
    /// The most Levenberg–Marquardt iterations (accepted and rejected steps) before the fit is given up.
    #[arg(long, value_name = "N", default_value_t = SolverOptions::default().max_iterations)]
    max_iterations: usize,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write the fitted device as a catalogue entry (TOML).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// The name of the written catalogue entry (default: `<model>-fitted`).
    #[arg(long, value_name = "NAME")]
    name: Option<String>,
    /// Score a spec with the nominal and with the fitted device: μ_v at its placement and optimised.
    #[arg(long, value_name = "SPEC")]
    spec: Option<PathBuf>,
    /// Draw the residuals over the workspace (PNG): the residual distance at every sample position, projected
    /// onto the three coordinate planes, before and after the fit.
    #[arg(long, value_name = "FILE")]
    figure: Option<PathBuf>,
    /// The unit of joint-angle columns whose name has no `_deg`/`_rad` suffix.
    #[arg(long, value_enum)]
    angle_unit: Option<AngleFlag>,
    /// The unit of position columns whose name has no `_mm`/`_m` suffix.
    #[arg(long, value_enum)]
    length_unit: Option<LengthFlag>,
    /// The three joint-angle columns, when not `theta1_deg,theta2_deg,theta3_deg` (or `_rad`, `q1…`).
    #[arg(long, value_name = "A,B,C", value_delimiter = ',', num_args = 3)]
    joint_columns: Option<Vec<String>>,
    /// The three position columns, when not `x_mm,y_mm,z_mm` (or `_m`).
    #[arg(long, value_name = "X,Y,Z", value_delimiter = ',', num_args = 3)]
    position_columns: Option<Vec<String>>,
    /// MCAP: the JSON topic with joints and positions (default: the first that has both).
    #[arg(long, value_name = "TOPIC")]
    topic: Option<String>,
    /// MCAP: a ROS `sensor_msgs/JointState` topic (JSON), paired with `--pose-topic`.
    #[arg(long, value_name = "TOPIC")]
    joint_state_topic: Option<String>,
    /// MCAP: a ROS `geometry_msgs/PoseStamped` topic (JSON, metres).
    #[arg(long, value_name = "TOPIC")]
    pose_topic: Option<String>,
    /// The third joint is recorded relative to the upper arm (ROS URDF drivers): θ3 = θ2 + elbow.
    #[arg(long)]
    elbow_relative: bool,
    /// The largest share of rows with a NaN or empty value that is skipped, per cent.
    #[arg(long, value_name = "PERCENT", default_value_t = 10.0)]
    max_skipped: f64,
}

impl From<CalibrationError> for Failure {
    fn from(e: CalibrationError) -> Self {
        if e.is_input_error() { Failure::usage(e.to_string()) } else { Failure::internal(e) }
    }
}

fn three(flag: &str, names: Option<&Vec<String>>) -> Result<Option<[String; 3]>, Failure> {
    names
        .map(|v| {
            <[String; 3]>::try_from(v.clone())
                .map_err(|v| Failure::usage(format!("--{flag} takes three names, found {}", v.len())))
        })
        .transpose()
}

fn start_values(args: &CalibrateArgs) -> Result<Vec<(String, f64)>, Failure> {
    args.start_values
        .iter()
        .map(|s| {
            let parsed =
                s.split_once('=').and_then(|(k, v)| Some((k.trim().to_owned(), v.trim().parse::<f64>().ok()?)));
            parsed.ok_or_else(|| Failure::usage(format!("--start takes KEY=VALUE (e.g. base_ry=180), found `{s}`")))
        })
        .collect()
}

/// The spec of `--spec` scored with the nominal and the fitted device ([`Spec::compare_calibration`]).
fn compare_spec(path: &Path, calibration: &Calibration) -> Result<CalibrationComparison, Failure> {
    let spec = Spec::from_file(path).map_err(Failure::from)?;
    let start = calibration.start();
    let fitted = calibration.fitted_device(&format!("{}-fitted", start.name()))?;
    let report = &calibration.report;
    let keys = start.model().geometry();
    let geometry = |value: fn(&ParameterReport) -> f64| -> BTreeMap<String, f64> {
        keys.iter().filter_map(|k| report.parameter(k)).map(|p| (p.key.clone(), value(p))).collect()
    };
    let fitted_keys =
        keys.iter().filter(|k| report.parameter(k).is_some_and(|p| p.fitted)).map(|k| (*k).to_owned()).collect();
    spec.compare_calibration((start.device(), geometry(|p| p.start)), (fitted, geometry(|p| p.value)), fitted_keys)
        .map_err(Failure::from)
}

fn spec_table(c: &CalibrationComparison) -> String {
    use std::fmt::Write as _;
    let mut out = format!("\nspec {}: nominal vs fitted device\n", c.file);
    let _ = writeln!(
        out,
        "{:<8} {:>12} {:>12} {:>8}  optimal CG position (mm)",
        "device", "μ_v placed", "μ_v optimal", "reach"
    );
    for (label, r) in [("nominal", &c.nominal), ("fitted", &c.fitted)] {
        let r = &r.score;
        let placed = r.mu_v_at_placement.map_or_else(|| "-".to_owned(), |m| format!("{m:.4}"));
        let [x, y, z] = r.optimised_position_mm;
        let _ = writeln!(
            out,
            "{label:<8} {placed:>12} {:>12.4} {:>8.3}  [{x:.1}, {y:.1}, {z:.1}]",
            r.optimised_mu_v, r.optimised_reachable_fraction
        );
    }
    let geometry = |r: &ScoredGeometry| {
        c.fitted_geometry
            .iter()
            .map(|k| format!("{k} = {:.3}", r.geometry.get(k).copied().unwrap_or(f64::NAN)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if !c.fitted_geometry.is_empty() {
        let _ =
            writeln!(out, "  nominal geometry: {}\n  fitted geometry:  {}", geometry(&c.nominal), geometry(&c.fitted));
    }
    out
}

/// The residual figure of `--figure`: the residual distance at every sample position, before and after.
fn residual_figure(path: &Path, recording: &Recording, calibration: &Calibration) -> Result<(), Failure> {
    let r = &calibration.report;
    let summary = |s: &muplace_calibrate::ResidualSummary| format!("RMS {:.4} mm, max {:.4} mm", s.rms_mm, s.max_mm);
    let figure = muplace_viz::ResidualFigure::before_after(
        format!("{}: residual |model − measured| over the workspace, {} samples", r.recording, r.samples),
        recording.positions.clone(),
        (
            format!("before: the starting model `{}` ({})", r.start_model, summary(&r.before)),
            calibration.solution.residuals_before.clone(),
        ),
        (
            format!("after: the fitted {} model, {} parameters ({})", r.family, r.fitted.len(), summary(&r.after)),
            calibration.solution.residuals_after.clone(),
        ),
    );
    muplace_viz::render_residual_png(path, &figure).map_err(Failure::internal)?;
    Ok(())
}

#[derive(Debug, Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    report: &'a muplace_calibrate::CalibrationReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    spec: Option<&'a CalibrationComparison>,
}

/// Run `muplace calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<(), Failure> {
    let family = args.family.as_str();
    let start = Start::builtin(family, args.model.as_deref())?;
    if args.elbow_relative && !start.model().elbow_relative_recordings() {
        return Err(Failure::usage(format!(
            "--elbow-relative converts a third joint recorded relative to the second (θ3 = θ2 + elbow); the \
             {family} family's recorded joints are not of that kind: leave the flag out"
        )));
    }
    if !(args.max_skipped.is_finite() && (0.0..=100.0).contains(&args.max_skipped)) {
        return Err(Failure::usage(format!(
            "--max-skipped must be a percentage in [0, 100], found {}",
            args.max_skipped
        )));
    }
    let read = ReadOptions {
        joint_columns: three("joint-columns", args.joint_columns.as_ref())?,
        position_columns: three("position-columns", args.position_columns.as_ref())?,
        angle_unit: args.angle_unit.map(|u| match u {
            AngleFlag::Deg => AngleUnit::Deg,
            AngleFlag::Rad => AngleUnit::Rad,
        }),
        length_unit: args.length_unit.map(|u| match u {
            LengthFlag::Mm => LengthUnit::Mm,
            LengthFlag::M => LengthUnit::M,
        }),
        max_skipped_share: args.max_skipped / 100.0,
        topic: args.topic.clone(),
        joint_state_topic: args.joint_state_topic.clone(),
        pose_topic: args.pose_topic.clone(),
        elbow_relative: args.elbow_relative,
    };
    super::figures::check_target(args.figure.as_deref())?;
    super::figures::check_target(args.out.as_deref())?;
    let recording = Recording::read(&args.recording, &read)?;
    let options = CalibrationOptions {
        fit: args.fit.clone(),
        start_values: start_values(args)?,
        solver: SolverOptions { huber_mm: args.huber, max_iterations: args.max_iterations, ..SolverOptions::default() },
    };
    let calibration = muplace_calibrate::calibrate(&start, &recording, &options)?;
    if let Some(out) = &args.out {
        let name = args.name.clone().unwrap_or_else(|| format!("{}-fitted", start.name()));
        output::write_atomic(out, calibration.catalogue_entry(&name).as_bytes())?;
    }
    if let Some(figure) = &args.figure {
        residual_figure(figure, &recording, &calibration)?;
    }
    let comparison = args.spec.as_deref().map(|path| compare_spec(path, &calibration)).transpose()?;
    if args.json {
        output::print_json(&Output { report: &calibration.report, spec: comparison.as_ref() })
    } else {
        print!("{}", calibration.report.table());
        if let Some(c) = &comparison {
            print!("{}", spec_table(c));
        }
        if let Some(out) = &args.out {
            println!("\nwrote the fitted device's catalogue entry to {}", out.display());
        }
        if let Some(figure) = &args.figure {
            println!("wrote the residual figure to {}", figure.display());
        }
        Ok(())
    }
}
