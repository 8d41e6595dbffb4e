//! The voxel field of a serial chain: the motor space sampled deterministically, and per voxel whether the map
//! reaches it and μ of each index there.
//!
//! **Sampling.** The motor box is sampled with the Halton sequence (radical inverses in the first primes, one
//! prime per motor). It is written here rather than taken from a crate: it is a dozen lines, its prefix property
//! (the first N points are the same for every N) is what makes the density a plain count, and the radical
//! inverse in a compile-time base is several times faster than a runtime division, which the map's speed needs.
//! Samples outside the joint ranges or the coupled limits are skipped.
//!
//! **Three motors: values at the voxel centres.** A three-motor chain reaches a point in one configuration (per
//! branch), so a voxel stands for the point at its centre: each voxel keeps the sample whose tip fell nearest its
//! centre, Newton's method takes that sample to the configuration that puts the tip on the centre, and the voxel
//! is reached when it converges inside the joint ranges and the coupled limits, with μ of that configuration.
//! Voxels no sample fell into are then tried from their reached face neighbours' samples, again and again until
//! no new voxel is reached: a flood fill that makes the map's reach the set of reachable centres, whatever the
//! sampling missed. A point is then reachable when its voxel's centre is, and its μ is the centre's: the μ of a
//! point half a voxel away at most (an error of `|∇μ|·h/2` that averages out over a volume), and a reach wrong
//! only in the voxels the workspace's boundary cuts, on whichever side of the centre the point lies. That error
//! changes sign along the boundary, so the reachable volume's error is much smaller than one voxel layer; its
//! bound, the volume of the voxels on the boundary, halves with the voxel edge ([`VoxelMap::on_boundary`]).
//!
//! **More motors: the best sampled.** A chain with more motors reaches each point along a family of
//! configurations: each voxel keeps the best μ of the samples that fell into it, and is reached when one did
//! (occupancy, which leans outward by up to a voxel layer at the boundary). Joints at the tip that move nothing
//! ([`SerialChain::idle_tail`]) are not sampled.
//!
//! **A solid of revolution.** When the first joint turns the whole chain a full turn about its axis
//! ([`SerialChain::revolution_axis`]), μ and reach do not depend on its angle: the other motors are sampled into
//! a table over the half plane (distance from the axis, height along it) in cells of a quarter voxel, each keeping
//! the best μ of its samples, and each voxel reads the cell holding its centre's circle (reach decided at the
//! centre, as for three motors, with the table's occupancy leaning outward by up to a cell).
//!
//! **Density.** For a three-motor chain a voxel of side `h` at configuration `q` receives on average
//! `N·h³ / (V·|det J(q)|)` of `N` samples spread over a motor box of volume `V`. Hadamard's inequality bounds
//! `|det J|` by the product of the largest column norms `c₁c₂c₃`, so `N = k·V·c₁c₂c₃ / h³` gives every reached
//! voxel at least `k` samples on average ([`SAMPLES_PER_VOXEL`], a quarter: a sample only starts Newton's method
//! and the flood fill covers the voxels that get none); the column norms come from a pilot run. With more motors
//! the count is [`SAMPLES_PER_BOX_VOXEL`] per voxel of the map's box, or [`SAMPLES_PER_TABLE_CELL`] per cell of a
//! solid of revolution's table, rules of thumb rather than bounds.
//!
//! **Determinism.** Samples are binned in parallel blocks with atomic minima (the nearest sample) or maxima (the
//! best μ), ties broken by the Halton index, and each flood-fill round reads only the previous round's voxels,
//! so the map does not depend on the number of threads or the order the blocks run in.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use nalgebra::{Matrix3, Point3};
use rayon::prelude::*;

use super::chain::{MAX_SERIAL_JOINTS, SerialChain};
use crate::{CoreError, ManipulabilityIndex};

/// The most voxels a map may have (8 bytes each: 192 MB).
pub const MAX_VOXELS: u64 = 24_000_000;

/// The most samples a map may take (a Halton index must fit the voxel's 32 bits).
pub const MAX_SAMPLES: u64 = 1 << 31;

/// The average count of samples per voxel at the sparsest configuration of a three-motor chain (a sample only
/// starts Newton's method; the flood fill reaches the voxels it misses).
pub const SAMPLES_PER_VOXEL: f64 = 0.25;

/// Samples per voxel of the map's box for chains with more than three motors.
pub const SAMPLES_PER_BOX_VOXEL: f64 = 8.0;

/// Cells of the (r, z) table per voxel edge, for a chain of more than three motors whose first joint turns it a
/// full turn about an axis, so that its map is a solid of revolution (docs/devices.md#the-serial-family).
pub const TABLE_CELLS_PER_VOXEL: f64 = 4.0;

/// Samples per cell of the (r, z) table's rectangle, for a chain whose map is a solid of revolution.
pub const SAMPLES_PER_TABLE_CELL: f64 = 8.0;

/// Samples of the pilot run that sizes the box and the density.
const PILOT: u64 = 1 << 16;

/// Samples per parallel block.
const BLOCK: u64 = 8192;

/// The first primes: one Halton base per motor.
const PRIMES: [u64; MAX_SERIAL_JOINTS] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];

/// The radical inverse of `i` in base `B`: the digits of `i` mirrored about the radix point.
#[inline]
fn radical_inverse<const B: u64>(mut i: u64) -> f64 {
    let inv = 1.0 / B as f64;
    let (mut value, mut scale) = (0.0, inv);
    while i > 0 {
        value += (i % B) as f64 * scale;
        i /= B;
        scale *= inv;
    }
    value
}

