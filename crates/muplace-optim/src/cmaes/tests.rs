//! The search's behaviour on test functions with known optima, its limits and its errors.

use std::cell::RefCell;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::sampler::Sampler;
use super::*;
use crate::error::OptimError;

fn minimise_to_max(f: impl Fn(&[f64]) -> f64) -> impl FnMut(&[Vec<f64>]) -> Vec<f64> {
    move |points: &[Vec<f64>]| points.iter().map(|p| -f(p)).collect()
}

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64 + x.iter().map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos()).sum::<f64>()
}

/// A fixed random rotation (QR of a seeded Gaussian matrix).
fn rotation(n: usize, seed: u64) -> DMatrix<f64> {
    let mut s = Sampler::new(seed);
    DMatrix::from_fn(n, n, |_, _| s.normal()).qr().q()
}

#[test]
fn sphere_converges() -> Result<(), OptimError> {
    let settings = CmaesSettings { restarts: RestartStrategy::None, ..CmaesSettings::new(vec![1.0; 5], 0.5) };
    let r = maximise(&settings, minimise_to_max(sphere))?;
    assert!(r.converged, "{r:?}");
    assert_eq!(r.termination, Termination::Converged);
    assert!(-r.best_value < 1e-10, "{}", r.best_value);
    assert!(r.best_x.iter().all(|v| v.abs() < 1e-5));
    assert_eq!(r.restarts, 0);
    assert_eq!(r.runs.len(), 1);
    Ok(())
}

#[test]
fn rotated_ellipsoid_converges() -> Result<(), OptimError> {
    let n = 8;
    let r_mat = rotation(n, 42);
    let ellipsoid = move |x: &[f64]| {
        let y = &r_mat * DVector::from_column_slice(x);
        (0..n).map(|i| 1e4_f64.powf(i as f64 / (n - 1) as f64) * y[i] * y[i]).sum::<f64>()
    };
    let settings = CmaesSettings { restarts: RestartStrategy::None, seed: 3, ..CmaesSettings::new(vec![2.0; n], 1.0) };
    let r = maximise(&settings, minimise_to_max(ellipsoid))?;
    assert!(r.converged, "{r:?}");
    assert!(-r.best_value < 1e-10, "{}", r.best_value);
    Ok(())
}

#[test]
fn rosenbrock_6d_reaches_global_optimum() -> Result<(), OptimError> {
    let settings = CmaesSettings {
        restarts: RestartStrategy::Ipop,
        target: Some(-1e-10),
        seed: 1,
        ..CmaesSettings::new(vec![0.0; 6], 0.5)
    };
    let r = maximise(&settings, minimise_to_max(rosenbrock))?;
    assert!(-r.best_value < 1e-8, "{r:?}");
    assert!(r.best_x.iter().all(|v| (v - 1.0).abs() < 1e-3), "{r:?}");
    // Also without a target: the first run alone converges to 0 (not the local minimum).
    let plain = CmaesSettings { restarts: RestartStrategy::None, seed: 1, ..CmaesSettings::new(vec![0.0; 6], 0.5) };
    let r = maximise(&plain, minimise_to_max(rosenbrock))?;
    assert!(-r.best_value < 1e-8, "{r:?}");
    Ok(())
}

#[test]
fn rastrigin_4d_bipop_reaches_global_optimum() -> Result<(), OptimError> {
    let settings = CmaesSettings {
        restarts: RestartStrategy::Bipop,
        mean: vec![3.0, -2.0, 4.0, 1.5],
        sigma: 2.0,
        lower: vec![-5.12; 4],
        upper: vec![5.12; 4],
        max_evaluations: 200_000,
        seed: 11,
        ..CmaesSettings::default()
    };
    let r = maximise(&settings, minimise_to_max(rastrigin))?;
    assert!(-r.best_value < 1e-6, "{:?}", (r.best_value, r.restarts, r.termination));
    assert!(r.best_x.iter().all(|v| v.abs() < 1e-3));
    assert!(r.restarts > 0, "a single run should not solve it: {:?}", r.runs);
    assert!(r.runs.iter().any(|run| run.regime == Regime::Large));
    Ok(())
}

