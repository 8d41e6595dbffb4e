//! Specs with several devices (`[[device]]`): the mount-inverse mapping against a hand computation, the joint
//! search against one-device searches of decoupled parts, determinism, the infeasible case, and the refusals of
//! one-device runs.

use std::ops::ControlFlow;

use muplace_spec::{EvaluateOverrides, OptimiseOverrides, Spec};

use crate::common::spec;

/// A sphere of radius 20 mm centred at (5, 30, 40) mm in the simulator frame, for one device mounted at
/// t = (−145, −20, 40) mm and turned +90° about the simulator's y axis.
const TURNED: &str = r#"
[evaluate]
resolution = 2.0
[[device]]
name = "turned"
model = "phantom-omni"
[device.mount]
position = [-145.0, -20.0, 40.0]
rotate = [{ axis = "y", deg = 90.0 }]
[[part]]
shape = "sphere"
radius = 20.0
position = [5.0, 30.0, 40.0]
"#;

#[test]
fn a_device_sees_its_parts_at_the_inverse_of_its_mount() {
    let report = spec(TURNED).evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    let device = &report.devices[0].evaluation;
    // By hand: M = Ry(90°) has rows (0, 0, 1), (0, 1, 0), (−1, 0, 0); the sphere's CG seen from the device is
    // Mᵀ·(CG − t) = Mᵀ·(150, 50, 0) = (0, 50, 150), and the EW is turned by Mᵀ, rows (0, 0, −1), (0, 1, 0), (1, 0, 0).
    let want_position = [0.0, 50.0, 150.0];
    let want_rotation = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]];
    for (k, want_row) in want_rotation.iter().enumerate() {
        assert!((device.placement.position_mm[k] - want_position[k]).abs() < 1e-9, "{:?}", device.placement);
        for (got, want) in device.placement.rotation_matrix[k].iter().zip(want_row) {
            assert!((got - want).abs() < 1e-12, "{:?}", device.placement.rotation_matrix);
        }
    }
    // The report's mount is the spec's: the device's origin at t, turned +90° about y.
    let t = [-145.0, -20.0, 40.0];
    for (got, want) in device.mount.origin_mm.iter().zip(t) {
        assert!((got - want).abs() < 1e-9, "{:?}", device.mount);
    }
    assert!((device.mount.rotate_xyz_deg[1] - 90.0).abs() < 1e-9, "{:?}", device.mount);
    // And μ_v is the one-device spec's at that hand-computed placement (the EW turned −90° about the device's y).
    let one = spec(
        "[evaluate]\nresolution = 2.0\n[[part]]\nshape = \"sphere\"\nradius = 20.0\nposition = [5.0, 30.0, 40.0]\n\
         [placement]\nposition = [0.0, 50.0, 150.0]\nrotate = [{ axis = \"y\", deg = -90.0 }]\n",
    )
    .evaluate(&EvaluateOverrides::default())
    .unwrap_or_else(|e| unreachable!("{e}"));
    assert!(one.mu_v > 0.3 && one.reachable_fraction == 1.0, "the hand placement is well inside the RW: {one:?}");
    assert!((device.mu_v - one.mu_v).abs() < 1e-12, "{} vs {}", device.mu_v, one.mu_v);
    assert_eq!(device.samples, one.samples);
    assert!(report.feasible && report.message.is_none());
    assert_eq!((report.objective.as_str(), report.value), ("min", device.mu_v));
}

/// Two devices whose parts are 1 m apart: a 60 mm cube for "left", a sphere of radius 35 mm for "right".
fn decoupled(objective: &str) -> String {
    format!(
        r#"
objective = "{objective}"
[evaluate]
resolution = 4.0
[[device]]
name = "left"
model = "phantom-omni"
[device.mount]
position = [0.0, -100.0, -150.0]
dof = ["x", "y", "z"]
[[device]]
name = "right"
model = "phantom-omni"
[device.mount]
position = [1000.0, -100.0, -150.0]
dof = ["x", "y", "z"]
[[part]]
name = "cube"
shape = "box"
size = [60.0, 60.0, 60.0]
devices = ["left"]
[[part]]
name = "ball"
shape = "sphere"
radius = 35.0
position = [1000.0, 0.0, 0.0]
devices = ["right"]
"#
    )
}

