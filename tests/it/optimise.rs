//! The optimiser's quality, determinism, constraints and cancellation.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use muplace::geometry::{Placement, score};
use muplace::spec::{EvaluateOverrides, OptimiseOverrides, Spec};
use muplace_testkit::linalg::{apply, matmul, transpose};
use muplace_testkit::rotation::{angle_between_deg, rotation};
use nalgebra::{UnitQuaternion, Vector3};

use crate::common::{catalogue_names, example, root};

const CUBE: &str = "[[part]]\nshape = \"box\"\nsize = [100.0, 100.0, 100.0]\n";

fn cube() -> Spec {
    Spec::from_toml(CUBE, "cube.toml", ".".as_ref()).unwrap_or_else(|e| unreachable!("{e}"))
}

fn optimised(spec: &Spec, seed: u64) -> muplace::spec::Optimised {
    let overrides = OptimiseOverrides { seed: Some(seed), ..OptimiseOverrides::default() };
    spec.optimise(&overrides, &mut |_| std::ops::ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"))
}

#[test]
fn five_seeds_agree_within_0_002_for_the_cube_and_the_shoulder() {
    let shoulder = example("shoulder.toml");
    for (name, spec) in [("cube", cube()), ("shoulder", shoulder)] {
        let values: Vec<f64> = (0..5)
            .map(|seed| optimised(&spec, seed))
            .inspect(|o| assert!(o.report.feasible))
            .map(|o| o.report.best.mu_v)
            .collect();
        let spread = values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - values.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(spread <= 0.002, "{name}: μ_v over seeds {values:?} spread {spread}");
    }
}

#[test]
fn the_default_run_converges_and_its_yaw_twins_score_the_same() {
    // The Omni's μ and reachability do not depend on the yaw about its Y axis: the one-device search fixes the
    // CG in the plane x = 0 in front of the device, and the placement turned about that axis by any yaw that
    // keeps the EW in θ1's range scores the same (the oracle: a rigid turn of every sample about the yaw axis).
    let spec = example("shoulder.toml");
    let o = optimised(&spec, 0);
    assert!(o.report.optimiser.converged && o.report.feasible);
    assert!(o.placement.position.x.abs() < 1e-9, "CG x = {}", o.placement.position.x);
    for deg in [-10.0f64, 7.0] {
        let turn = UnitQuaternion::from_scaled_axis(Vector3::y() * deg.to_radians());
        let twin = Placement::new((turn * o.placement.position.coords).into(), turn * o.placement.rotation);
        let overrides = EvaluateOverrides { placement: Some(twin), ..EvaluateOverrides::default() };
        let again = spec.evaluate(&overrides).unwrap_or_else(|e| unreachable!("{e}"));
        assert!(
            (again.mu_v - o.report.best.mu_v).abs() < 1e-9,
            "turned by {deg}°: {} vs {}",
            again.mu_v,
            o.report.best.mu_v
        );
        assert_eq!(again.reachable_fraction.to_bits(), o.report.best.reachable_fraction.to_bits());
    }
}

#[test]
fn same_seed_same_result_whatever_the_thread_count() {
    let spec = example("shoulder.toml");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap_or_else(|e| unreachable!("{e}"));
        pool.install(|| optimised(&spec, 7))
    };
    let (one, two, again) = (run(1), run(2), run(2));
    for other in [&two, &again] {
        assert_eq!(one.placement, other.placement, "placements differ");
        assert_eq!(one.report.best, other.report.best);
        assert_eq!(one.report.optimiser.evaluations, other.report.optimiser.evaluations);
        assert_eq!(one.history.len(), other.history.len());
    }
}

