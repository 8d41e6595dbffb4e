//! Kinematic properties over random in-limit joints.

use muplace_core::{Device, JointAngles, ManipulabilityIndex, PhantomDevice, Point};
use proptest::prelude::*;

use muplace_testkit as oracle;

/// One device for every case: its reachability grid is built once, not per case.
static OMNI: std::sync::LazyLock<PhantomDevice> = std::sync::LazyLock::new(PhantomDevice::omni);

/// In-limit joints (degrees) at least `margin` degrees inside every limit.
fn joints_inside(margin: f64) -> impl Strategy<Value = [f64; 3]> {
    (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0).prop_filter_map("inside the limits", move |(a, b, c)| {
        let t1 = oracle::THETA1.0 + margin + a * (oracle::THETA1.1 - oracle::THETA1.0 - 2.0 * margin);
        let t2 = margin + b * (105.0 - 2.0 * margin);
        let (lo, hi) = oracle::theta3_range(t2)?;
        // Keep the θ3 margin also against the neighbouring θ2 values, since the limits slope.
        let (lo, hi) = (lo + 2.0 * margin, hi - 2.0 * margin);
        (lo < hi).then_some([t1, t2, lo + c * (hi - lo)])
    })
}

/// How closely the library's singular values can follow the SVD's. The library computes them from the tip's
/// position (its distance from the shoulder gives sin(θ3 − θ2)), and the position is rounded to about ε·σmax·(reach
/// in joint units); near a stretched or folded arm a small σ is a square root of a small difference, so its error
/// grows as ε·σmax²/σ (differentiate σ = √(σ²) at a rounded σ²). Far from the singularities this is the SVD's own
/// 1e-12·σmax; at σmin ≈ 0.01 mm it is a few 1e-10 mm.
fn position_conditioned_bounds(sigma: [f64; 3]) -> [f64; 3] {
    let condition = |s: f64| 16.0 * f64::EPSILON * sigma[0] * sigma[0] / s.max(f64::MIN_POSITIVE);
    sigma.map(|s| 1e-12 * sigma[0] + condition(s))
}

