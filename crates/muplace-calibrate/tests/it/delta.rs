//! The delta family: synthetic recordings of a libnifalcon-geometry device made by libnifalcon's own inverse
//! kinematics (muplace-testkit's transcription, for any geometry; no muplace code), with a base pose, motor
//! offsets and seeded Gaussian noise.

use muplace_calibrate::{
    Calibration, CalibrationError, CalibrationOptions, Recording, SolverOptions, Start, calibrate,
};
use muplace_testkit::delta::{FALCON, Geometry, libnifalcon_ik_with};
use nalgebra::{Rotation3, Vector3};

use crate::common::{keys, ok, rank_keys};
use crate::synthetic::Noise;

/// The true parameters of a synthetic delta, interface units (mm, degrees).
#[derive(Debug, Clone, Copy)]
pub struct DeltaTruth {
    pub geometry: Geometry,
    pub base: [f64; 3],
    /// Base rotation about x, y, z, degrees: p = Rx·Ry·Rz·p_dev + base.
    pub rotation_deg: [f64; 3],
    pub offsets_deg: [f64; 3],
    pub scales: [f64; 3],
}

impl DeltaTruth {
    /// A Falcon whose thigh, shin, offsets, hips and leg angles differ from libnifalcon's numbers by up to a
    /// millimetre or half a degree, on a tilted and shifted base, with motor offsets.
    pub fn unit() -> Self {
        Self {
            geometry: Geometry { a: 60.8, b: 101.9, d: 11.7, r: 40.6, s: -22.7, phi: [105.4, -15.3, -134.8], ..FALCON },
            base: [3.0, -2.0, 1.5],
            rotation_deg: [0.8, -0.6, 0.0],
            offsets_deg: [0.5, -0.7, 0.4],
            scales: [1.0; 3],
        }
    }

    pub fn value(&self, key: &str) -> f64 {
        let g = &self.geometry;
        match key {
            "a" => g.a,
            "b" => g.b,
            "c" => g.c,
            "d" => g.d,
            "e" => g.e,
            "f" => g.f,
            "r" => g.r,
            "s" => g.s,
            "phi1" => g.phi[0],
            "phi2" => g.phi[1],
            "phi3" => g.phi[2],
            "base_x" => self.base[0],
            "base_y" => self.base[1],
            "base_z" => self.base[2],
            "base_rx" => self.rotation_deg[0],
            "base_ry" => self.rotation_deg[1],
            "base_rz" => self.rotation_deg[2],
            "theta1_offset" => self.offsets_deg[0],
            "theta2_offset" => self.offsets_deg[1],
            "theta3_offset" => self.offsets_deg[2],
            "theta1_scale" => self.scales[0],
            "theta2_scale" => self.scales[1],
            "theta3_scale" => self.scales[2],
            _ => f64::NAN,
        }
    }

    /// The recording frame's point of a device-frame point.
    fn in_recording_frame(&self, p: [f64; 3]) -> [f64; 3] {
        let [rx, ry, rz] = self.rotation_deg.map(f64::to_radians);
        let rotation = Rotation3::from_axis_angle(&Vector3::x_axis(), rx)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), ry)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), rz);
        let q = rotation * Vector3::from(p) + Vector3::from(self.base);
        [q.x, q.y, q.z]
    }
}

/// A recording of `truth` at `n` effector positions drawn in the Falcon's workspace (x, y in ±30 mm, z in
/// 100 … 150 mm, motor angles in −15° … 80°), with noise of `sigma` mm per coordinate: (recorded motor angles
/// in radians, measured positions in mm).
pub fn delta_record(truth: &DeltaTruth, n: usize, sigma: f64, seed: u64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut places = Noise::new(seed);
    let mut noise = Noise::new(seed ^ 0x5eed);
    let (mut joints, mut positions) = (Vec::with_capacity(n), Vec::with_capacity(n));
    while joints.len() < n {
        let p = [-30.0 + 60.0 * places.uniform(), -30.0 + 60.0 * places.uniform(), 100.0 + 50.0 * places.uniform()];
        let Some(theta) = libnifalcon_ik_with(&truth.geometry, p) else { continue };
        if theta.iter().any(|t| !(-15.0..=80.0).contains(t)) {
            continue;
        }
        let recorded: [f64; 3] =
            std::array::from_fn(|i| ((theta[i] - truth.offsets_deg[i]) / truth.scales[i]).to_radians());
        let m = truth.in_recording_frame(p);
        joints.push(recorded);
        positions.push([m[0] + sigma * noise.normal(), m[1] + sigma * noise.normal(), m[2] + sigma * noise.normal()]);
    }
    (joints, positions)
}

