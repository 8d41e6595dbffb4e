//! Regressions of inputs found with the fuzz targets (issue #8, docs/fuzzing.md): each once panicked, hung or ran
//! out of memory, and must now be refused (or accepted) cleanly.

use muplace_geometry::{GeometryError, Point, TrajectoryError, TrajectorySolid, Turn, rotation_from_turns};

/// Positions more than 2^50 radii from the origin made the hash cell indices saturate at `i64::MAX`, and the
/// volume estimate's neighbour cells (`i + 1`) overflowed: a panic with overflow checks, garbage without.
#[test]
fn a_trajectory_too_far_from_the_origin_for_its_radius_is_refused() {
    let points = vec![[0.0, 0.0, 0.0], [30.0, 0.0, 0.0]];
    match TrajectorySolid::new(points, 5e-20) {
        Err(TrajectoryError::TooFar { index: 1, value, radius }) => {
            assert_eq!((value, radius), ([30.0, 0.0, 0.0], 5e-20));
        }
        other => unreachable!("expected TooFar for position 1, got {other:?}"),
    }
    let message = TrajectorySolid::new(vec![[-1e21, 0.0, 0.0]], 1.0).map(|_| ()).unwrap_err().to_string();
    assert!(message.contains("more than 2^50 radii") && message.contains("use a larger radius"), "{message}");
}

/// Just inside the limit the solid is built, and its inside test and volume stay sound.
#[test]
fn a_trajectory_far_from_the_origin_within_the_limit_works() {
    let x = 2.0_f64.powi(48);
    let solid = TrajectorySolid::new(vec![[x, 0.0, 0.0]], 1.0).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(solid.volume().is_finite() && solid.volume() >= 0.0, "{}", solid.volume());
    assert!(solid.contains(&Point::new(x, 0.5, 0.0)) && !solid.contains(&Point::new(0.0, 0.0, 0.0)));
    assert!(!solid.contains(&Point::new(f64::MAX, f64::MIN, f64::NAN)));
}

/// An axis whose norm overflows ([1e308, 1e308, 0]) was normalised to the zero vector, which gave a quaternion
/// of norm cos(θ/2), not a rotation: the EW was shrunk, silently. Tiny axes were refused as zero.
#[test]
fn huge_and_tiny_turn_axes_give_the_rotation_of_their_direction() {
    let turn =
        |axis: [f64; 3]| rotation_from_turns(&[Turn { axis, deg: 90.0 }]).unwrap_or_else(|e| unreachable!("{e}"));
    let reference = turn([1.0, 1.0, 0.0]);
    for axis in [[1e308, 1e308, 0.0], [f64::MAX, f64::MAX, 0.0], [1e-300, 1e-300, 0.0], [5e-324, 5e-324, 0.0]] {
        let q = turn(axis);
        assert!((q.quaternion().norm() - 1.0).abs() < 1e-12, "{axis:?}: |q| = {}", q.quaternion().norm());
        assert!(q.angle_to(&reference) < 1e-12, "{axis:?}: {q:?} is not {reference:?}");
    }
    let zero = rotation_from_turns(&[Turn { axis: [0.0, -0.0, 0.0], deg: 90.0 }]);
    assert!(matches!(zero, Err(GeometryError::ZeroAxis)), "{zero:?}");
}