/// The `d`-th coordinate (0-based) of the Halton point `i`, in [0, 1).
#[inline]
fn halton(i: u64, d: usize) -> f64 {
    match PRIMES[d] {
        2 => (i.reverse_bits() >> 11) as f64 * (1.0 / (1u64 << 53) as f64),
        3 => radical_inverse::<3>(i),
        5 => radical_inverse::<5>(i),
        7 => radical_inverse::<7>(i),
        11 => radical_inverse::<11>(i),
        13 => radical_inverse::<13>(i),
        17 => radical_inverse::<17>(i),
        19 => radical_inverse::<19>(i),
        23 => radical_inverse::<23>(i),
        29 => radical_inverse::<29>(i),
        31 => radical_inverse::<31>(i),
        _ => radical_inverse::<37>(i),
    }
}

/// The motor coordinates (internal units) of Halton sample `i` in `motor_box`, written into `out`.
#[inline]
pub(crate) fn sample(motor_box: &[[f64; 2]], i: u64, out: &mut [f64]) {
    for (d, (m, [lo, hi])) in out.iter_mut().zip(motor_box).enumerate() {
        *m = lo + (hi - lo) * halton(i, d);
    }
}

/// The motor coordinates (internal units) of Halton sample `i` with only the motors in `free` drawn (the `d`-th
/// of them from the Halton coordinate `d`), written into `out`; the others keep the values `out` holds.
#[inline]
fn sample_free(motor_box: &[[f64; 2]], free: &[usize], i: u64, out: &mut [f64]) {
    for (d, &k) in free.iter().enumerate() {
        let [lo, hi] = motor_box[k];
        out[k] = lo + (hi - lo) * halton(i, d);
    }
}

/// The half plane of a chain whose map is a solid of revolution about its first joint's axis, cut into square
/// cells: distance `r` from the axis by height `z` along it.
#[derive(Debug, Clone)]
struct Revolution {
    /// A point on the axis and its direction, base frame.
    centre: Point3<f64>,
    axis: nalgebra::Vector3<f64>,
    /// The height of the table's first row, mm.
    z0: f64,
    /// Cells per mm.
    per_mm: f64,
    /// Cells along r and along z.
    nr: usize,
    nz: usize,
}

impl Revolution {
    /// The table covering the box `lo` + `dims` voxels of `voxel_mm`, for a chain of more than three motors whose
    /// first joint turns it about an axis ([`SerialChain::revolution_axis`]); `None` otherwise.
    fn new(chain: &SerialChain, lo: &[f64; 3], dims: &[usize; 3], voxel_mm: f64) -> Option<Self> {
        if chain.motor_count() <= 3 {
            return None;
        }
        let (centre, axis) = chain.revolution_axis()?;
        let axis = axis.into_inner();
        let (mut z_lo, mut z_hi, mut r_hi) = (f64::INFINITY, f64::NEG_INFINITY, 0.0_f64);
        // Height is linear and distance from a line convex: both take their extremes over the box at corners.
        for corner in 0..8_usize {
            let p =
                Point3::from(std::array::from_fn(|a| lo[a] + ((corner >> a) & 1) as f64 * dims[a] as f64 * voxel_mm));
            let d = p - centre;
            let z = d.dot(&axis);
            z_lo = z_lo.min(z);
            z_hi = z_hi.max(z);
            r_hi = r_hi.max((d - axis * z).norm());
        }
        let cell = voxel_mm / TABLE_CELLS_PER_VOXEL;
        let count = |extent: f64| (extent / cell).ceil().max(1.0) as usize;
        Some(Self { centre, axis, z0: z_lo, per_mm: 1.0 / cell, nr: count(r_hi), nz: count(z_hi - z_lo) })
    }

    fn cells(&self) -> usize {
        self.nr * self.nz
    }

    /// The cell holding the circle about the axis through `p`, or `None` outside the table.
    #[inline]
    fn cell(&self, p: &Point3<f64>) -> Option<usize> {
        let d = p - self.centre;
        let z = d.dot(&self.axis);
        let r = (d - self.axis * z).norm();
        let (fr, fz) = (r * self.per_mm, (z - self.z0) * self.per_mm);
        // NaN fails the range tests too.
        if !((0.0..self.nr as f64).contains(&fr) && (0.0..self.nz as f64).contains(&fz)) {
            return None;
        }
        Some(fr as usize + self.nr * fz as usize)
    }
}

/// Per cell (of `cells`, found by `cell`) and index the best μ of the admissible samples `1..=samples` whose
/// tip falls into it, NaN where none does: the motors in `free` drawn from the Halton sequence, the others at the
/// middle of their ranges.
fn best_sampled(
    chain: &SerialChain,
    samples: u64,
    free: &[usize],
    cells: usize,
    cell: impl Fn(&Point3<f64>) -> Option<usize> + Sync,
) -> [Vec<f32>; 3] {
    let n = chain.motor_count();
    let motor_box = chain.motor_box();
    let best: [Vec<AtomicU32>; 3] = std::array::from_fn(|_| (0..cells).map(|_| AtomicU32::new(0)).collect());
    let blocks = samples.div_ceil(BLOCK);
    (0..blocks).into_par_iter().for_each(|b| {
        let mut motor = [0.0; MAX_SERIAL_JOINTS];
        for (m, [lo, hi]) in motor.iter_mut().zip(motor_box) {
            *m = 0.5 * (lo + hi);
        }
        let end = ((b + 1) * BLOCK).min(samples);
        for i in (b * BLOCK + 1)..=end {
            sample_free(motor_box, free, i, &mut motor[..n]);
            if !chain.admissible(&motor[..n]) {
                continue;
            }
            let (tip, gram, _) = chain.tip_and_gram(&motor[..n]);
            let Some(v) = cell(&tip) else { continue };
            for (k, mu) in mu_from_gram(&gram).into_iter().enumerate() {
                // μ ≥ 0, so its bits order like it; one more, so that 0 is "not reached".
                best[k][v].fetch_max(mu.to_bits() + 1, Ordering::Relaxed);
            }
        }
    });
    best.map(|codes| {
        codes
            .into_par_iter()
            .map(|c| match c.into_inner() {
                0 => f32::NAN,
                code => f32::from_bits(code - 1),
            })
            .collect()
    })
}

