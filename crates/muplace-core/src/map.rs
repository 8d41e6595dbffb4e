//! Sampled manipulability maps with interpolated lookup and exact reachability.

use std::sync::Arc;

use rayon::prelude::*;

use crate::{CoreError, Device, ManipulabilityIndex, Point, PointManipulability, UserFrame};

/// The largest number of grid nodes a map may have (8 bytes each: 400 MB at the cap).
pub const MAX_MAP_NODES: u64 = 50_000_000;

/// How a map is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapKind {
    /// A 2-D grid over horizontal reach `H` and height `y`, for devices whose μ does not depend on yaw.
    Planar,
    /// A 3-D grid over the real workspace's bounding box.
    Volumetric,
}

/// A regular grid: `origin`, `spacing` and node counts along each axis.
#[derive(Debug, Clone)]
struct Grid {
    origin: [f64; 3],
    spacing: f64,
    counts: [usize; 3],
}

impl Grid {
    fn node(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        let s = self.spacing;
        [self.origin[0] + i as f64 * s, self.origin[1] + j as f64 * s, self.origin[2] + k as f64 * s]
    }

    fn len(&self) -> usize {
        self.counts.iter().product()
    }

    /// The cell holding `coord` along `axis` and the fractional position in it, or `None` outside the grid.
    #[inline]
    fn locate(&self, axis: usize, coord: f64) -> Option<(usize, f64)> {
        let t = (coord - self.origin[axis]) / self.spacing;
        let last = self.counts[axis].checked_sub(2)?;
        if t.is_nan() || t < 0.0 {
            return None;
        }
        let cell = t.floor();
        if cell > last as f64 + 1.0 {
            return None;
        }
        let cell = (cell as usize).min(last);
        Some((cell, t - cell as f64))
    }
}

/// μ sampled once on a grid over the device's real workspace (RW), for fast interpolated lookup.
///
/// Node values are the index at the inverse-kinematics solution (NaN where the chain cannot reach). A lookup
/// interpolates the four (planar) or eight (volumetric) surrounding nodes; where any of them is NaN, near the
/// edge of the chain's reach, it evaluates the device exactly instead. Reachability is always exact.
#[derive(Debug, Clone)]
pub struct ManipulabilityMap {
    device: Arc<dyn Device>,
    frame: UserFrame,
    index: ManipulabilityIndex,
    kind: MapKind,
    grid: Grid,
    values: Vec<f64>,
}

impl ManipulabilityMap {
    /// Sample `index` over the RW of `device` at `spacing_mm`, in parallel. Yaw-symmetric devices get a
    /// [`MapKind::Planar`] map unless `force_volumetric` is set.
    ///
    /// ```
    /// use std::sync::Arc;
    /// use muplace_core::{ManipulabilityIndex, ManipulabilityMap, MapKind, PhantomDevice, Point, UserFrame};
    /// let map = ManipulabilityMap::build(Arc::new(PhantomDevice::omni()), UserFrame::default(),
    ///                                    ManipulabilityIndex::InverseCondition, 1.0, false)?;
    /// assert_eq!(map.kind(), MapKind::Planar);
    /// let at = map.lookup(&Point::new(0.0, 20.0, 180.0));
    /// assert!(at.reachable && at.mu > 0.5);
    /// # Ok::<(), muplace_core::CoreError>(())
    /// ```
    ///
    /// # Errors
    /// [`CoreError::NotPositive`] for a bad spacing, [`CoreError::MapTooLarge`] when the grid would exceed
    /// [`MAX_MAP_NODES`].
    pub fn build(
        device: Arc<dyn Device>,
        frame: UserFrame,
        index: ManipulabilityIndex,
        spacing_mm: f64,
        force_volumetric: bool,
    ) -> Result<Self, CoreError> {
        if !(spacing_mm.is_finite() && spacing_mm > 0.0) {
            return Err(CoreError::NotPositive { key: "spacing", value: spacing_mm });
        }
        let (lo, hi) = device.workspace_bounds();
        let kind = if device.yaw_symmetric() && !force_volumetric { MapKind::Planar } else { MapKind::Volumetric };
        let count = |a: f64, b: f64| ((b - a) / spacing_mm).ceil().max(1.0) as u64 + 1;
        let grid = match kind {
            MapKind::Planar => {
                let h_max = lo.x.abs().max(hi.x.abs()).hypot(lo.z.abs().max(hi.z.abs()));
                [count(0.0, h_max), count(lo.y, hi.y), 1, 0]
            }
            MapKind::Volumetric => [count(lo.x, hi.x), count(lo.y, hi.y), count(lo.z, hi.z), 0],
        };
        let nodes = grid[0] * grid[1] * grid[2];
        if nodes > MAX_MAP_NODES {
            let dims = if kind == MapKind::Planar { 2.0 } else { 3.0 };
            let suggested_mm = spacing_mm * (nodes as f64 / MAX_MAP_NODES as f64).powf(1.0 / dims) * 1.01;
            return Err(CoreError::MapTooLarge { spacing_mm, nodes, cap: MAX_MAP_NODES, suggested_mm });
        }
        let origin = match kind {
            MapKind::Planar => [0.0, lo.y, 0.0],
            MapKind::Volumetric => [lo.x, lo.y, lo.z],
        };
        let grid = Grid { origin, spacing: spacing_mm, counts: [grid[0] as usize, grid[1] as usize, grid[2] as usize] };
        let [ni, nj, _] = grid.counts;
        let values = (0..grid.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|flat| {
                let (i, j, k) = (flat % ni, (flat / ni) % nj, flat / (ni * nj));
                let [a, b, c] = grid.node(i, j, k);
                let point = match kind {
                    MapKind::Planar => Point::new(0.0, b, a),
                    MapKind::Volumetric => Point::new(a, b, c),
                };
                device.manipulability(&point, index).0.unwrap_or(f64::NAN)
            })
            .collect();
        Ok(Self { device, frame, index, kind, grid, values })
    }

