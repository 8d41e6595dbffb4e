//! Compares the optimiser with an exhaustive search over translations for a set of orientations, on the same
//! objective (the 100 mm cube at 10 mm cells, unreachable = 0, every sample reachable). Run:
//! `cargo run --release --example translation_grid`. The numbers go into docs/optimiser.md.

use std::time::Instant;

use muplace::geometry::{Placement, score};
use muplace::spec::{EvaluateOverrides, OptimiseOverrides, Spec};
use nalgebra::{UnitQuaternion, Vector3};

fn main() -> Result<(), muplace::spec::SpecError> {
    let spec = Spec::from_toml(
        "[evaluate]\nresolution = 10.0\n[[part]]\nshape = \"box\"\nsize = [100.0, 100.0, 100.0]\n",
        "cube.toml",
        ".".as_ref(),
    )?;
    let started = Instant::now();
    let best = spec.optimise(&OptimiseOverrides::default(), &mut |_| std::ops::ControlFlow::Continue(()))?;
    let optimiser_s = started.elapsed().as_secs_f64();
    let sampled = spec.sample(10.0)?;
    let (index, _, options) = spec.settings(&EvaluateOverrides::default());
    let field = spec.field(index);
    for (label, step_mm, step_deg) in [("coarse", 10.0, 15.0), ("fine", 5.0, 10.0)] {
        let angles: Vec<f64> = (-3..=3).map(|k| f64::from(k) * step_deg).collect();
        let started = Instant::now();
        let (mut grid_best, mut evaluations) = (f64::NEG_INFINITY, 0u64);
        for &a in &angles {
            for &b in &angles {
                let rotation = UnitQuaternion::from_scaled_axis(Vector3::z() * a.to_radians())
                    * UnitQuaternion::from_scaled_axis(Vector3::x() * b.to_radians());
                let n = |span: f64| (span / step_mm) as i32;
                for i in 0..=n(160.0) {
                    for j in 0..=n(160.0) {
                        for k in 0..=n(120.0) {
                            let p = [
                                -80.0 + step_mm * f64::from(i),
                                20.0 + step_mm * f64::from(j),
                                90.0 + step_mm * f64::from(k),
                            ];
                            let s = score(&sampled, &field, &Placement::new(p, rotation), &options);
                            evaluations += 1;
                            if s.reachable_fraction >= 1.0 {
                                grid_best = grid_best.max(s.mu_v);
                            }
                        }
                    }
                }
            }
        }
        println!(
            "grid {label}: {step_mm} mm × {step_deg}° ({} orientations about Z and X): {evaluations} evaluations, \
             {:.2} s, best μ_v {grid_best:.4}",
            angles.len() * angles.len(),
            started.elapsed().as_secs_f64()
        );
    }
    println!(
        "optimiser: {} evaluations (coarse, medium and fine samplings), {optimiser_s:.2} s, μ_v {:.4} at 10 mm",
        best.report.optimiser.evaluations, best.report.best.mu_v
    );
    Ok(())
}
