//! The clearance of a scene against independent oracles: closed forms (box–box, sphere–box, point–segment)
//! and a brute-force distance between dense surface samples of the solids, with inside tests written here.

use muplace_core::{BodyShape, BodySolid, Device, PhantomDevice, catalogue_device};
use muplace_geometry::clearance::{ArmQuery, Scene};
use muplace_geometry::{GeometryError, Point, Shape};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

fn solid(name: &str, shape: BodyShape, centre: [f64; 3], rotation: UnitQuaternion<f64>) -> BodySolid {
    BodySolid { name: name.into(), shape, centre_mm: centre, rotation, source: Some("test".into()), assumed: None }
}

fn cuboid(size: [f64; 3]) -> BodyShape {
    BodyShape::Box { size_mm: size }
}

fn iso(t: [f64; 3], rv_deg: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_scaled_axis(Vector3::from(rv_deg.map(f64::to_radians))),
    )
}

/// Surface samples of a solid in its own frame, and the largest distance from any surface point to its nearest
/// sample.
fn surface_samples(shape: &BodyShape, n: usize) -> (Vec<Point>, f64) {
    let mut points = Vec::new();
    let nf = n as f64;
    match *shape {
        BodyShape::Box { size_mm: [sx, sy, sz] } => {
            let h = [sx / 2.0, sy / 2.0, sz / 2.0];
            // Each face on an n × n grid including its edges.
            for axis in 0..3 {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                for side in [-1.0, 1.0] {
                    for i in 0..=n {
                        for j in 0..=n {
                            let mut p = [0.0; 3];
                            p[axis] = side * h[axis];
                            p[u] = -h[u] + 2.0 * h[u] * i as f64 / nf;
                            p[v] = -h[v] + 2.0 * h[v] * j as f64 / nf;
                            points.push(Point::from(p));
                        }
                    }
                }
            }
            let step = 2.0 * h.iter().copied().fold(0.0, f64::max) / nf;
            (points, step * std::f64::consts::FRAC_1_SQRT_2)
        }
        BodyShape::Cylinder { radius_mm: r, height_mm } => {
            let hh = height_mm / 2.0;
            let m = 4 * n;
            let dtheta = std::f64::consts::TAU / m as f64;
            for k in 0..m {
                let (s, c) = (k as f64 * dtheta).sin_cos();
                for j in 0..=n {
                    points.push(Point::new(r * c, -hh + height_mm * j as f64 / nf, r * s));
                }
                for j in 0..=n {
                    let rr = r * j as f64 / nf;
                    points.push(Point::new(rr * c, hh, rr * s));
                    points.push(Point::new(rr * c, -hh, rr * s));
                }
            }
            let arc = r * dtheta;
            let step = arc.max(height_mm / nf).max(r / nf);
            (points, step * std::f64::consts::FRAC_1_SQRT_2)
        }
        BodyShape::Sphere { radius_mm: r } => {
            let m = 4 * n;
            for i in 0..=2 * n {
                let phi = std::f64::consts::PI * i as f64 / (2.0 * nf);
                for k in 0..m {
                    let theta = std::f64::consts::TAU * k as f64 / m as f64;
                    points.push(Point::new(r * phi.sin() * theta.cos(), r * phi.cos(), r * phi.sin() * theta.sin()));
                }
            }
            (points, r * std::f64::consts::TAU / m as f64)
        }
    }
}

/// Whether a point of the solid's own frame lies inside it (closed forms).
fn inside(shape: &BodyShape, p: &Point) -> bool {
    match *shape {
        BodyShape::Box { size_mm: [sx, sy, sz] } => {
            p.x.abs() <= sx / 2.0 && p.y.abs() <= sy / 2.0 && p.z.abs() <= sz / 2.0
        }
        BodyShape::Cylinder { radius_mm, height_mm } => p.y.abs() <= height_mm / 2.0 && p.x.hypot(p.z) <= radius_mm,
        BodyShape::Sphere { radius_mm } => p.coords.norm() <= radius_mm,
    }
}