    /// The layout of the map.
    #[must_use]
    pub fn kind(&self) -> MapKind {
        self.kind
    }

    /// The index the map samples.
    #[must_use]
    pub fn index(&self) -> ManipulabilityIndex {
        self.index
    }

    /// The device the map samples.
    #[must_use]
    pub fn device(&self) -> &Arc<dyn Device> {
        &self.device
    }

    /// The user frame the map's lookups use.
    #[must_use]
    pub fn frame(&self) -> &UserFrame {
        &self.frame
    }

    /// Grid spacing, mm.
    #[must_use]
    pub fn spacing_mm(&self) -> f64 {
        self.grid.spacing
    }

    /// The number of grid nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.values.len()
    }

    /// Interpolated μ at a kinematic-frame point, or `None` where a surrounding node is out of reach.
    #[inline]
    fn interpolate(&self, p: &Point) -> Option<f64> {
        let [ni, nj, _] = self.grid.counts;
        match self.kind {
            MapKind::Planar => {
                let (i, u) = self.grid.locate(0, p.x.hypot(p.z))?;
                let (j, v) = self.grid.locate(1, p.y)?;
                let at = |di: usize, dj: usize| self.values[(j + dj) * ni + i + di];
                let value =
                    (1.0 - v) * ((1.0 - u) * at(0, 0) + u * at(1, 0)) + v * ((1.0 - u) * at(0, 1) + u * at(1, 1));
                value.is_finite().then_some(value)
            }
            MapKind::Volumetric => {
                let (i, u) = self.grid.locate(0, p.x)?;
                let (j, v) = self.grid.locate(1, p.y)?;
                let (k, w) = self.grid.locate(2, p.z)?;
                let at = |di: usize, dj: usize, dk: usize| self.values[((k + dk) * nj + j + dj) * ni + i + di];
                let lerp = |a: f64, b: f64, t: f64| a + t * (b - a);
                let face =
                    |dk: usize| lerp(lerp(at(0, 0, dk), at(1, 0, dk), u), lerp(at(0, 1, dk), at(1, 1, dk), u), v);
                let value = lerp(face(0), face(1), w);
                value.is_finite().then_some(value)
            }
        }
    }

    /// μ (interpolated) and reachability (exact) at a user-frame point.
    #[inline]
    #[must_use]
    pub fn lookup(&self, user: &Point) -> PointManipulability {
        let p = self.frame.to_device(user);
        let reachable = self.device.reachable(&p);
        let mu = self.interpolate(&p).or_else(|| self.device.manipulability(&p, self.index).0).unwrap_or(f64::NAN);
        PointManipulability { mu, reachable }
    }

    /// Every grid node as `(user-frame point, μ, reachable)`. Planar maps place their nodes in the plane of
    /// θ1 = 0 (X = 0 of the kinematic frame).
    #[must_use]
    pub fn nodes(&self) -> Vec<(Point, f64, bool)> {
        let [ni, nj, _] = self.grid.counts;
        (0..self.values.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|flat| {
                let [a, b, c] = self.grid.node(flat % ni, (flat / ni) % nj, flat / (ni * nj));
                let p = match self.kind {
                    MapKind::Planar => Point::new(0.0, b, a),
                    MapKind::Volumetric => Point::new(a, b, c),
                };
                (self.frame.to_user(&p), self.values[flat], self.device.reachable(&p))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PhantomDevice;

    fn omni_map(spacing: f64, volumetric: bool) -> ManipulabilityMap {
        let built = ManipulabilityMap::build(
            Arc::new(PhantomDevice::omni()),
            UserFrame::default(),
            ManipulabilityIndex::InverseCondition,
            spacing,
            volumetric,
        );
        match built {
            Ok(map) => map,
            Err(e) => unreachable!("the Omni's map builds: {e}"),
        }
    }

    #[test]
    fn too_fine_a_map_is_refused_with_a_spacing_that_fits() {
        let err = ManipulabilityMap::build(
            Arc::new(PhantomDevice::omni()),
            UserFrame::default(),
            ManipulabilityIndex::InverseCondition,
            0.5,
            true,
        )
        .unwrap_err();
        let CoreError::MapTooLarge { suggested_mm, .. } = err else { unreachable!("wrong error {err}") };
        assert!(
            ManipulabilityMap::build(
                Arc::new(PhantomDevice::omni()),
                UserFrame::default(),
                ManipulabilityIndex::InverseCondition,
                suggested_mm,
                true
            )
            .is_ok()
        );
    }

    #[test]
    fn planar_and_volumetric_maps_agree_with_the_device() {
        let omni = PhantomDevice::omni();
        let planar = omni_map(1.0, false);
        let volumetric = omni_map(4.0, true);
        for k in 0..400 {
            let t = f64::from(k);
            let p =
                Point::new(80.0 * (t * 0.37).sin(), 60.0 + 80.0 * (t * 0.11).cos(), 150.0 + 60.0 * (t * 0.23).sin());
            let (exact, reachable) = omni.manipulability(&p, ManipulabilityIndex::InverseCondition);
            let a = planar.lookup(&p);
            let b = volumetric.lookup(&p);
            assert_eq!(a.reachable, reachable);
            assert_eq!(b.reachable, reachable);
            if let Some(exact) = exact {
                assert!((a.mu - exact).abs() < 0.01, "planar {} vs {exact} at {p}", a.mu);
                assert!((b.mu - exact).abs() < 0.03, "volumetric {} vs {exact} at {p}", b.mu);
            }
        }
    }
}
