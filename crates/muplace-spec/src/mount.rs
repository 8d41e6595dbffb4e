//! The placement the other way round: where the device sits and how it is turned, seen from the EW
//! (docs/model.md#mount).

use muplace_core::UserFrame;
use muplace_geometry::{Placement, Point};
use serde::{Deserialize, Serialize};

/// The device's mount relative to the EW: what someone building the simulator sets up around a fixed task.
///
/// A placement says where the EW goes in the device's frame; this is the same rigid transform inverted. With
/// `p_device = R·(p_ew − CG) + position` in the user frame and the device's kinematic origin at `−origin` there,
/// the kinematic origin lies at `CG + Rᵀ·(−origin − position)` in the EW frame, and the device's axes are the EW's
/// axes turned by `Rᵀ`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "python", derive(Default))]
#[cfg_attr(feature = "python", pyo3::pyclass(get_all, frozen, eq, name = "Mount", module = "muplace._muplace"))]
#[cfg_attr(
    feature = "python",
    expect(
        clippy::unsafe_derive_deserialize,
        reason = "the unsafe methods are pyo3's generated getters; the data has no invariant"
    )
)]
pub struct MountReport {
    /// Where the device's kinematic origin (for the PHANToM family the centre of the base yaw joint) lies in the
    /// EW frame, mm.
    pub origin_mm: [f64; 3],
    /// How the device is turned relative to the EW, degrees: turn it by `[x, y, z]` about the EW's x axis, then
    /// its y axis, then its z axis, each about the fixed EW axis (extrinsic x-y-z, the order of a spec's `rotate`
    /// list). x and z lie in (−180°, 180°], y in [−90°, 90°].
    pub rotate_xyz_deg: [f64; 3],
}

