//! The `Device` trait: a 3-joint positional manipulator.

use nalgebra::Matrix3;

use crate::{JointAngles, ManipulabilityIndex, Point, Vector};

/// The range of one joint, degrees. For a coupled joint (θ3 of the PHANToM family) this is the envelope over
/// the other joints; [`Device::within_limits`] is the exact test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointRange {
    /// Lowest angle, degrees.
    pub min_deg: f64,
    /// Highest angle, degrees.
    pub max_deg: f64,
}

/// A positional manipulator with three joints, in its own kinematic frame (mm).
///
/// Implementors supply kinematics and limits; manipulability comes from the Jacobian's singular values by
/// default, and devices with a closed form override [`Device::singular_values`].
pub trait Device: Send + Sync + std::fmt::Debug {
    /// The device's model name, as written in specs.
    fn name(&self) -> &str;

    /// The number of joints (3 for a positional manipulator).
    fn joint_count(&self) -> usize {
        3
    }

    /// The range of each joint (envelopes for coupled limits).
    fn joint_ranges(&self) -> [JointRange; 3];

    /// The end-effector position at `joints`, mm.
    fn forward(&self, joints: &JointAngles) -> Point;

    /// The joint angles that put the end effector at `point`, or `None` when no configuration of the
    /// kinematic chain reaches it. Joint limits are not applied here: see [`Device::reachable`].
    fn inverse(&self, point: &Point) -> Option<JointAngles>;

    /// The translational Jacobian ∂(x, y, z)/∂θ at `joints`, mm/rad.
    fn jacobian(&self, joints: &JointAngles) -> Matrix3<f64>;

    /// Whether `joints` respects every joint limit.
    fn within_limits(&self, joints: &JointAngles) -> bool;

    /// Whether `point` lies in the real workspace: the inverse kinematics has a solution within the limits.
    fn reachable(&self, point: &Point) -> bool {
        self.inverse(point).is_some_and(|q| self.within_limits(&q))
    }

    /// The singular values of the Jacobian at `joints`, descending.
    fn singular_values(&self, joints: &JointAngles) -> [f64; 3] {
        let svd = self.jacobian(joints).svd(false, false);
        let mut values: [f64; 3] = svd.singular_values.into();
        values.sort_by(|a, b| b.total_cmp(a));
        values
    }

    /// Whether μ is independent of the first (yaw) joint about the Y axis, so that it is a function of the
    /// horizontal reach `H = √(x² + z²)` and the height `y` alone (paper §4.2). Such devices get a 2-D map.
    fn yaw_symmetric(&self) -> bool {
        false
    }

    /// The index at `point` and whether the point is reachable. The index is `None` where the inverse
    /// kinematics has no solution at all; it is computed (but the point flagged unreachable) where a solution
    /// exists outside the joint limits.
    fn manipulability(&self, point: &Point, index: ManipulabilityIndex) -> (Option<f64>, bool) {
        match self.inverse(point) {
            Some(q) => (Some(index.from_singular_values(self.singular_values(&q))), self.within_limits(&q)),
            None => (None, false),
        }
    }

    /// The box (kinematic frame, mm) that contains the real workspace: `(min, max)`.
    fn workspace_bounds(&self) -> (Point, Point);

    /// The volume of the real workspace, mm³. The default counts reachable cell centres on a grid of about
    /// eight million cells over [`Device::workspace_bounds`] (an error of a fraction of a per cent); devices
    /// with a better method override it.
    fn workspace_volume(&self) -> f64 {
        use rayon::prelude::*;
        let (lo, hi) = self.workspace_bounds();
        let extent = hi - lo;
        let spacing = (extent.x * extent.y * extent.z / 8.0e6).cbrt();
        let count = |e: f64| (e / spacing).ceil() as usize;
        let (nx, ny, nz) = (count(extent.x), count(extent.y), count(extent.z));
        let reachable: usize = (0..nz)
            .into_par_iter()
            .map(|k| {
                let mut n = 0;
                for j in 0..ny {
                    for i in 0..nx {
                        let p = lo + Vector::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * spacing;
                        n += usize::from(self.reachable(&p));
                    }
                }
                n
            })
            .sum();
        reachable as f64 * spacing.powi(3)
    }
}

/// A shared device is a device: lets `Arc<dyn Device>` go wherever a device does.
impl<D: Device + ?Sized> Device for std::sync::Arc<D> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn joint_count(&self) -> usize {
        (**self).joint_count()
    }
    fn joint_ranges(&self) -> [JointRange; 3] {
        (**self).joint_ranges()
    }
    fn forward(&self, joints: &JointAngles) -> Point {
        (**self).forward(joints)
    }
    fn inverse(&self, point: &Point) -> Option<JointAngles> {
        (**self).inverse(point)
    }
    fn jacobian(&self, joints: &JointAngles) -> Matrix3<f64> {
        (**self).jacobian(joints)
    }
    fn within_limits(&self, joints: &JointAngles) -> bool {
        (**self).within_limits(joints)
    }
    fn reachable(&self, point: &Point) -> bool {
        (**self).reachable(point)
    }
    fn singular_values(&self, joints: &JointAngles) -> [f64; 3] {
        (**self).singular_values(joints)
    }
    fn yaw_symmetric(&self) -> bool {
        (**self).yaw_symmetric()
    }
    fn manipulability(&self, point: &Point, index: ManipulabilityIndex) -> (Option<f64>, bool) {
        (**self).manipulability(point, index)
    }
    fn workspace_bounds(&self) -> (Point, Point) {
        (**self).workspace_bounds()
    }
    fn workspace_volume(&self) -> f64 {
        (**self).workspace_volume()
    }
}
