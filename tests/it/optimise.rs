//! The optimiser's quality, determinism, constraints and cancellation.

use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use muplace::geometry::{Placement, score};
use muplace::spec::{OptimiseOverrides, Spec};
use nalgebra::{UnitQuaternion, Vector3};

use crate::{example, root};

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

#[test]
fn locks_bounds_and_tilt_are_respected() {
    let text = format!(
        "{CUBE}[placement]\nposition = [0.0, 90.0, 150.0]\nrotate = [{{ axis = \"y\", deg = 30.0 }}]\n\
         [optimise]\ndof = [\"x\", \"y\", \"z\", \"ry\"]\nbounds = {{ x = [-5.0, 5.0], z = [140.0, 160.0] }}\n"
    );
    let spec = Spec::from_toml(&text, "locked.toml", ".".as_ref()).unwrap_or_else(|e| unreachable!("{e}"));
    let o = optimised(&spec, 0);
    let [x, _, z] = o.report.best.placement.position_mm;
    assert!((-5.0..=5.0).contains(&x) && (140.0..=160.0).contains(&z), "bounds: {x}, {z}");
    // Only turns about Y are free: the EW's up axis stays vertical.
    let up = o.placement.rotation * Vector3::y();
    assert!((up - Vector3::y()).norm() < 1e-9, "tilted: {up}");

    let tilted = format!("{CUBE}[optimise]\nmax_tilt_deg = 10.0\n");
    let spec = Spec::from_toml(&tilted, "tilt.toml", ".".as_ref()).unwrap_or_else(|e| unreachable!("{e}"));
    let o = optimised(&spec, 1);
    let up = o.placement.rotation * Vector3::y();
    assert!(up.y.acos().to_degrees() <= 10.0 + 1e-9, "tilt {}", up.y.acos().to_degrees());
    assert!(o.report.feasible);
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

#[test]
fn ctrl_c_in_the_cli_prints_the_best_so_far() {
    let child = Command::new(env!("CARGO_BIN_EXE_muplace"))
        .args(["optimise", "--json", "--budget", "5000000"])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| unreachable!("{e}"));
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    assert!(status.is_ok_and(|s| s.success()));
    let out = child.wait_with_output().unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    assert_eq!(v["optimiser"]["converged"], false);
    assert!(v["mu_v"].as_f64().is_some_and(|m| m > 0.5));
}
