//! Real-workspace facts against brute force and the closed form.

use std::sync::Arc;

use muplace_core::{Device, ManipulabilityIndex, ManipulabilityMap, PhantomDevice, Point, RealWorkspace, UserFrame};

use muplace_testkit as oracle;

#[test]
fn the_highest_inverse_condition_is_l1_over_l2() {
    // σ−/σ+ ≤ l1/l2 with equality where cos(θ2 − θ3) = ±1, and μ = min(H, σ−)/max(H, σ+) ≤ σ−/σ+, so the
    // supremum over the RW is 129/133, attained where θ3 = θ2 and 129 ≤ H ≤ 133 (e.g. θ2 = θ3 = 0).
    let rw = RealWorkspace::analyse(
        &PhantomDevice::omni(),
        &UserFrame::default(),
        ManipulabilityIndex::InverseCondition,
        0.5,
    );
    let bound = oracle::L1 / oracle::L2;
    assert!(rw.mu_max <= bound + 1e-12, "{} exceeds the bound {bound}", rw.mu_max);
    assert!(rw.mu_max > bound - 2e-4, "{} is far below {bound}", rw.mu_max);
    assert!(oracle::reachable(rw.mu_max_at_mm), "the maximum is reported at an unreachable point");
}

#[test]
fn workspace_volume_matches_a_brute_force_count() {
    // Count reachable cell centres on a 1.5 mm grid with the oracle's own IK and limits.
    let omni = PhantomDevice::omni();
    let (lo, hi) = omni.workspace_bounds();
    let h = 1.5;
    let mut count = 0u64;
    let mut x = lo.x + h / 2.0;
    while x < hi.x {
        let mut y = lo.y + h / 2.0;
        while y < hi.y {
            let mut z = lo.z + h / 2.0;
            while z < hi.z {
                count += u64::from(oracle::reachable([x, y, z]));
                z += h;
            }
            y += h;
        }
        x += h;
    }
    let brute = count as f64 * h * h * h;
    let volume = omni.workspace_volume();
    assert!((volume - brute).abs() / brute < 2e-3, "quadrature {volume} vs brute force {brute}");
    // Every reachable point found by the brute force lies inside the reported bounds (by construction) and the
    // bounds are not loose by more than a few mm.
    assert!(hi.z < 270.0 && lo.y > -200.0);
}

#[test]
fn planar_map_error_is_small_away_from_the_boundary() {
    // The documented accuracy of the 1 mm planar map: the largest error against the closed form over the RW,
    // at points at least 2 mm from the edge of the chain's reach.
    let omni = PhantomDevice::omni();
    let map = ManipulabilityMap::build(
        Arc::new(omni.clone()),
        UserFrame::default(),
        ManipulabilityIndex::InverseCondition,
        1.0,
        false,
    )
    .unwrap_or_else(|e| unreachable!("{e}"));
    let mut worst: f64 = 0.0;
    for i in 0..300 {
        for j in 0..300 {
            let p = [0.0, -150.0 + 1.37 * f64::from(j), 1.0 + 0.91 * f64::from(i)];
            let reach = (p[1] * p[1] + p[2] * p[2]).sqrt();
            if !((oracle::L2 - oracle::L1) + 2.0..=oracle::L1 + oracle::L2 - 2.0).contains(&reach) {
                continue;
            }
            let looked_up = map.lookup(&Point::from(p));
            assert_eq!(looked_up.reachable, oracle::reachable(p), "reachability must be exact at {p:?}");
            if looked_up.reachable {
                let q = oracle::ik(p).unwrap_or_default();
                let sv = oracle::closed_form_singular_values(q);
                worst = worst.max((looked_up.mu - sv[2] / sv[0]).abs());
            }
        }
    }
    // Measured: 0.0021 at 1 mm, at the kinks of min(H, σ−)/max(H, σ+) where bilinear interpolation is first
    // order; documented in the crate's map docs and docs/accuracy.md.
    assert!(worst < 2.5e-3, "largest map error {worst}");
}

#[test]
fn origin_shifts_every_user_position() {
    let frame = UserFrame::new([10.0, -20.0, 30.0]);
    let omni = PhantomDevice::omni();
    let rw0 = RealWorkspace::analyse(&omni, &UserFrame::default(), ManipulabilityIndex::InverseCondition, 4.0);
    let rw1 = RealWorkspace::analyse(&omni, &frame, ManipulabilityIndex::InverseCondition, 4.0);
    for k in 0..3 {
        assert!((rw0.bounds_min_mm[k] - rw1.bounds_min_mm[k] - frame.origin_mm()[k]).abs() < 1e-9);
    }
}
