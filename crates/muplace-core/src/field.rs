//! Something that gives μ and reachability at user-frame points.

use std::any::Any;
use std::sync::Arc;

use crate::{Device, ManipulabilityIndex, ManipulabilityMap, PhantomDevice, Point, PointManipulability, UserFrame};

/// A source of μ and reachability at user-frame points: a device evaluated directly ([`DirectField`]) or a
/// sampled [`ManipulabilityMap`]. The effective-workspace layer scores placements through this trait.
pub trait ManipulabilityField: Send + Sync {
    /// μ and reachability at a user-frame point (mm).
    fn at(&self, user: &Point) -> PointManipulability;

    /// [`ManipulabilityField::at`] at many user-frame points given as coordinate slices (structure of arrays):
    /// `mu[i]` and `reachable[i]` are `at(&Point::new(xs[i], ys[i], zs[i]))`'s, bit for bit. The default calls
    /// `at` point by point; [`DirectField`]s of the PHANToM family run the vectorised closed form of
    /// [`PhantomDevice::manipulability_batch`], a dozen times faster.
    ///
    /// # Panics
    /// When the five slices do not all have the same length.
    fn at_batch(&self, xs: &[f64], ys: &[f64], zs: &[f64], mu: &mut [f64], reachable: &mut [bool]) {
        pointwise(self, xs, ys, zs, mu, reachable);
    }

    /// The index this field evaluates.
    fn index(&self) -> ManipulabilityIndex;

    /// The device behind the field.
    fn device(&self) -> &dyn Device;
}

/// [`ManipulabilityField::at_batch`] by [`ManipulabilityField::at`] point by point.
fn pointwise<F: ManipulabilityField + ?Sized>(
    field: &F,
    xs: &[f64],
    ys: &[f64],
    zs: &[f64],
    mu: &mut [f64],
    reachable: &mut [bool],
) {
    let n = xs.len();
    assert!(
        ys.len() == n && zs.len() == n && mu.len() == n && reachable.len() == n,
        "batch slices of different lengths"
    );
    for i in 0..n {
        let at = field.at(&Point::new(xs[i], ys[i], zs[i]));
        mu[i] = at.mu;
        reachable[i] = at.reachable;
    }
}

/// A device evaluated exactly at every point (the closed form for the PHANToM family).
#[derive(Debug, Clone)]
pub struct DirectField<D> {
    device: D,
    frame: UserFrame,
    index: ManipulabilityIndex,
}

impl<D: Device> DirectField<D> {
    /// A field that evaluates `device` exactly, in the user frame `frame`.
    ///
    /// ```
    /// use muplace_core::{DirectField, ManipulabilityField, ManipulabilityIndex, PhantomDevice, Point, UserFrame};
    /// let field = DirectField::new(PhantomDevice::omni(), UserFrame::default(), ManipulabilityIndex::InverseCondition);
    /// assert!(field.at(&Point::new(0.0, 0.0, 150.0)).reachable);
    /// ```
    pub fn new(device: D, frame: UserFrame, index: ManipulabilityIndex) -> Self {
        Self { device, frame, index }
    }

    /// The user frame.
    pub fn frame(&self) -> &UserFrame {
        &self.frame
    }
}

impl<D: Device + 'static> DirectField<D> {
    /// The PHANToM-family device behind the field, when it is one (held directly or in an `Arc`): the fields
    /// whose batches run the closed-form kernel.
    #[inline]
    fn phantom(&self) -> Option<&PhantomDevice> {
        let any: &dyn Any = &self.device;
        any.downcast_ref::<PhantomDevice>().or_else(|| any.downcast_ref::<Arc<PhantomDevice>>().map(AsRef::as_ref))
    }
}

impl<D: Device + 'static> ManipulabilityField for DirectField<D> {
    #[inline]
    fn at(&self, user: &Point) -> PointManipulability {
        let (mu, reachable) = self.device.manipulability(&self.frame.to_device(user), self.index);
        PointManipulability { mu: mu.unwrap_or(f64::NAN), reachable }
    }

    fn at_batch(&self, xs: &[f64], ys: &[f64], zs: &[f64], mu: &mut [f64], reachable: &mut [bool]) {
        match self.phantom() {
            Some(device) => device.batch::<true>(self.frame.origin_mm(), xs, ys, zs, self.index, mu, reachable),
            None => pointwise(self, xs, ys, zs, mu, reachable),
        }
    }

    fn index(&self) -> ManipulabilityIndex {
        self.index
    }

    fn device(&self) -> &dyn Device {
        &self.device
    }
}

impl ManipulabilityField for ManipulabilityMap {
    #[inline]
    fn at(&self, user: &Point) -> PointManipulability {
        self.lookup(user)
    }

    fn index(&self) -> ManipulabilityIndex {
        ManipulabilityMap::index(self)
    }

    fn device(&self) -> &dyn Device {
        ManipulabilityMap::device(self).as_ref()
    }
}
