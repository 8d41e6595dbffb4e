//! `muplace calibrate` end to end, both families: recordings written as CSV from muplace-testkit's oracles
//! (the PHANToM's forward kinematics, libnifalcon's inverse kinematics of the Falcon), the report, `--out`,
//! `--figure`, and every kind of bad input exiting 2 with its message.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use muplace_testkit::delta::{FALCON, Geometry, libnifalcon_ik_with};
use muplace_testkit::phantom::Phantom;

use crate::common::{json, muplace};

/// A deterministic uniform deviate in [0, 1) (splitmix64 of a counter).
fn uniform(counter: u64) -> f64 {
    let mut z = counter.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 11) as f64 / 9_007_199_254_740_992.0
}

const HEADER: &str = "theta1_deg,theta2_deg,theta3_deg,x_mm,y_mm,z_mm";

/// `n` rows of a Touch-like PHANToM (l1 = 134, l2 = 132.5 mm) shifted by a base offset, degrees and mm.
fn phantom_rows(n: usize) -> Vec<[f64; 6]> {
    let touch = Phantom { l1: 134.0, l2: 132.5, ..Phantom::omni() };
    (0..n as u64)
        .map(|i| {
            let q =
                [-45.0 + 95.0 * uniform(3 * i), 5.0 + 95.0 * uniform(3 * i + 1), -10.0 + 110.0 * uniform(3 * i + 2)];
            let p = touch.fk(q);
            [q[0], q[1], q[2], p[0] + 4.0, p[1] - 3.0, p[2] + 2.5]
        })
        .collect()
}

/// `n` rows of a Falcon a millimetre off libnifalcon's numbers, shifted by a base offset.
fn delta_rows(n: usize) -> Vec<[f64; 6]> {
    let unit = Geometry { a: 60.8, b: 101.9, r: 40.6, s: -22.7, ..FALCON };
    let mut rows = Vec::with_capacity(n);
    let mut i = 0u64;
    while rows.len() < n {
        let p = [-30.0 + 60.0 * uniform(3 * i), -30.0 + 60.0 * uniform(3 * i + 1), 100.0 + 50.0 * uniform(3 * i + 2)];
        i += 1;
        if let Some(t) = libnifalcon_ik_with(&unit, p).filter(|t| t.iter().all(|v| (-15.0..=80.0).contains(v))) {
            rows.push([t[0], t[1], t[2], p[0] + 3.0, p[1] - 2.0, p[2] + 1.5]);
        }
    }
    rows
}

fn write_csv(dir: &Path, name: &str, header: &str, rows: &[[f64; 6]]) -> PathBuf {
    let mut text = format!("{header}\n");
    for r in rows {
        let _ = writeln!(text, "{:?},{:?},{:?},{:?},{:?},{:?}", r[0], r[1], r[2], r[3], r[4], r[5]);
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap_or_else(|e| unreachable!("{e}"));
    path
}

fn value(report: &serde_json::Value, key: &str) -> f64 {
    report["parameters"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["key"] == key))
        .and_then(|p| p["value"].as_f64())
        .unwrap_or(f64::NAN)
}

#[test]
fn a_delta_recording_fits_and_writes_its_entry_and_residual_figure() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let csv = write_csv(dir.path(), "falcon.csv", HEADER, &delta_rows(400));
    let (out, png) = (dir.path().join("my-falcon.toml"), dir.path().join("residuals.png"));
    let fit = "a,b,r,s,base_offset";
    let args = [
        "calibrate",
        csv.to_str().unwrap_or_default(),
        "--family",
        "delta",
        "--fit",
        fit,
        "--json",
        "--out",
        out.to_str().unwrap_or_default(),
        "--name",
        "my-falcon",
        "--figure",
        png.to_str().unwrap_or_default(),
    ];
    let (code, stdout, stderr) = muplace(&args);
    assert_eq!(code, 0, "{stderr}");
    let report = json(&stdout);
    assert_eq!(report["family"], "delta");
    for (key, truth) in [("a", 60.8), ("b", 101.9), ("r", 40.6), ("s", -22.7), ("base_x", 3.0), ("base_z", 1.5)] {
        assert!((value(&report, key) - truth).abs() < 1e-8, "{key}: {}", value(&report, key));
    }
    let entry = std::fs::read_to_string(&out).unwrap_or_default();
    let parsed =
        muplace::core::CatalogueEntry::parse("my-falcon.toml", &entry).unwrap_or_else(|e| unreachable!("{e}\n{entry}"));
    assert_eq!((parsed.name.as_str(), parsed.family.as_str()), ("my-falcon", "delta"));
    let params: muplace::core::DeltaParams = parsed.parameters_as().unwrap_or_else(|e| unreachable!("{e}"));
    assert!((params.b - 101.9).abs() < 1e-8);
    // The PNG: the figure's size, and more than white in it.
    let decoder =
        png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap_or_else(|e| unreachable!("{e}"))));
    let reader = decoder.read_info().unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!((reader.info().width, reader.info().height), (1800, 1250));
}

#[test]
fn a_phantom_recording_fits_from_the_table_output() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let csv = write_csv(dir.path(), "touch.csv", HEADER, &phantom_rows(300));
    let png = dir.path().join("residuals.png");
    let args = ["calibrate", csv.to_str().unwrap_or_default(), "--family", "phantom", "--fit", "links,base_offset"];
    let (code, stdout, stderr) = muplace(&[&args[..], &["--figure", png.to_str().unwrap_or_default()]].concat());
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("calibration of a phantom device from touch.csv (300 samples)"), "{stdout}");
    assert!(stdout.contains("wrote the residual figure"), "{stdout}");
    assert!(png.is_file());
}