#[test]
fn optimum_beats_a_brute_force_grid_over_translations_and_rotations() {
    // Both on the same coarse objective: the cube at 10 mm, μ_v with unreachable = 0, every sample reachable.
    let spec = Spec::from_toml(&format!("[evaluate]\nresolution = 10.0\n{CUBE}"), "cube.toml", ".".as_ref())
        .unwrap_or_else(|e| unreachable!("{e}"));
    let best = optimised(&spec, 0).report;
    let sampled = spec.sample(10.0).unwrap_or_else(|e| unreachable!("{e}"));
    let (index, _, options) = spec.settings(&muplace::spec::EvaluateOverrides::default());
    let field = spec.field(index);
    let mut grid_best = f64::NEG_INFINITY;
    let turns: Vec<UnitQuaternion<f64>> = [-30.0f64, -15.0, 0.0, 15.0, 30.0]
        .iter()
        .flat_map(|&a| [-20.0f64, 0.0, 20.0].map(move |b| (a, b)))
        .flat_map(|(a, b)| [0.0f64, 45.0].map(move |c| (a, b, c)))
        .map(|(a, b, c)| {
            UnitQuaternion::from_scaled_axis(Vector3::z() * a.to_radians())
                * UnitQuaternion::from_scaled_axis(Vector3::x() * b.to_radians())
                * UnitQuaternion::from_scaled_axis(Vector3::y() * c.to_radians())
        })
        .collect();
    for rotation in &turns {
        for i in 0..=16 {
            for j in 0..=16 {
                for k in 0..=12 {
                    let p = [-80.0 + 10.0 * f64::from(i), 20.0 + 10.0 * f64::from(j), 90.0 + 10.0 * f64::from(k)];
                    let s = score(&sampled, &field, &Placement::new(p, *rotation), &options);
                    if s.reachable_fraction >= 1.0 {
                        grid_best = grid_best.max(s.mu_v);
                    }
                }
            }
        }
    }
    assert!(grid_best > 0.6, "the grid finds feasible placements ({grid_best})");
    assert!(best.feasible && best.best.mu_v >= grid_best, "optimum {} below the grid's {grid_best}", best.best.mu_v);
}

/// The rotation matrix of an optimum, row-major.
fn matrix(o: &muplace::spec::Optimised) -> [[f64; 3]; 3] {
    o.report.best.placement.rotation_matrix
}

/// A box of three different sides is the same solid after a half turn about any of its own axes: the turns that
/// map it onto itself.
const BOX_SYMMETRIES: [([f64; 3], f64); 4] =
    [([1.0, 0.0, 0.0], 0.0), ([1.0, 0.0, 0.0], 180.0), ([0.0, 1.0, 0.0], 180.0), ([0.0, 0.0, 1.0], 180.0)];

/// The least tilt of the EW's Y axis from the device's Y axis over the box's symmetries, degrees: the tilt of the
/// placed solid, whichever of its equivalent rotations the optimiser reports.
fn box_tilt_deg(o: &muplace::spec::Optimised) -> f64 {
    let m = matrix(o);
    let tilt = angle_between_deg([m[0][1], m[1][1], m[2][1]], [0.0, 1.0, 0.0]);
    tilt.min(180.0 - tilt)
}

#[test]
fn bounds_are_respected() {
    let text = format!("{CUBE}[optimise]\nbounds = {{ x = [-5.0, 5.0], z = [140.0, 160.0] }}\n");
    let spec = Spec::from_toml(&text, "bounded.toml", ".".as_ref()).unwrap_or_else(|e| unreachable!("{e}"));
    let o = optimised(&spec, 0);
    let [x, _, z] = o.report.best.placement.position_mm;
    assert!((-5.0..=5.0).contains(&x) && (140.0..=160.0).contains(&z), "bounds: {x}, {z}");
}

