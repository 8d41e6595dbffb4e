//! The PHANToM family: recovery of known parameters, standard errors, rank deficiency, Huber, bad input.

use muplace_calibrate::{
    Calibration, CalibrationError, CalibrationOptions, Recording, SolverOptions, Start, calibrate,
};

use crate::common::{keys, ok, rank_keys};
use crate::synthetic::{Noise, Truth, joints, record};

fn fit(
    truth: &Truth,
    n: usize,
    sigma: f64,
    seed: u64,
    options: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    let (q, p) = record(truth, &joints(n, seed), sigma, seed);
    let recording = Recording::from_rows("synthetic", q, p, 0.0)?;
    calibrate(&Start::builtin("phantom", None)?, &recording, options)
}

#[test]
fn noise_free_default_fit_is_exact() {
    // The default selection: links, base offset, base_rx, base_rz, the three joint offsets (10 parameters),
    // over 5000 samples (three QR blocks), starting from the paper's Omni (129, 133 mm).
    let truth = Truth::touch();
    let calibration = ok(fit(&truth, 5000, 0.0, 1, &CalibrationOptions::default()));
    let report = &calibration.report;
    assert_eq!(report.fitted.len(), 10);
    for p in &report.parameters {
        assert!((p.value - truth.value(&p.key)).abs() < 1e-9, "{}: {} vs {}", p.key, p.value, truth.value(&p.key));
    }
    assert!(report.after.max_mm < 1e-9, "{:?}", report.after);
    // The Omni's links are 5 mm off the Touch's: the starting model's residuals show it.
    assert!(report.before.rms_mm > 1.0);
}

#[test]
fn noise_free_fit_with_encoder_scales_is_exact() {
    let mut truth = Truth::touch();
    truth.scales = [1.01, 0.985, 1.02];
    let options = keys(&["links", "base_offset", "base_rx", "base_rz", "offsets", "scales"]);
    let report = ok(fit(&truth, 800, 0.0, 2, &options)).report;
    assert_eq!(report.fitted.len(), 13);
    for p in report.parameters.iter().filter(|p| p.fitted) {
        assert!((p.value - truth.value(&p.key)).abs() < 1e-9, "{}: {} vs {}", p.key, p.value, truth.value(&p.key));
    }
}

#[test]
fn noisy_fit_recovers_every_parameter_within_three_standard_errors() {
    let truth = Truth::touch();
    for seed in [3, 4, 5] {
        let report = ok(fit(&truth, 400, 0.3, seed, &CalibrationOptions::default())).report;
        // σ estimated from the residuals matches the noise put in.
        assert!((report.sigma_mm / 0.3 - 1.0).abs() < 0.1, "σ = {}", report.sigma_mm);
        for p in report.parameters.iter().filter(|p| p.fitted) {
            let se = p.std_error.unwrap_or(0.0);
            assert!(se > 0.0, "{}", p.key);
            let z = (p.value - truth.value(&p.key)) / se;
            assert!(z.abs() < 3.0, "seed {seed}, {}: {} vs {} (SE {se}, z = {z})", p.key, p.value, truth.value(&p.key));
        }
    }
}

/// The standard errors match the spread of the estimates over repeated noisy recordings. With R repeats the
/// sample standard deviation itself scatters by about 1/√(2R) (10 % at 50), so a 20 % band at 50 repeats
/// would fail one parameter in twenty by chance; 200 repeats (5 % scatter) make the 20 % band a 4σ test.
#[test]
fn standard_errors_match_the_spread_over_repeats() {
    let truth = Truth::touch();
    let joints = joints(250, 7);
    let repeats = 200;
    let start = Start::builtin("phantom", None).unwrap_or_else(|e| panic!("{e}"));
    let mut estimates: Vec<Vec<f64>> = Vec::new();
    let mut errors: Vec<Vec<f64>> = Vec::new();
    for r in 0..repeats {
        let (q, p) = record(&truth, &joints, 0.25, 1000 + r);
        let recording = Recording::from_rows("repeat", q, p, 0.0).unwrap_or_else(|e| panic!("{e}"));
        let report = ok(calibrate(&start, &recording, &CalibrationOptions::default())).report;
        let fitted: Vec<_> = report.parameters.iter().filter(|p| p.fitted).collect();
        estimates.push(fitted.iter().map(|p| p.value).collect());
        errors.push(fitted.iter().map(|p| p.std_error.unwrap_or(f64::NAN)).collect());
    }
    let k = estimates[0].len();
    for j in 0..k {
        let mean = estimates.iter().map(|e| e[j]).sum::<f64>() / repeats as f64;
        let spread = (estimates.iter().map(|e| (e[j] - mean).powi(2)).sum::<f64>() / (repeats as f64 - 1.0)).sqrt();
        let reported = errors.iter().map(|e| e[j]).sum::<f64>() / repeats as f64;
        let ratio = reported / spread;
        assert!((ratio - 1.0).abs() < 0.2, "parameter {j}: reported SE {reported:.3e}, spread {spread:.3e}");
    }
}