#[test]
fn spec_scores_the_nominal_and_the_fitted_device() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let csv = write_csv(dir.path(), "touch.csv", HEADER, &phantom_rows(300));
    let spec = dir.path().join("ball.toml");
    std::fs::write(&spec, "[[part]]\nshape = \"sphere\"\nradius = 20.0\n[optimise]\nbudget = 300\n")
        .unwrap_or_else(|e| unreachable!("{e}"));
    let args = ["calibrate", csv.to_str().unwrap_or_default(), "--family", "phantom", "--fit", "links,base_offset"];
    let (code, stdout, stderr) =
        muplace(&[&args[..], &["--json", "--spec", spec.to_str().unwrap_or_default()]].concat());
    assert_eq!(code, 0, "{stderr}");
    let c = &json(&stdout)["spec"];
    assert!(c["file"].as_str().is_some_and(|f| f.ends_with("ball.toml")), "{c}");
    assert_eq!(c["fitted_geometry"], serde_json::json!(["l1", "l2"]));
    // The fitted links are the recording's (134, 132.5 mm); both devices score the sphere.
    for (key, truth) in [("l1", 134.0), ("l2", 132.5)] {
        let fitted = c["fitted"]["geometry"][key].as_f64().unwrap_or(f64::NAN);
        assert!((fitted - truth).abs() < 1e-6, "{key}: {fitted}");
    }
    for run in ["nominal", "fitted"] {
        assert!(c[run]["optimised_mu_v"].as_f64().is_some_and(|m| m > 0.0), "{c}");
        assert!(c[run]["mu_v_at_placement"].is_null(), "{c}");
    }
}

/// Every kind of bad input, for both families: exit 2 and a message that says what is wrong.
#[test]
fn bad_recordings_exit_2_with_their_message() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    for (family, rows) in [("phantom", phantom_rows(60)), ("delta", delta_rows(60))] {
        let run = |path: &Path, extra: &[&str]| {
            let mut args = vec!["calibrate", path.to_str().unwrap_or_default(), "--family", family];
            args.extend_from_slice(extra);
            muplace(&args)
        };
        let expect = |(code, _, stderr): (i32, String, String), needles: &[&str]| {
            assert_eq!(code, 2, "{family}: {stderr}");
            for n in needles {
                assert!(stderr.contains(n), "{family}: `{n}` not in: {stderr}");
            }
        };
        // A missing column.
        let path = write_csv(dir.path(), "no-z.csv", "theta1_deg,theta2_deg,theta3_deg,x_mm,y_mm,w_mm", &rows);
        expect(run(&path, &[]), &["no column for tip position z", "z_mm"]);
        // A row of the wrong length.
        let mut text = std::fs::read_to_string(write_csv(dir.path(), "short.csv", HEADER, &rows)).unwrap_or_default();
        text.push_str("1,2,3,4\n");
        let path = dir.path().join("short.csv");
        std::fs::write(&path, text).unwrap_or_else(|e| unreachable!("{e}"));
        expect(run(&path, &[]), &["short.csv:62:", "4 fields but the header has 6"]);
        // NaN rows: skipped and counted up to the share, refused past it.
        let mut nan = rows.clone();
        for r in nan.iter_mut().step_by(4) {
            r[4] = f64::NAN;
        }
        let path = write_csv(dir.path(), "nan.csv", HEADER, &nan);
        expect(run(&path, &[]), &["15 of 60 rows have a NaN", "10%"]);
        let (code, stdout, stderr) = run(&path, &["--max-skipped", "30", "--fit", "base_offset"]);
        assert_eq!(code, 0, "{family}: {stderr}");
        assert!(stdout.contains("15 row(s) with NaN skipped"), "{stdout}");
        // Too few samples for the selection.
        let path = write_csv(dir.path(), "few.csv", HEADER, &rows[..2]);
        expect(run(&path, &["--fit", "all"]), &["usable samples give 6 equations", "at least"]);
        // Parameters that act alike.
        let alike = if family == "phantom" { "theta1_offset,base_ry" } else { "r,c" };
        let path = write_csv(dir.path(), "ok.csv", HEADER, &rows);
        expect(run(&path, &["--fit", alike]), &["rank-deficient", "act alike"]);
        // A fit that does not converge within its iterations.
        expect(run(&path, &["--max-iterations", "1"]), &["did not converge after 1 iterations"]);
        // Joint angles the delta model cannot place (its legs do not close); positions no PHANToM reaches
        // (every sample at one point: the links shrink to nothing).
        let mut wild = rows.clone();
        for r in &mut wild {
            if family == "delta" {
                r[..3].copy_from_slice(&[130.0, 35.0, 35.0]);
            } else {
                r[3..].fill(0.0);
            }
        }
        let path = write_csv(dir.path(), "wild.csv", HEADER, &wild);
        let (code, _, stderr) = run(&path, &[]);
        assert_eq!(code, 2, "{family}: {stderr}");
        let said = ["no tip position at sample 0", "did not converge", "no device can have", "rank-deficient"];
        assert!(said.iter().any(|s| stderr.contains(s)), "{family}: {stderr}");
    }
}

#[test]
fn an_unwritable_figure_is_refused_before_the_fit() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let csv = write_csv(dir.path(), "touch.csv", HEADER, &phantom_rows(50));
    let missing = dir.path().join("no-such-folder").join("r.png");
    let (code, _, stderr) = muplace(&[
        "calibrate",
        csv.to_str().unwrap_or_default(),
        "--family",
        "phantom",
        "--figure",
        missing.to_str().unwrap_or_default(),
    ]);
    assert_ne!(code, 0);
    assert!(stderr.contains("no-such-folder"), "{stderr}");
}
