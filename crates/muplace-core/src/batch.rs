//! Batch evaluation of μ and reachability.

use rayon::prelude::*;

use crate::{Device, ManipulabilityIndex, Point, UserFrame};

/// μ and reachability at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointManipulability {
    /// The index's value at the inverse-kinematics solution, or NaN where the chain cannot reach the point at all.
    pub mu: f64,
    /// Whether the point is in the real workspace (a solution within every joint limit).
    pub reachable: bool,
}

/// Below this many points a batch runs on the calling thread: rayon's fork costs more than it saves.
const PARALLEL_THRESHOLD: usize = 4096;

/// μ and reachability at every point (user frame, mm), in parallel; the output is in input order and does not
/// depend on the number of threads.
///
/// ```
/// use muplace_core::{evaluate_points, ManipulabilityIndex, PhantomDevice, Point, UserFrame};
/// let omni = PhantomDevice::omni();
/// let out = evaluate_points(&omni, &UserFrame::default(), ManipulabilityIndex::InverseCondition,
///                           &[Point::new(0.0, 0.0, 150.0), Point::new(0.0, 0.0, 1000.0)]);
/// assert!(out[0].reachable && out[0].mu > 0.0);
/// assert!(!out[1].reachable && out[1].mu.is_nan());
/// ```
#[must_use]
pub fn evaluate_points(
    device: &dyn Device,
    frame: &UserFrame,
    index: ManipulabilityIndex,
    points: &[Point],
) -> Vec<PointManipulability> {
    let one = |p: &Point| {
        let (mu, reachable) = device.manipulability(&frame.to_device(p), index);
        PointManipulability { mu: mu.unwrap_or(f64::NAN), reachable }
    };
    if points.len() < PARALLEL_THRESHOLD {
        points.iter().map(one).collect()
    } else {
        points.par_iter().with_min_len(1024).map(one).collect()
    }
}