#[test]
fn bounds_are_respected() -> Result<(), OptimError> {
    // The optimum (10, −10, 0.5) lies outside in the first two coordinates; the third
    // coordinate is bounded below only.
    let lower = vec![-1.0, -2.0, 0.0];
    let upper = vec![1.0, 3.0, f64::INFINITY];
    let outside = RefCell::new(0_usize);
    let count = RefCell::new(0_usize);
    let settings = CmaesSettings {
        restarts: RestartStrategy::Ipop,
        max_restarts: 2,
        lower: lower.clone(),
        upper: upper.clone(),
        mean: vec![5.0, 0.0, 3.0], // outside: clamped
        sigma: 3.0,
        max_evaluations: 20_000,
        ..CmaesSettings::default()
    };
    let r = maximise(&settings, |points: &[Vec<f64>]| {
        *count.borrow_mut() += points.len();
        points
            .iter()
            .map(|p| {
                for i in 0..3 {
                    if !(lower[i] <= p[i] && p[i] <= upper[i]) {
                        *outside.borrow_mut() += 1;
                    }
                }
                -((p[0] - 10.0).powi(2) + (p[1] + 10.0).powi(2) + (p[2] - 0.5).powi(2))
            })
            .collect()
    })?;
    assert_eq!(*outside.borrow(), 0);
    assert_eq!(*count.borrow(), r.evaluations);
    assert!((r.best_x[0] - 1.0).abs() < 1e-6, "{r:?}");
    assert!((r.best_x[1] + 2.0).abs() < 1e-6, "{r:?}");
    assert!((r.best_x[2] - 0.5).abs() < 1e-6, "{r:?}");
    Ok(())
}

fn trace(settings: &CmaesSettings) -> Result<(CmaesResult, Vec<u64>), OptimError> {
    let mut bits = Vec::new();
    let r = maximise_with(settings, minimise_to_max(rastrigin), |p: &Progress<'_>| {
        bits.extend(p.points.iter().flatten().map(|v| v.to_bits()));
        bits.push(p.sigma.to_bits());
        ControlFlow::Continue(())
    })?;
    Ok((r, bits))
}

#[test]
fn runs_are_bit_identical() -> Result<(), OptimError> {
    let settings =
        CmaesSettings { max_evaluations: 5_000, seed: 99, ..CmaesSettings::in_box(vec![-5.0; 3], vec![5.0; 3]) };
    let (a, trace_a) = trace(&settings)?;
    let (b, trace_b) = trace(&settings)?;
    assert_eq!(a, b);
    assert_eq!(a.best_value.to_bits(), b.best_value.to_bits());
    assert_eq!(trace_a, trace_b);
    assert!(a.restarts > 0);
    let other = CmaesSettings { seed: 100, ..settings.clone() };
    let (_, trace_c) = trace(&other)?;
    assert_ne!(trace_a, trace_c);
    Ok(())
}

#[test]
fn parallel_objective_gives_the_same_result() -> Result<(), OptimError> {
    let settings =
        CmaesSettings { max_evaluations: 3_000, seed: 5, ..CmaesSettings::in_box(vec![-5.12; 3], vec![5.12; 3]) };
    let serial = maximise(&settings, minimise_to_max(rastrigin))?;
    let parallel = maximise(&settings, |points: &[Vec<f64>]| {
        std::thread::scope(|scope| {
            let handles: Vec<_> = points
                .chunks(3)
                .map(|chunk| scope.spawn(move || chunk.iter().map(|p| -rastrigin(p)).collect::<Vec<_>>()))
                .collect();
            handles.into_iter().flat_map(|h| h.join().unwrap_or_default()).collect()
        })
    })?;
    assert_eq!(serial, parallel);
    Ok(())
}

