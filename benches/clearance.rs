//! Clearance queries as the optimiser calls them: two Omnis' bodies against each other and a table top after
//! a mount change, and one Omni's arm (capsules at the inverse-kinematics pose) over EW samples, measured exactly
//! (the report's query) and only below the requirement (the search's).
#![allow(missing_docs, clippy::unwrap_used, reason = "a benchmark binary")]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use muplace_core::{Device, catalogue_device};
use muplace_geometry::clearance::{ArmQuery, Scene};
use muplace_geometry::{Point, Shape};
use nalgebra::{Isometry3, Vector3};

fn scene() -> Scene {
    let omni = catalogue_device("phantom-omni").unwrap();
    let mut scene = Scene::new();
    scene.add_device("scope", omni.collision_body(), &Isometry3::translation(-200.0, 0.0, 0.0)).unwrap();
    scene.add_device("tool", omni.collision_body(), &Isometry3::translation(200.0, 0.0, 0.0)).unwrap();
    let table = Shape::cuboid([900.0, 20.0, 600.0]).unwrap();
    scene.add_obstacle("table", &table, &Isometry3::translation(0.0, -135.0, 100.0)).unwrap();
    let patient = Shape::capsule(60.0, 300.0).unwrap();
    scene
        .add_obstacle(
            "patient",
            &patient,
            &Isometry3::new(Vector3::new(0.0, 0.0, 420.0), Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2)),
        )
        .unwrap();
    scene
}

fn bench(c: &mut Criterion) {
    let mut scene = scene();
    let mut k = 0.0_f64;
    c.bench_function("clearance/two-omnis-table-patient", |b| {
        b.iter(|| {
            k = (k + 1.0) % 50.0;
            scene
                .set_mount(1, &Isometry3::new(Vector3::new(200.0 + k, 0.0, k), Vector3::new(0.0, 0.01 * k, 0.0)))
                .unwrap();
            black_box(scene.clearance())
        });
    });
    let omni = catalogue_device("phantom-omni").unwrap();
    // 512 samples of a 60 mm cube in front of the scope (simulator frame).
    let samples: Vec<Point> = (0..512)
        .map(|i| {
            Point::new(
                -230.0 + f64::from(i % 8) * 8.5,
                20.0 + f64::from((i / 8) % 8) * 8.5,
                140.0 + f64::from(i / 64) * 8.5,
            )
        })
        .collect();
    let reachable = samples.iter().filter(|p| omni.reachable(&(*p + Vector3::new(200.0, 0.0, 0.0)))).count();
    assert!(reachable > 400, "{reachable}");
    c.bench_function("clearance/arm-512-samples", |b| {
        b.iter(|| black_box(scene.arm_clearance("scope", omni.as_ref(), &samples, 8.0).unwrap()));
    });
    // The search's query: only what could fall short of the requirement is measured (here nothing is near).
    let mounts = [Isometry3::translation(-200.0, 0.0, 0.0), Isometry3::translation(200.0, 0.0, 0.0)];
    let query = ArmQuery { radius_mm: 8.0, required_mm: 0.0, cutoff_mm: 0.0 };
    c.bench_function("clearance/arm-512-samples-search", |b| {
        b.iter(|| black_box(scene.arm_clearance_at(0, omni.as_ref(), &mounts, &samples, &query).unwrap()));
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
