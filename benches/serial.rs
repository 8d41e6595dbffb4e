//! The serial family: building a voxel map (the Omni written as a URDF chain at 2 mm, the UR5 from its DH table
//! at 10 mm, each from its spec file's `[device]`, as a user's first evaluation does, with the map cache off) and
//! looking μ up in it.
//!
//! `cargo bench --bench serial` (full) or `cargo bench --bench serial -- --quick --noplot` (quick).

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use muplace::core::{Device, ManipulabilityIndex, UserFrame};
use muplace::spec::Spec;

const INDEX: ManipulabilityIndex = ManipulabilityIndex::InverseCondition;

fn spec(name: &str) -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/devices").join(name);
    Spec::from_file(&path).unwrap_or_else(|e| unreachable!("{e}"))
}

/// The `[device]` of a spec file built anew each call: past the process's device cache, which would hand every
/// iteration after the first the device whose map is built already (the URDF path resolved as a spec does).
fn fresh_device(name: &str) -> Arc<dyn Device> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/devices");
    let text = std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| unreachable!("{e}"));
    let mut spec: toml::Table = toml::from_str(&text).unwrap_or_else(|e| unreachable!("{e}"));
    let Some(toml::Value::Table(mut device)) = spec.remove("device") else { unreachable!("{name} has no [device]") };
    device.remove("family");
    if let Some(toml::Value::String(urdf)) = device.get_mut("urdf") {
        *urdf = dir.join(&*urdf).to_string_lossy().into_owned();
    }
    let keys = toml::to_string(&device).unwrap_or_else(|e| unreachable!("{e}"));
    muplace::core::family("serial").and_then(|f| f.build_from_toml(name, &keys)).unwrap_or_else(|e| unreachable!("{e}"))
}

fn build(c: &mut Criterion) {
    // Every iteration builds its map: the map cache off (it would read the map back), each device new.
    muplace::core::set_map_cache_dir(None);
    let mut group = c.benchmark_group("serial_map");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    for (name, file) in [("omni_urdf_2mm", "omni.toml"), ("ur5_dh_10mm", "ur5.toml")] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let device = fresh_device(file);
                // The first μ asked for builds the map.
                black_box(device.manipulability(&muplace::core::Point::new(0.0, 0.0, 150.0), INDEX))
            });
        });
    }
    group.finish();
}

fn lookups(c: &mut Criterion) {
    let device = spec("omni.toml").device;
    let frame = UserFrame::default();
    // The cell centres of a 100 mm cube at 1 mm around (0, 0, 150 mm): the paper's case A1.
    let (mut xs, mut ys, mut zs) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..100 {
        for j in 0..100 {
            for i in 0..100 {
                xs.push(-49.5 + f64::from(i));
                ys.push(-49.5 + f64::from(j));
                zs.push(100.5 + f64::from(k));
            }
        }
    }
    let n = xs.len();
    let mut sum = 0.0;
    device.sum_reachable_user(&frame, &xs, &ys, &zs, INDEX, &mut sum);
    let mut group = c.benchmark_group("serial_lookup");
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("omni_urdf_sum_reachable", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            black_box(device.sum_reachable_user(&frame, &xs, &ys, &zs, INDEX, &mut sum));
            black_box(sum)
        });
    });
    group.finish();
}

criterion_group!(benches, build, lookups);
criterion_main!(benches);
