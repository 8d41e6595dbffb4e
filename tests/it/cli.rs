//! The `muplace` binary end to end.

use std::process::Command;

use crate::common::{muplace, report_keys, root};

#[test]
fn options_out_of_range_exit_2_naming_the_flag() {
    for (args, flag, words) in [
        (&["optimise", "--budget", "0"][..], "--budget", "must be a number of evaluations in [1, 10000000], found 0"),
        (&["optimise", "--budget", "20000000"][..], "--budget", "in [1, 10000000], found 20000000"),
        (&["compare", "--budget", "0"][..], "--budget", "in [1, 10000000], found 0"),
        (&["evaluate", "examples/A2.toml", "--resolution", "0"][..], "--resolution", "greater than 0, found 0"),
        (&["map", "--spacing=-1"][..], "--spacing", "greater than 0, found -1"),
        (&["evaluate", "examples/A2.toml", "--index", "speed"][..], "--index", "yoshikawa"),
        (&["evaluate", "examples/A2.toml", "--unreachable", "ignore"][..], "--unreachable", "exclude"),
    ] {
        let (code, _, err) = muplace(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(flag) && err.contains(words), "{args:?}: {err}");
    }
}

#[test]
fn devices_lists_the_omni_with_its_volume() {
    let (code, out, _) = muplace(&["devices"]);
    assert_eq!(code, 0);
    assert!(out.contains("phantom-omni") && out.contains("RW volume"), "{out}");
    let (code, out, _) = muplace(&["devices", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_default();
    let omni = &v["devices"][0];
    assert_eq!(omni["name"], "phantom-omni");
    let volume = omni["rw_volume_mm3"].as_f64().unwrap_or_default();
    assert!(volume > 1.0e7 && volume < 2.0e7, "{volume}");
}

#[test]
fn evaluate_json_has_exactly_the_spec_keys() {
    let (code, out, err) = muplace(&["evaluate", "examples/A2.toml", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_default();
    let keys: Vec<&str> = v.as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
    assert_eq!(keys, report_keys("Evaluation"), "keys in the order of docs/model.md#reports");
    let placement: Vec<&str> =
        v["placement"].as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
    assert_eq!(placement, ["position_mm", "quaternion_wxyz", "rotation_matrix"]);
    // The mount is the placement inverted: A2's cube is centred on the EW origin and not turned, so the device's
    // origin lies at −position in the EW frame.
    let mount: Vec<&str> = v["mount"].as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
    assert_eq!(mount, ["origin_mm", "rotate_xyz_deg"]);
    let numbers = |key: &str| -> Vec<f64> {
        v["mount"][key].as_array().map(|a| a.iter().filter_map(serde_json::Value::as_f64).collect()).unwrap_or_default()
    };
    for (got, want) in
        numbers("origin_mm").iter().zip([10.0, -94.0, -151.0]).chain(numbers("rotate_xyz_deg").iter().zip([0.0; 3]))
    {
        assert!((got - want).abs() < 1e-9, "{}", v["mount"]);
    }
    assert_eq!(numbers("origin_mm").len() + numbers("rotate_xyz_deg").len(), 6);
    let (_, table, _) = muplace(&["evaluate", "examples/A2.toml"]);
    assert!(table.contains("device mount    origin at (10.00, -94.00, -151.00) mm in the EW frame"), "{table}");
    assert_eq!(v["samples"], 125_000);
    assert_eq!(v["histogram"]["edges"].as_array().map(Vec::len), Some(11));
    assert_eq!(v["parts"][0]["name"], "cube");
    // Overrides.
    let (_, out, _) = muplace(&[
        "evaluate",
        "examples/A2.toml",
        "--json",
        "--resolution",
        "5",
        "--unreachable",
        "exclude",
        "--index",
        "yoshikawa",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_default();
    assert_eq!(v["resolution_mm"], 5.0);
    assert_eq!(v["unreachable"], "exclude");
    assert_eq!(v["index"], "yoshikawa");
}

#[test]
fn bad_specs_exit_2_with_file_line_column() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[[part]]\nshape = \"sphere\"\nradius = -3.0\n[placement]\nposition = [0.0, 0.0, 150.0]\n")
        .unwrap_or_else(|e| unreachable!("{e}"));
    let path = bad.to_string_lossy().into_owned();
    let (code, out, err) = muplace(&["evaluate", &path]);
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert!(err.contains("bad.toml:3:10") && err.contains("part[1].radius") && err.contains("greater than 0"), "{err}");
    let (code, _, err) = muplace(&["evaluate", "no-such-spec.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("no such file"), "{err}");
    let (code, _, err) = muplace(&["evaluate", "examples"]);
    assert_eq!(code, 2);
    assert!(err.contains("directory"), "{err}");
    let (code, _, _) = muplace(&["evaluate", "examples/A2.toml", "--resolution", "abc"]);
    assert_eq!(code, 2);
    let (code, _, err) = muplace(&["evaluate", "examples/C.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("needs a placement"), "{err}");
}

#[test]
fn optimise_without_arguments_runs_the_built_in_shoulder() {
    let (code, out, err) = muplace(&["optimise"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("<built-in shoulder>") && out.contains("glenohumeral") && out.contains("[placement]"),
        "{out}"
    );
    let (code, out, _) = muplace(&["optimise", "--json", "--budget", "3000"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_default();
    let keys: Vec<&str> = v.as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
    assert_eq!(keys, report_keys("Optimisation"), "keys in the order of docs/model.md#reports");
    assert_eq!(v["optimiser"]["seed"], 0);
    let mu_v = v["mu_v"].as_f64().unwrap_or_else(|| unreachable!("no mu_v in {out}"));
    // The built-in shoulder has a [placement]: its evaluation is the baseline, and the optimum beats it.
    let baseline = v["baseline"]["mu_v"].as_f64().unwrap_or_else(|| unreachable!("no baseline.mu_v in {out}"));
    assert!(mu_v > baseline, "optimum {mu_v} does not beat the baseline {baseline}");
    let sensitivity = v["sensitivity"].as_array().cloned().unwrap_or_default();
    assert_eq!(sensitivity.len(), 12);
    for s in &sensitivity {
        let (moved, drop) = (s["mu_v"].as_f64().unwrap_or(f64::NAN), s["drop"].as_f64().unwrap_or(f64::NAN));
        assert!((mu_v - moved - drop).abs() < 1e-12, "drop = μ_v − μ_v after the move: {s}");
    }
}

#[test]
fn out_files_are_written_whole() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let out = dir.path().join("a2.json");
    let path = out.to_string_lossy().into_owned();
    let (code, stdout, _) = muplace(&["evaluate", "examples/A2.toml", "--json", "--out", &path]);
    assert_eq!(code, 0);
    let written = std::fs::read_to_string(&out).unwrap_or_default();
    assert_eq!(written.trim(), stdout.trim());
    let leftovers = std::fs::read_dir(dir.path()).map(Iterator::count).unwrap_or(0);
    assert_eq!(leftovers, 1, "no temporary file is left behind");
    let (code, _, _) = muplace(&["evaluate", "examples/A2.toml", "--out", "/nonexistent-folder/x.json"]);
    assert_eq!(code, 1);
}

#[test]
fn every_bad_spec_of_the_catalogue_exits_2_with_its_message() {
    let dir = root().join("tests/bad-specs");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| unreachable!("{e}"))
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let command = if text.contains("[placement]") { "evaluate" } else { "optimise" };
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let out = Command::new(env!("CARGO_BIN_EXE_muplace"))
            .args([command, &name, "--budget", "200"].into_iter().take(if command == "optimise" { 4 } else { 2 }))
            .current_dir(&dir)
            .output()
            .unwrap_or_else(|e| unreachable!("{e}"));
        assert_eq!(out.status.code(), Some(2), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(out.stdout.is_empty(), "{name} printed on stdout");
        // miette wraps long lines in a frame: compare with the frame and the wrapping taken out.
        let stderr = String::from_utf8_lossy(&out.stderr).replace(['│', '×'], " ");
        let flat = stderr.split_whitespace().collect::<Vec<_>>().join(" ");
        for expected in text.lines().filter_map(|l| l.strip_prefix("# expect: ")) {
            let expected = expected.split_whitespace().collect::<Vec<_>>().join(" ");
            assert!(flat.contains(&expected), "{name}: stderr lacks `{expected}`:\n{stderr}");
        }
    }
}

#[test]
fn the_bimanual_example_evaluates_and_optimises_per_device() {
    let (code, out, err) = muplace(&["evaluate", "examples/shoulder-bimanual.toml", "--json", "--resolution", "4"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_default();
    let keys: Vec<&str> = v.as_object().map(|o| o.keys().map(String::as_str).collect()).unwrap_or_default();
    assert_eq!(keys, ["objective", "value", "feasible", "message", "clearance", "arm_clearance", "devices"]);
    let devices = v["devices"].as_array().cloned().unwrap_or_default();
    let names: Vec<&str> = devices.iter().filter_map(|d| d["name"].as_str()).collect();
    assert_eq!(names, ["scope", "instrument"]);
    // Each device carries the one-device evaluation keys after its own.
    let evaluation = report_keys("Evaluation");
    for d in &devices {
        let keys: Vec<String> = d.as_object().map(|o| o.keys().cloned().collect()).unwrap_or_default();
        assert_eq!(keys[..3], ["name", "weight", "min_reachable"]);
        assert_eq!(keys[3..], evaluation[..], "{d}");
    }
    let lowest = devices.iter().filter_map(|d| d["mu_v"].as_f64()).fold(f64::INFINITY, f64::min);
    assert_eq!(v["value"].as_f64(), Some(lowest), "objective = \"min\"");
    let (code, out, err) = muplace(&["evaluate", "examples/shoulder-bimanual.toml", "--resolution", "4"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("device \"scope\"") && out.contains("device \"instrument\"") && out.contains("objective"));

    let (code, out, err) =
        muplace(&["optimise", "examples/shoulder-bimanual.toml", "--json", "--budget", "1000", "--resolution", "4"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_default();
    for key in ["devices", "baseline", "optimiser", "sensitivity", "feasible", "value"] {
        assert!(!v[key].is_null(), "no `{key}` in {out}");
    }
    assert!(v["value"].as_f64() >= v["baseline"]["value"].as_f64(), "{out}");
    let (code, out, err) =
        muplace(&["optimise", "examples/shoulder-bimanual.toml", "--budget", "500", "--resolution", "4"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("[device.mount]") && out.contains("robustness of \"scope\""), "{out}");
}
