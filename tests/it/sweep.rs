//! `muplace sweep` end to end: the example sweep, Parquet and CSV with the same rows, `--jobs`, reruns that reuse
//! stored rows, and resuming after a killed or interrupted run without losing or duplicating a case.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use parquet::file::reader::SerializedFileReader;
use parquet::record::Field;

use crate::common::{OMNI_LIMIT_TABLE, json, muplace, root, s};

/// A table as rows of column → text (floats in the CSV writer's form, so Parquet and CSV compare as text).
type Table = Vec<BTreeMap<String, String>>;

fn read_parquet(path: &Path) -> Table {
    let file = std::fs::File::open(path).unwrap_or_else(|e| unreachable!("{}: {e}", path.display()));
    let reader = SerializedFileReader::new(file).unwrap_or_else(|e| unreachable!("{e}"));
    reader
        .into_iter()
        .map(|row| {
            let row = row.unwrap_or_else(|e| unreachable!("{e}"));
            row.into_columns()
                .into_iter()
                .map(|(name, field)| {
                    let text = match field {
                        Field::Null => String::new(),
                        Field::Bool(v) => v.to_string(),
                        Field::Long(v) => v.to_string(),
                        Field::Double(v) => format!("{v:?}"),
                        Field::Str(v) => v,
                        other => unreachable!("unexpected field {other:?}"),
                    };
                    (name, text)
                })
                .collect()
        })
        .collect()
}

/// A CSV table without quoted fields (the test sweeps vary no text).
fn read_csv(path: &Path) -> Table {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| unreachable!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    lines.map(|l| header.iter().zip(l.split(',')).map(|(h, v)| ((*h).to_owned(), v.to_owned())).collect()).collect()
}

fn without_seconds(table: &Table) -> Table {
    table
        .iter()
        .map(|r| r.iter().filter(|(k, _)| *k != "seconds").map(|(k, v)| (k.clone(), v.clone())).collect())
        .collect()
}

/// A quick sweep of `n_seeds` × 2 cases: a small box optimised on the Omni and on a custom device.
fn quick_sweep(dir: &Path, n_seeds: usize) -> PathBuf {
    let path = dir.join("quick.toml");
    let text = format!(
        r#"
[sweep]
budget = 300
[axes]
"device.l1" = [129.0, 110.0]
"optimise.seed" = {{ from = 0, to = {} }}
[base.device]
{OMNI_LIMIT_TABLE}
[base.evaluate]
resolution = 4.0
[[base.part]]
shape = "box"
size = [60.0, 60.0, 60.0]
"#,
        n_seeds - 1
    );
    std::fs::write(&path, text).unwrap_or_else(|e| unreachable!("{e}"));
    path
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"))
}

fn journal(out: &Path) -> PathBuf {
    PathBuf::from(format!("{}.journal.jsonl", out.display()))
}

fn expected_ids(sweep: &Path) -> Vec<String> {
    let (code, out, err) = muplace(&["sweep", &s(sweep), "--out", "unused.parquet", "--dry-run", "--json"]);
    assert_eq!(code, 0, "{err}");
    json(&out)["cases"]
        .as_array()
        .map(|cases| cases.iter().filter_map(|c| c["case_id"].as_str().map(str::to_owned)).collect())
        .unwrap_or_default()
}

#[test]
fn the_links_example_writes_a_parquet_table_whose_omni_case_is_muplace_optimise() {
    let dir = tempdir();
    let out = dir.path().join("study.parquet");
    let (code, stdout, err) = muplace(&["sweep", "examples/sweep-links.toml", "--out", &s(&out), "--json"]);
    assert_eq!(code, 0, "{err}");
    let summary = json(&stdout);
    assert_eq!(summary["cases"], 9);
    assert_eq!(summary["computed"], 9);
    assert!(!journal(&out).exists(), "the journal is removed once the table is written");
    let table = read_parquet(&out);
    assert_eq!(table.len(), 9);
    let columns: Vec<&str> = table[0].keys().map(String::as_str).collect();
    for key in [
        "case",
        "case_id",
        "device.l1",
        "device.l2",
        "mu_v",
        "reachable_fraction",
        "feasible",
        "position_x_mm",
        "quaternion_w",
        "seconds",
        "evaluations",
    ] {
        assert!(columns.contains(&key), "{key} missing from {columns:?}");
    }
    // The first axis varies slowest.
    let l1: Vec<&str> = table.iter().map(|r| r["device.l1"].as_str()).collect();
    assert_eq!(l1, ["103.2", "103.2", "103.2", "129.0", "129.0", "129.0", "154.8", "154.8", "154.8"]);
    // At the Omni's link lengths the case is the shoulder of examples/shoulder.toml: the same μ_v to the last bit.
    let omni = table
        .iter()
        .find(|r| r["device.l1"] == "129.0" && r["device.l2"] == "133.0")
        .unwrap_or_else(|| unreachable!("no row at the Omni's link lengths in {table:?}"));
    let (code, stdout, err) = muplace(&["optimise", "examples/shoulder.toml", "--budget", "2000", "--json"]);
    assert_eq!(code, 0, "{err}");
    let reference = json(&stdout);
    let mu = reference["mu_v"].as_f64().unwrap_or_else(|| unreachable!("no mu_v in {stdout}"));
    assert_eq!(omni["mu_v"], format!("{mu:?}"));
    assert_eq!(omni["evaluations"], reference["optimiser"]["evaluations"].to_string());
    assert!(table.iter().all(|r| r["feasible"] == "true" && r["reachable_fraction"] == "1.0"));
}