fn all_joints() -> impl Strategy<Value = [f64; 3]> {
    (-80.0f64..85.0, -30.0f64..135.0, -50.0f64..144.0).prop_map(|(a, b, c)| [a, b, c])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn fk_then_ik_round_trips(q in joints_inside(0.0)) {
        let omni = &*OMNI;
        let p = omni.forward(&JointAngles::from_degrees(q));
        let expected = oracle::fk(q);
        prop_assert!((p - Point::from(expected)).norm() < 1e-9);
        let back = omni.inverse(&p);
        prop_assert!(back.is_some());
        let again = omni.forward(&back.unwrap_or(JointAngles::from_degrees([0.0; 3])));
        prop_assert!((again - p).norm() <= 1e-9, "FK∘IK moved {p} to {again}");
        let joints = back.map(|b| b.degrees()).unwrap_or_default();
        for (got, want) in joints.iter().zip(q) {
            prop_assert!((got - want).abs() < 1e-7, "IK gave {joints:?} for {q:?}");
        }
    }

    #[test]
    fn jacobian_matches_central_differences(q in all_joints()) {
        let omni = &*OMNI;
        let j = omni.jacobian(&JointAngles::from_degrees(q));
        let step = 1e-6;
        for col in 0..3 {
            let mut plus = q.map(f64::to_radians);
            let mut minus = plus;
            plus[col] += step;
            minus[col] -= step;
            let fp = oracle::fk(plus.map(f64::to_degrees));
            let fm = oracle::fk(minus.map(f64::to_degrees));
            for row in 0..3 {
                let numeric = (fp[row] - fm[row]) / (2.0 * step);
                prop_assert!((j[(row, col)] - numeric).abs() < 1e-5, "J[{row},{col}] = {} vs {numeric}", j[(row, col)]);
            }
        }
    }

    #[test]
    fn singular_values_agree_with_svd_and_closed_form(q in all_joints()) {
        let omni = &*OMNI;
        let joints = JointAngles::from_degrees(q);
        let svd = omni.jacobian(&joints).svd(false, false);
        let mut svd_values: Vec<f64> = svd.singular_values.iter().copied().collect();
        svd_values.sort_by(|a, b| b.total_cmp(a));
        let fast = omni.singular_values(&joints);
        let oracle = oracle::closed_form_singular_values(q);
        let sigma = [svd_values[0], svd_values[1], svd_values[2]];
        let bounds = position_conditioned_bounds(sigma);
        for k in 0..3 {
            prop_assert!((fast[k] - sigma[k]).abs() <= bounds[k], "{fast:?} vs SVD {svd_values:?} (bounds {bounds:?})");
            prop_assert!((oracle[k] - sigma[k]).abs() <= 1e-9 * sigma[0], "{oracle:?} vs SVD {svd_values:?}");
        }
        for index in ManipulabilityIndex::ALL {
            let from_svd = index.from_singular_values(sigma);
            let from_fast = index.from_singular_values(fast);
            // How far the index can move when each σ moves within its bound: the largest change over the corners
            // of the box of σs, plus the SVD's own resolution on the scale of the index at σ = σmax.
            let scale = match index {
                ManipulabilityIndex::InverseCondition => 1.0,
                ManipulabilityIndex::MinSingularValue => sigma[0],
                _ => sigma[0].powi(3),
            };
            let spread = (0..8)
                .map(|corner: usize| {
                    let moved: [f64; 3] = std::array::from_fn(|k| {
                        if corner >> k & 1 == 1 { sigma[k] + bounds[k] } else { (sigma[k] - bounds[k]).max(0.0) }
                    });
                    (index.from_singular_values(moved) - from_svd).abs()
                })
                .fold(0.0, f64::max);
            prop_assert!(
                (from_svd - from_fast).abs() <= 1e-12 * scale + spread,
                "{index}: {from_fast} vs {from_svd} (allowed {})", 1e-12 * scale + spread
            );
        }
    }

    #[test]
    fn in_limit_joints_reach_and_out_of_limit_joints_do_not(q in all_joints()) {
        let omni = &*OMNI;
        let p = Point::from(oracle::fk(q));
        let [t1, t2, t3] = q;
        let margin = 0.5;
        let inside = t1 > oracle::THETA1.0 + margin && t1 < oracle::THETA1.1 - margin
            && oracle::theta3_range(t2 - margin).zip(oracle::theta3_range(t2 + margin)).is_some_and(|(a, b)| {
                t3 > a.0.max(b.0) + margin && t3 < a.1.min(b.1) - margin
            });
        let far_outside = !(oracle::THETA1.0 - margin..=oracle::THETA1.1 + margin).contains(&t1)
            || !(-margin..=105.0 + margin).contains(&t2)
            || oracle::theta3_range(t2).is_some_and(|(lo, hi)| t3 < lo - 3.0 * margin || t3 > hi + 3.0 * margin);
        // A configuration outside the limits may still reach its point through the other IK branch or another
        // yaw; the oracle decides what docs/model.md says about the point itself.
        if inside {
            prop_assert!(omni.reachable(&p), "{q:?} is inside the limits, so FK(q) = {p} is reachable");
        } else if far_outside {
            prop_assert_eq!(omni.reachable(&p), oracle::reachable(p.coords.into()));
        }
    }

    #[test]
    fn mu_does_not_depend_on_yaw(q in joints_inside(0.0), yaw in -50.0f64..55.0) {
        let omni = &*OMNI;
        let a = Point::from(oracle::fk(q));
        let b = Point::from(oracle::fk([yaw, q[1], q[2]]));
        for index in ManipulabilityIndex::ALL {
            let (mu_a, _) = omni.manipulability(&a, index);
            let (mu_b, _) = omni.manipulability(&b, index);
            let (mu_a, mu_b) = (mu_a.unwrap_or(f64::NAN), mu_b.unwrap_or(f64::NAN));
            prop_assert!((mu_a - mu_b).abs() <= 1e-9 * mu_a.abs().max(1.0), "{index}: {mu_a} vs {mu_b}");
        }
    }

    #[test]
    fn inverse_condition_lies_in_the_unit_interval(p in (-300.0f64..300.0, -300.0f64..300.0, -300.0f64..300.0)) {
        let omni = &*OMNI;
        let (mu, _) = omni.manipulability(&Point::new(p.0, p.1, p.2), ManipulabilityIndex::InverseCondition);
        if let Some(mu) = mu {
            prop_assert!((0.0..=1.0).contains(&mu));
        }
    }

    #[test]
    fn reachability_matches_the_oracle_everywhere(p in (-260.0f64..260.0, -200.0f64..270.0, -100.0f64..270.0)) {
        let omni = &*OMNI;
        let p = [p.0, p.1, p.2];
        prop_assert_eq!(omni.reachable(&Point::from(p)), oracle::reachable(p));
    }
}