impl MountReport {
    /// The mount of `placement` for an EW whose volume centroid is `centroid` (EW frame, mm), in a spec whose user
    /// frame is `frame`.
    ///
    /// ```
    /// use muplace_core::UserFrame;
    /// use muplace_geometry::{Placement, Point};
    /// use nalgebra::{UnitQuaternion, Vector3};
    /// // The EW's centroid 150 mm in front of the device, the EW turned +90° about the device's Y.
    /// let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 90f64.to_radians());
    /// let placement = Placement::new([0.0, 0.0, 150.0], turn);
    /// let mount = muplace_spec::MountReport::new(&placement, &Point::origin(), &UserFrame::default());
    /// // Seen from the EW the device is turned −90° about Y, and its origin lies 150 mm along the EW's +X.
    /// assert!((mount.rotate_xyz_deg[1] + 90.0).abs() < 1e-9);
    /// assert!((mount.origin_mm[0] - 150.0).abs() < 1e-9 && mount.origin_mm[2].abs() < 1e-9);
    /// ```
    #[must_use]
    pub fn new(placement: &Placement, centroid: &Point, frame: &UserFrame) -> Self {
        let inverse = placement.rotation.inverse();
        let kinematic_origin_in_user = -nalgebra::Vector3::from(frame.origin_mm());
        let origin = centroid + inverse * (kinematic_origin_in_user - placement.position.coords);
        // nalgebra's (roll, pitch, yaw) satisfy R = Rz(yaw)·Ry(pitch)·Rx(roll): extrinsic turns about x, y, z.
        let (x, y, z) = inverse.euler_angles();
        // A turn of −0° reads as a turn; report it as 0.
        let degrees = |a: f64| if a == 0.0 { 0.0 } else { a.to_degrees() };
        Self { origin_mm: origin.coords.into(), rotate_xyz_deg: [x, y, z].map(degrees) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use muplace_geometry::Vector;
    use nalgebra::{Matrix3, UnitQuaternion};

    /// The elementary rotation matrix about axis `k` (0 = x, 1 = y, 2 = z) by `deg`, written out by hand.
    fn about(k: usize, deg: f64) -> Matrix3<f64> {
        let (s, c) = deg.to_radians().sin_cos();
        match k {
            0 => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
            1 => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
            _ => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
        }
    }

    /// The device-to-EW transform the report describes, built from its numbers alone: a device-frame point
    /// (kinematic frame) goes to `M·p + origin` in the EW frame, with M = Rz·Ry·Rx.
    fn device_to_ew(m: &MountReport, p_kinematic: &Vector) -> Vector {
        let [x, y, z] = m.rotate_xyz_deg;
        about(2, z) * about(1, y) * about(0, x) * p_kinematic + Vector::from(m.origin_mm)
    }

    /// The forward placement as docs/model.md#placement and #user-frame define it: EW frame → kinematic frame.
    fn ew_to_kinematic(placement: &Placement, centroid: &Point, frame_origin: [f64; 3], p_ew: &Vector) -> Vector {
        placement.rotation * (p_ew - centroid.coords) + placement.position.coords + Vector::from(frame_origin)
    }

    #[test]
    fn the_mount_inverts_the_placement_on_points() {
        let centroid = Point::new(4.0, -7.0, 12.5);
        let frame_origin = [3.0, 5.0, -60.0];
        let frame = UserFrame::new(frame_origin);
        let axes = [[0.3, -1.0, 0.4], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [-2.0, 1.0, 5.0]];
        let angles: [f64; 5] = [0.0, 17.0, -95.0, 140.0, 179.0];
        let points = [Vector::zeros(), Vector::new(50.0, -20.0, 10.0), Vector::new(-33.0, 81.0, 7.0)];
        for (axis, shift) in axes.iter().zip([0.0, 1.5, -2.0, 7.0]) {
            for deg in angles {
                let rotation = UnitQuaternion::from_scaled_axis(Vector::from(*axis).normalize() * deg.to_radians());
                let placement = Placement::new([-10.0 + shift, 94.0, 151.0 - deg / 10.0], rotation);
                let mount = MountReport::new(&placement, &centroid, &frame);
                // The device's kinematic origin, mapped into the EW frame by the report, goes back to zero.
                let back = ew_to_kinematic(&placement, &centroid, frame_origin, &Vector::from(mount.origin_mm));
                assert!(back.norm() < 1e-9, "{back:?} for axis {axis:?}, {deg}°");
                // Every point: EW frame → kinematic frame by the placement → EW frame by the report's numbers.
                for p in &points {
                    let there = ew_to_kinematic(&placement, &centroid, frame_origin, p);
                    let again = device_to_ew(&mount, &there);
                    assert!((again - p).norm() < 1e-9, "{again:?} ≠ {p:?} for axis {axis:?}, {deg}°");
                }
                let [x, y, z] = mount.rotate_xyz_deg;
                assert!(x.abs() <= 180.0 && y.abs() <= 90.0 && z.abs() <= 180.0, "{:?}", mount.rotate_xyz_deg);
            }
        }
    }

    #[test]
    #[expect(clippy::float_cmp, reason = "without a turn the inverse is exact")]
    fn a_single_turn_of_the_ew_is_the_opposite_turn_of_the_device() {
        for (k, axis) in [Vector::x_axis(), Vector::y_axis(), Vector::z_axis()].into_iter().enumerate() {
            let placement = Placement::new([0.0, 100.0, 150.0], UnitQuaternion::from_axis_angle(&axis, 0.5));
            let mount = MountReport::new(&placement, &Point::origin(), &UserFrame::default());
            for (j, deg) in mount.rotate_xyz_deg.iter().enumerate() {
                let want = if j == k { -0.5f64.to_degrees() } else { 0.0 };
                assert!((deg - want).abs() < 1e-9, "axis {k}: {:?}", mount.rotate_xyz_deg);
                // The other two read 0, never −0.
                assert!(j == k || deg.to_bits() == 0, "axis {k}: {:?}", mount.rotate_xyz_deg);
            }
        }
        // No turn: the device's origin is where the EW's centroid sits, seen backwards.
        let mount = MountReport::new(
            &Placement::new([-10.0, 94.0, 151.0], UnitQuaternion::identity()),
            &Point::new(1.0, 2.0, 3.0),
            &UserFrame::default(),
        );
        assert_eq!(mount.origin_mm, [11.0, -92.0, -148.0]);
        assert_eq!(mount.rotate_xyz_deg, [0.0, 0.0, 0.0]);
    }
}
