//! Integration tests of the placement search on fields whose optimum is known in closed form.
// Tests compare floats exactly where bit-identical results are the claim, and keep helpers terse.
#![expect(clippy::float_cmp, reason = "tests compare floats exactly where bit-identical results are the claim")]

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use muplace_core::{Device, ManipulabilityField, ManipulabilityIndex, PhantomDevice, Point, PointManipulability};
use muplace_geometry::{EffectiveWorkspace, EvaluationOptions, Mode, Part, Placement, SampledWorkspace, Shape};
use muplace_optim::{PlacementProblem, optimise_placement};
use nalgebra::{UnitQuaternion, Vector3};

/// μ = exp(−|p − c|² / 2s²) inside a ball of radius `reach` around `c`, unreachable outside: the best placement
/// of a ball-shaped EW puts its centre on `c`, whatever its turn.
struct Bump {
    centre: Point,
    width: f64,
    reach: f64,
    device: PhantomDevice,
}

impl ManipulabilityField for Bump {
    fn at(&self, user: &Point) -> PointManipulability {
        let d2 = (user - self.centre).norm_squared();
        PointManipulability {
            mu: (-d2 / (2.0 * self.width * self.width)).exp(),
            reachable: d2 <= self.reach * self.reach,
        }
    }
    fn index(&self) -> ManipulabilityIndex {
        ManipulabilityIndex::InverseCondition
    }
    fn device(&self) -> &dyn Device {
        &self.device
    }
}

fn sampled(shape: Shape, h: f64) -> SampledWorkspace {
    let ew = EffectiveWorkspace::new(vec![Part::new("ew", shape, [0.0; 3], UnitQuaternion::identity(), Mode::Add)])
        .unwrap_or_else(|e| unreachable!("{e}"));
    SampledWorkspace::sample(&ew, h).unwrap_or_else(|e| unreachable!("{e}"))
}

fn problem<'a>(
    fine: &'a SampledWorkspace,
    coarse: &'a SampledWorkspace,
    field: &'a Bump,
    free: [bool; 6],
) -> PlacementProblem<'a> {
    PlacementProblem {
        fine,
        medium: coarse,
        coarse,
        field,
        options: EvaluationOptions::default(),
        start: Placement::new([0.0, 0.0, 0.0], UnitQuaternion::identity()),
        free,
        yaw_axis: None,
        bounds: [[-100.0, 100.0], [-100.0, 100.0], [-100.0, 100.0]],
        max_tilt_deg: None,
        min_reachable: 1.0,
        seed: 3,
        budget: 3000,
        refine_budget: 300,
        polish_budget: 100,
        time_limit: None,
        cancel: Arc::new(AtomicBool::new(false)),
    }
}

fn bump() -> Bump {
    Bump { centre: Point::new(31.0, -17.0, 42.0), width: 30.0, reach: 60.0, device: PhantomDevice::omni() }
}

#[test]
fn finds_the_centre_of_a_bump_for_a_ball() {
    let field = bump();
    let (fine, coarse) = (
        sampled(Shape::sphere(20.0).unwrap_or_else(|e| unreachable!("{e}")), 2.0),
        sampled(Shape::sphere(20.0).unwrap_or_else(|e| unreachable!("{e}")), 5.0),
    );
    let result = optimise_placement(&problem(&fine, &coarse, &field, [true; 6]), |_| ControlFlow::Continue(()))
        .unwrap_or_else(|e| unreachable!("{e}"));
    let error = (result.placement.position - field.centre).norm();
    assert!(error < 0.5, "CG {} is {error} mm from the bump's centre", result.placement.position);
    assert!(result.feasible);
    assert!(result.history.windows(2).all(|w| w[1].evaluations >= w[0].evaluations));
}

#[test]
fn locked_degrees_of_freedom_keep_their_start_values() {
    let field = bump();
    let shape = || Shape::cuboid([30.0, 10.0, 10.0]).unwrap_or_else(|e| unreachable!("{e}"));
    let (fine, coarse) = (sampled(shape(), 2.0), sampled(shape(), 5.0));
    let mut p = problem(&fine, &coarse, &field, [true, false, true, false, false, false]);
    p.start = Placement::new([0.0, 5.0, 0.0], UnitQuaternion::from_scaled_axis(Vector3::y() * 0.3));
    let result = optimise_placement(&p, |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(result.placement.position.y, 5.0);
    assert!(result.placement.rotation.angle_to(&p.start.rotation) < 1e-12);
    assert!(
        (result.placement.position.x - field.centre.x).abs() < 1.0
            && (result.placement.position.z - field.centre.z).abs() < 1.0
    );
}

#[test]
fn the_observer_can_stop_the_search() {
    let field = bump();
    let shape = || Shape::sphere(10.0).unwrap_or_else(|e| unreachable!("{e}"));
    let (fine, coarse) = (sampled(shape(), 2.0), sampled(shape(), 5.0));
    let mut generations = 0;
    let result = optimise_placement(&problem(&fine, &coarse, &field, [true; 6]), |_| {
        generations += 1;
        if generations >= 2 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    })
    .unwrap_or_else(|e| unreachable!("{e}"));
    assert!(!result.converged);
    assert!(result.evaluations < 200, "{}", result.evaluations);
}

#[test]
fn a_run_that_ends_on_its_spread_says_converged_before_its_ceilings() {
    // The bump has one optimum: every stage ends on its spread long before the budgets (ceilings) are spent.
    let field = bump();
    let shape = || Shape::sphere(20.0).unwrap_or_else(|e| unreachable!("{e}"));
    let (fine, coarse) = (sampled(shape(), 2.0), sampled(shape(), 5.0));
    let mut p = problem(&fine, &coarse, &field, [true, true, true, false, false, false]);
    p.polish_budget = 10_000;
    let result = optimise_placement(&p, |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(result.converged, "{} evaluations", result.evaluations);
    let polish = result.history.iter().filter(|r| r.polish).count();
    assert!(polish > 0 && result.evaluations < p.budget + p.refine_budget + 1000, "{}", result.evaluations);
    assert!((result.placement.position - field.centre).norm() < 0.5);
}