/// A body's solids placed by `mount`: (shape, solid → world).
fn placed(body: &[BodySolid], mount: &Isometry3<f64>) -> Vec<(BodyShape, Isometry3<f64>)> {
    body.iter()
        .map(|s| {
            let local = Isometry3::from_parts(Translation3::from(Vector3::from(s.centre_mm)), s.rotation);
            (s.shape, mount * local)
        })
        .collect()
}

/// Brute force between two bodies: (smallest sample distance, sampling slack, whether a sample of one lies
/// inside a solid of the other).
fn brute_force(a: &[(BodyShape, Isometry3<f64>)], b: &[(BodyShape, Isometry3<f64>)], n: usize) -> (f64, f64, bool) {
    let world = |set: &[(BodyShape, Isometry3<f64>)]| -> (Vec<Point>, f64) {
        let mut all = Vec::new();
        let mut slack: f64 = 0.0;
        for (shape, pose) in set {
            let (pts, s) = surface_samples(shape, n);
            slack = slack.max(s);
            all.extend(pts.iter().map(|p| pose * p));
        }
        (all, slack)
    };
    let (pa, sa) = world(a);
    let (pb, sb) = world(b);
    let mut best = f64::INFINITY;
    for p in &pa {
        for q in &pb {
            best = best.min((p - q).norm_squared());
        }
    }
    let in_other = |pts: &[Point], set: &[(BodyShape, Isometry3<f64>)]| {
        pts.iter().any(|p| set.iter().any(|(shape, pose)| inside(shape, &pose.inverse_transform_point(p))))
    };
    (best.sqrt(), sa + sb, in_other(&pa, b) || in_other(&pb, a))
}

fn two_devices(a: &[BodySolid], ma: &Isometry3<f64>, b: &[BodySolid], mb: &Isometry3<f64>) -> Scene {
    let mut scene = Scene::new();
    scene.add_device("a", a, ma).unwrap_or_else(|e| unreachable!("{e}"));
    scene.add_device("b", b, mb).unwrap_or_else(|e| unreachable!("{e}"));
    scene
}

#[test]
fn box_box_matches_the_closed_form() {
    // Two axis-aligned boxes; the distance is the norm of the per-axis gaps.
    let a = [solid("base", cuboid([100.0, 40.0, 60.0]), [0.0; 3], UnitQuaternion::identity())];
    let b = [solid("base", cuboid([20.0, 20.0, 20.0]), [0.0; 3], UnitQuaternion::identity())];
    for (t, expected) in [
        ([100.0, 0.0, 0.0], 40.0),
        ([100.0, 50.0, 0.0], 40.0_f64.hypot(20.0)),
        ([100.0, 50.0, 70.0], (40.0_f64 * 40.0 + 20.0 * 20.0 + 30.0 * 30.0).sqrt()),
        ([0.0, 0.0, 40.0], 0.0),
        ([0.0, 0.0, 0.0], 0.0),
    ] {
        let scene = two_devices(&a, &Isometry3::identity(), &b, &iso(t, [0.0; 3]));
        let c = scene.clearance();
        assert!((c.smallest_mm - expected).abs() < 1e-9, "{t:?}: {} vs {expected}", c.smallest_mm);
        assert_eq!(c.intersecting, expected == 0.0, "{t:?}");
        assert_eq!((c.between.0.as_str(), c.between.1.as_str()), ("a", "b"));
    }
    // Deep overlap: the penetration depth is the smaller overlap along an axis (boxes nested by 30 mm in x).
    let scene = two_devices(&a, &Isometry3::identity(), &b, &iso([40.0, 0.0, 0.0], [0.0; 3]));
    let c = scene.clearance();
    assert!(c.intersecting && c.smallest_mm == 0.0 && (c.penetration_mm - 20.0).abs() < 1e-6, "{c:?}");
}