#[test]
fn scale_handles_very_different_units() -> Result<(), OptimError> {
    // Coordinates in micro-units and in kilo-units; optimum at (3e-6, 2000).
    let settings =
        CmaesSettings { restarts: RestartStrategy::None, ..CmaesSettings::in_box(vec![0.0, 0.0], vec![1e-5, 1e4]) };
    let r = maximise(
        &settings,
        minimise_to_max(|x: &[f64]| ((x[0] - 3e-6) / 1e-6).powi(2) + ((x[1] - 2e3) / 1e3).powi(2)),
    )?;
    assert!(r.converged, "{r:?}");
    assert!((r.best_x[0] - 3e-6).abs() < 1e-11 && (r.best_x[1] - 2e3).abs() < 1e-2, "{r:?}");
    Ok(())
}

#[test]
fn cancel_flag_stops_after_that_generation() -> Result<(), OptimError> {
    let settings = CmaesSettings::new(vec![1.0; 4], 1.0);
    let flag = Arc::clone(&settings.cancel);
    let r = maximise_with(&settings, minimise_to_max(sphere), |p: &Progress<'_>| {
        if p.generation == 4 {
            flag.store(true, Ordering::Release);
        }
        ControlFlow::Continue(())
    })?;
    assert_eq!(r.termination, Termination::Cancelled);
    assert!(!r.converged);
    assert_eq!(r.generations, 5);
    assert_eq!(r.evaluations, 5 * CmaesSettings::default_population(4));
    Ok(())
}

#[test]
fn cancel_flag_set_beforehand_still_runs_one_generation() -> Result<(), OptimError> {
    let settings = CmaesSettings::new(vec![1.0; 2], 1.0);
    settings.cancel.store(true, Ordering::Release);
    let r = maximise(&settings, minimise_to_max(sphere))?;
    assert_eq!((r.termination, r.generations), (Termination::Cancelled, 1));
    assert!(r.best_value.is_finite());
    Ok(())
}

#[test]
fn budget_is_never_exceeded() -> Result<(), OptimError> {
    for budget in [6, 7, 100, 1_000, 2_345] {
        let calls = RefCell::new(0_usize);
        let settings =
            CmaesSettings { max_evaluations: budget, ..CmaesSettings::in_box(vec![-5.12; 2], vec![5.12; 2]) };
        let r = maximise(&settings, |points: &[Vec<f64>]| {
            *calls.borrow_mut() += points.len();
            points.iter().map(|p| -rastrigin(p)).collect()
        })?;
        assert_eq!(*calls.borrow(), r.evaluations);
        assert!(r.evaluations <= budget, "{budget}: {r:?}");
        let largest = r.runs.iter().map(|run| run.population).max().unwrap_or(0);
        assert!(r.evaluations + 2 * largest > budget, "{budget}: {r:?}");
        assert_eq!(r.termination, Termination::MaxEvaluations);
        assert!(!r.converged);
    }
    Ok(())
}

#[test]
fn past_deadline_stops_after_first_generation() -> Result<(), OptimError> {
    let settings = CmaesSettings { deadline: Some(Instant::now()), ..CmaesSettings::new(vec![1.0; 3], 1.0) };
    let r = maximise(&settings, minimise_to_max(sphere))?;
    assert_eq!((r.termination, r.generations), (Termination::Deadline, 1));
    Ok(())
}

#[test]
fn ipop_doubles_the_population() -> Result<(), OptimError> {
    let settings =
        CmaesSettings { restarts: RestartStrategy::Ipop, max_restarts: 3, ..CmaesSettings::new(vec![1.0; 3], 1.0) };
    let r = maximise(&settings, minimise_to_max(sphere))?;
    let pops: Vec<usize> = r.runs.iter().map(|run| run.population).collect();
    assert_eq!(pops, vec![7, 14, 28, 56]);
    assert_eq!(r.restarts, 3);
    assert_eq!(r.termination, Termination::Converged);
    assert!(r.converged);
    Ok(())
}