#[test]
fn a_joint_offset_and_the_base_yaw_cannot_be_told_apart() {
    let truth = Truth::touch();
    let (message, groups) = rank_keys(fit(&truth, 300, 0.1, 8, &keys(&["l1", "l2", "theta1_offset", "base_ry"])));
    assert_eq!(groups, vec![vec!["base_ry".to_owned(), "theta1_offset".to_owned()]], "{message}");
    assert!(message.contains("act alike") && message.contains("--fit"), "{message}");
    // `all` has the same pair and nothing else.
    let (message, groups) = rank_keys(fit(&truth, 300, 0.1, 8, &keys(&["all"])));
    assert_eq!(groups.len(), 1, "{message}");
    let mut group = groups[0].clone();
    group.sort();
    assert_eq!(group, vec!["base_ry".to_owned(), "theta1_offset".to_owned()], "{message}");
}

#[test]
fn pitch_offsets_and_a_base_tilt_alike_when_the_yaw_never_moves() {
    // With θ1 fixed at 0 the arm stays in the y–z plane, where a tilt about x adds the same angle to θ2 and θ3.
    let truth = Truth { rotation_deg: [0.0; 3], ..Truth::touch() };
    let mut q: Vec<[f64; 3]> = joints(300, 9);
    for row in &mut q {
        row[0] = 0.0;
    }
    let (q, p) = record(&truth, &q, 0.0, 9);
    let recording = Recording::from_rows("planar", q, p, 0.0).unwrap_or_else(|e| panic!("{e}"));
    let start = Start::builtin("phantom", None).unwrap_or_else(|e| panic!("{e}"));
    let (message, groups) =
        rank_keys(calibrate(&start, &recording, &keys(&["l1", "l2", "theta2_offset", "theta3_offset", "base_rx"])));
    assert_eq!(groups.len(), 1, "{message}");
    let mut group = groups[0].clone();
    group.sort();
    assert_eq!(group, ["base_rx", "theta2_offset", "theta3_offset"].map(str::to_owned), "{message}");
    // A parameter with no effect at all (θ1's gain when θ1 is always 0) is named too.
    let (message, groups) = rank_keys(calibrate(&start, &recording, &keys(&["l1", "theta1_scale"])));
    assert_eq!(groups, vec![vec!["theta1_scale".to_owned()]], "{message}");
}

#[test]
fn huber_loss_resists_tracker_outliers() {
    let truth = Truth::touch();
    let (q, mut p) = record(&truth, &joints(600, 10), 0.2, 10);
    let mut noise = Noise::new(99);
    for row in p.iter_mut().step_by(20) {
        for v in row.iter_mut() {
            *v += 25.0 * (noise.uniform() - 0.5).signum();
        }
    }
    let recording = Recording::from_rows("outliers", q, p, 0.0).unwrap_or_else(|e| panic!("{e}"));
    let start = Start::builtin("phantom", None).unwrap_or_else(|e| panic!("{e}"));
    let plain = ok(calibrate(&start, &recording, &CalibrationOptions::default())).report;
    let robust_options = CalibrationOptions {
        solver: SolverOptions { huber_mm: Some(1.0), ..Default::default() },
        ..Default::default()
    };
    let robust = ok(calibrate(&start, &recording, &robust_options)).report;
    assert_eq!(robust.loss, "huber");
    let err = |r: &muplace_calibrate::CalibrationReport, k: &str| {
        (r.parameter(k).map_or(f64::NAN, |p| p.value) - truth.value(k)).abs()
    };
    let plain_error = err(&plain, "l1") + err(&plain, "l2");
    let robust_error = err(&robust, "l1") + err(&robust, "l2");
    assert!(robust_error < 0.25 * plain_error, "Huber {robust_error} vs least squares {plain_error}");
    assert!(robust_error < 0.2, "{robust_error}");
}

#[test]
fn too_few_samples_are_refused() {
    let truth = Truth::touch();
    match fit(&truth, 3, 0.0, 11, &CalibrationOptions::default()) {
        Err(e @ CalibrationError::TooFewSamples { samples: 3, parameters: 10, .. }) => {
            assert!(e.to_string().contains("at least 4 samples"), "{e}");
        }
        other => panic!("expected TooFewSamples, got {:?}", other.map(|c| c.report)),
    }
}