/// The one-device optimum of one part over translations only.
fn one_device_optimum(part: &str) -> f64 {
    let text = format!(
        "[evaluate]\nresolution = 4.0\n{part}\n[placement]\nposition = [0.0, 100.0, 150.0]\n[optimise]\ndof = [\"x\", \"y\", \"z\"]\n"
    );
    let optimised = spec(&text)
        .optimise(&OptimiseOverrides::default(), &mut |_| ControlFlow::Continue(()))
        .unwrap_or_else(|e| unreachable!("{e}"));
    assert!(optimised.report.feasible);
    optimised.report.best.mu_v
}

#[test]
fn decoupled_devices_reach_their_one_device_optima() {
    let joint = spec(&decoupled("sum"))
        .optimise_devices(&OptimiseOverrides::default(), &mut |_| ControlFlow::Continue(()))
        .unwrap_or_else(|e| unreachable!("{e}"));
    let r = &joint.report;
    assert!(r.best.feasible, "{:?}", r.best.message);
    let cube = one_device_optimum("[[part]]\nshape = \"box\"\nsize = [60.0, 60.0, 60.0]\n");
    let ball = one_device_optimum("[[part]]\nshape = \"sphere\"\nradius = 35.0\n");
    let (left, right) = (r.best.devices[0].evaluation.mu_v, r.best.devices[1].evaluation.mu_v);
    assert!((left - cube).abs() < 0.002, "left {left} vs one-device {cube}");
    assert!((right - ball).abs() < 0.002, "right {right} vs one-device {ball}");
    assert!((r.best.value - (left + right)).abs() < 1e-12, "sum objective: {}", r.best.value);
    // The optimum beats the spec's own mounts, and the sensitivity is per device.
    assert!(r.best.value >= r.baseline.value);
    assert_eq!(r.sensitivity.len(), 2);
    assert!(r.sensitivity.iter().all(|s| s.moves.len() == 12));
}