/// The singular values of a 3×n Jacobian from its Gram matrix `G = J·Jᵀ`: the square roots of G's eigenvalues,
/// descending (the trigonometric solution of the characteristic cubic of a symmetric 3×3 matrix).
#[inline]
pub(crate) fn singular_values_from_gram(g: &Matrix3<f64>) -> [f64; 3] {
    let off = g[(0, 1)].powi(2) + g[(0, 2)].powi(2) + g[(1, 2)].powi(2);
    let q = g.trace() / 3.0;
    let diag = (g[(0, 0)] - q).powi(2) + (g[(1, 1)] - q).powi(2) + (g[(2, 2)] - q).powi(2);
    let p = ((diag + 2.0 * off) / 6.0).sqrt();
    let mut l = if p <= 1e-300 {
        [q; 3]
    } else {
        let b = (g - Matrix3::identity() * q) / p;
        let phi = (b.determinant() / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
        let l0 = q + 2.0 * p * phi.cos();
        let l2 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
        [l0, 3.0 * q - l0 - l2, l2]
    };
    l.sort_by(|a, b| b.total_cmp(a));
    l.map(|v| v.max(0.0).sqrt())
}

/// The box and the sample count a map of a chain at a voxel size will use.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelPlan {
    /// The box's low corner, mm.
    pub lo: [f64; 3],
    /// Voxels along x, y, z.
    pub dims: [usize; 3],
    /// Halton samples of the motor box.
    pub samples: u64,
}

impl VoxelPlan {
    /// The plan for `chain` at voxels of `voxel_mm`: a pilot run sizes the box and the density.
    ///
    /// # Errors
    /// [`CoreError::BadKey`] (key `voxel`) when the map would need more than [`MAX_VOXELS`] voxels or
    /// [`MAX_SAMPLES`] samples (with the smallest voxel size that fits), or when no pilot sample is admissible.
    pub fn new(chain: &SerialChain, voxel_mm: f64) -> Result<Self, CoreError> {
        let n = chain.motor_count();
        let motor_box = chain.motor_box();
        let mut motor = [0.0; MAX_SERIAL_JOINTS];
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let mut norms = [0.0_f64; MAX_SERIAL_JOINTS];
        let mut accepted = 0_u64;
        for i in 1..=PILOT {
            sample(motor_box, i, &mut motor[..n]);
            if !chain.admissible(&motor[..n]) {
                continue;
            }
            accepted += 1;
            let (tip, _, col) = chain.tip_and_gram(&motor[..n]);
            for a in 0..3 {
                lo[a] = lo[a].min(tip[a]);
                hi[a] = hi[a].max(tip[a]);
            }
            for k in 0..n {
                norms[k] = norms[k].max(col[k]);
            }
        }
        if accepted == 0 {
            return Err(CoreError::BadKey {
                key: "coupled_limits",
                message: format!(
                    "none of {PILOT} configurations sampled in the joint ranges meets every coupled limit: the limits \
                     leave (almost) nothing of the joint space"
                ),
            });
        }
        // Pad by what a pilot cell can move the tip (each motor's column norm times its share of a cell) and two
        // voxels, and keep the box within the chain's reach.
        let cell = (PILOT as f64).powf(-1.0 / n as f64);
        let pad: f64 =
            (0..n).map(|k| norms[k] * 1.1 * (motor_box[k][1] - motor_box[k][0]) * cell).sum::<f64>() + 2.0 * voxel_mm;
        let reach = chain.reach_bound() + voxel_mm;
        let mut dims = [0; 3];
        for a in 0..3 {
            lo[a] = (lo[a] - pad).max(-reach);
            hi[a] = (hi[a] + pad).min(reach);
            dims[a] = ((hi[a] - lo[a]) / voxel_mm).ceil().max(1.0) as usize;
        }
        let voxels = dims.iter().map(|&d| d as u64).product::<u64>();
        let volume: f64 = (0..3).map(|a| hi[a] - lo[a]).product();
        if voxels > MAX_VOXELS {
            let suggested = (volume / MAX_VOXELS as f64).cbrt() * 1.05;
            return Err(CoreError::BadKey {
                key: "voxel",
                message: format!(
                    "a map at {voxel_mm} mm voxels needs {voxels} voxels over the chain's {:.0} × {:.0} × {:.0} mm box, \
                     more than the cap of {MAX_VOXELS}; use voxel = {suggested:.1} or more",
                    hi[0] - lo[0],
                    hi[1] - lo[1],
                    hi[2] - lo[2]
                ),
            });
        }
        let samples = if n == 3 {
            let motor_volume: f64 = motor_box.iter().map(|[a, b]| b - a).product();
            let columns: f64 = norms[..3].iter().map(|c| c * 1.1).product();
            SAMPLES_PER_VOXEL * motor_volume * columns / voxel_mm.powi(3)
        } else if let Some(revolution) = Revolution::new(chain, &lo, &dims, voxel_mm) {
            SAMPLES_PER_TABLE_CELL * revolution.cells() as f64
        } else {
            SAMPLES_PER_BOX_VOXEL * voxels as f64
        };
        let samples = samples.ceil().max(PILOT as f64);
        if samples > MAX_SAMPLES as f64 {
            let suggested = voxel_mm * (samples / MAX_SAMPLES as f64).cbrt() * 1.05;
            return Err(CoreError::BadKey {
                key: "voxel",
                message: format!(
                    "a map at {voxel_mm} mm voxels needs {samples:.3e} joint-space samples, more than the cap of \
                     {MAX_SAMPLES}; use voxel = {suggested:.1} or more"
                ),
            });
        }
        Ok(Self { lo, dims, samples: samples as u64 })
    }