#[test]
fn csv_and_parquet_hold_the_same_rows_and_jobs_do_not_change_them() {
    let dir = tempdir();
    let sweep = quick_sweep(dir.path(), 2);
    let (parquet, csv) = (dir.path().join("t.parquet"), dir.path().join("t.csv"));
    let (code, _, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&parquet)]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&csv), "--jobs", "2"]);
    assert_eq!(code, 0, "{err}");
    let (a, b) = (read_parquet(&parquet), read_csv(&csv));
    assert_eq!(a.len(), 4);
    assert_eq!(without_seconds(&a), without_seconds(&b));
    assert_eq!(a.iter().map(|r| r["case_id"].clone()).collect::<Vec<_>>(), expected_ids(&sweep));
    // A rerun finds every case in the table and runs none; the table is unchanged.
    let (code, stdout, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&parquet), "--json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!((json(&stdout)["computed"].clone(), json(&stdout)["reused"].clone()), (0.into(), 4.into()));
    assert_eq!(read_parquet(&parquet), a);
    let (code, stdout, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&csv), "--json"]);
    assert_eq!((code, json(&stdout)["reused"].clone()), (0, 4.into()), "{err}");
    // Growing the sweep runs only the new cases and drops nothing.
    let bigger = quick_sweep(dir.path(), 3);
    let (code, stdout, err) = muplace(&["sweep", &s(&bigger), "--out", &s(&parquet), "--json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!((json(&stdout)["computed"].clone(), json(&stdout)["reused"].clone()), (2.into(), 4.into()));
    let grown = read_parquet(&parquet);
    assert_eq!(grown.len(), 6);
    let kept: Vec<_> = without_seconds(&grown).into_iter().filter(|r| r["optimise.seed"] != "2").collect();
    let old: Vec<_> = without_seconds(&a)
        .into_iter()
        .map(|mut r| {
            // Case numbers shift when an axis grows; the case itself (its id and results) is the same.
            r.remove("case");
            r
        })
        .collect();
    let kept: Vec<_> = kept
        .into_iter()
        .map(|mut r| {
            r.remove("case");
            r
        })
        .collect();
    assert_eq!(kept, old);
}

/// Wait until the journal has at least `lines` complete lines (or the child ends).
fn wait_for_journal(child: &mut std::process::Child, journal: &Path, lines: usize) {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let n = std::fs::read_to_string(journal).map(|t| t.matches('\n').count()).unwrap_or(0);
        if n >= lines {
            return;
        }
        if let Ok(Some(status)) = child.try_wait() {
            unreachable!("the sweep ended ({status}) before its journal had {lines} lines");
        }
        assert!(Instant::now() < deadline, "the journal never reached {lines} lines");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn spawn_sweep(sweep: &Path, out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_muplace"))
        .args(["sweep", &s(sweep), "--out", &s(out)])
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| unreachable!("cannot run muplace: {e}"))
}

#[test]
fn a_killed_sweep_resumes_without_losing_or_duplicating_a_case() {
    let dir = tempdir();
    let sweep = quick_sweep(dir.path(), 8);
    let ids = expected_ids(&sweep);
    assert_eq!(ids.len(), 16);
    let out = dir.path().join("killed.parquet");
    let mut child = spawn_sweep(&sweep, &out);
    wait_for_journal(&mut child, &journal(&out), 3);
    assert!(matches!(child.try_wait(), Ok(None)), "the sweep must still be running when it is killed");
    child.kill().unwrap_or_else(|e| unreachable!("{e}")); // SIGKILL: no handler runs
    let _ = child.wait();
    assert!(!out.exists(), "a killed sweep writes no table");
    let journal_text = std::fs::read_to_string(journal(&out)).unwrap_or_default();
    let before = journal_text.matches('\n').count();
    assert!((3..16).contains(&before), "{before} cases in the journal");
    // A torn last line (a kill in the middle of a write) is ignored.
    std::fs::write(journal(&out), format!("{journal_text}{{\"case\": 7, \"case_id\": \"0123"))
        .unwrap_or_else(|e| unreachable!("{e}"));

    let (code, stdout, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&out), "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("ignored 1 unreadable line"), "{err}");
    let summary = json(&stdout);
    assert_eq!(summary["reused"], before);
    assert_eq!(summary["computed"], 16 - before);
    let resumed = read_parquet(&out);
    let got: Vec<String> = resumed.iter().map(|r| r["case_id"].clone()).collect();
    assert_eq!(got, ids, "every case exactly once, in order");
    assert_eq!(got.iter().collect::<BTreeSet<_>>().len(), 16);
    assert!(!journal(&out).exists());
    // The same rows as a run that was never interrupted.
    let fresh = dir.path().join("fresh.parquet");
    let (code, _, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&fresh)]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(without_seconds(&resumed), without_seconds(&read_parquet(&fresh)));
}