#[test]
fn same_seed_same_mounts_whatever_the_thread_count() {
    let spec = spec(&decoupled("min"));
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap_or_else(|e| unreachable!("{e}"));
        pool.install(|| {
            let o = OptimiseOverrides { budget: Some(2000), ..OptimiseOverrides::default() };
            spec.optimise_devices(&o, &mut |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"))
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.mounts, b.mounts);
    assert_eq!(a.report.best.value.to_bits(), b.report.best.value.to_bits());
    assert_eq!(a.report.optimiser.evaluations, b.report.optimiser.evaluations);
    assert!(a.history.len() > 1 && a.history.iter().all(|g| g.placement.len() == 2));
}

#[test]
fn an_unreachable_setup_reports_infeasible_with_the_best_mounts_and_a_message() {
    // "far" may only stand 2 m from its part: nothing reaches it.
    let text = r#"
[[device]]
name = "near"
model = "phantom-omni"
[device.mount]
position = [0.0, -50.0, -150.0]
dof = ["x"]
bounds = { x = [-20.0, 20.0] }
[[device]]
name = "far"
model = "phantom-omni"
[device.mount]
position = [2000.0, -50.0, -150.0]
dof = ["x"]
bounds = { x = [1900.0, 2100.0] }
[[part]]
shape = "sphere"
radius = 20.0
"#;
    let spec = spec(text);
    let evaluated = spec.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(!evaluated.feasible);
    let message = evaluated.message.unwrap_or_default();
    assert!(message.contains("device \"far\" reaches 0.0 %"), "{message}");
    let o = OptimiseOverrides { budget: Some(500), ..OptimiseOverrides::default() };
    let optimised =
        spec.optimise_devices(&o, &mut |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(!optimised.report.best.feasible);
    assert!(optimised.report.best.message.is_some_and(|m| m.contains("\"far\"")));
    let x = optimised.mounts[1].translation.vector.x;
    assert!((1900.0..=2100.0).contains(&x), "the best mounts stay in bounds: {x}");
}

#[test]
fn one_device_runs_and_several_device_runs_refuse_each_others_specs() {
    let several = spec(TURNED);
    let e = several.evaluate(&EvaluateOverrides::default()).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("places 1 devices") || e.contains("[[device]]"), "{e}");
    assert!(several.optimise(&OptimiseOverrides::default(), &mut |_| ControlFlow::Continue(())).is_err());
    let one = spec("[[part]]\nshape = \"sphere\"\nradius = 3.0\n[placement]\nposition = [0.0, 0.0, 150.0]\n");
    let e = one.evaluate_devices(&EvaluateOverrides::default()).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("one device"), "{e}");
}

#[test]
fn the_bimanual_example_reads_and_evaluates() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/shoulder-bimanual.toml");
    let spec = Spec::from_file(&path).unwrap_or_else(|e| unreachable!("{e}"));
    let set = spec.devices.as_deref().unwrap_or_else(|| unreachable!("two devices"));
    assert_eq!(set.devices.iter().map(|d| d.name.as_str()).collect::<Vec<_>>(), ["scope", "instrument"]);
    assert_eq!(set.obstacles.len(), 1);
    // The scope works in both sub-workspaces, the instrument in the subacromial space only.
    assert_eq!(set.devices[0].workspace.names(), ["glenohumeral", "subacromial"]);
    assert_eq!(set.devices[1].workspace.names(), ["subacromial"]);
    let report = spec.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(report.devices[0].evaluation.parts.len(), 2);
    assert_eq!(report.devices[1].evaluation.parts.len(), 1);
    // The scope stands at t = (−125, −70, −105) mm turned +20° about y (M) and works in the whole shoulder: it
    // sees the shoulder's centroid at Mᵀ·(CG − t).
    let one = Spec::from_file(&path.with_file_name("shoulder.toml")).unwrap_or_else(|e| unreachable!("{e}"));
    let centroid = one.sample(2.0).unwrap_or_else(|e| unreachable!("{e}")).centroid();
    let (sin, cos) = 20f64.to_radians().sin_cos();
    let d = [centroid[0] + 125.0, centroid[1] + 70.0, centroid[2] + 105.0];
    // Mᵀ for Ry: rows (cos, 0, −sin), (0, 1, 0), (sin, 0, cos).
    let want = [cos * d[0] - sin * d[2], d[1], sin * d[0] + cos * d[2]];
    let scope = &report.devices[0].evaluation;
    for k in 0..3 {
        assert!((scope.placement.position_mm[k] - want[k]).abs() < 1e-9, "{:?} vs {want:?}", scope.placement);
    }
    // The hand placement is a working one: both devices reach all their parts and the bodies keep 20 mm; the
    // closest pair is the two bases, at the brute-force distance.
    assert!(report.feasible, "{report:?}");
    assert!(report.devices.iter().all(|d| d.evaluation.reachable_fraction == 1.0), "{report:?}");
    let c = report.clearance.as_ref().unwrap_or_else(|| unreachable!("bodies to check"));
    let body = |k: usize| -> Vec<brute::Placed> {
        let d = &set.devices[k];
        d.device.collision_body().iter().map(|s| brute::place(s, &d.mount)).collect()
    };
    let want = brute::between(&body(0), &body(1), 1.0);
    assert!(c.smallest_mm <= want + 1e-9 && c.smallest_mm >= want - 0.75, "{c:?} vs brute force {want}");
    assert!(c.smallest_mm >= 20.0 && c.required_mm == 20.0, "{c:?}");
    assert_eq!(c.between, ["scope", "instrument"]);
    // The optimised setup keeps them too.
    let o = OptimiseOverrides { budget: Some(4000), ..OptimiseOverrides::default() };
    let run = spec.optimise_devices(&o, &mut |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
    let best = &run.report.best;
    let c = best.clearance.as_ref().unwrap_or_else(|| unreachable!("bodies to check"));
    assert!(best.feasible && c.smallest_mm >= 20.0, "{best:?}");
    assert!(best.value >= report.value - 1e-9, "{} < baseline {}", best.value, report.value);
}

/// An independent distance oracle for collision bodies: the exact distance from a point to a box, cylinder (axis
/// local y) or ball, and points on a solid's surface at a spacing of at most `h` mm.
mod brute {
    use muplace_core::{BodyShape, BodySolid};
    use nalgebra::{Isometry3, Point3, Translation3, Vector3};

    /// A solid placed in the simulator frame: its shape and solid frame → simulator frame.
    pub struct Placed {
        pub shape: BodyShape,
        pub pose: Isometry3<f64>,
    }

    pub fn place(solid: &BodySolid, mount: &Isometry3<f64>) -> Placed {
        let local = Isometry3::from_parts(Translation3::from(Vector3::from(solid.centre_mm)), solid.rotation);
        Placed { shape: solid.shape, pose: mount * local }
    }

    /// The exact distance from `p` (simulator frame) to the solid (0 inside).
    pub fn distance(s: &Placed, p: &Point3<f64>) -> f64 {
        let q = s.pose.inverse_transform_point(p);
        match s.shape {
            BodyShape::Box { size_mm } => {
                (0..3).map(|k| (q[k].abs() - size_mm[k] / 2.0).max(0.0).powi(2)).sum::<f64>().sqrt()
            }
            BodyShape::Cylinder { radius_mm, height_mm } => {
                let radial = (q.x.hypot(q.z) - radius_mm).max(0.0);
                let axial = (q.y.abs() - height_mm / 2.0).max(0.0);
                radial.hypot(axial)
            }
            BodyShape::Sphere { radius_mm } => (q.coords.norm() - radius_mm).max(0.0),
        }
    }

    /// Points of the solid's surface (simulator frame), no point of the surface farther than `h` from one.
    pub fn surface(s: &Placed, h: f64) -> Vec<Point3<f64>> {
        let steps = |len: f64| {
            let n = (len / h).ceil().max(1.0) as usize;
            (0..=n).map(move |i| -len / 2.0 + len * i as f64 / n as f64)
        };
        let mut out = Vec::new();
        match s.shape {
            BodyShape::Box { size_mm } => {
                for face in 0..3 {
                    let (a, b) = ((face + 1) % 3, (face + 2) % 3);
                    for side in [-1.0, 1.0] {
                        for u in steps(size_mm[a]) {
                            for v in steps(size_mm[b]) {
                                let mut q = [0.0; 3];
                                q[face] = side * size_mm[face] / 2.0;
                                q[a] = u;
                                q[b] = v;
                                out.push(s.pose * Point3::from(q));
                            }
                        }
                    }
                }
            }
            BodyShape::Cylinder { radius_mm, height_mm } => {
                let turns = (std::f64::consts::TAU * radius_mm / h).ceil() as usize;
                for i in 0..turns {
                    let phi = std::f64::consts::TAU * i as f64 / turns as f64;
                    for y in steps(height_mm) {
                        out.push(s.pose * Point3::new(radius_mm * phi.cos(), y, radius_mm * phi.sin()));
                    }
                    for r in steps(2.0 * radius_mm).filter(|r| *r >= 0.0) {
                        for y in [-height_mm / 2.0, height_mm / 2.0] {
                            out.push(s.pose * Point3::new(r * phi.cos(), y, r * phi.sin()));
                        }
                    }
                }
            }
            BodyShape::Sphere { radius_mm } => {
                let rings = (std::f64::consts::PI * radius_mm / h).ceil() as usize;
                for i in 0..=rings {
                    let theta = std::f64::consts::PI * i as f64 / rings as f64;
                    let around = ((std::f64::consts::TAU * radius_mm * theta.sin() / h).ceil() as usize).max(1);
                    for j in 0..around {
                        let phi = std::f64::consts::TAU * j as f64 / around as f64;
                        let d = Vector3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                        out.push(s.pose * Point3::from(d * radius_mm));
                    }
                }
            }
        }
        out
    }

    /// The smallest distance between two bodies: every surface point of `a` against `b` exactly.
    pub fn between(a: &[Placed], b: &[Placed], h: f64) -> f64 {
        a.iter()
            .flat_map(|s| surface(s, h))
            .map(|p| b.iter().map(|s| distance(s, &p)).fold(f64::INFINITY, f64::min))
            .fold(f64::INFINITY, f64::min)
    }
}

/// Two Omnis turned about the vertical and a table top below them, placed by hand.
const BODIES: &str = r#"
clearance = 5.0
[evaluate]
resolution = 4.0
[[device]]
name = "left"
model = "phantom-omni"
[device.mount]
position = [0.0, 0.0, 0.0]
rotate = [{ axis = "y", deg = 30.0 }]
[[device]]
name = "right"
model = "phantom-omni"
[device.mount]
position = [240.0, 30.0, 80.0]
rotate = [{ axis = "y", deg = -20.0 }, { axis = "x", deg = 5.0 }]
[[part]]
shape = "sphere"
radius = 20.0
position = [100.0, 0.0, 150.0]
[[obstacle]]
name = "table"
shape = "box"
size = [800.0, 20.0, 600.0]
position = [0.0, -160.0, 300.0]
"#;

#[test]
fn the_reported_clearance_is_the_brute_force_distance_between_the_bodies() {
    let spec = spec(BODIES);
    let set = spec.devices.as_deref().unwrap_or_else(|| unreachable!("two devices"));
    let body = |k: usize| -> Vec<brute::Placed> {
        let d = &set.devices[k];
        d.device.collision_body().iter().map(|s| brute::place(s, &d.mount)).collect()
    };
    let table = [brute::Placed {
        shape: muplace_core::BodyShape::Box { size_mm: [800.0, 20.0, 600.0] },
        pose: nalgebra::Isometry3::translation(0.0, -160.0, 300.0),
    }];
    let h = 1.0;
    let pairs = [
        (brute::between(&body(0), &body(1), h), ["left", "right"]),
        (brute::between(&body(0), &table, h), ["left", "table"]),
        (brute::between(&body(1), &table, h), ["right", "table"]),
    ];
    let (want, names) = pairs.iter().fold((f64::INFINITY, ["", ""]), |a, b| if b.0 < a.0 { *b } else { a });
    assert!(want > 5.0 && want < 100.0, "the hand placement keeps the bodies apart, closer than 100 mm: {pairs:?}");
    let report = spec.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    let c = report.clearance.unwrap_or_else(|| unreachable!("bodies to check"));
    // The sampled distance is at least the true one and at most h·√2/2 above it (a point of the closest face lies
    // within that of a sample; the cylinder's chords add less than 0.01 mm at h = 1 mm).
    assert!(c.smallest_mm <= want + 1e-9 && c.smallest_mm >= want - 0.75, "{c:?} vs brute force {want} ({names:?})");
    assert_eq!(c.between, names.map(str::to_owned));
    assert!(!c.intersecting && c.required_mm == 5.0);
}

/// Two Omnis side by side whose mount bounds keep their origins within 40 mm of each other along x: their bases,
/// 167.4 mm wide, must overlap.
const MUST_OVERLAP: &str = r#"
[evaluate]
resolution = 4.0
[[device]]
name = "left"
model = "phantom-omni"
[device.mount]
position = [-10.0, -100.0, -150.0]
dof = ["x"]
bounds = { x = [-20.0, 0.0] }
[[device]]
name = "right"
model = "phantom-omni"
[device.mount]
position = [10.0, -100.0, -150.0]
dof = ["x"]
bounds = { x = [0.0, 20.0] }
[[part]]
shape = "sphere"
radius = 20.0
"#;

#[test]
fn bodies_that_must_overlap_report_infeasible_with_the_best_mounts_and_a_message() {
    let spec = spec(MUST_OVERLAP);
    let evaluated = spec.evaluate_devices(&EvaluateOverrides::default()).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(!evaluated.feasible);
    let o = OptimiseOverrides { budget: Some(300), ..OptimiseOverrides::default() };
    let run = spec.optimise_devices(&o, &mut |_| ControlFlow::Continue(())).unwrap_or_else(|e| unreachable!("{e}"));
    let best = &run.report.best;
    assert!(!best.feasible, "{best:?}");
    let message = best.message.as_deref().unwrap_or_default();
    assert!(message.contains("left") && message.contains("right") && message.contains("intersect"), "{message}");
    let c = best.clearance.as_ref().unwrap_or_else(|| unreachable!("bodies to check"));
    assert!(c.intersecting && c.smallest_mm < 0.0, "{c:?}");
    // The best placement found is reported, inside the bounds. The deepest overlap is the columns' (radius 70 mm,
    // level, at most 40 mm apart): at least 140 − 40 mm along x, less than their 107.45 mm height.
    assert!(run.mounts[0].translation.x >= -20.0 && run.mounts[1].translation.x <= 20.0, "{:?}", run.mounts);
    assert!(-c.smallest_mm >= 100.0 - 1e-6, "{c:?}");
}