    /// How many voxels the plan's box has.
    #[must_use]
    pub fn voxels(&self) -> u64 {
        self.dims.iter().map(|&d| d as u64).product()
    }
}

/// A voxel grid over a box of the chain's base frame with, per voxel, μ of each index where the map reaches it
/// (module documentation: at the voxel's centre for a three-motor chain, the best sampled otherwise).
#[derive(Debug)]
pub struct VoxelMap {
    pub(crate) lo: [f64; 3],
    pub(crate) voxel_mm: f64,
    /// Voxels per mm: the lookups multiply rather than divide.
    pub(crate) per_mm: f64,
    pub(crate) dims: [usize; 3],
    /// μ per voxel, one array per index in [`ManipulabilityIndex::ALL`]'s order; NaN where not reached.
    pub(crate) mu: [Vec<f32>; 3],
    /// Three motors: the Halton index of the sample Newton's method starts from in each voxel (0: none).
    /// Empty for more motors.
    pub(crate) start: Vec<u32>,
    pub(crate) samples: u64,
}

/// The most Newton steps from a sample to a voxel centre (a start within a voxel or two converges in four).
const NEWTON_STEPS: usize = 12;

/// Newton's method on a three-motor chain from motor coordinates `from` to the configuration that puts the tip
/// at `target` (within 10⁻⁶ mm), or `None` when it does not converge or ends outside the joint ranges and the
/// coupled limits.
pub(crate) fn newton(chain: &SerialChain, from: [f64; 3], target: &Point3<f64>) -> Option<[f64; 3]> {
    newton_and_mu(chain, from, target).map(|(m, _)| m)
}

/// [`newton`], with μ of the three indices at the solution (in [`ManipulabilityIndex::ALL`]'s order) from the
/// Jacobian the last step computed there.
fn newton_and_mu(chain: &SerialChain, from: [f64; 3], target: &Point3<f64>) -> Option<([f64; 3], [f32; 3])> {
    let mut m = from;
    let mut columns = [nalgebra::Vector3::zeros(); MAX_SERIAL_JOINTS];
    for _ in 0..NEWTON_STEPS {
        let tip = chain.tip_and_columns(&m, &mut columns);
        let err = target - tip;
        if !err.iter().all(|v| v.is_finite()) {
            return None;
        }
        if err.norm() < 1e-6 {
            if !chain.admissible(&m) {
                return None;
            }
            let gram = columns[..3].iter().fold(Matrix3::zeros(), |g, c| g + c * c.transpose());
            return Some((m, mu_from_gram(&gram)));
        }
        let j = Matrix3::from_columns(&columns[..3]);
        let step = j.try_inverse()? * err;
        for k in 0..3 {
            m[k] += step[k];
        }
    }
    None
}

/// μ of the three indices (in [`ManipulabilityIndex::ALL`]'s order) from the Gram matrix of the Jacobian.
fn mu_from_gram(gram: &Matrix3<f64>) -> [f32; 3] {
    let sv = singular_values_from_gram(gram);
    ManipulabilityIndex::ALL.map(|index| {
        let mu = index.from_singular_values(sv);
        if mu.is_finite() { mu.max(0.0) as f32 } else { 0.0 }
    })
}

/// The slot of `index` in [`ManipulabilityIndex::ALL`].
#[inline]
fn slot(index: ManipulabilityIndex) -> usize {
    match index {
        ManipulabilityIndex::InverseCondition => 0,
        ManipulabilityIndex::Yoshikawa => 1,
        ManipulabilityIndex::MinSingularValue => 2,
    }
}

/// A voxel grid's constants: the box's low corner (mm), voxels per mm and the voxel counts as floats.
#[derive(Debug, Clone, Copy)]
struct Grid {
    lo: [f64; 3],
    per_mm: f64,
    dims: [f64; 3],
}

impl Grid {
    /// μ in the voxel containing `p` read from `values`, NaN outside the box or where not reached.
    ///
    /// The same voxel as [`VoxelMap::cell`], found without a branch but the (never failing) bounds check: the
    /// three range tests are combined into one mask, the voxel's index is formed in floating point (whole numbers
    /// below 2⁵³, so exactly) and converted once, and a point outside reads voxel 0 and is masked to NaN.
    #[expect(clippy::inline_always, reason = "inlined into the level's compiled lookup loop")]
    #[inline(always)]
    fn value(&self, values: &[f32], p: [f64; 3]) -> f32 {
        let (index, inside) = self.index(p);
        let mu = values.get(index).copied().unwrap_or(f32::NAN);
        if inside { mu } else { f32::NAN }
    }

    /// The index of the voxel containing `p` and whether `p` is inside the box (if not, the index is 0).
    #[expect(clippy::inline_always, reason = "inlined into the level's compiled lookup loop")]
    #[expect(clippy::needless_bitwise_bool, reason = "one mask of the six range tests, no branch")]
    #[inline(always)]
    fn index(&self, p: [f64; 3]) -> (usize, bool) {
        let mut inside = true;
        let mut at = [0.0; 3];
        for a in 0..3 {
            let f = (p[a] - self.lo[a]) * self.per_mm;
            // NaN fails both comparisons.
            inside &= (f >= 0.0) & (f < self.dims[a]);
            at[a] = f.floor();
        }
        let index = at[0] + self.dims[0] * (at[1] + self.dims[1] * at[2]);
        // Inside the box the index is a whole number in [0, voxels), voxels < 2³¹ (`MAX_VOXELS`).
        (if inside { index as i32 as usize } else { 0 }, inside)
    }
}

/// The loop of [`VoxelMap::sum_reached`] as a `pulp` operation, compiled for each instruction-set level.
struct SumLoop<'a> {
    grid: Grid,
    values: &'a [f32],
    origin: [f64; 3],
    xs: &'a [f64],
    ys: &'a [f64],
    zs: &'a [f64],
    sum: f64,
}