#[test]
fn restart_patience_ends_the_restarts_that_gain_nothing() -> Result<(), OptimError> {
    // The sphere has one optimum: the first run finds it, so no restart can gain 1e-6 on it, and the search ends
    // after `patience` restarts instead of the nine IPOP would otherwise make.
    let base =
        CmaesSettings { restarts: RestartStrategy::Ipop, max_restarts: 9, ..CmaesSettings::new(vec![1.0; 3], 1.0) };
    let patient = CmaesSettings { restart_patience: Some(2), restart_min_gain: 1e-6, ..base.clone() };
    let r = maximise(&patient, minimise_to_max(sphere))?;
    assert_eq!(r.runs.len(), 3, "{:?}", r.runs);
    assert_eq!(r.termination, Termination::Converged);
    assert!(r.converged && -r.best_value < 1e-10);
    // Without patience IPOP restarts until its budget ends (the next doubled population would not fit).
    let all = maximise(&base, minimise_to_max(sphere))?;
    assert!(all.runs.len() > 5, "{:?}", all.runs);
    // A gain resets the count: the first restart (IPOP's λ = 14) finds values 1 higher, then two restarts gain
    // nothing, and the search ends after four runs.
    let r = maximise(&patient, |points: &[Vec<f64>]| {
        let bonus = if points.len() == 14 { 1.0 } else { 0.0 };
        points.iter().map(|p| bonus - sphere(p)).collect()
    })?;
    let pops: Vec<usize> = r.runs.iter().map(|run| run.population).collect();
    assert_eq!(pops, vec![7, 14, 28, 56]);
    assert_eq!(r.termination, Termination::Converged);
    assert_eq!(
        error_of(&CmaesSettings { restart_patience: Some(0), ..base })
            .map(|e| e.to_string().contains("restart_patience")),
        Some(true)
    );
    Ok(())
}

#[test]
fn bipop_interleaves_regimes() -> Result<(), OptimError> {
    let settings = CmaesSettings {
        max_restarts: 4,
        max_evaluations: 1_000_000,
        ..CmaesSettings::in_box(vec![-5.12; 3], vec![5.12; 3])
    };
    let r = maximise(&settings, minimise_to_max(rastrigin))?;
    assert_eq!(r.runs[0].regime, Regime::Initial);
    assert_eq!(r.runs[1].regime, Regime::Large);
    let large: Vec<usize> = r.runs.iter().filter(|run| run.regime == Regime::Large).map(|run| run.population).collect();
    assert_eq!(large, vec![14, 28, 56, 112]);
    let small: Vec<&RunSummary> = r.runs.iter().filter(|run| run.regime == Regime::Small).collect();
    assert!(!small.is_empty());
    assert!(small.iter().all(|run| run.population >= 7 && run.population <= 56));
    assert!(small.iter().all(|run| run.sigma0 <= 0.3 && run.sigma0 >= 0.003));
    let small_evals: usize = small.iter().map(|run| run.evaluations).sum();
    let large_evals: usize = r.runs.iter().filter(|run| run.regime == Regime::Large).map(|run| run.evaluations).sum();
    // The small regime stops getting runs once it has used as much as the large one.
    let last_small = small.last().map_or(0, |run| run.evaluations);
    assert!(small_evals - last_small < large_evals);
    assert_eq!(r.restarts, r.runs.len() - 1);
    Ok(())
}

#[test]
fn nan_values_rank_last() -> Result<(), OptimError> {
    // NaN wherever x0 < 0: the search must still find the optimum at (1, 1).
    let settings = CmaesSettings { restarts: RestartStrategy::None, ..CmaesSettings::new(vec![2.0, 2.0], 1.0) };
    let r = maximise(&settings, |points: &[Vec<f64>]| {
        points
            .iter()
            .map(|p| if p[0] < 0.0 { f64::NAN } else { -((p[0] - 1.0).powi(2) + (p[1] - 1.0).powi(2)) })
            .collect()
    })?;
    assert!(-r.best_value < 1e-10, "{r:?}");
    Ok(())
}

#[test]
fn all_nan_objective_terminates() -> Result<(), OptimError> {
    let settings = CmaesSettings::new(vec![0.0; 2], 1.0);
    let r = maximise(&settings, |points: &[Vec<f64>]| vec![f64::NAN; points.len()])?;
    assert!(r.best_value.is_infinite() && r.best_value < 0.0);
    assert!(r.evaluations <= settings.max_evaluations);
    Ok(())
}

fn error_of(settings: &CmaesSettings) -> Option<OptimError> {
    maximise(settings, minimise_to_max(sphere)).err()
}