#[test]
fn locking_two_of_three_rotations_keeps_them_at_the_placements_values() {
    // A box of three different sides, started turned x 35° then y 30°. Free, the optimiser turns it about more
    // than the z axis (whichever symmetric equivalent it reports); with only rz free, the optimum is the start
    // followed by one turn about the device's z axis: R·R_startᵀ keeps the z axis.
    let solid = "[evaluate]\nresolution = 4.0\n[[part]]\nshape = \"box\"\nsize = [120.0, 90.0, 60.0]\n";
    let placement = "[placement]\nposition = [0.0, 90.0, 150.0]\nrotate = [{ axis = \"x\", deg = 35.0 }, { axis = \"y\", deg = 30.0 }]\n";
    let start = rotation(&[([1.0, 0.0, 0.0], 35.0), ([0.0, 1.0, 0.0], 30.0)]);
    // How far the z axis moves under the turn that follows the start, least over the box's symmetries.
    let z_moved = |o: &muplace::spec::Optimised| {
        BOX_SYMMETRIES
            .iter()
            .map(|&s| {
                let extra = matmul(&matmul(&matrix(o), &rotation(&[s])), &transpose(&start));
                angle_between_deg(apply(&extra, [0.0, 0.0, 1.0]), [0.0, 0.0, 1.0])
            })
            .fold(f64::INFINITY, f64::min)
    };
    let free = Spec::from_toml(&format!("{solid}{placement}"), "free.toml", ".".as_ref())
        .unwrap_or_else(|e| unreachable!("{e}"));
    let free = optimised(&free, 0);
    assert!(
        z_moved(&free) > 10.0,
        "unlocked, the optimum turns only about z ({}°): the lock would not bind",
        z_moved(&free)
    );
    let text = format!("{solid}{placement}[optimise]\ndof = [\"x\", \"y\", \"z\", \"rz\"]\n");
    let spec = Spec::from_toml(&text, "locked.toml", ".".as_ref()).unwrap_or_else(|e| unreachable!("{e}"));
    let locked = optimised(&spec, 0);
    let extra = matmul(&matrix(&locked), &transpose(&start));
    let moved = angle_between_deg(apply(&extra, [0.0, 0.0, 1.0]), [0.0, 0.0, 1.0]);
    assert!(moved < 1e-6, "rx and ry moved the z axis by {moved}° from the placement's");
    assert!(extra[0][0] < 1.0 - 1e-9, "rz never moved: {extra:?}");
    assert!(locked.report.feasible);
}

#[test]
fn max_tilt_binds_where_the_free_optimum_tilts_more() {
    // A box of three different sides: the free optimum tilts it by more than 10° (in every equivalent rotation);
    // with max_tilt_deg = 10 the optimum stays within it.
    let prism = "[evaluate]\nresolution = 4.0\n[[part]]\nshape = \"box\"\nsize = [160.0, 90.0, 50.0]\n";
    let free = Spec::from_toml(prism, "prism.toml", ".".as_ref()).unwrap_or_else(|e| unreachable!("{e}"));
    let free = optimised(&free, 1);
    assert!(box_tilt_deg(&free) > 11.0, "the free optimum tilts {}°: a 10° limit would not bind", box_tilt_deg(&free));
    let limited = Spec::from_toml(&format!("{prism}[optimise]\nmax_tilt_deg = 10.0\n"), "tilt.toml", ".".as_ref())
        .unwrap_or_else(|e| unreachable!("{e}"));
    let limited = optimised(&limited, 1);
    let m = matrix(&limited);
    // The limit applies to the rotation as reported (the EW's own Y axis), not to a symmetric equivalent.
    let tilt = angle_between_deg([m[0][1], m[1][1], m[2][1]], [0.0, 1.0, 0.0]);
    assert!(tilt <= 10.0 + 1e-6, "tilt {tilt}°");
    assert!(limited.report.feasible);
}

