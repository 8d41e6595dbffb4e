//! What a spec file says, read back through the spec reader, against the testkit's independent oracle on random
//! inputs: `[placement] rotate` and `[[part]] rotate` lists of several turns (extrinsic, in the order written),
//! every shape of the shape table with its keys, and custom PHANToM devices (`model = "phantom"` with other links,
//! θ1 ranges and limit tables).

use muplace_core::Device;
use muplace_geometry::Point;
use muplace_testkit::linalg::max_abs_diff;
use muplace_testkit::rotation::{from_quaternion_wxyz, rotation};
use muplace_testkit::shape::{Part, Shape};
use muplace_testkit::strategies::{devices, rotate_toml, shapes, triples, turns};
use proptest::prelude::*;

use crate::common::spec;

const SMALL_BOX: &str = "[[part]]\nshape = \"box\"\nsize = [10.0, 10.0, 10.0]\n";

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn placement_rotate_lists_turn_as_the_oracle(turns in turns()) {
        let text = format!("{SMALL_BOX}[placement]\nposition = [0.0, 50.0, 150.0]\nrotate = {}\n", rotate_toml(&turns));
        let placement = spec(&text).placement.unwrap_or_else(|| unreachable!("the spec has a placement"));
        let want = rotation(&turns);
        prop_assert!(max_abs_diff(&placement.rotation_matrix(), &want) < 1e-12, "{text}");
        prop_assert!(max_abs_diff(&from_quaternion_wxyz(placement.quaternion_wxyz()), &want) < 1e-12, "{text}");
    }

    #[test]
    fn parts_with_rotate_lists_have_the_oracles_inside_test(
        shape in shapes(),
        turns in turns(),
        position in (-50.0f64..50.0, -50.0f64..50.0, -50.0f64..50.0),
        points in triples(128, -1.2, 1.2),
    ) {
        let oracle = Part { shape, position: [position.0, position.1, position.2], turns };
        let text = oracle.toml();
        let ew = spec(&text).workspace;
        let reach = shape.half_extent().iter().copied().fold(0.0, f64::max) * 1.2;
        for f in points {
            let p = [0, 1, 2].map(|k| oracle.position[k] + f[k] * reach);
            if oracle.margin(p).abs() > 1e-7 {
                prop_assert_eq!(ew.contains(&Point::from(p)), oracle.contains(p), "{} at {:?}", text, p);
            }
        }
    }

    #[test]
    fn custom_devices_of_a_spec_reach_as_the_oracle(device in devices(), units in triples(96, 0.0, 1.0)) {
        let text = format!("{}{SMALL_BOX}", device.toml());
        let lib = spec(&text).device;
        for u in units {
            let p = device.fk(device.joints_from_unit(u, 10.0));
            if device.limit_margin(p).is_some_and(|m| m.abs() > 1e-6) {
                prop_assert_eq!(lib.reachable(&Point::from(p)), device.reachable(p), "{} at {:?}", text, p);
            }
        }
    }
}

#[test]
fn two_turns_in_the_other_order_are_another_placement() {
    // x 90° then z 90° sends the EW's Y axis to +Z; z 90° then x 90° sends it to −X.
    let at = |rotate: &str| {
        let text = format!("{SMALL_BOX}[placement]\nposition = [0.0, 50.0, 150.0]\nrotate = {rotate}\n");
        let m = spec(&text).placement.map(|p| p.rotation_matrix()).unwrap_or_default();
        [m[0][1], m[1][1], m[2][1]].map(f64::round)
    };
    assert_eq!(at("[{ axis = \"x\", deg = 90.0 }, { axis = \"z\", deg = 90.0 }]"), [0.0, 0.0, 1.0]);
    assert_eq!(at("[{ axis = \"z\", deg = 90.0 }, { axis = \"x\", deg = 90.0 }]"), [-1.0, 0.0, 0.0]);
}

#[test]
fn a_cone_part_points_its_apex_up_and_a_pipe_sector_opens_towards_plus_z() {
    let cone = Shape::Cone { radius: 50.0, height: 50.0 };
    let ew = spec(&format!("[[part]]\n{}", cone.toml())).workspace;
    assert!(ew.contains(&Point::new(0.0, 24.0, 0.0)) && !ew.contains(&Point::new(40.0, 20.0, 0.0)));
    assert!(ew.contains(&Point::new(40.0, -20.0, 0.0)));
    let sector = Shape::PipeSector { inner_radius: 40.0, outer_radius: 60.0, height: 30.0, angle_deg: 120.0 };
    let ew = spec(&format!("[[part]]\n{}", sector.toml())).workspace;
    assert!(ew.contains(&Point::new(0.0, 0.0, 50.0)) && !ew.contains(&Point::new(0.0, 0.0, -50.0)));
}
