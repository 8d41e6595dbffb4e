//! `[arm_clearance]`: the devices' links as capsules at the inverse-kinematics pose of EW points, against a
//! brute-force distance written here (points along each link to a box, by their closed-form distance), an
//! obstacle the arm must pass through (infeasible, not an error), and a search that moves the arm clear.

use std::ops::ControlFlow;

use muplace_core::{Device, Point};
use muplace_spec::{EvaluateOverrides, OptimiseOverrides};

use crate::common;

/// One Omni below and behind a sphere of radius 15 mm at the origin, a box beside its arm, and the arm check with
/// capsules of 5 mm, at every point of the 4 mm sampling (the sphere has about 220: fewer than `samples`).
const BESIDE: &str = r#"
[evaluate]
resolution = 4.0
[[device]]
name = "scope"
model = "phantom-omni"
[device.mount]
position = [0.0, -100.0, -150.0]
[[part]]
shape = "sphere"
radius = 15.0
[[obstacle]]
name = "block"
shape = "box"
size = [40.0, 40.0, 40.0]
position = [60.0, -40.0, -70.0]
[arm_clearance]
radius = 5.0
samples = 1000
"#;

/// The distance from `p` to the axis-aligned box of centre `c` and half sizes `h` (0 inside).
fn point_box(p: &Point, c: [f64; 3], h: [f64; 3]) -> f64 {
    (0..3).map(|k| ((p[k] - c[k]).abs() - h[k]).max(0.0).powi(2)).sum::<f64>().sqrt()
}

/// The distance from the segment `[a, b]` to the box, by 20 001 points along it (the distance is within half a
/// step, < 0.01 mm here, of the true one), less the capsule's radius.
fn capsule_box(a: &Point, b: &Point, radius: f64, c: [f64; 3], h: [f64; 3]) -> f64 {
    let n = 20_000;
    (0..=n).map(|i| point_box(&(a + (b - a) * (f64::from(i) / f64::from(n))), c, h)).fold(f64::INFINITY, f64::min)
        - radius
}

#[test]
fn the_arm_check_is_the_brute_force_capsule_distance() {
    let spec = common::spec(BESIDE);
    let report = spec.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    let arm = report.arm_clearance.as_ref().unwrap_or_else(|| unreachable!("the spec asks for the check"));
    // Brute force over the 4 mm sampling of the part: the Omni's links at the pose reaching each point (the
    // kinematics' own inverse), in the simulator frame (the mount is a translation).
    let omni = muplace_core::catalogue_device("phantom-omni").unwrap_or_else(|e| unreachable!("{e}"));
    let mount = nalgebra::Vector3::new(0.0, -100.0, -150.0);
    let sampled = spec.sample(4.0).unwrap_or_else(|e| unreachable!("{e}"));
    let (centre, half) = ([60.0, -40.0, -70.0], [20.0, 20.0, 20.0]);
    let mut want = f64::INFINITY;
    let mut reached = 0;
    for i in 0..sampled.len() {
        let p = sampled.centroid() + sampled.relative(i);
        let local = p - mount;
        if !omni.reachable(&local) {
            continue;
        }
        reached += 1;
        for [a, b] in omni.linkage_reaching(&local) {
            want = want.min(capsule_box(&(a + mount), &(b + mount), 5.0, centre, half));
        }
    }
    assert!(reached == sampled.len() && reached > 150, "the hand mount reaches the sphere: {reached}");
    assert!(want > 10.0 && want < 60.0, "the block is beside the arm, not touching it: {want}");
    let got = arm.smallest_mm.unwrap_or(f64::NAN);
    assert!((got - want).abs() < 0.01, "{arm:?} vs brute force {want}");
    assert_eq!((arm.points_checked, arm.samples, arm.blocked), (reached, sampled.len(), 0));
    assert_eq!((arm.device.as_deref(), arm.against.as_deref()), (Some("scope"), Some("block")));
    assert!(!arm.intersecting && arm.radius_mm == 5.0 && arm.required_mm == 0.0, "{arm:?}");
    // The point that gave it is one of the sphere's.
    let p = arm.point_mm.unwrap_or_else(|| unreachable!("a point gave it"));
    assert!(p.iter().map(|v| v * v).sum::<f64>().sqrt() <= 15.0, "{p:?}");
    assert!(report.feasible, "{report:?}");
    // Asking for more clearance than there is makes the setup infeasible, with the shortfall in the message.
    let strict =
        common::spec(&BESIDE.replace("samples = 1000", &format!("samples = 1000\nclearance = {}", want + 5.0)));
    let report = strict.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    let arm = report.arm_clearance.as_ref().unwrap_or_else(|| unreachable!("checked"));
    assert!(!report.feasible && arm.blocked > 0 && !arm.intersecting, "{report:?}");
    let message = report.message.unwrap_or_default();
    assert!(message.contains("arm of scope comes within") && message.contains("block"), "{message}");
}

