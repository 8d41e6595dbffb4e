//! Sampling of an EW into grid cells, once per EW.

use rayon::prelude::*;

use crate::{EffectiveWorkspace, GeometryError, Point, Vector};

/// The most samples a sampling may hold (24 bytes each plus 8 for multi-name membership: about 0.5 GB at the cap).
pub const MAX_SAMPLES: u64 = 16_000_000;
/// The most grid cells a sampling may scan (the EW's bounding box at the resolution).
pub const MAX_GRID_CELLS: u64 = 128_000_000;

/// The EW sampled at the centres of the cells of a regular grid, stored relative to the sampled solid's
/// volume centroid, in structure-of-arrays layout.
#[derive(Debug, Clone)]
pub struct SampledWorkspace {
    resolution: f64,
    /// Sample coordinates relative to the CG, EW axes, mm.
    pub(crate) xs: Vec<f64>,
    pub(crate) ys: Vec<f64>,
    pub(crate) zs: Vec<f64>,
    /// Membership masks, one per sample; empty when the EW has a single name.
    pub(crate) membership: Vec<u64>,
    /// The names behind the mask bits (only those with samples are reported).
    pub(crate) names: Vec<String>,
    centroid: Point,
    coarse: Option<Box<SampledWorkspace>>,
}

/// What sampling an EW at a resolution would take, known before anything is sampled
/// ([`SampledWorkspace::estimate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleEstimate {
    /// Cells of the grid that the sampling scans: the EW's bounding box at the resolution.
    pub grid_cells: f64,
    /// Samples expected: the added parts' volumes over the cell volume, at most [`grid_cells`](Self::grid_cells)
    /// (overlapping parts fill a cell once). An upper bound of the samples up to the grid's rounding.
    pub samples: f64,
}

/// The caps a sampling must stay under: a spec past them is refused before anything is sampled. The default is
/// [`MAX_SAMPLES`] and [`MAX_GRID_CELLS`]; a service passes its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleCaps {
    /// The most samples.
    pub samples: u64,
    /// The most grid cells scanned.
    pub grid_cells: u64,
}

impl Default for SampleCaps {
    fn default() -> Self {
        Self { samples: MAX_SAMPLES, grid_cells: MAX_GRID_CELLS }
    }
}

fn refuse(resolution_mm: f64, what: &'static str, needed: u64, cap: u64) -> GeometryError {
    let suggested_mm = resolution_mm * (needed as f64 / cap as f64).cbrt() * 1.01;
    GeometryError::TooManySamples { resolution_mm, what, needed, cap, suggested_mm }
}