impl pulp::WithSimd for SumLoop<'_> {
    type Output = (f64, u64);

    #[expect(clippy::inline_always, reason = "the level's `with_simd` is where the loop is compiled for it")]
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> (f64, u64) {
        let Self { grid, values, origin: o, xs, ys, zs, mut sum } = self;
        let n = xs.len().min(ys.len()).min(zs.len());
        let (xs, ys, zs) = (&xs[..n], &ys[..n], &zs[..n]);
        let mut count = 0;
        #[cfg(not(target_arch = "x86_64"))]
        let done = {
            let _ = simd;
            0
        };
        #[cfg(target_arch = "x86_64")]
        let done = by_fours(simd, grid, values, o, (xs, ys, zs), |v3, _, mu, reached| {
            // Zero where not reached, added lane by lane in point order: the sum of the scalar loop, bit for bit.
            let add = v3.select_f64x4(reached, mu, v3.splat_f64x4(0.0));
            sum = sum + add.0 + add.1 + add.2 + add.3;
            count += u64::from(v3.avx._mm256_movemask_pd(pulp::cast(reached)).count_ones());
        });
        for i in done..n {
            let mu = grid.value(values, [xs[i] + o[0], ys[i] + o[1], zs[i] + o[2]]);
            // Adding 0 where the map does not reach leaves the sum as skipping the point would: no branch.
            let reached = !mu.is_nan();
            sum += if reached { f64::from(mu) } else { 0.0 };
            count += u64::from(reached);
        }
        (sum, count)
    }
}

/// When `simd` is the AVX2 level, `each(simd, i, μ, reached)` for the points `i..i + 4` from the first on, four
/// at a time ([`Four::values`]); returns how many points it did, the rest (fewer than four) being the caller's,
/// point by point. At any other level it does nothing and returns 0.
#[cfg(target_arch = "x86_64")]
#[expect(clippy::inline_always, reason = "inlined into the level's compiled lookup loop")]
#[inline(always)]
fn by_fours<S: pulp::Simd>(
    simd: S,
    grid: Grid,
    values: &[f32],
    origin: [f64; 3],
    (xs, ys, zs): (&[f64], &[f64], &[f64]),
    mut each: impl FnMut(pulp::x86::V3, usize, pulp::f64x4, pulp::m64x4),
) -> usize {
    let Some(&v3) = (&simd as &dyn std::any::Any).downcast_ref::<pulp::x86::V3>() else { return 0 };
    let four = Four::new(v3, grid, origin);
    let n = xs.len().min(ys.len()).min(zs.len());
    let done = n - n % 4;
    for i in (0..done).step_by(4) {
        let (mu, reached) = four.values(values, &xs[i..i + 4], &ys[i..i + 4], &zs[i..i + 4]);
        each(v3, i, mu, reached);
    }
    done
}

/// [`Grid::value`] at four points at once, in AVX2: the voxel's index formed in four lanes by the same operations
/// (so the same voxel, bit for bit), the four values then read one by one (a gather needs `unsafe`, which this
/// crate forbids).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Four {
    simd: pulp::x86::V3,
    lo: [pulp::f64x4; 3],
    origin: [pulp::f64x4; 3],
    dims: [pulp::f64x4; 3],
    per_mm: pulp::f64x4,
}

#[cfg(target_arch = "x86_64")]
impl Four {
    #[expect(clippy::inline_always, reason = "inlined into the level's compiled lookup loop")]
    #[inline(always)]
    fn new(simd: pulp::x86::V3, grid: Grid, origin: [f64; 3]) -> Self {
        Self {
            simd,
            lo: grid.lo.map(|v| simd.splat_f64x4(v)),
            origin: origin.map(|v| simd.splat_f64x4(v)),
            dims: grid.dims.map(|v| simd.splat_f64x4(v)),
            per_mm: simd.splat_f64x4(grid.per_mm),
        }
    }

    /// μ at the four points `(xs[i], ys[i], zs[i]) + origin` (each slice four long), and the mask of those the map
    /// reaches (μ is NaN in the others).
    #[expect(clippy::inline_always, reason = "inlined into the level's compiled lookup loop")]
    #[inline(always)]
    fn values(&self, values: &[f32], xs: &[f64], ys: &[f64], zs: &[f64]) -> (pulp::f64x4, pulp::m64x4) {
        let simd = self.simd;
        let zero = simd.splat_f64x4(0.0);
        let mut inside = simd.cmp_eq_f64x4(zero, zero);
        let mut at = [zero; 3];
        for (a, p) in [xs, ys, zs].into_iter().enumerate() {
            let p = pulp::f64x4(p[0], p[1], p[2], p[3]);
            let f = simd.mul_f64x4(simd.sub_f64x4(simd.add_f64x4(p, self.origin[a]), self.lo[a]), self.per_mm);
            // NaN fails both comparisons.
            let range = simd.and_m64x4(simd.cmp_ge_f64x4(f, zero), simd.cmp_lt_f64x4(f, self.dims[a]));
            inside = simd.and_m64x4(inside, range);
            at[a] = simd.floor_f64x4(f);
        }
        let index = simd
            .add_f64x4(at[0], simd.mul_f64x4(self.dims[0], simd.add_f64x4(at[1], simd.mul_f64x4(self.dims[1], at[2]))));
        // Inside the box a whole number in [0, voxels), voxels < 2³¹ (`MAX_VOXELS`); 0 outside.
        let index: [i32; 4] = pulp::cast(simd.convert_f64x4_to_i32x4(simd.select_f64x4(inside, index, zero)));
        let read = |v: i32| values.get(v as usize).copied().unwrap_or(f32::NAN);
        let mu =
            simd.convert_f32x4_to_f64x4(pulp::f32x4(read(index[0]), read(index[1]), read(index[2]), read(index[3])));
        let reached = simd.and_m64x4(inside, simd.is_not_nan_f64x4(mu));
        (simd.select_f64x4(reached, mu, simd.splat_f64x4(f64::NAN)), reached)
    }
}