#[test]
fn invalid_vectors_are_errors() {
    let ok = CmaesSettings::new(vec![0.0; 2], 1.0);
    let with = |f: fn(&mut CmaesSettings)| {
        let mut s = ok.clone();
        f(&mut s);
        error_of(&s)
    };
    assert_eq!(error_of(&CmaesSettings::default()), Some(OptimError::ZeroDimension));
    let e = with(|s| s.scale = vec![1.0]);
    assert!(matches!(e, Some(OptimError::DimensionMismatch { field: "scale", expected: 2, found: 1 })));
    let e = with(|s| s.upper = vec![1.0; 3]);
    assert!(matches!(e, Some(OptimError::DimensionMismatch { field: "upper", .. })));
    let e = with(|s| (s.lower, s.upper) = (vec![0.0, 2.0], vec![1.0, 1.0]));
    assert!(matches!(e, Some(OptimError::InvertedBounds { index: 1, .. })));
    let e = with(|s| s.mean = vec![0.0, f64::NAN]);
    assert!(matches!(e, Some(OptimError::NonFinite { field: "mean", index: 1, .. })));
    let e = with(|s| s.scale = vec![1.0, f64::INFINITY]);
    assert!(matches!(e, Some(OptimError::NonFinite { field: "scale", index: 1, .. })));
    let e = with(|s| s.scale = vec![1.0, 0.0]);
    assert!(matches!(e, Some(OptimError::NotPositive { field: "scale", index: 1, .. })));
    let e = with(|s| s.lower = vec![f64::INFINITY, 0.0]);
    assert!(matches!(e, Some(OptimError::InvalidBound { field: "lower", index: 0, .. })));
    let e = with(|s| s.upper = vec![f64::NAN, 0.0]);
    assert!(matches!(e, Some(OptimError::InvalidBound { field: "upper", index: 0, .. })));
    // Infinite bounds in the unbounded direction are fine.
    let open = CmaesSettings { lower: vec![f64::NEG_INFINITY, 0.0], upper: vec![f64::INFINITY, f64::INFINITY], ..ok };
    assert!(open.validate().is_ok());
}

#[test]
fn invalid_scalars_are_errors() {
    let ok = CmaesSettings::new(vec![0.0; 2], 1.0);
    for sigma in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        let e = error_of(&CmaesSettings { sigma, ..ok.clone() });
        assert!(matches!(e, Some(OptimError::InvalidSetting { field: "sigma", .. })));
    }
    let e = error_of(&CmaesSettings { tol_x: -1.0, ..ok.clone() });
    assert!(matches!(e, Some(OptimError::InvalidSetting { field: "tol_x", .. })));
    let e = error_of(&CmaesSettings { tol_fun: f64::NAN, ..ok.clone() });
    assert!(matches!(e, Some(OptimError::InvalidSetting { field: "tol_fun", .. })));
    let e = error_of(&CmaesSettings { target: Some(f64::NAN), ..ok.clone() });
    assert!(matches!(e, Some(OptimError::InvalidSetting { field: "target", .. })));
    let e = error_of(&CmaesSettings { population: Some(1), ..ok.clone() });
    assert_eq!(e, Some(OptimError::PopulationTooSmall { population: 1, minimum: 2 }));
    let e = error_of(&CmaesSettings { max_evaluations: 5, ..ok });
    assert_eq!(e, Some(OptimError::BudgetTooSmall { budget: 5, population: 6 }));
}

#[test]
fn wrong_objective_length_is_an_error() {
    let settings = CmaesSettings::new(vec![0.0; 2], 1.0);
    let err = maximise(&settings, |points: &[Vec<f64>]| vec![0.0; points.len() - 1]).err();
    assert_eq!(err, Some(OptimError::ObjectiveLength { expected: 6, found: 5 }));
}

#[test]
fn one_dimensional_and_minimal_population() -> Result<(), OptimError> {
    let settings =
        CmaesSettings { population: Some(2), restarts: RestartStrategy::None, ..CmaesSettings::new(vec![3.0], 1.0) };
    let r = maximise(&settings, minimise_to_max(sphere))?;
    assert!(-r.best_value < 1e-10, "{r:?}");
    Ok(())
}