/// Three explicit cases of a small box: two quick optimisations, then one that is quick too or, when `long`, runs
/// for about 20 s: ten million evaluations, explored and scored at 0.6 mm (a budget alone does not make a long
/// case: the search converges after about ten thousand evaluations whatever its budget).
fn three_case_sweep(dir: &Path, long: bool) -> PathBuf {
    let path = dir.join("three.toml");
    let last = if long {
        format!(
            "\"optimise.budget\" = {}\n\"evaluate.resolution\" = 0.6\n\"optimise.coarse_resolution\" = 0.6",
            muplace::spec::MAX_BUDGET
        )
    } else {
        "\"optimise.budget\" = 300".to_owned()
    };
    let text = format!(
        r#"
[sweep]
budget = 300
[[case]]
"optimise.seed" = 0
[[case]]
"optimise.seed" = 1
[[case]]
"optimise.seed" = 2
{last}
[base.evaluate]
resolution = 4.0
[[base.part]]
shape = "box"
size = [60.0, 60.0, 60.0]
"#
    );
    std::fs::write(&path, text).unwrap_or_else(|e| unreachable!("{e}"));
    path
}

#[test]
fn ctrl_c_keeps_the_finished_cases_and_a_rerun_completes() {
    // Deterministic: the signal goes once the journal holds the two quick cases, while the third case (about 20 s
    // of search) runs: it cannot end first, so the sweep is always interrupted in that case.
    let dir = tempdir();
    let sweep = three_case_sweep(dir.path(), true);
    let out = dir.path().join("interrupted.csv");
    let mut child = spawn_sweep(&sweep, &out);
    wait_for_journal(&mut child, &journal(&out), 2);
    let pid = child.id().to_string();
    let sent = Command::new("kill").args(["-INT", &pid]).status().map(|s| s.success()).unwrap_or(false);
    assert!(sent, "kill -INT failed");
    let status = child.wait().unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(status.code(), Some(130), "an interrupted sweep exits 130");
    assert!(!out.exists(), "an interrupted sweep writes no table");
    let kept = std::fs::read_to_string(journal(&out)).unwrap_or_default().lines().count();
    assert_eq!(kept, 2, "the two finished cases are kept, the interrupted one is not");
    // The rerun (with the last case made quick: the first two cases are the same cases) reuses both rows.
    let sweep = three_case_sweep(dir.path(), false);
    let (code, stdout, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&out), "--json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!((json(&stdout)["reused"].clone(), json(&stdout)["computed"].clone()), (2.into(), 1.into()));
    assert_eq!(read_csv(&out).iter().map(|r| r["case_id"].clone()).collect::<Vec<_>>(), expected_ids(&sweep));
    assert!(!journal(&out).exists());
}