impl SampledWorkspace {
    /// Sample `ew` at `resolution_mm`, with a coarser sampling at twice the cell size for the error estimate.
    ///
    /// ```
    /// use muplace_geometry::{EffectiveWorkspace, Mode, Part, SampledWorkspace, Shape};
    /// let cube = Part::new("ew", Shape::cuboid([100.0; 3])?, [0.0; 3], nalgebra::UnitQuaternion::identity(), Mode::Add);
    /// let sampled = SampledWorkspace::new(&EffectiveWorkspace::new(vec![cube])?, 2.0)?;
    /// assert_eq!(sampled.len(), 125_000);
    /// assert_eq!(sampled.volume_mm3(), 1.0e6);
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::NotPositive`] for a bad resolution, [`GeometryError::TooManySamples`] past the caps,
    /// [`GeometryError::Empty`] when no cell centre lies inside.
    pub fn new(ew: &EffectiveWorkspace, resolution_mm: f64) -> Result<Self, GeometryError> {
        Self::new_within(ew, resolution_mm, &SampleCaps::default())
    }

    /// As [`SampledWorkspace::new`], under `caps` (the coarse companion too).
    ///
    /// # Errors
    /// As [`SampledWorkspace::new`], [`GeometryError::TooManySamples`] past `caps`.
    pub fn new_within(ew: &EffectiveWorkspace, resolution_mm: f64, caps: &SampleCaps) -> Result<Self, GeometryError> {
        let mut fine = Self::sample_within(ew, resolution_mm, caps)?;
        fine.coarse = Self::sample_within(ew, 2.0 * resolution_mm, caps).ok().map(Box::new);
        Ok(fine)
    }

    /// The [`estimate`](Self::estimate) of sampling `ew` at `resolution_mm`, refused past `caps` exactly as
    /// [`SampledWorkspace::sample_within`] would refuse it, before anything is sampled.
    ///
    /// ```
    /// use muplace_geometry::{EffectiveWorkspace, GeometryError, Mode, Part, SampleCaps, SampledWorkspace, Shape};
    /// let cube = Part::new("ew", Shape::cuboid([100.0; 3])?, [0.0; 3], nalgebra::UnitQuaternion::identity(), Mode::Add);
    /// let ew = EffectiveWorkspace::new(vec![cube])?;
    /// let caps = SampleCaps { samples: 100_000, ..SampleCaps::default() };
    /// assert!(matches!(SampledWorkspace::check(&ew, 2.0, &caps), Err(GeometryError::TooManySamples { cap: 100_000, .. })));
    /// assert!(SampledWorkspace::check(&ew, 2.5, &caps).is_ok());
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::NotPositive`] for a bad resolution, [`GeometryError::TooManySamples`] past `caps`.
    pub fn check(
        ew: &EffectiveWorkspace,
        resolution_mm: f64,
        caps: &SampleCaps,
    ) -> Result<SampleEstimate, GeometryError> {
        let estimate = Self::estimate(ew, resolution_mm)?;
        let grid = estimate.grid_cells / caps.grid_cells as f64;
        let samples = estimate.samples / caps.samples as f64;
        if grid > 1.0 || samples > 1.0 {
            // The suggestion fits both caps: the larger ratio decides it.
            let suggested_mm = resolution_mm * grid.max(samples).cbrt() * 1.01;
            let (what, needed, cap) = if grid >= samples {
                ("grid cells", estimate.grid_cells as u64, caps.grid_cells)
            } else {
                ("samples", estimate.samples as u64, caps.samples)
            };
            return Err(GeometryError::TooManySamples { resolution_mm, what, needed, cap, suggested_mm });
        }
        Ok(estimate)
    }

    /// What sampling `ew` at `resolution_mm` would take: the grid's cells and the samples expected, the same
    /// numbers that [`SampledWorkspace::sample`] checks against [`MAX_GRID_CELLS`] and [`MAX_SAMPLES`] before it
    /// samples.
    ///
    /// ```
    /// use muplace_geometry::{EffectiveWorkspace, Mode, Part, SampledWorkspace, Shape};
    /// let ball = Shape::sphere(60.0)?;
    /// let part = Part::new("ew", ball, [0.0; 3], nalgebra::UnitQuaternion::identity(), Mode::Add);
    /// // Twenty spheres in one place fill the grid of one sphere: the estimate is capped at its 60³ cells.
    /// let twenty = EffectiveWorkspace::new(vec![part; 20])?;
    /// let e = SampledWorkspace::estimate(&twenty, 2.0)?;
    /// assert_eq!(e.grid_cells, 216_000.0);
    /// assert_eq!(e.samples, 216_000.0);
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::NotPositive`] for a resolution that is not a finite number above 0.
    pub fn estimate(ew: &EffectiveWorkspace, resolution_mm: f64) -> Result<SampleEstimate, GeometryError> {
        if !(resolution_mm.is_finite() && resolution_mm > 0.0) {
            return Err(GeometryError::NotPositive { key: "resolution", value: resolution_mm });
        }
        let h = resolution_mm;
        let (lo, hi) = ew.bounds();
        let counts = (hi - lo).map(|e| (e / h).ceil().max(1.0));
        let grid_cells = counts.x * counts.y * counts.z;
        let samples = (ew.added_volume() / (h * h * h)).min(grid_cells);
        Ok(SampleEstimate { grid_cells, samples })
    }

    /// Sample without the coarse companion.
    ///
    /// # Errors
    /// As [`SampledWorkspace::new`].
    pub fn sample(ew: &EffectiveWorkspace, resolution_mm: f64) -> Result<Self, GeometryError> {
        Self::sample_within(ew, resolution_mm, &SampleCaps::default())
    }

    /// As [`SampledWorkspace::sample`], under `caps`.
    ///
    /// # Errors
    /// As [`SampledWorkspace::check`], and [`GeometryError::Empty`] when no cell centre lies inside.
    pub fn sample_within(
        ew: &EffectiveWorkspace,
        resolution_mm: f64,
        caps: &SampleCaps,
    ) -> Result<Self, GeometryError> {
        Self::check(ew, resolution_mm, caps)?;
        let h = resolution_mm;
        let (lo, hi) = ew.bounds();
        let counts = (hi - lo).map(|e| (e / h).ceil().max(1.0));
        let (nx, ny, nz) = (counts.x as usize, counts.y as usize, counts.z as usize);
        // Anchor the grid at the bounding box's lower corner: a side of length e then gets round(e / h) layers
        // of cells (unbiased, exact for multiples of h). A grid centred on the box would get ceil(e / h).
        let start = lo;
        let slabs: Vec<Vec<(Point, u64)>> = (0..nz)
            .into_par_iter()
            .map(|k| {
                let mut inside = Vec::new();
                for j in 0..ny {
                    for i in 0..nx {
                        let p = start + Vector::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * h;
                        let mask = ew.membership(&p);
                        if mask != 0 {
                            inside.push((p, mask));
                        }
                    }
                }
                inside
            })
            .collect();
        let count: usize = slabs.iter().map(Vec::len).sum();
        if count == 0 {
            return Err(GeometryError::Empty { resolution_mm: h });
        }
        if count as u64 > caps.samples {
            return Err(refuse(h, "samples", count as u64, caps.samples));
        }
        // The centroid of the sampled solid, summed slab by slab in order (deterministic).
        let sum = slabs
            .iter()
            .map(|slab| slab.iter().fold(Vector::zeros(), |acc, (p, _)| acc + p.coords))
            .fold(Vector::zeros(), |acc, s| acc + s);
        let centroid = Point::from(sum / count as f64);
        let multi_name = ew.all_names().len() > 1;
        let (mut xs, mut ys, mut zs) =
            (Vec::with_capacity(count), Vec::with_capacity(count), Vec::with_capacity(count));
        let mut membership = Vec::with_capacity(if multi_name { count } else { 0 });
        for (p, mask) in slabs.into_iter().flatten() {
            xs.push(p.x - centroid.x);
            ys.push(p.y - centroid.y);
            zs.push(p.z - centroid.z);
            if multi_name {
                membership.push(mask);
            }
        }
        Ok(Self { resolution: h, xs, ys, zs, membership, names: ew.all_names().to_vec(), centroid, coarse: None })
    }

    /// The number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.xs.len()
    }

    /// Whether there are no samples (never true for a sampling that was built).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.xs.is_empty()
    }

    /// The cell size, mm.
    #[must_use]
    pub fn resolution_mm(&self) -> f64 {
        self.resolution
    }

    /// The volume of one cell, mm³.
    #[must_use]
    pub fn cell_volume_mm3(&self) -> f64 {
        self.resolution.powi(3)
    }

    /// The volume of the sampled solid, mm³.
    #[must_use]
    pub fn volume_mm3(&self) -> f64 {
        self.len() as f64 * self.cell_volume_mm3()
    }

    /// The volume centroid of the sampled solid, EW frame, mm.
    #[must_use]
    pub fn centroid(&self) -> Point {
        self.centroid
    }

    /// The coarser companion sampling at twice the cell size, if it has any sample.
    #[must_use]
    pub fn coarse(&self) -> Option<&SampledWorkspace> {
        self.coarse.as_deref()
    }

    /// The sample at `i` relative to the CG, EW axes, mm.
    #[inline]
    #[must_use]
    pub fn relative(&self, i: usize) -> Vector {
        Vector::new(self.xs[i], self.ys[i], self.zs[i])
    }

    /// The samples relative to the CG, EW axes, mm, as `[x, y, z]` rows.
    #[must_use]
    pub fn relative_points(&self) -> Vec<[f64; 3]> {
        (0..self.len()).map(|i| [self.xs[i], self.ys[i], self.zs[i]]).collect()
    }

    /// The half-width of the samples' span along each EW axis, mm: half of `max − min` of their coordinates.
    #[must_use]
    pub fn half_spans_mm(&self) -> [f64; 3] {
        let half = |v: &[f64]| {
            let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(*x), hi.max(*x)));
            if lo <= hi { 0.5 * (hi - lo) } else { 0.0 }
        };
        [half(&self.xs), half(&self.ys), half(&self.zs)]
    }

    /// The same samples with their coordinates relative to the CG multiplied by `factors` along the EW's axes
    /// (the cell size, the centroid and the names unchanged; no companion): a coarse sampling whose outermost
    /// samples stand where a finer sampling's do, for a search that judges coarse candidates by the fine EW's
    /// reach.
    ///
    /// ```
    /// use muplace_geometry::{EffectiveWorkspace, Mode, Part, SampledWorkspace, Shape};
    /// let cube = Part::new("ew", Shape::cuboid([100.0; 3])?, [0.0; 3], nalgebra::UnitQuaternion::identity(), Mode::Add);
    /// let coarse = SampledWorkspace::sample(&EffectiveWorkspace::new(vec![cube])?, 10.0)?;
    /// assert_eq!(coarse.half_spans_mm(), [45.0; 3]);
    /// let stretched = coarse.stretched([49.0 / 45.0; 3]);
    /// assert!(stretched.half_spans_mm().iter().all(|h| (h - 49.0).abs() < 1e-9));
    /// assert_eq!(stretched.len(), coarse.len());
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    #[must_use]
    pub fn stretched(&self, factors: [f64; 3]) -> Self {
        let scale = |v: &[f64], f: f64| v.iter().map(|x| x * f).collect();
        Self {
            resolution: self.resolution,
            xs: scale(&self.xs, factors[0]),
            ys: scale(&self.ys, factors[1]),
            zs: scale(&self.zs, factors[2]),
            membership: self.membership.clone(),
            names: self.names.clone(),
            centroid: self.centroid,
            coarse: None,
        }
    }

    /// Whether sample `i` belongs to the internal name `name`.
    #[inline]
    pub(crate) fn in_name(&self, i: usize, name: usize) -> bool {
        self.membership.is_empty() || self.membership[i] & (1 << name) != 0
    }
}