fn falcon() -> Start {
    Start::builtin("delta", None).unwrap_or_else(|e| panic!("{e}"))
}

fn fit(
    truth: &DeltaTruth,
    n: usize,
    sigma: f64,
    seed: u64,
    options: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    let (q, p) = delta_record(truth, n, sigma, seed);
    let recording = Recording::from_rows("synthetic-falcon", q, p, 0.0)?;
    calibrate(&falcon(), &recording, options)
}

#[test]
fn noise_free_default_fit_is_exact() {
    let truth = DeltaTruth::unit();
    let calibration = ok(fit(&truth, 3000, 0.0, 31, &CalibrationOptions::default()));
    let report = &calibration.report;
    assert_eq!(report.fitted.len(), 16);
    for p in &report.parameters {
        assert!((p.value - truth.value(&p.key)).abs() < 1e-9, "{}: {} vs {}", p.key, p.value, truth.value(&p.key));
    }
    assert!(report.after.max_mm < 1e-9, "{:?}", report.after);
    assert!(report.before.rms_mm > 1.0, "{:?}", report.before);
}

#[test]
fn noise_free_fit_with_encoder_gains_is_exact() {
    let truth = DeltaTruth { scales: [1.01, 0.985, 1.02], ..DeltaTruth::unit() };
    let options = CalibrationOptions {
        fit: Some(
            ["a", "b", "d", "r", "s", "legs", "base_offset", "base_rx", "base_ry", "offsets", "scales"]
                .map(str::to_owned)
                .to_vec(),
        ),
        ..Default::default()
    };
    let report = ok(fit(&truth, 1500, 0.0, 32, &options)).report;
    assert_eq!(report.fitted.len(), 19);
    for p in report.parameters.iter().filter(|p| p.fitted) {
        assert!((p.value - truth.value(&p.key)).abs() < 1e-9, "{}: {} vs {}", p.key, p.value, truth.value(&p.key));
    }
}

#[test]
fn noisy_fit_recovers_every_parameter_within_three_standard_errors() {
    let truth = DeltaTruth::unit();
    for seed in [33, 34, 35] {
        let report = ok(fit(&truth, 600, 0.2, seed, &CalibrationOptions::default())).report;
        assert!((report.sigma_mm / 0.2 - 1.0).abs() < 0.1, "σ = {}", report.sigma_mm);
        for p in report.parameters.iter().filter(|p| p.fitted) {
            let se = p.std_error.unwrap_or(0.0);
            assert!(se > 0.0, "{}", p.key);
            let z = (p.value - truth.value(&p.key)) / se;
            assert!(z.abs() < 3.0, "seed {seed}, {}: {} vs {} (SE {se}, z = {z})", p.key, p.value, truth.value(&p.key));
        }
    }
}

/// The standard errors match the spread of the estimates over repeated noisy recordings of the same motion
/// (the PHANToM test's reasoning for 200 repeats: with 50 the sample deviation itself scatters by 10 %, and a
/// 20 % band would fail one of the 16 parameters by chance in most runs).
#[test]
fn standard_errors_match_the_spread_over_repeats() {
    let truth = DeltaTruth::unit();
    let (joints, exact) = delta_record(&truth, 300, 0.0, 36);
    let start = falcon();
    let repeats = 200;
    let mut estimates: Vec<Vec<f64>> = Vec::new();
    let mut errors: Vec<Vec<f64>> = Vec::new();
    for r in 0..repeats {
        let mut noise = Noise::new(2000 + r);
        let positions: Vec<[f64; 3]> = exact.iter().map(|p| p.map(|v| v + 0.2 * noise.normal())).collect();
        let recording =
            Recording::from_rows("repeat", joints.clone(), positions, 0.0).unwrap_or_else(|e| panic!("{e}"));
        let report = ok(calibrate(&start, &recording, &CalibrationOptions::default())).report;
        let fitted: Vec<_> = report.parameters.iter().filter(|p| p.fitted).collect();
        estimates.push(fitted.iter().map(|p| p.value).collect());
        errors.push(fitted.iter().map(|p| p.std_error.unwrap_or(f64::NAN)).collect());
    }
    for j in 0..estimates[0].len() {
        let mean = estimates.iter().map(|e| e[j]).sum::<f64>() / repeats as f64;
        let spread = (estimates.iter().map(|e| (e[j] - mean).powi(2)).sum::<f64>() / (repeats as f64 - 1.0)).sqrt();
        let reported = errors.iter().map(|e| e[j]).sum::<f64>() / repeats as f64;
        let ratio = reported / spread;
        assert!((ratio - 1.0).abs() < 0.2, "parameter {j}: reported SE {reported:.3e}, spread {spread:.3e}");
    }
}