/// The same Omni with a wall between it and its part: every pose's arm passes through the wall.
fn walled(extra: &str) -> String {
    format!(
        r#"
[evaluate]
resolution = 4.0
[[device]]
name = "scope"
model = "phantom-omni"
[device.mount]
position = [0.0, -100.0, -150.0]
{extra}
[[part]]
shape = "sphere"
radius = 15.0
[[obstacle]]
name = "wall"
shape = "box"
size = [600.0, 600.0, 10.0]
position = [0.0, 0.0, -50.0]
[arm_clearance]
radius = 5.0
"#
    )
}

#[test]
fn an_obstacle_through_the_arm_is_infeasible_with_a_message_not_an_error() {
    let spec = common::spec(&walled(""));
    let report = spec.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    let arm = report.arm_clearance.as_ref().unwrap_or_else(|| unreachable!("checked"));
    assert!(!report.feasible, "{report:?}");
    assert!(arm.intersecting && arm.smallest_mm == Some(0.0), "{arm:?}");
    assert_eq!(arm.blocked, arm.points_checked);
    assert!(arm.points_checked > 0 && arm.samples <= muplace_spec::DEFAULT_ARM_SAMPLES, "{arm:?}");
    let message = report.message.unwrap_or_default();
    assert!(message.contains("the arm of scope passes through wall"), "{message}");
    // The bodies themselves keep clear of the wall: only the arm breaks the setup.
    let c = report.clearance.as_ref().unwrap_or_else(|| unreachable!("a body and an obstacle"));
    assert!(!c.intersecting, "{c:?}");
    // One point per device is enough to fail, however thin the part is at that spacing.
    let one = common::spec(&walled("").replace("radius = 5.0\n", "radius = 5.0\nsamples = 1\n"));
    let report = one.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    let arm = report.arm_clearance.as_ref().unwrap_or_else(|| unreachable!("checked"));
    assert_eq!((arm.samples, arm.blocked), (1, 1), "{arm:?}");
    // Without the check the same setup is feasible.
    let unchecked = common::spec(&walled("").replace("[arm_clearance]\nradius = 5.0\n", ""));
    let report = unchecked.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(report.feasible && report.arm_clearance.is_none(), "{report:?}");
}

/// A bar in front of the Omni, along y: at x = 0 its arm passes through the bar; the mount may slide along x.
const BAR: &str = r#"
[evaluate]
resolution = 4.0
[optimise]
seed = 1
[[device]]
name = "scope"
model = "phantom-omni"
[device.mount]
position = [0.0, -100.0, -150.0]
dof = ["x"]
bounds = { x = [-120.0, 120.0] }
[[part]]
shape = "sphere"
radius = 10.0
[[obstacle]]
name = "bar"
shape = "box"
size = [20.0, 600.0, 20.0]
position = [0.0, 0.0, -50.0]
[arm_clearance]
radius = 5.0
"#;

#[test]
fn the_search_treats_the_arm_check_as_a_constraint() {
    let spec = common::spec(BAR);
    let o = OptimiseOverrides { budget: Some(600), ..OptimiseOverrides::default() };
    let run = spec.optimise_devices(&o, &mut |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
    let baseline = run.report.baseline.arm_clearance.as_ref().unwrap_or_else(|| unreachable!("checked"));
    assert!(baseline.intersecting && !run.report.baseline.feasible, "{:?}", run.report.baseline);
    let best = &run.report.best;
    let arm = best.arm_clearance.as_ref().unwrap_or_else(|| unreachable!("checked"));
    assert!(best.feasible && arm.blocked == 0 && arm.points_checked > 0, "{best:?}");
    // Clear of the bar: the arm's plane turns away from x = 0 by more than the bar's half width and the radius.
    assert!(run.mounts[0].translation.x.abs() > 15.0, "{:?}", run.mounts[0]);
}