#[test]
fn sphere_box_obstacle_matches_the_closed_form() {
    let mut scene = Scene::new();
    let body = [solid("ball", BodyShape::Sphere { radius_mm: 15.0 }, [0.0, 10.0, 0.0], UnitQuaternion::identity())];
    let mount = iso([120.0, -30.0, 75.0], [0.0; 3]);
    scene.add_device("dev", &body, &mount).unwrap_or_else(|e| unreachable!("{e}"));
    // A table top: box 200 × 20 × 100 centred at the origin, turned 30° about Y.
    let table = Shape::cuboid([200.0, 20.0, 100.0]).unwrap_or_else(|e| unreachable!("{e}"));
    let turn = iso([0.0; 3], [0.0, 30.0, 0.0]);
    scene.add_obstacle("table", &table, &turn).unwrap_or_else(|e| unreachable!("{e}"));
    // Closed form: the sphere's centre in the box frame, clamped to the box, minus the radius.
    let centre = turn.inverse_transform_point(&(mount * Point::new(0.0, 10.0, 0.0)));
    let clamped = Point::new(centre.x.clamp(-100.0, 100.0), centre.y.clamp(-10.0, 10.0), centre.z.clamp(-50.0, 50.0));
    let expected = (centre - clamped).norm() - 15.0;
    let c = scene.clearance();
    assert!((c.smallest_mm - expected).abs() < 1e-6, "{} vs {expected}", c.smallest_mm);
    assert_eq!((c.between.1.as_str(), c.solids.0.as_str(), c.solids.1.as_str()), ("table", "ball", "table"));
    // The same table given as an EW part.
    let mut again = Scene::new();
    again.add_device("dev", &body, &mount).unwrap_or_else(|e| unreachable!("{e}"));
    let part = muplace_geometry::Part::new("table", table, [0.0; 3], turn.rotation, muplace_geometry::Mode::Add);
    again.add_part_obstacle(&part).unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(again.clearance(), c);
}

#[test]
fn a_device_is_never_measured_against_itself_nor_obstacles_against_each_other() {
    // One device whose two solids overlap, two overlapping obstacles: nothing to report.
    let body = [
        solid("base", cuboid([100.0; 3]), [0.0; 3], UnitQuaternion::identity()),
        solid(
            "column",
            BodyShape::Cylinder { radius_mm: 30.0, height_mm: 200.0 },
            [0.0; 3],
            UnitQuaternion::identity(),
        ),
    ];
    let mut scene = Scene::new();
    scene.add_device("only", &body, &Isometry3::identity()).unwrap_or_else(|e| unreachable!("{e}"));
    let ball = Shape::sphere(10.0).unwrap_or_else(|e| unreachable!("{e}"));
    scene.add_obstacle("o1", &ball, &iso([0.0, 500.0, 0.0], [0.0; 3])).unwrap_or_else(|e| unreachable!("{e}"));
    scene.add_obstacle("o2", &ball, &iso([5.0, 500.0, 0.0], [0.0; 3])).unwrap_or_else(|e| unreachable!("{e}"));
    let c = scene.clearance();
    assert!(!c.intersecting && (c.smallest_mm - (500.0 - 100.0 - 10.0)).abs() < 1e-6, "{c:?}");
    assert_eq!(c.solids.0, "column");
}