#[test]
fn bad_sweeps_and_arguments_exit_2_with_a_location() {
    let dir = tempdir();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "base = \"missing.toml\"\n").unwrap_or_else(|e| unreachable!("{e}"));
    let (code, _, err) = muplace(&["sweep", &s(&bad), "--out", "x.parquet"]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.toml:1:1") && err.contains("missing.toml"), "{err}");
    let shoulder = s(&root().join("examples/shoulder.toml"));
    std::fs::write(&bad, format!("base = {shoulder:?}\n[axes]\n\"part[1].radius\" = [20.0, -1.0]\n"))
        .unwrap_or_else(|e| unreachable!("{e}"));
    let (code, _, err) = muplace(&["sweep", &s(&bad), "--out", "x.parquet"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("bad.toml case 1") && err.contains("part[1].radius") && err.contains("greater than 0"),
        "{err}"
    );
    std::fs::write(&bad, format!("base = {shoulder:?}\n[axes]\n\"part[9].radius\" = [20.0]\n"))
        .unwrap_or_else(|e| unreachable!("{e}"));
    let (code, _, err) = muplace(&["sweep", &s(&bad), "--out", "x.parquet"]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.toml:3:1") && err.contains("has 4 entries"), "{err}");
    let (code, _, err) = muplace(&["sweep", "examples/sweep-links.toml", "--out", "x.xlsx"]);
    assert_eq!(code, 2);
    assert!(err.contains("FILE.parquet or FILE.csv"), "{err}");
    let (code, _, _) = muplace(&["sweep", "examples/sweep-links.toml", "--out", "x.csv", "--jobs", "0"]);
    assert_eq!(code, 2);
    // A table that is not one of ours is not overwritten.
    let foreign = dir.path().join("foreign.parquet");
    std::fs::write(&foreign, "not parquet").unwrap_or_else(|e| unreachable!("{e}"));
    let (code, _, err) = muplace(&["sweep", "examples/sweep-links.toml", "--out", &s(&foreign)]);
    assert_eq!(code, 2);
    assert!(err.contains("cannot read the existing"), "{err}");
    assert_eq!(std::fs::read_to_string(&foreign).unwrap_or_default(), "not parquet");
}

#[test]
fn every_example_sweep_expands() {
    let mut found = 0;
    for entry in std::fs::read_dir(root().join("examples")).unwrap_or_else(|e| unreachable!("examples/: {e}")) {
        let entry = entry.unwrap_or_else(|e| unreachable!("examples/: {e}"));
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with("sweep-") && entry.path().extension().is_some_and(|e| e == "toml") {
            let sweep = muplace::spec::Sweep::from_file(&entry.path());
            assert!(sweep.as_ref().is_ok_and(|s| !s.cases.is_empty()), "{name}: {:?}", sweep.err());
            found += 1;
        }
    }
    assert!(found >= 4, "only {found} example sweeps found");
}

#[test]
fn the_committed_design_study_is_what_the_code_computes() {
    // docs/design-study.md: rerun the best case and the Omni's, and check the committed table to the last bit.
    let sweep = muplace::spec::Sweep::from_file(&root().join("examples/sweep-design-study.toml"))
        .unwrap_or_else(|e| unreachable!("{e}"));
    let table = read_csv(&root().join("docs/design-study.csv"));
    let ids: Vec<&str> = table.iter().map(|r| r["case_id"].as_str()).collect();
    let expected: Vec<&str> = sweep.cases.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(
        ids, expected,
        "docs/design-study.csv is not the table of examples/sweep-design-study.toml: rerun scripts/design-study.py"
    );
    let mu = |r: &BTreeMap<String, String>| r["mu_v"].parse::<f64>().unwrap_or(f64::NAN);
    let best = table.iter().max_by(|a, b| mu(a).total_cmp(&mu(b)));
    let omni =
        table.iter().find(|r| r["device.l1"] == "129.0" && r["device.l2"] == "133.0" && r["optimise.seed"] == "0");
    let columns = sweep.columns();
    let mu_at = columns.iter().position(|c| c.name == "mu_v").unwrap_or_default();
    let best = best.unwrap_or_else(|| unreachable!("docs/design-study.csv has no rows"));
    let omni = omni.unwrap_or_else(|| unreachable!("docs/design-study.csv has no Omni row (l1 129, l2 133, seed 0)"));
    for row in [best, omni] {
        let case = &sweep.cases[row["case"].parse::<usize>().unwrap_or_default()];
        let cells =
            case.run(None, &mut |_| std::ops::ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
        let row_now = muplace::spec::Sweep::row(case, &cells);
        assert_eq!(
            row_now[mu_at],
            muplace::spec::Cell::Float(mu(row)),
            "case {} of the design study changed: rerun python3 scripts/design-study.py",
            case.index
        );
    }
}

/// Two Omnis, each with a sphere of its own, a table below them and the arm check: the base of the
/// several-device sweeps. `{tool}` is the instrument's mount position.
fn two_devices(tool: &str) -> String {
    format!(
        r#"clearance = 10.0
[evaluate]
resolution = 4.0
[optimise]
seed = 0
budget = 300
[[device]]
name = "scope"
model = "phantom-omni"
[device.mount]
position = [-150.0, -100.0, -150.0]
dof = ["x"]
bounds = {{ x = [-200.0, -100.0] }}
[[device]]
name = "tool"
model = "phantom-omni"
[device.mount]
position = {tool}
dof = ["x"]
bounds = {{ x = [100.0, 200.0] }}
[[part]]
shape = "sphere"
radius = 20.0
position = [-150.0, 0.0, 0.0]
devices = ["scope"]
[[part]]
shape = "sphere"
radius = 20.0
position = [150.0, 0.0, 0.0]
devices = ["tool"]
[[obstacle]]
name = "table"
shape = "box"
size = [800.0, 20.0, 400.0]
position = [0.0, -300.0, 0.0]
[arm_clearance]
radius = 5.0
samples = 32
"#
    )
}

/// The number in a table's text cell (NaN for an empty one).
fn number(cell: &str) -> f64 {
    cell.parse().unwrap_or(f64::NAN)
}

#[test]
#[expect(clippy::float_cmp, reason = "a row is the evaluation's report, bit for bit")]
fn a_sweep_of_two_devices_has_their_columns_and_each_row_is_muplace_evaluate_of_its_spec() {
    let dir = tempdir();
    std::fs::write(dir.path().join("base.toml"), two_devices("[150.0, -100.0, -150.0]"))
        .unwrap_or_else(|e| unreachable!("{e}"));
    let tools = ["[150.0, -100.0, -150.0]", "[170.0, -90.0, -120.0]", "[-100.0, -100.0, -150.0]"];
    let sweep = dir.path().join("sweep.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = \"base.toml\"\n[sweep]\nrun = \"evaluate\"\n[axes]\n\"device.tool.mount.position\" = [{}]\n",
            tools.join(", ")
        ),
    )
    .unwrap_or_else(|e| unreachable!("{e}"));
    let out = dir.path().join("two.parquet");
    let (code, stdout, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&out), "--json"]);
    assert_eq!(code, 0, "{err}");
    let summary = json(&stdout);
    let columns: Vec<&str> = summary["columns"].as_array().into_iter().flatten().filter_map(|c| c.as_str()).collect();
    for c in [
        "device.tool.mount.position",
        "objective",
        "value",
        "feasible",
        "message",
        "clearance_mm",
        "arm_clearance_mm",
        "scope.mu_v",
        "scope.reachable_fraction",
        "tool.mu_v",
        "tool.reachable_fraction",
        "tool.mount_x_mm",
    ] {
        assert!(columns.contains(&c), "no column {c}: {columns:?}");
    }
    let table = read_parquet(&out);
    assert_eq!(table.len(), tools.len());
    // The oracle: `muplace evaluate --json` of the base with the tool's position written in by hand.
    for (row, tool) in table.iter().zip(tools) {
        let spec = dir.path().join("one.toml");
        std::fs::write(&spec, two_devices(tool)).unwrap_or_else(|e| unreachable!("{e}"));
        let (code, stdout, err) = muplace(&["evaluate", &s(&spec), "--json"]);
        assert_eq!(code, 0, "{err}");
        let want = json(&stdout);
        assert_eq!(number(&row["value"]), want["value"].as_f64().unwrap_or(f64::NAN), "{tool}: {row:?}");
        assert_eq!(row["feasible"], want["feasible"].to_string(), "{tool}");
        assert_eq!(row["message"], want["message"].as_str().unwrap_or_default(), "{tool}");
        assert_eq!(number(&row["clearance_mm"]), want["clearance"]["smallest_mm"].as_f64().unwrap_or(f64::NAN));
        let arm = want["arm_clearance"]["smallest_mm"].as_f64();
        assert!(arm.is_none_or(|a| number(&row["arm_clearance_mm"]) == a), "{tool}: {row:?} vs {arm:?}");
        for (k, name) in ["scope", "tool"].iter().enumerate() {
            let device = &want["devices"][k];
            assert_eq!(number(&row[&format!("{name}.mu_v")]), device["mu_v"].as_f64().unwrap_or(f64::NAN));
            assert_eq!(
                number(&row[&format!("{name}.reachable_fraction")]),
                device["reachable_fraction"].as_f64().unwrap_or(f64::NAN)
            );
            assert_eq!(
                number(&row[&format!("{name}.mount_x_mm")]),
                device["mount"]["origin_mm"][0].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    // The third case puts the tool's body into the scope's, and out of reach of its sphere.
    assert_eq!(table[0]["feasible"], "true", "{:?}", table[0]);
    assert_eq!(table[2]["feasible"], "false");
    assert!(table[2]["message"].contains("intersect") && number(&table[2]["clearance_mm"]) < 0.0, "{:?}", table[2]);
    // An optimise sweep of the base alone: its one row is `muplace optimise` of the base (the same seed).
    std::fs::write(&sweep, "base = \"base.toml\"\n").unwrap_or_else(|e| unreachable!("{e}"));
    let out = dir.path().join("optimised.csv");
    let (code, _, err) = muplace(&["sweep", &s(&sweep), "--out", &s(&out)]);
    assert_eq!(code, 0, "{err}");
    let (code, stdout, err) = muplace(&["optimise", &s(&dir.path().join("base.toml")), "--json"]);
    assert_eq!(code, 0, "{err}");
    let want = json(&stdout);
    let table = read_parquet_or_csv(&out);
    assert_eq!(number(&table[0]["value"]), want["value"].as_f64().unwrap_or(f64::NAN), "{:?}", table[0]);
    assert_eq!(number(&table[0]["evaluations"]), want["optimiser"]["evaluations"].as_f64().unwrap_or(f64::NAN));
    assert_eq!(
        number(&table[0]["tool.mount_x_mm"]),
        want["devices"][1]["mount"]["origin_mm"][0].as_f64().unwrap_or(f64::NAN)
    );
}

/// A CSV table whose text fields may be quoted (RFC 4180), as rows of column → text.
fn read_parquet_or_csv(path: &Path) -> Table {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| unreachable!("{}: {e}", path.display()));
    let mut records: Vec<Vec<String>> = vec![];
    let (mut field, mut record, mut quoted) = (String::new(), vec![], false);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => record.push(std::mem::take(&mut field)),
            ('\n', false) => {
                record.push(std::mem::take(&mut field));
                records.push(std::mem::take(&mut record));
            }
            ('\r', false) => {}
            (c, _) => field.push(c),
        }
    }
    let header = records.first().cloned().unwrap_or_default();
    records[1..].iter().map(|r| header.iter().cloned().zip(r.iter().cloned()).collect()).collect()
}