#[test]
fn parameters_that_act_alike_are_named() {
    let truth = DeltaTruth::unit();
    // Only r − c enters the loop closure.
    let (message, groups) = rank_keys(fit(&truth, 300, 0.1, 37, &keys(&["a", "b", "r", "c"])));
    assert_eq!(groups, vec![vec!["c".to_owned(), "r".to_owned()]], "{message}");
    assert!(message.contains("act alike") && message.contains("--fit"), "{message}");
    // Only d + e.
    let (message, groups) = rank_keys(fit(&truth, 300, 0.1, 37, &keys(&["a", "d", "e"])));
    assert_eq!(groups, vec![vec!["d".to_owned(), "e".to_owned()]], "{message}");
    // A base turn about the axis of symmetry is a common turn of the three legs.
    let (message, groups) = rank_keys(fit(&truth, 300, 0.1, 37, &keys(&["a", "legs", "base_rz"])));
    assert_eq!(groups, vec![["base_rz", "phi1", "phi2", "phi3"].map(str::to_owned).to_vec()], "{message}");
}

#[test]
fn too_few_samples_and_a_runaway_fit_are_errors() {
    let truth = DeltaTruth::unit();
    match fit(&truth, 5, 0.0, 38, &CalibrationOptions::default()) {
        Err(e @ CalibrationError::TooFewSamples { samples: 5, parameters: 16, .. }) => {
            assert!(e.to_string().contains("at least 6 samples"), "{e}");
        }
        other => panic!("expected TooFewSamples, got {:?}", other.map(|c| c.report)),
    }
    let options =
        CalibrationOptions { solver: SolverOptions { max_iterations: 1, ..Default::default() }, ..Default::default() };
    match fit(&truth, 200, 0.1, 39, &options) {
        Err(e @ CalibrationError::Diverged { iterations: 1, .. }) => {
            assert!(e.to_string().contains("did not converge"), "{e}");
        }
        other => panic!("expected Diverged, got {:?}", other.map(|c| c.report)),
    }
}

#[test]
fn motor_angles_where_the_legs_do_not_close_are_named() {
    let truth = DeltaTruth::unit();
    let (mut q, p) = delta_record(&truth, 100, 0.0, 40);
    // Leg 1's thigh turned up and back to 130° while the others stay at 35°: no effector position closes all legs.
    q[17] = [130f64.to_radians(), 35f64.to_radians(), 35f64.to_radians()];
    let recording = Recording::from_rows("broken", q, p, 0.0).unwrap_or_else(|e| panic!("{e}"));
    let message = calibrate(&falcon(), &recording, &CalibrationOptions::default())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(message.contains("sample 17") && message.contains("delta"), "{message}");
}

#[test]
fn the_catalogue_entry_is_a_valid_delta_device() {
    let truth = DeltaTruth::unit();
    let calibration = ok(fit(&truth, 500, 0.1, 41, &CalibrationOptions::default()));
    let entry = calibration.catalogue_entry("my-falcon");
    let parsed =
        muplace_core::CatalogueEntry::parse("my-falcon.toml", &entry).unwrap_or_else(|e| panic!("{e}\n{entry}"));
    assert_eq!((parsed.name.as_str(), parsed.family.as_str()), ("my-falcon", "delta"));
    let params: muplace_core::DeltaParams = parsed.parameters_as().unwrap_or_else(|e| panic!("{e}\n{entry}"));
    let value = |k: &str| calibration.report.parameter(k).map_or(f64::NAN, |p| p.value);
    assert!((params.a - value("a")).abs() < 1e-12 && (params.phi[2] - value("phi3")).abs() < 1e-12, "{entry}");
    assert_eq!((params.c, params.e, params.f, params.theta), (FALCON.c, FALCON.e, FALCON.f, [-20.0, 85.0]));
    assert!(entry.contains("fitted from synthetic-falcon, 500 samples, RMS"), "{entry}");
    assert!(entry.contains("# theta2_offset = ") && entry.contains("c, e, f: not fitted"), "{entry}");
    assert_eq!(parsed.sources.len(), 2);
    let device = muplace_core::DeltaDevice::new("my-falcon", params).unwrap_or_else(|e| panic!("{e}"));
    let fitted = calibration.fitted_device("my-falcon").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((fitted.family(), fitted.name()), ("delta", "my-falcon"));
    assert_eq!(muplace_core::Device::parameters(&device), fitted.parameters());
}
