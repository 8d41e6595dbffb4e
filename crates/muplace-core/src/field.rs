//! Something that gives μ and reachability at user-frame points.

use std::any::Any;
use std::sync::Arc;

use crate::phantom::{Moved, Offset};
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

    /// Adds to `sum`, in point order, μ of every reachable point among the user-frame points `(xs[i], ys[i],
    /// zs[i])` and returns how many are reachable: the loop `for p { let at = self.at(p); if at.reachable {
    /// *sum += at.mu } }`, bit for bit. The inner loop of μ_v; [`DirectField`]s of the PHANToM family fuse it
    /// into the batch kernel of [`PhantomDevice::manipulability_batch`].
    ///
    /// # Panics
    /// When the three slices do not all have the same length.
    fn sum_reachable(&self, xs: &[f64], ys: &[f64], zs: &[f64], sum: &mut f64) -> u64 {
        pointwise_sum(self, xs, ys, zs, sum)
    }

    /// [`ManipulabilityField::sum_reachable`] at the user-frame points `R·p + t` of the points `p = (xs[i],
    /// ys[i], zs[i])`, `R` given by its rows: each coordinate computed as `((r0·x + r1·y) + r2·z) + t`. The
    /// μ_v of a placed effective workspace in one call; [`DirectField`]s of the PHANToM family fuse the motion
    /// into the batch kernel too.
    ///
    /// # Panics
    /// When the three slices do not all have the same length.
    fn sum_reachable_moved(
        &self,
        rows: &[[f64; 3]; 3],
        translation: [f64; 3],
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        sum: &mut f64,
    ) -> u64 {
        moved_sum(self, rows, translation, xs, ys, zs, sum)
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
    let n = crate::phantom::checked_batch_len(xs, ys, zs, mu, reachable);
    for i in 0..n {
        let at = field.at(&Point::new(xs[i], ys[i], zs[i]));
        mu[i] = at.mu;
        reachable[i] = at.reachable;
    }
}

/// [`ManipulabilityField::sum_reachable`] by [`ManipulabilityField::at`] point by point.
fn pointwise_sum<F: ManipulabilityField + ?Sized>(field: &F, xs: &[f64], ys: &[f64], zs: &[f64], sum: &mut f64) -> u64 {
    let n = xs.len();
    assert!(ys.len() == n && zs.len() == n, "batch slices of different lengths");
    let mut count = 0;
    for i in 0..n {
        let at = field.at(&Point::new(xs[i], ys[i], zs[i]));
        if at.reachable {
            *sum += at.mu;
            count += 1;
        }
    }
    count
}

/// [`ManipulabilityField::sum_reachable_moved`] by moving blocks of points into stack arrays and
/// [`ManipulabilityField::sum_reachable`].
fn moved_sum<F: ManipulabilityField + ?Sized>(
    field: &F,
    rows: &[[f64; 3]; 3],
    t: [f64; 3],
    xs: &[f64],
    ys: &[f64],
    zs: &[f64],
    sum: &mut f64,
) -> u64 {
    const BLOCK: usize = 256;
    let n = xs.len();
    assert!(ys.len() == n && zs.len() == n, "batch slices of different lengths");
    let r = rows;
    let (mut px, mut py, mut pz) = ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
    let mut count = 0;
    for ((bx, by), bz) in xs.chunks(BLOCK).zip(ys.chunks(BLOCK)).zip(zs.chunks(BLOCK)) {
        let n = bx.len();
        let (by, bz, px, py, pz) = (&by[..n], &bz[..n], &mut px[..n], &mut py[..n], &mut pz[..n]);
        for k in 0..n {
            let (x, y, z) = (bx[k], by[k], bz[k]);
            px[k] = r[0][0] * x + r[0][1] * y + r[0][2] * z + t[0];
            py[k] = r[1][0] * x + r[1][1] * y + r[1][2] * z + t[1];
            pz[k] = r[2][0] * x + r[2][1] * y + r[2][2] * z + t[2];
        }
        count += field.sum_reachable(px, py, pz, sum);
    }
    count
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
            Some(device) => device.batch(Offset(self.frame.origin_mm()), xs, ys, zs, self.index, mu, reachable),
            None => pointwise(self, xs, ys, zs, mu, reachable),
        }
    }

    fn sum_reachable(&self, xs: &[f64], ys: &[f64], zs: &[f64], sum: &mut f64) -> u64 {
        match self.phantom() {
            Some(device) => device.sum_reachable(Offset(self.frame.origin_mm()), xs, ys, zs, self.index, sum),
            None => pointwise_sum(self, xs, ys, zs, sum),
        }
    }

    fn sum_reachable_moved(
        &self,
        rows: &[[f64; 3]; 3],
        translation: [f64; 3],
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        sum: &mut f64,
    ) -> u64 {
        match self.phantom() {
            Some(device) => {
                let mapping = Moved { rows: *rows, translation, origin: self.frame.origin_mm() };
                device.sum_reachable(mapping, xs, ys, zs, self.index, sum)
            }
            None => moved_sum(self, rows, translation, xs, ys, zs, sum),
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