#[test]
fn a_sweep_key_naming_an_unknown_device_exits_2_with_its_location() {
    let dir = tempdir();
    std::fs::write(dir.path().join("base.toml"), two_devices("[150.0, -100.0, -150.0]"))
        .unwrap_or_else(|e| unreachable!("{e}"));
    let sweep = dir.path().join("sweep.toml");
    std::fs::write(&sweep, "base = \"base.toml\"\n[axes]\n\"device.scop.mount.position\" = [[0.0, -100.0, -150.0]]\n")
        .unwrap_or_else(|e| unreachable!("{e}"));
    let (code, _, err) = muplace(&["sweep", &s(&sweep), "--out", "x.parquet"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("sweep.toml:3:1") && err.contains("device.scop.mount.position"), "{err}");
    assert!(err.contains("no device \"scop\"") && err.contains("\"scope\", \"tool\""), "{err}");
    // A one-device key (`device` is `device.model`) on two devices: name the device.
    std::fs::write(&sweep, "base = \"base.toml\"\n[axes]\ndevice = [\"touch\"]\n")
        .unwrap_or_else(|e| unreachable!("{e}"));
    let (code, _, err) = muplace(&["sweep", &s(&sweep), "--out", "x.parquet"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("sweep.toml:3:1") && err.contains("device.scope.model"), "{err}");
    // By name and by number, a device's model can be swept.
    std::fs::write(
        &sweep,
        "base = \"base.toml\"\n[sweep]\nrun = \"evaluate\"\n[axes]\n\"device.tool.model\" = [\"phantom-omni\", \"touch\"]\n",
    )
    .unwrap_or_else(|e| unreachable!("{e}"));
    let (code, stdout, err) = muplace(&["sweep", &s(&sweep), "--out", "x.parquet", "--dry-run", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&stdout)["cases"].as_array().map(Vec::len), Some(2), "{stdout}");
}