#[test]
fn sensitivity_values_are_re_evaluations_of_the_moved_optimum() {
    // Each entry, recomputed: the optimum moved by ±5 mm along a device axis, or turned by ±5° about a device
    // axis through the CG (applied after the optimum's own rotation), and evaluated as `muplace evaluate` would.
    let spec = Spec::from_toml(&format!("[evaluate]\nresolution = 5.0\n{CUBE}"), "cube.toml", ".".as_ref())
        .unwrap_or_else(|e| unreachable!("{e}"));
    let o = optimised(&spec, 0);
    let best = &o.report.best;
    let names = ["x", "y", "z", "rx", "ry", "rz"];
    assert_eq!(o.report.sensitivity.len(), 12);
    for (k, s) in o.report.sensitivity.iter().enumerate() {
        let (axis, sign) = (k / 2, if k % 2 == 0 { -1.0 } else { 1.0 });
        assert_eq!((s.axis.as_str(), s.step), (names[axis], sign * 5.0));
        let mut position = best.placement.position_mm;
        let mut m = o.placement.rotation_matrix();
        if axis < 3 {
            position[axis] += sign * 5.0;
            assert_eq!(s.unit, "mm");
        } else {
            let mut about = [0.0; 3];
            about[axis - 3] = 1.0;
            m = matmul(&rotation(&[(about, sign * 5.0)]), &m);
            assert_eq!(s.unit, "deg");
        }
        let turned = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
            nalgebra::Matrix3::from_fn(|i, j| m[i][j]),
        ));
        let overrides =
            EvaluateOverrides { placement: Some(Placement::new(position, turned)), ..EvaluateOverrides::default() };
        let again = spec.evaluate(&overrides).unwrap_or_else(|e| unreachable!("{e}"));
        assert!(
            (again.mu_v - s.mu_v).abs() < 1e-9,
            "{} {:+}: reported {} but re-evaluated {}",
            s.axis,
            s.step,
            s.mu_v,
            again.mu_v
        );
        assert!((s.drop - (best.mu_v - again.mu_v)).abs() < 1e-9, "{} {:+}: drop {}", s.axis, s.step, s.drop);
        assert!(s.mu_v < best.mu_v + 1e-3, "{} {:+}: a small move beats the optimum", s.axis, s.step);
    }
}

#[test]
fn infeasible_problems_say_so_and_return_the_most_reachable_placement() {
    // A 400 mm cube cannot fit inside the Omni's workspace.
    let text = "[evaluate]\nresolution = 20.0\n[[part]]\nshape = \"box\"\nsize = [400.0, 400.0, 400.0]\n";
    let spec = Spec::from_toml(text, "huge.toml", ".".as_ref()).unwrap_or_else(|e| unreachable!("{e}"));
    let o = optimised(&spec, 0);
    assert!(!o.report.feasible);
    assert!(o.report.best.reachable_fraction > 0.05 && o.report.best.reachable_fraction < 1.0);
}

#[test]
fn cancellation_returns_the_best_so_far_unconverged() {
    let spec = example("shoulder.toml");
    let cancel = Arc::new(AtomicBool::new(true));
    let overrides = OptimiseOverrides { cancel: Some(cancel), ..OptimiseOverrides::default() };
    let o =
        spec.optimise(&overrides, &mut |_| std::ops::ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(!o.report.optimiser.converged);
    assert!(o.report.optimiser.evaluations < 1000);
    let mut calls = 0;
    let o = spec
        .optimise(&OptimiseOverrides::default(), &mut |_| {
            calls += 1;
            if calls == 3 { std::ops::ControlFlow::Break(()) } else { std::ops::ControlFlow::Continue(()) }
        })
        .unwrap_or_else(|e| unreachable!("{e}"));
    assert!(!o.report.optimiser.converged);
}

/// Runs the CLI with `args`, sends it SIGINT once a stderr line satisfies `handshake` (off a terminal it logs
/// generations 1, 2, 4, 8, …; by a 16th the Ctrl-C handler is in place and the search has a best placement), and
/// returns its JSON answer and the rest of its log after checking that it exited 0.
fn interrupted_json(args: &[&str], handshake: impl Fn(&str) -> bool) -> (serde_json::Value, Vec<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_muplace"))
        .args(args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| unreachable!("{e}"));
    let stderr = child.stderr.take().unwrap_or_else(|| unreachable!("stderr is piped"));
    let mut lines = BufReader::new(stderr).lines();
    let progress = lines.by_ref().map_while(Result::ok).find(|l| handshake(l));
    assert!(progress.is_some(), "the CLI ended before the handshake line");
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    assert!(status.is_ok_and(|s| s.success()));
    let rest = std::thread::spawn(move || lines.map_while(Result::ok).collect::<Vec<_>>());
    let out = child.wait_with_output().unwrap_or_else(|e| unreachable!("{e}"));
    let log = rest.join().unwrap_or_default();
    assert_eq!(out.status.code(), Some(0), "{log:?}");
    (serde_json::from_slice(&out.stdout).unwrap_or_default(), log)
}

#[test]
fn ctrl_c_in_the_cli_prints_the_best_so_far() {
    // A search of tens of seconds cannot end before the signal (a budget alone does not make one: the default
    // shoulder converges in about a second whatever its budget).
    let spec = crate::common::long_optimisation();
    let (v, _) = interrupted_json(&["optimise", &crate::common::s(&spec), "--json", "--budget", "5000000"], |l| {
        l.starts_with("muplace optimise: generation 16,")
    });
    assert_eq!(v["optimiser"]["converged"], false);
    assert!(v["mu_v"].as_f64().is_some_and(|m| m > 0.5), "{v}");
}

/// Every device asked for is either a row or listed as not run, once.
fn accounted_for(c: &muplace::spec::Comparison) -> Vec<String> {
    let mut names: Vec<String> = c.devices.iter().map(|r| r.device.clone()).chain(c.not_run.iter().cloned()).collect();
    names.sort();
    names
}

#[test]
fn a_compare_cancelled_mid_search_keeps_the_best_so_far_of_the_running_devices() {
    use muplace::spec::CompareProgress;
    use std::sync::atomic::Ordering;
    let spec = example("shoulder.toml");
    let cancel = Arc::new(AtomicBool::new(false));
    // Five million evaluations a device cannot finish; the flag is set from the searches' own progress (the
    // second generation of any device), as a Ctrl-C handler would set it.
    let overrides = OptimiseOverrides { budget: Some(5_000_000), cancel: Some(cancel.clone()), ..Default::default() };
    let progress = |event: CompareProgress<'_>| {
        if let CompareProgress::Generation { generation: 2, .. } = event {
            cancel.store(true, Ordering::SeqCst);
        }
    };
    let c = spec.compare_with(None, &overrides, &progress).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(c.interrupted);
    let mut all = catalogue_names();
    all.sort();
    assert_eq!(accounted_for(&c), all);
    assert!(!c.devices.is_empty(), "the device that reported its second generation has a row");
    for row in &c.devices {
        assert!(row.interrupted, "{row:?}");
        assert!(row.mu_v > 0.0 && row.evaluations < 100_000, "{row:?}");
    }
    assert!(c.devices.windows(2).all(|w| w[0].rank + 1 == w[1].rank));
}

