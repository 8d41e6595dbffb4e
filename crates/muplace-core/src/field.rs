//! Something that gives μ and reachability at user-frame points.

use crate::{Device, ManipulabilityIndex, ManipulabilityMap, Point, PointManipulability, UserFrame};

/// A source of μ and reachability at user-frame points: a device evaluated directly ([`DirectField`]) or a
/// sampled [`ManipulabilityMap`]. The effective-workspace layer scores placements through this trait.
pub trait ManipulabilityField: Send + Sync {
    /// μ and reachability at a user-frame point (mm).
    fn at(&self, user: &Point) -> PointManipulability;

    /// The index this field evaluates.
    fn index(&self) -> ManipulabilityIndex;

    /// The device behind the field.
    fn device(&self) -> &dyn Device;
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

impl<D: Device> ManipulabilityField for DirectField<D> {
    #[inline]
    fn at(&self, user: &Point) -> PointManipulability {
        let (mu, reachable) = self.device.manipulability(&self.frame.to_device(user), self.index);
        PointManipulability { mu: mu.unwrap_or(f64::NAN), reachable }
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