/// The loop of [`VoxelMap::store_values`] as a `pulp` operation, compiled for each instruction-set level.
struct StoreLoop<'a> {
    grid: Grid,
    values: &'a [f32],
    origin: [f64; 3],
    xs: &'a [f64],
    ys: &'a [f64],
    zs: &'a [f64],
    mu: &'a mut [f64],
    reachable: &'a mut [bool],
}

impl pulp::WithSimd for StoreLoop<'_> {
    type Output = ();

    #[expect(clippy::inline_always, reason = "the level's `with_simd` is where the loop is compiled for it")]
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Self { grid, values, origin: o, xs, ys, zs, mu, reachable } = self;
        let n = xs.len().min(ys.len()).min(zs.len()).min(mu.len()).min(reachable.len());
        let (xs, ys, zs, mu, reachable) = (&xs[..n], &ys[..n], &zs[..n], &mut mu[..n], &mut reachable[..n]);
        #[cfg(not(target_arch = "x86_64"))]
        let done = {
            let _ = simd;
            0
        };
        #[cfg(target_arch = "x86_64")]
        let done = by_fours(simd, grid, values, o, (xs, ys, zs), |v3, i, at, reached| {
            mu[i..i + 4].copy_from_slice(&pulp::cast::<_, [f64; 4]>(at));
            let reached = v3.avx._mm256_movemask_pd(pulp::cast(reached));
            for (lane, r) in reachable[i..i + 4].iter_mut().enumerate() {
                *r = reached & (1 << lane) != 0;
            }
        });
        for i in done..n {
            let at = grid.value(values, [xs[i] + o[0], ys[i] + o[1], zs[i] + o[2]]);
            mu[i] = f64::from(at);
            reachable[i] = !at.is_nan();
        }
    }
}

/// One voxel of a three-motor map while it is built: μ at its centre and the sample Newton started from.
#[derive(Debug, Clone, Copy)]
struct Solved {
    mu: [f32; 3],
    start: u32,
}

const UNSOLVED: Solved = Solved { mu: [f32::NAN; 3], start: 0 };

impl VoxelMap {
    /// The map of `chain` on `plan`'s box at voxels of `voxel_mm`, every index at once, built in parallel.
    #[must_use]
    pub fn build(chain: &SerialChain, plan: &VoxelPlan, voxel_mm: f64) -> Self {
        let mut map = Self {
            lo: plan.lo,
            voxel_mm,
            per_mm: 1.0 / voxel_mm,
            dims: plan.dims,
            mu: Default::default(),
            start: Vec::new(),
            samples: plan.samples,
        };
        if chain.motor_count() == 3 {
            map.build_at_centres(chain);
        } else {
            map.build_best_sampled(chain);
        }
        map
    }

    /// Three motors: the sample nearest each voxel's centre, Newton's method from it to the centre, then the
    /// voxels no sample fell into solved from their reached neighbours' samples until none is left.
    fn build_at_centres(&mut self, chain: &SerialChain) {
        let voxels = self.voxel_count();
        let motor_box = chain.motor_box();
        let nearest: Vec<AtomicU64> = (0..voxels).map(|_| AtomicU64::new(u64::MAX)).collect();
        let blocks = self.samples.div_ceil(BLOCK);
        (0..blocks).into_par_iter().for_each(|b| {
            let mut motor = [0.0; 3];
            let end = ((b + 1) * BLOCK).min(self.samples);
            for i in (b * BLOCK + 1)..=end {
                sample(motor_box, i, &mut motor);
                if !chain.admissible(&motor) {
                    continue;
                }
                let tip = chain.tip(&motor);
                let Some(v) = self.cell(&tip) else { continue };
                let d = (tip - self.centre(v)).norm_squared() as f32;
                nearest[v].fetch_min((u64::from(d.to_bits()) << 32) | i, Ordering::Relaxed);
            }
        });
        let solve = |v: usize, start: u32| -> Option<Solved> {
            let mut from = [0.0; 3];
            sample(motor_box, u64::from(start), &mut from);
            let (_, mu) = newton_and_mu(chain, from, &self.centre(v))?;
            Some(Solved { mu, start })
        };
        let mut cells: Vec<Solved> = nearest
            .par_iter()
            .enumerate()
            .map(|(v, code)| match code.load(Ordering::Relaxed) {
                u64::MAX => UNSOLVED,
                code => solve(v, (code & 0xFFFF_FFFF) as u32).unwrap_or(UNSOLVED),
            })
            .collect();
        drop(nearest);
        let reached = |cells: &[Solved], v: usize| cells[v].start != 0;
        let mut frontier: Vec<usize> = (0..voxels)
            .into_par_iter()
            .filter(|&v| !reached(&cells, v) && self.neighbours(v).any(|u| reached(&cells, u)))
            .collect();
        while !frontier.is_empty() {
            let found: Vec<(usize, Solved)> = frontier
                .par_iter()
                .filter_map(|&v| {
                    self.neighbours(v)
                        .filter(|&u| reached(&cells, u))
                        .find_map(|u| solve(v, cells[u].start))
                        .map(|s| (v, s))
                })
                .collect();
            for &(v, s) in &found {
                cells[v] = s;
            }
            let mut next: Vec<usize> =
                found.iter().flat_map(|&(v, _)| self.neighbours(v)).filter(|&u| !reached(&cells, u)).collect();
            next.sort_unstable();
            next.dedup();
            frontier = next;
        }
        self.mu = std::array::from_fn(|k| cells.par_iter().map(|c| c.mu[k]).collect());
        self.start = cells.par_iter().map(|c| c.start).collect();
    }