#[test]
fn omni_bodies_match_the_brute_force_distance() {
    let omni = catalogue_device("phantom-omni").unwrap_or_else(|e| unreachable!("{e}"));
    let body = omni.collision_body();
    for (t, rv) in [
        ([300.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ([250.0, 30.0, 120.0], [0.0, 70.0, 0.0]),
        ([0.0, 0.0, 260.0], [0.0, 180.0, 10.0]),
    ] {
        let mb = iso(t, rv);
        let c = two_devices(body, &Isometry3::identity(), body, &mb).clearance();
        let (brute, slack, overlap) = brute_force(&placed(body, &Isometry3::identity()), &placed(body, &mb), 24);
        assert!(!overlap && !c.intersecting, "{t:?}");
        assert!(
            c.smallest_mm <= brute + 1e-4 && brute <= c.smallest_mm + slack,
            "{t:?}: {} vs brute {brute} ± {slack}",
            c.smallest_mm
        );
    }
}

fn random_solid() -> impl Strategy<Value = BodyShape> {
    prop_oneof![
        (10.0..120.0, 10.0..120.0, 10.0..120.0).prop_map(|(x, y, z)| cuboid([x, y, z])),
        (5.0..60.0, 10.0..150.0).prop_map(|(r, h)| BodyShape::Cylinder { radius_mm: r, height_mm: h }),
        (5.0..60.0).prop_map(|r| BodyShape::Sphere { radius_mm: r }),
    ]
}

fn random_pose() -> impl Strategy<Value = Isometry3<f64>> {
    (prop::array::uniform3(-150.0..150.0), prop::array::uniform3(-180.0..180.0)).prop_map(|(t, r)| iso(t, r))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn random_pairs_match_the_brute_force(
        sa in random_solid(), sb in random_solid(), la in random_pose(), ma in random_pose(), mb in random_pose(),
    ) {
        let a = [solid("a", sa, la.translation.vector.into(), la.rotation)];
        let b = [solid("b", sb, [0.0; 3], UnitQuaternion::identity())];
        let c = two_devices(&a, &ma, &b, &mb).clearance();
        // The same scene built at the origin and queried at the mounts gives the same answer.
        let at = two_devices(&a, &Isometry3::identity(), &b, &Isometry3::identity()).clearance_at(&[ma, mb]);
        prop_assert_eq!(at.ok(), Some(c.clone()));
        let (brute, slack, overlap) = brute_force(&placed(&a, &ma), &placed(&b, &mb), 20);
        if overlap {
            // A surface sample inside the other solid: they overlap.
            prop_assert!(c.intersecting && c.smallest_mm == 0.0, "{c:?}");
        } else if c.intersecting {
            // Overlap the samples missed: the surfaces must come within the sampling slack.
            prop_assert!(brute <= slack + 1e-6, "parry overlaps, brute force {brute} ± {slack}");
        } else {
            // The true distance lies between parry's (GJK tolerance aside) and the samples' upper bound.
            prop_assert!(c.smallest_mm <= brute + 1e-4, "{} > brute {brute}", c.smallest_mm);
            prop_assert!(brute <= c.smallest_mm + slack + 1e-4, "{} + {slack} < brute {brute}", c.smallest_mm);
        }
    }
}

/// A closed box mesh of full size `s`, centred on the origin, outward triangles.
fn box_mesh(s: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let h = s.map(|v| v / 2.0);
    let v: Vec<[f64; 3]> = (0..8)
        .map(|k| {
            [
                if k & 1 == 0 { -h[0] } else { h[0] },
                if k & 2 == 0 { -h[1] } else { h[1] },
                if k & 4 == 0 { -h[2] } else { h[2] },
            ]
        })
        .collect();
    #[rustfmt::skip]
    let t = vec![
        [0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
        [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5],
    ];
    (v, t)
}

#[test]
fn mesh_obstacles_count_bodies_inside_them_and_open_meshes_are_refused() {
    let (v, t) = box_mesh([400.0, 400.0, 400.0]);
    let body = [solid("base", cuboid([20.0; 3]), [0.0; 3], UnitQuaternion::identity())];
    let mut scene = Scene::new();
    let dev = scene.add_device("dev", &body, &Isometry3::identity()).unwrap_or_else(|e| unreachable!("{e}"));
    scene.add_obstacle_mesh("crate", &v, &t, &Isometry3::identity()).unwrap_or_else(|e| unreachable!("{e}"));
    // Wholly inside the mesh, far from its surface: overlapping.
    let c = scene.clearance();
    assert!(c.intersecting && c.smallest_mm == 0.0, "{c:?}");
    // Outside: the distance to the surface (box-box closed form).
    scene.set_mount(dev, &iso([0.0, 0.0, 250.0], [0.0; 3])).unwrap_or_else(|e| unreachable!("{e}"));
    let c = scene.clearance();
    assert!(!c.intersecting && (c.smallest_mm - 40.0).abs() < 1e-6, "{c:?}");
    // The mesh wholly inside a device's box: overlapping too.
    let mut scene = Scene::new();
    let (v, t) = box_mesh([10.0, 10.0, 10.0]);
    scene
        .add_device(
            "big",
            &[solid("base", cuboid([300.0; 3]), [0.0; 3], UnitQuaternion::identity())],
            &Isometry3::identity(),
        )
        .unwrap_or_else(|e| unreachable!("{e}"));
    scene.add_obstacle_mesh("pebble", &v, &t, &Isometry3::identity()).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(scene.clearance().intersecting);
    // A box mesh missing a face is not a solid.
    let err = scene.add_obstacle_mesh("lid", &v, &t[..10], &Isometry3::identity()).unwrap_err();
    assert!(matches!(err, GeometryError::ObstacleNotSolid { ref name, kind: "mesh", .. } if name == "lid"), "{err}");
}

#[test]
fn unsupported_obstacles_and_repeated_names_are_refused() {
    let mut scene = Scene::new();
    let sector = Shape::pipe_sector(40.0, 60.0, 30.0, 120.0).unwrap_or_else(|e| unreachable!("{e}"));
    let err = scene.add_obstacle("ring", &sector, &Isometry3::identity()).unwrap_err();
    assert!(matches!(err, GeometryError::ObstacleNotSolid { kind: "pipe-sector", .. }), "{err}");
    assert!(err.to_string().contains("closed mesh"), "{err}");
    let ball = Shape::sphere(1.0).unwrap_or_else(|e| unreachable!("{e}"));
    scene.add_obstacle("x", &ball, &Isometry3::identity()).unwrap_or_else(|e| unreachable!("{e}"));
    let err = scene.add_device("x", &[], &Isometry3::identity()).unwrap_err();
    assert!(matches!(err, GeometryError::DuplicateSceneName { .. }), "{err}");
    let bad = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(scene.add_device("y", &[], &bad).is_err());
    assert!(scene.clearance_at(&[bad]).is_err());
    assert!(scene.clearance().smallest_mm.is_infinite());
}

/// The distance from `p` to the segment `[a, b]`.
fn point_segment(p: Point, a: Point, b: Point) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm()
}

#[test]
fn arm_capsules_match_a_hand_built_case() {
    // The Omni at θ = (0°, 30°, 60°), by the paper's forward kinematics written out here: elbow at
    // (0, l1 sin θ2, l1 cos θ2), tip at r = l1 cos θ2 + l2 sin θ3, y = l1 sin θ2 − l2 cos θ3.
    let (l1, l2) = (129.0_f64, 133.0_f64);
    let (t2, t3) = (30.0_f64.to_radians(), 60.0_f64.to_radians());
    let elbow = Point::new(0.0, l1 * t2.sin(), l1 * t2.cos());
    let tip = Point::new(0.0, l1 * t2.sin() - l2 * t3.cos(), l1 * t2.cos() + l2 * t3.sin());
    let omni = PhantomDevice::omni();
    let mount = iso([400.0, -20.0, 35.0], [0.0, 0.0, 0.0]);
    let mid = Point::from((elbow.coords + tip.coords) / 2.0);
    // A ball 60 mm to the side of the rod's middle, radius 10; capsules of radius 5.
    let centre = mid + Vector3::new(60.0, 0.0, 0.0);
    let expected = point_segment(centre, elbow, tip).min(point_segment(centre, Point::origin(), elbow)) - 10.0 - 5.0;
    let at = |p: Point| Isometry3::translation(p.x, p.y, p.z);
    let mut scene = Scene::new();
    let body = [solid(
        "column",
        BodyShape::Cylinder { radius_mm: 70.0, height_mm: 100.0 },
        [0.0; 3],
        UnitQuaternion::identity(),
    )];
    scene.add_device("scope", &body, &mount).unwrap_or_else(|e| unreachable!("{e}"));
    let ball = Shape::sphere(10.0).unwrap_or_else(|e| unreachable!("{e}"));
    scene.add_obstacle("ball", &ball, &at(mount * centre)).unwrap_or_else(|e| unreachable!("{e}"));
    let samples = [mount * tip, mount * Point::new(0.0, 0.0, 900.0)];
    let arm = scene.arm_clearance("scope", &omni, &samples, 5.0).unwrap_or_else(|e| unreachable!("{e}"));
    assert!((arm.smallest_mm - expected).abs() < 1e-6, "{} vs {expected}", arm.smallest_mm);
    assert_eq!((arm.point_index, arm.link, arm.points_checked), (Some(0), 1, 1));
    assert_eq!(arm.against, "ball");
    assert!(!arm.intersecting);
    // The device's own column (which the crank starts in) is not measured; a ball on the rod overlaps.
    let mut scene2 = Scene::new();
    scene2.add_device("scope", &body, &mount).unwrap_or_else(|e| unreachable!("{e}"));
    scene2.add_obstacle("on-rod", &ball, &at(mount * mid)).unwrap_or_else(|e| unreachable!("{e}"));
    let arm = scene2.arm_clearance("scope", &omni, &samples, 5.0).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(arm.intersecting && arm.smallest_mm == 0.0, "{arm:?}");
    // Another device's body counts.
    let mut scene3 = Scene::new();
    scene3.add_device("scope", &body, &mount).unwrap_or_else(|e| unreachable!("{e}"));
    scene3
        .add_device(
            "tool",
            &[solid("base", BodyShape::Sphere { radius_mm: 10.0 }, [0.0; 3], UnitQuaternion::identity())],
            &at(mount * centre),
        )
        .unwrap_or_else(|e| unreachable!("{e}"));
    let arm = scene3.arm_clearance("scope", &omni, &samples, 5.0).unwrap_or_else(|e| unreachable!("{e}"));
    assert!((arm.smallest_mm - expected).abs() < 1e-6 && arm.against == "tool", "{arm:?}");
    assert!(scene3.arm_clearance("nobody", &omni, &samples, 5.0).is_err());
    assert!(scene3.arm_clearance("scope", &omni, &samples, 0.0).is_err());
    assert!(omni.collision_body().is_empty());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// The search's arm query (pairs measured only when they could fall short of the requirement) blocks exactly
    /// the points the exact query blocks, and agrees with it on any distance below the requirement; the other
    /// device's body counts at candidate mounts, not at the scene's own.
    #[test]
    fn the_search_query_blocks_what_the_exact_query_blocks(
        ball in (-150.0..150.0f64, -60.0..120.0f64, -120.0..120.0f64),
        radius in 5.0..40.0f64,
        required in 0.0..40.0f64,
        other in (-250.0..250.0f64, -100.0..0.0f64, -250.0..250.0f64),
    ) {
        let omni = PhantomDevice::omni();
        let mut scene = Scene::new();
        let own = scene.add_device("scope", &[], &Isometry3::identity()).unwrap_or_else(|e| unreachable!("{e}"));
        let tool = [solid("base", cuboid([80.0, 60.0, 80.0]), [0.0; 3], UnitQuaternion::identity())];
        scene.add_device("tool", &tool, &Isometry3::translation(900.0, 0.0, 0.0)).unwrap_or_else(|e| unreachable!("{e}"));
        let sphere = Shape::sphere(radius).unwrap_or_else(|e| unreachable!("{e}"));
        scene
            .add_obstacle("ball", &sphere, &Isometry3::translation(ball.0, ball.1, ball.2))
            .unwrap_or_else(|e| unreachable!("{e}"));
        let samples: Vec<Point> = (0..64)
            .map(|i| Point::new(-60.0 + f64::from(i % 4) * 40.0, 20.0 + f64::from((i / 4) % 4) * 30.0, 120.0 + f64::from(i / 16) * 25.0))
            .collect();
        let mounts = [Isometry3::identity(), Isometry3::translation(other.0, other.1, other.2)];
        let exact = ArmQuery::exact(6.0, required);
        let search = ArmQuery { cutoff_mm: required, ..exact };
        let a = scene.arm_clearance_at(own, &omni, &mounts, &samples, &exact).unwrap_or_else(|e| unreachable!("{e}"));
        let b = scene.arm_clearance_at(own, &omni, &mounts, &samples, &search).unwrap_or_else(|e| unreachable!("{e}"));
        prop_assert_eq!((a.blocked, a.points_checked, a.intersecting), (b.blocked, b.points_checked, b.intersecting));
        prop_assert!(a.points_checked > 0);
        if a.smallest_mm < required {
            prop_assert!((a.smallest_mm - b.smallest_mm).abs() < 1e-9, "{:?} vs {:?}", a, b);
        } else {
            prop_assert!(b.smallest_mm >= a.smallest_mm - 1e-9, "{:?} vs {:?}", a, b);
        }
        // The exact query at the scene's own mounts (the tool 900 mm away) never sees the tool.
        let own_mounts = scene.arm_clearance("scope", &omni, &samples, 6.0).unwrap_or_else(|e| unreachable!("{e}"));
        prop_assert!(own_mounts.against != "tool" || own_mounts.smallest_mm > 500.0, "{:?}", own_mounts);
    }
}