#[test]
fn compare_honours_the_specs_time_limit_for_the_whole_comparison() {
    let body = std::fs::read_to_string(root().join("examples/shoulder.toml")).unwrap_or_default();
    // The shoulder's last table is [optimise].
    assert!(body.trim_end().ends_with("seed = 0"), "the shoulder example changed");
    let spec = Spec::from_toml(&format!("{body}time_limit_s = 1e-6\n"), "limited.toml", &root().join("examples"));
    let spec = spec.unwrap_or_else(|e| unreachable!("{e}"));
    let overrides = OptimiseOverrides { budget: Some(5_000_000), ..Default::default() };
    let c = spec.compare(None, &overrides).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(c.interrupted);
    let mut all = catalogue_names();
    all.sort();
    assert_eq!(accounted_for(&c), all);
    assert!(c.devices.iter().all(|r| r.interrupted && r.evaluations < 100_000), "{:?}", c.devices);
}

#[test]
fn ctrl_c_in_compare_prints_the_devices_so_far_marked_interrupted() {
    // Each device's search logs its own generations; a search of tens of seconds cannot end before the signal.
    let spec = crate::common::long_optimisation();
    let args = ["compare", &crate::common::s(&spec), "--json", "--budget", "5000000"];
    let (v, log) = interrupted_json(&args, |l| l.contains(": generation 16,"));
    assert_eq!(v["interrupted"], true, "{v}");
    let rows = v["devices"].as_array().cloned().unwrap_or_default();
    let not_run = v["not_run"].as_array().cloned().unwrap_or_default();
    assert!(!rows.is_empty(), "{v}");
    assert_eq!(rows.len() + not_run.len(), catalogue_names().len(), "{v}");
    for row in &rows {
        assert_eq!(row["interrupted"], true, "{row}");
        assert!(row["mu_v"].as_f64().is_some_and(|m| m > 0.0), "{row}");
        let device = row["device"].as_str().unwrap_or_default();
        assert!(log.iter().any(|l| l.starts_with(&format!("muplace compare: {device}: interrupted"))), "{log:?}");
    }
}