    /// More motors: per voxel and index the best μ of the samples that fell into it; for a chain whose map is a
    /// solid of revolution, the best μ of the table cell holding the circle through the voxel's centre. The
    /// joints at the tip that move nothing ([`SerialChain::idle_tail`]) stay at the middle of their ranges.
    fn build_best_sampled(&mut self, chain: &SerialChain) {
        let n = chain.motor_count();
        let moving = n - chain.idle_tail();
        let Some(revolution) = Revolution::new(chain, &self.lo, &self.dims, self.voxel_mm) else {
            let free: Vec<usize> = (0..moving).collect();
            self.mu = best_sampled(chain, self.samples, &free, self.voxel_count(), |p| self.cell(p));
            return;
        };
        // The first motor turns the map about the axis: the others are drawn with it at the middle of its turn.
        let free: Vec<usize> = (1..moving).collect();
        let table = best_sampled(chain, self.samples, &free, revolution.cells(), |p| revolution.cell(p));
        let mut mu: [Vec<f32>; 3] = std::array::from_fn(|_| vec![f32::NAN; self.voxel_count()]);
        let [m0, m1, m2] = &mut mu;
        m0.par_iter_mut().zip(m1.par_iter_mut()).zip(m2.par_iter_mut()).enumerate().for_each(|(v, ((a, b), c))| {
            if let Some(cell) = revolution.cell(&self.centre(v)) {
                (*a, *b, *c) = (table[0][cell], table[1][cell], table[2][cell]);
            }
        });
        self.mu = mu;
    }

    fn voxel_count(&self) -> usize {
        self.dims.iter().product()
    }

    /// The voxel containing `p` (base frame, mm), or `None` outside the box.
    #[inline]
    pub(crate) fn cell(&self, p: &Point3<f64>) -> Option<usize> {
        let mut at = [0usize; 3];
        for a in 0..3 {
            let f = (p[a] - self.lo[a]) * self.per_mm;
            // NaN fails the range test too.
            if !(0.0..self.dims[a] as f64).contains(&f) {
                return None;
            }
            at[a] = f as usize;
        }
        Some(at[0] + self.dims[0] * (at[1] + self.dims[1] * at[2]))
    }

    /// The centre of voxel `v`, mm.
    fn centre(&self, v: usize) -> Point3<f64> {
        let at = [v % self.dims[0], (v / self.dims[0]) % self.dims[1], v / (self.dims[0] * self.dims[1])];
        Point3::from(std::array::from_fn(|a| self.lo[a] + (at[a] as f64 + 0.5) * self.voxel_mm))
    }

    /// The face neighbours of voxel `v` inside the box.
    fn neighbours(&self, v: usize) -> impl Iterator<Item = usize> + use<> {
        let [nx, ny, nz] = self.dims;
        let (i, j, k) = (v % nx, (v / nx) % ny, v / (nx * ny));
        let stride = [1, nx, nx * ny];
        let at = [i, j, k];
        (0..6).filter_map(move |d| {
            let a = d / 2;
            let limit = [nx, ny, nz][a];
            if d % 2 == 0 { (at[a] > 0).then(|| v - stride[a]) } else { (at[a] + 1 < limit).then(|| v + stride[a]) }
        })
    }

    /// μ per voxel of `index` (NaN where not reached), in the order of [`VoxelMap::cell`].
    #[inline]
    #[must_use]
    pub(crate) fn values(&self, index: ManipulabilityIndex) -> &[f32] {
        &self.mu[slot(index)]
    }

    /// The grid's constants, for a lookup loop to keep in registers.
    #[inline]
    fn grid(&self) -> Grid {
        Grid { lo: self.lo, per_mm: self.per_mm, dims: self.dims.map(|d| d as f64) }
    }

    /// Adds to `sum`, in point order, μ (from `values`) at every point `(xs[i], ys[i], zs[i]) + origin` (base
    /// frame, mm) the map reaches, and returns how many it reaches: the inner loop of μ_v, compiled for the
    /// processor's widest instruction set (`crate::simd`; the same voxels and bits at every level).
    pub(crate) fn sum_reached(
        &self,
        values: &[f32],
        origin: [f64; 3],
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        sum: &mut f64,
    ) -> u64 {
        let (total, count) = crate::simd::run(SumLoop { grid: self.grid(), values, origin, xs, ys, zs, sum: *sum });
        *sum = total;
        count
    }

    /// μ (from `values`, NaN where not reached) and reachability at every point `(xs[i], ys[i], zs[i]) + origin`
    /// (base frame, mm), written into `mu` and `reachable`, compiled as [`VoxelMap::sum_reached`] is.
    #[expect(clippy::too_many_arguments, reason = "the values, the origin, the points as three slices and two outputs")]
    pub(crate) fn store_values(
        &self,
        values: &[f32],
        origin: [f64; 3],
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        mu: &mut [f64],
        reachable: &mut [bool],
    ) {
        crate::simd::run(StoreLoop { grid: self.grid(), values, origin, xs, ys, zs, mu, reachable });
    }

    /// μ of `index` in the voxel containing `p` (base frame, mm), `None` where the map does not reach it.
    #[inline]
    #[must_use]
    pub fn at(&self, p: &Point3<f64>, index: ManipulabilityIndex) -> Option<f64> {
        let mu = self.values(index)[self.cell(p)?];
        (!mu.is_nan()).then(|| f64::from(mu))
    }

    /// Whether the voxel containing `p` lies on the map's reach boundary: it and one of the 26 voxels around it
    /// (sharing a face, an edge or a corner) differ in being reached. There a point's reachability is decided by
    /// the voxel's centre (or, with more than three motors, by whether a sample fell into the voxel) and may be
    /// wrong; elsewhere the boundary does not pass through the voxel.
    #[must_use]
    pub fn on_boundary(&self, p: &Point3<f64>) -> bool {
        let Some(v) = self.cell(p) else { return false };
        let mu = &self.mu[0];
        let here = !mu[v].is_nan();
        let dims = self.dims;
        let at = [v % dims[0], (v / dims[0]) % dims[1], v / (dims[0] * dims[1])];
        let range = |a: usize| at[a].saturating_sub(1)..=(at[a] + 1).min(dims[a] - 1);
        // A voxel outside the box is not reached.
        if here && (0..3).any(|a| at[a] == 0 || at[a] + 1 == dims[a]) {
            return true;
        }
        range(2).any(|k| range(1).any(|j| range(0).any(|i| mu[i + dims[0] * (j + dims[1] * k)].is_nan() == here)))
    }

