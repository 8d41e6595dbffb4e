//! Facts about a device's real workspace (RW).

use rayon::prelude::*;

use crate::{Device, ManipulabilityIndex, Point, UserFrame};

/// The real workspace of a device, summarised: its volume, bounding box and where μ is highest.
#[derive(Debug, Clone, PartialEq)]
pub struct RealWorkspace {
    /// RW volume, mm³.
    pub volume_mm3: f64,
    /// Lower corner of the bounding box, user frame, mm.
    pub bounds_min_mm: [f64; 3],
    /// Upper corner of the bounding box, user frame, mm.
    pub bounds_max_mm: [f64; 3],
    /// The index these μ facts are for.
    pub index: ManipulabilityIndex,
    /// The highest μ found inside the RW.
    pub mu_max: f64,
    /// A point where it is attained, user frame, mm.
    pub mu_max_at_mm: [f64; 3],
    /// The fraction of the RW's volume with μ in each tenth of [0, μmax] (a distribution summary).
    pub mu_deciles: [f64; 10],
}

impl RealWorkspace {
    /// Analyse the RW of `device` by sampling it at `spacing_mm`: in the plane of the middle yaw angle for
    /// yaw-symmetric devices (each sample weighted by its horizontal reach, the cylindrical volume element),
    /// on a 3-D grid otherwise.
    ///
    /// ```
    /// use muplace_core::{ManipulabilityIndex, PhantomDevice, RealWorkspace, UserFrame};
    /// let rw = RealWorkspace::analyse(&PhantomDevice::omni(), &UserFrame::default(),
    ///                                 ManipulabilityIndex::InverseCondition, 2.0);
    /// assert!(rw.mu_max > 0.96 && rw.mu_max <= 129.0 / 133.0 + 1e-12);
    /// ```
    #[must_use]
    pub fn analyse(device: &dyn Device, frame: &UserFrame, index: ManipulabilityIndex, spacing_mm: f64) -> Self {
        let spacing = if spacing_mm.is_finite() && spacing_mm > 0.0 { spacing_mm } else { 1.0 };
        let (lo, hi) = device.workspace_bounds();
        let samples: Vec<(Point, f64)> = if device.yaw_symmetric() {
            let [yaw, _, _] = device.joint_ranges();
            let mid = (0.5 * (yaw.min_deg + yaw.max_deg)).to_radians();
            let (s, c) = mid.sin_cos();
            let h_max = lo.x.abs().max(hi.x.abs()).hypot(lo.z.abs().max(hi.z.abs()));
            let nh = (h_max / spacing).ceil() as usize;
            let ny = ((hi.y - lo.y) / spacing).ceil() as usize;
            (0..ny)
                .flat_map(|j| (0..nh).map(move |i| (i, j)))
                .map(|(i, j)| {
                    let h = (i as f64 + 0.5) * spacing;
                    (Point::new(h * s, lo.y + (j as f64 + 0.5) * spacing, h * c), h)
                })
                .collect()
        } else {
            let n = |e: f64| (e / spacing).ceil() as usize;
            let (nx, ny, nz) = (n(hi.x - lo.x), n(hi.y - lo.y), n(hi.z - lo.z));
            (0..nx * ny * nz)
                .map(|f| {
                    let (i, j, k) = (f % nx, (f / nx) % ny, f / (nx * ny));
                    (lo + nalgebra::Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * spacing, 1.0)
                })
                .collect()
        };
        let evaluated: Vec<(Point, f64, f64)> = samples
            .par_iter()
            .with_min_len(2048)
            .filter_map(|(p, weight)| match device.manipulability(p, index) {
                (Some(mu), true) => Some((*p, mu, *weight)),
                _ => None,
            })
            .collect();
        let (mut mu_max, mut at) = (f64::NEG_INFINITY, Point::origin());
        for (p, mu, _) in &evaluated {
            if *mu > mu_max {
                mu_max = *mu;
                at = *p;
            }
        }
        let total: f64 = evaluated.iter().map(|e| e.2).sum();
        let mut mu_deciles = [0.0; 10];
        if mu_max > 0.0 && total > 0.0 {
            for (_, mu, weight) in &evaluated {
                let band = ((mu / mu_max) * 10.0).floor().clamp(0.0, 9.0) as usize;
                mu_deciles[band] += weight / total;
            }
        }
        let user = |p: Point| frame.to_user(&p).coords.into();
        Self {
            volume_mm3: device.workspace_volume(),
            bounds_min_mm: user(lo),
            bounds_max_mm: user(hi),
            index,
            mu_max: mu_max.max(0.0),
            mu_max_at_mm: user(at),
            mu_deciles,
        }
    }
}