#[test]
fn a_fit_that_runs_out_of_iterations_is_an_error_not_a_result() {
    let truth = Truth::touch();
    let options = CalibrationOptions {
        solver: SolverOptions { max_iterations: 1, ..Default::default() },
        ..CalibrationOptions::default()
    };
    match fit(&truth, 200, 0.1, 12, &options) {
        Err(e @ CalibrationError::Diverged { iterations: 1, .. }) => {
            assert!(e.to_string().contains("did not converge"), "{e}");
            assert!(e.is_input_error());
        }
        other => panic!("expected Diverged, got {:?}", other.map(|c| c.report)),
    }
}

#[test]
fn recordings_in_metres_read_as_millimetres_fit_but_are_flagged() {
    // Positions a thousand times too small fit a tiny PHANToM exactly; the report must say that the links moved
    // implausibly far from the starting model's.
    let truth = Truth { rotation_deg: [0.0; 3], offsets_deg: [0.0; 3], base: [0.0; 3], ..Truth::touch() };
    let (q, p) = record(&truth, &joints(200, 13), 0.0, 13);
    let p: Vec<[f64; 3]> = p.iter().map(|r| r.map(|v| v / 1000.0)).collect();
    let recording = Recording::from_rows("metres", q, p, 0.0).unwrap_or_else(|e| panic!("{e}"));
    let start = Start::builtin("phantom", None).unwrap_or_else(|e| panic!("{e}"));
    let report = ok(calibrate(&start, &recording, &keys(&["links"]))).report;
    assert!((report.parameter("l1").map_or(0.0, |p| p.value) - 0.134).abs() < 1e-9);
    assert!(report.warnings.iter().any(|w| w.contains("`l1`") && w.contains("metres")), "{:?}", report.warnings);
    assert!(report.table().contains("warning"), "{}", report.table());
}

#[test]
fn unknown_keys_are_listed() {
    let truth = Truth::touch();
    let Err(e) = fit(&truth, 50, 0.0, 14, &keys(&["l1", "l3"])) else { panic!("l3 accepted") };
    let message = e.to_string();
    assert!(message.contains("`l3`") && message.contains("theta2_offset") && message.contains("offsets"), "{message}");
}

#[test]
fn start_values_set_the_starting_point() {
    // A device turned half round about its vertical: from base_ry = 175° the fit finds 180°.
    let truth = Truth { rotation_deg: [0.0, 180.0, 0.0], offsets_deg: [0.0; 3], ..Truth::touch() };
    let options = CalibrationOptions {
        start_values: vec![("base_ry".to_owned(), 175.0)],
        ..keys(&["links", "base_offset", "base_rotation"])
    };
    let report = ok(fit(&truth, 300, 0.0, 15, &options)).report;
    let ry = report.parameter("base_ry").map_or(f64::NAN, |p| p.value);
    assert!((ry - 180.0).abs() < 1e-9, "{ry}");
}

#[test]
fn the_catalogue_entry_carries_the_fit_and_its_source() {
    let truth = Truth::touch();
    let calibration = ok(fit(&truth, 400, 0.2, 16, &CalibrationOptions::default()));
    let entry = calibration.catalogue_entry("my-touch");
    let table: toml::Table = toml::from_str(&entry).unwrap_or_else(|e| panic!("{e}\n{entry}"));
    assert_eq!(table.get("family").and_then(toml::Value::as_str), Some("phantom"));
    let params = table.get("parameters").and_then(toml::Value::as_table).unwrap_or_else(|| panic!("{entry}"));
    let l1 = params.get("l1").and_then(toml::Value::as_float).unwrap_or(f64::NAN);
    assert!((l1 - calibration.report.parameter("l1").map_or(0.0, |p| p.value)).abs() < 1e-12);
    let keys: Vec<&str> = params.keys().map(String::as_str).collect();
    assert_eq!(keys, ["l1", "l2", "theta1", "theta2", "theta3_max", "theta3_min"]);
    let sources = table.get("sources").and_then(toml::Value::as_array).map_or(0, Vec::len);
    assert_eq!(sources, 2);
    assert!(entry.contains("fitted from synthetic, 400 samples, RMS"), "{entry}");
    assert!(entry.contains("# theta2_offset = "), "{entry}");
    // The fitted device is a valid device of the family with the fitted links.
    let device = calibration.fitted_device("my-touch").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((device.family(), device.name()), ("phantom", "my-touch"));
    let l2 = match device.parameters().get("l2") {
        Some(muplace_core::ParameterValue::Number(l2)) => *l2,
        _ => f64::NAN,
    };
    assert!((l2 - calibration.report.parameter("l2").map_or(0.0, |p| p.value)).abs() < 1e-12);
    // The limits are the starting model's.
    let omni = muplace_core::catalogue_device("phantom-omni").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(device.parameters().get("theta3_max"), omni.parameters().get("theta3_max"));
}