    /// The Halton index of the sample Newton's method starts from in `p`'s voxel (three motors only).
    #[must_use]
    pub(crate) fn start_sample(&self, p: &Point3<f64>) -> Option<u64> {
        let start = *self.start.get(self.cell(p)?)?;
        (start != 0).then_some(u64::from(start))
    }

    /// How many voxels were reached.
    #[must_use]
    pub fn reached(&self) -> u64 {
        self.mu[0].par_iter().filter(|m| !m.is_nan()).count() as u64
    }

    /// Whether reachability and μ are taken at the voxel centres (a three-motor chain) rather than from the
    /// samples that fell into each voxel.
    #[must_use]
    pub fn at_centres(&self) -> bool {
        !self.start.is_empty()
    }

    /// The voxel edge, mm.
    #[must_use]
    pub fn voxel_mm(&self) -> f64 {
        self.voxel_mm
    }

    /// How many samples were drawn.
    #[must_use]
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The box of the grid: `(low corner, high corner)`, mm.
    #[must_use]
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let hi = std::array::from_fn(|a| self.lo[a] + self.dims[a] as f64 * self.voxel_mm);
        (self.lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halton_is_the_radical_inverse() {
        // Base 2: 1 → 0.5, 2 → 0.25, 3 → 0.75; base 3: 1 → 1/3, 2 → 2/3, 3 → 1/9, 4 → 4/9.
        let two: Vec<f64> = (1..=3).map(|i| halton(i, 0)).collect();
        assert_eq!(two, vec![0.5, 0.25, 0.75]);
        let three: Vec<f64> = (1..=4).map(|i| halton(i, 1)).collect();
        for (a, b) in three.iter().zip([1.0 / 3.0, 2.0 / 3.0, 1.0 / 9.0, 4.0 / 9.0]) {
            assert!((a - b).abs() < 1e-15, "{a} {b}");
        }
    }

    #[test]
    fn the_lookup_loops_read_the_voxel_cell_finds_at_every_level() {
        let dims = [5, 4, 3];
        let voxels: usize = dims.iter().product();
        // Every third voxel not reached; the others hold their index.
        let values: Vec<f32> = (0..voxels).map(|v| if v % 3 == 0 { f32::NAN } else { v as f32 }).collect();
        let map = VoxelMap {
            lo: [-7.3, 2.1, 0.4],
            voxel_mm: 0.7,
            per_mm: 1.0 / 0.7,
            dims,
            mu: [values.clone(), values.clone(), values.clone()],
            start: Vec::new(),
            samples: 0,
        };
        // Points inside, on the voxel faces, just outside each face, far away and not a number.
        let mut points = Vec::new();
        for k in -2..=8 {
            for j in -2..=10 {
                for i in -2..=12 {
                    let at = [i, j, k].map(|c| f64::from(c) * 0.35);
                    points.push([at[0] - 7.3, at[1] + 2.1, at[2] + 0.4]);
                }
            }
        }
        points.extend([[f64::NAN, 3.0, 1.0], [-1.0, f64::INFINITY, 1.0], [1e300, 3.0, 1.0], [-5.0, 3.0, -1e-300]]);
        let origin = [0.25, -0.5, 0.125];
        let (xs, ys, zs): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            points.iter().map(|p| p[0] - origin[0]).collect(),
            points.iter().map(|p| p[1] - origin[1]).collect(),
            points.iter().map(|p| p[2] - origin[2]).collect(),
        );
        let want: Vec<f32> = (0..points.len())
            .map(|i| {
                let p = Point3::new(xs[i] + origin[0], ys[i] + origin[1], zs[i] + origin[2]);
                map.cell(&p).map_or(f32::NAN, |v| values[v])
            })
            .collect();
        let (mut want_sum, mut want_count) = (0.5, 0);
        for mu in want.iter().filter(|m| !m.is_nan()) {
            want_sum += f64::from(*mu);
            want_count += 1;
        }
        assert!(want_count > 100, "the points miss the reached voxels");
        for &level in crate::simd::Level::ALL {
            let ran = crate::simd::with_level(level, || {
                let mut sum = 0.5;
                let count = map.sum_reached(&values, origin, &xs, &ys, &zs, &mut sum);
                assert_eq!((sum.to_bits(), count), (want_sum.to_bits(), want_count), "{level:?}");
                let (mut mu, mut reachable) = (vec![0.0; xs.len()], vec![false; xs.len()]);
                map.store_values(&values, origin, &xs, &ys, &zs, &mut mu, &mut reachable);
                for i in 0..xs.len() {
                    assert_eq!(mu[i].to_bits(), f64::from(want[i]).to_bits(), "{level:?} {:?}", points[i]);
                    assert_eq!(reachable[i], !want[i].is_nan());
                }
            });
            if ran.is_none() {
                eprintln!("{level:?}: not on this processor");
            }
        }
    }

    #[test]
    fn singular_values_match_an_svd() {
        let j = nalgebra::Matrix3x4::new(1.0, 2.0, 0.5, -1.0, 0.0, 3.0, 1.0, 2.0, -2.0, 1.0, 0.0, 0.5);
        let svd = j.svd(false, false);
        let mut want: Vec<f64> = svd.singular_values.iter().copied().collect();
        want.sort_by(|a, b| b.total_cmp(a));
        let got = singular_values_from_gram(&(j * j.transpose()));
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() < 1e-9, "{got:?} {want:?}");
        }
    }
}
