//! The batch kernel of the PHANToM family: μ and reachability at many points, bit for bit the point-by-point
//! [`crate::Device::manipulability`], over blocks of points in a loop the compiler vectorises; serial and split
//! over rayon's threads, into output arrays or into an in-order sum.

// The batch kernel's helpers must inline into its vectorised loop, whose tests combine booleans without
// short-circuits (a branch per lane would stop the vectorisation).
#![expect(
    clippy::inline_always,
    clippy::manual_range_contains,
    reason = "the kernel's helpers inline into a vectorised loop whose tests must not short-circuit"
)]

use std::f64::consts::PI;

use rayon::prelude::*;

use crate::batch::{Identity, Mapping, Offset, checked_batch_len};
use crate::{ManipulabilityIndex, PhantomDevice, UserFrame};

impl PhantomDevice {
    /// [`Device::manipulability`](crate::Device::manipulability) at many kinematic-frame points given as coordinate slices (structure of
    /// arrays): `mu[i]` is the index at point `i` (NaN where the chain cannot reach it at all) and
    /// `reachable[i]` whether it lies in the real workspace. Bit for bit the values of the point-by-point call,
    /// at a fraction of the cost: the closed form runs over blocks of points in a loop the compiler vectorises
    /// (no trigonometry, no branch), the reachability is a yaw-sector test and one read of the classified grid
    /// per point, and only points in boundary cells of the grid pay for the exact inverse kinematics.
    ///
    /// ```
    /// use muplace_core::{Device, ManipulabilityIndex, PhantomDevice, Point};
    /// let omni = PhantomDevice::omni();
    /// let (xs, ys, zs) = ([0.0, 10.0, 0.0], [0.0, 20.0, 0.0], [150.0, 170.0, 1000.0]);
    /// let (mut mu, mut reachable) = ([0.0; 3], [false; 3]);
    /// omni.manipulability_batch(&xs, &ys, &zs, ManipulabilityIndex::InverseCondition, &mut mu, &mut reachable);
    /// for i in 0..3 {
    ///     let (value, ok) = omni.manipulability(&Point::new(xs[i], ys[i], zs[i]), ManipulabilityIndex::InverseCondition);
    ///     assert_eq!(mu[i].to_bits(), value.unwrap_or(f64::NAN).to_bits());
    ///     assert_eq!(reachable[i], ok);
    /// }
    /// ```
    ///
    /// # Panics
    /// When the five slices do not all have the same length.
    pub fn manipulability_batch(
        &self,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        index: ManipulabilityIndex,
        mu: &mut [f64],
        reachable: &mut [bool],
    ) {
        self.batch(Identity, xs, ys, zs, index, mu, reachable);
    }

    /// [`PhantomDevice::manipulability_batch`] split over rayon's threads in chunks of a fixed size; the
    /// output is the serial call's, bit for bit, whatever the thread count.
    ///
    /// ```
    /// use muplace_core::{ManipulabilityIndex, PhantomDevice};
    /// let omni = PhantomDevice::omni();
    /// let n = 50_000;
    /// let xs: Vec<f64> = (0..n).map(|i| (i % 200) as f64 - 100.0).collect();
    /// let ys: Vec<f64> = (0..n).map(|i| (i % 170) as f64 - 20.0).collect();
    /// let zs: Vec<f64> = (0..n).map(|i| 100.0 + (i % 130) as f64).collect();
    /// let (mut mu, mut ok) = (vec![0.0; n], vec![false; n]);
    /// omni.par_manipulability_batch(&xs, &ys, &zs, ManipulabilityIndex::InverseCondition, &mut mu, &mut ok);
    /// let (mut mu1, mut ok1) = (vec![0.0; n], vec![false; n]);
    /// omni.manipulability_batch(&xs, &ys, &zs, ManipulabilityIndex::InverseCondition, &mut mu1, &mut ok1);
    /// assert!(mu.iter().zip(&mu1).all(|(a, b)| a.to_bits() == b.to_bits()) && ok == ok1);
    /// ```
    ///
    /// # Panics
    /// When the five slices do not all have the same length.
    pub fn par_manipulability_batch(
        &self,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        index: ManipulabilityIndex,
        mu: &mut [f64],
        reachable: &mut [bool],
    ) {
        let n = checked_batch_len(xs, ys, zs, mu, reachable);
        if n <= PARALLEL_CHUNK {
            self.manipulability_batch(xs, ys, zs, index, mu, reachable);
            return;
        }
        xs.par_chunks(PARALLEL_CHUNK)
            .zip(ys.par_chunks(PARALLEL_CHUNK))
            .zip(zs.par_chunks(PARALLEL_CHUNK))
            .zip(mu.par_chunks_mut(PARALLEL_CHUNK).zip(reachable.par_chunks_mut(PARALLEL_CHUNK)))
            .for_each(|(((x, y), z), (m, r))| self.manipulability_batch(x, y, z, index, m, r));
    }

    /// [`evaluate_points`](crate::evaluate_points) for points given as coordinate slices (user frame, mm), through the batch kernel and
    /// in parallel: `mu[i]` and `reachable[i]` are `evaluate_points(self, frame, index, ..)[i]`'s, bit for bit
    /// (each point goes through [`UserFrame::to_device`], also with a zero origin).
    ///
    /// ```
    /// use muplace_core::{evaluate_points, ManipulabilityIndex, PhantomDevice, Point, UserFrame};
    /// let (omni, frame) = (PhantomDevice::omni(), UserFrame::new([0.0, 5.0, -60.0]));
    /// let (xs, ys, zs) = ([0.0, -0.0, 30.0], [60.0, 0.0, 80.0], [200.0, 60.0, 210.0]);
    /// let (mut mu, mut ok) = ([0.0; 3], [false; 3]);
    /// omni.par_manipulability_batch_user(&frame, &xs, &ys, &zs, ManipulabilityIndex::InverseCondition, &mut mu, &mut ok);
    /// let points: Vec<Point> = (0..3).map(|i| Point::new(xs[i], ys[i], zs[i])).collect();
    /// let expected = evaluate_points(&omni, &frame, ManipulabilityIndex::InverseCondition, &points);
    /// for i in 0..3 {
    ///     assert!(mu[i].to_bits() == expected[i].mu.to_bits() && ok[i] == expected[i].reachable);
    /// }
    /// ```
    ///
    /// # Panics
    /// When the five slices do not all have the same length.
    #[expect(clippy::too_many_arguments, reason = "a batch call takes three input and two output slices")]
    pub fn par_manipulability_batch_user(
        &self,
        frame: &UserFrame,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        index: ManipulabilityIndex,
        mu: &mut [f64],
        reachable: &mut [bool],
    ) {
        checked_batch_len(xs, ys, zs, mu, reachable);
        let offset = Offset(frame.origin_mm());
        xs.par_chunks(PARALLEL_CHUNK)
            .zip(ys.par_chunks(PARALLEL_CHUNK))
            .zip(zs.par_chunks(PARALLEL_CHUNK))
            .zip(mu.par_chunks_mut(PARALLEL_CHUNK).zip(reachable.par_chunks_mut(PARALLEL_CHUNK)))
            .for_each(|(((x, y), z), (m, r))| self.batch(offset, x, y, z, index, m, r));
    }

    /// [`PhantomDevice::manipulability_batch`] at the points `mapping(p)`, each coordinate rounded exactly as
    /// the point-by-point path rounds it.
    #[expect(clippy::too_many_arguments, reason = "a batch call takes three input and two output slices")]
    pub(crate) fn batch<M: Mapping>(
        &self,
        mapping: M,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        index: ManipulabilityIndex,
        mu: &mut [f64],
        reachable: &mut [bool],
    ) {
        checked_batch_len(xs, ys, zs, mu, reachable);
        self.dispatch(mapping, xs, ys, zs, index, &mut Store { mu, reachable });
    }

    /// Adds to `sum`, in point order, μ of every reachable point among `mapping(p)` and returns how many
    /// there are: the loop `for p { if reachable { sum += μ } }` over [`Device::manipulability`](crate::Device::manipulability), bit for bit,
    /// without intermediate arrays (the in-order sum runs beside the gathers of the reachability grid).
    ///
    /// # Panics
    /// When the three slices do not all have the same length.
    pub(crate) fn sum_reachable<M: Mapping>(
        &self,
        mapping: M,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        index: ManipulabilityIndex,
        sum: &mut f64,
    ) -> u64 {
        crate::batch::checked_point_len(xs, ys, zs);
        let mut sink = Sum { sum: *sum, count: 0 };
        self.dispatch(mapping, xs, ys, zs, index, &mut sink);
        *sum = sink.sum;
        sink.count
    }

    fn dispatch<M: Mapping, S: Sink>(
        &self,
        mapping: M,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        index: ManipulabilityIndex,
        sink: &mut S,
    ) {
        match index {
            ManipulabilityIndex::InverseCondition => {
                self.kernel::<InverseCondition, M, S>(mapping, xs, ys, zs, sink);
            }
            ManipulabilityIndex::Yoshikawa => self.kernel::<Yoshikawa, M, S>(mapping, xs, ys, zs, sink),
            ManipulabilityIndex::MinSingularValue => {
                self.kernel::<MinSingularValue, M, S>(mapping, xs, ys, zs, sink);
            }
        }
    }

    /// The batch kernel for one index, block by block. Pass 1 is straight-line arithmetic over the block
    /// (vectorised: the mapping into the kinematic frame, the closed form, the yaw-sector test, the grid
    /// index); pass 2 reads the grid (a gather), sends the rare points on the grid's boundary cells (the yaw
    /// axis among them) to the exact tests and hands each point's `(μ, reachable)` to the sink.
    ///
    /// The blocks run at the widest vector instruction set the processor has (see `crate::simd`): the same
    /// code and the same bits at every level.
    #[inline(never)]
    fn kernel<I: IndexFn, M: Mapping, S: Sink>(&self, mapping: M, xs: &[f64], ys: &[f64], zs: &[f64], sink: &mut S) {
        let index = std::marker::PhantomData::<I>;
        crate::simd::run(KernelBlocks { device: self, mapping, xs, ys, zs, sink, index });
    }

    /// The body of [`PhantomDevice::kernel`], inlined into each instruction-set level's copy.
    #[inline(always)]
    #[expect(clippy::needless_bitwise_bool, reason = "a short-circuit would put a branch in the vectorised loop")]
    fn kernel_blocks<I: IndexFn, M: Mapping, S: Sink>(
        &self,
        mapping: M,
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        sink: &mut S,
    ) {
        let grid = self.grid();
        let form = ClosedForm::new(self.params.l1, self.params.l2);
        let [(s_lo, c_lo), (s_hi, c_hi)] = self.sector;
        let narrow = self.theta1.1 - self.theta1.0 <= PI;
        let mut moved = [[0.0f64; BLOCK]; 3];
        for (b, ((bx, by), bz)) in xs.chunks(BLOCK).zip(ys.chunks(BLOCK)).zip(zs.chunks(BLOCK)).enumerate() {
            let n = bx.len();
            // Pass 0: into the kinematic frame, in a loop of its own (fused into pass 1, its constants would
            // crowd the vector registers).
            let (bx, by, bz): (&[f64], &[f64], &[f64]) = if M::IDENTITY {
                (bx, &by[..n], &bz[..n])
            } else {
                let [mx, my, mz] = &mut moved;
                let (mx, my, mz, by, bz) = (&mut mx[..n], &mut my[..n], &mut mz[..n], &by[..n], &bz[..n]);
                for k in 0..n {
                    [mx[k], my[k], mz[k]] = mapping.map(bx[k], by[k], bz[k]);
                }
                (mx, my, mz)
            };
            let mut bmu = [0.0f64; BLOCK];
            let bmu = &mut bmu[..n];
            // Pass 1, vectorised: μ, and per point the index of a grid cell that decides its reachability, or
            // of an outside corner of the grid when the closed form or the yaw sector already says no. Points
            // on the yaw axis (H = 0) land in the first column, all boundary cells: they get the exact tests.
            // Everything is computed for every point and selected after: a value computed under a condition
            // would make the compiler's cost model refuse to vectorise the divisions and square roots.
            let mut cells = [0.0f64; BLOCK];
            let cells = &mut cells[..n];
            for k in 0..n {
                let (x, y, z) = (bx[k], by[k], bz[k]);
                let h_sq = x * x + z * z;
                let h = h_sq.sqrt();
                let l_sq = h_sq + y * y;
                let sin_diff = form.sin_diff(l_sq);
                let valid = (sin_diff >= -1.0) & (sin_diff <= 1.0) & (l_sq != 0.0);
                let [s_plus, s_minus] = form.planar(sin_diff);
                let value = I::value([h, s_plus, s_minus]);
                bmu[k] = if valid { value } else { f64::NAN };
                let below_max = x * c_hi - z * s_hi;
                let above_min = x * c_lo - z * s_lo;
                let yaw = if narrow {
                    (below_max <= 0.0) & (above_min >= 0.0)
                } else {
                    !((below_max > 0.0) & (above_min < 0.0))
                };
                let cell = grid.padded_index(h, y);
                cells[k] = if valid & yaw { cell } else { MAGIC };
            }
            // Pass 2: one read per point (a gather); boundary cells (rare) go to the exact tests.
            let mut reachable = [false; BLOCK];
            let reachable = &mut reachable[..n];
            for k in 0..n {
                let class = grid.padded_class(crate::reach::index_bits(cells[k]));
                reachable[k] = if class == crate::reach::BOUNDARY {
                    self.exact_reachable([bx[k], by[k], bz[k]])
                } else {
                    class == crate::reach::INSIDE
                };
            }
            // Pass 3: the block to the sink at once, so that a sum stays in a register over the block.
            sink.put_block(b * BLOCK, bmu, reachable);
        }
    }

    /// The reachability of a point whose closed form is valid and whose grid cell is a boundary cell (points
    /// on the yaw axis among them): the tests of [`Device::manipulability`](crate::Device::manipulability) with the same roundings.
    #[cold]
    #[inline(never)]
    fn exact_reachable(&self, [x, y, z]: [f64; 3]) -> bool {
        let h = (x * x + z * z).sqrt();
        self.yaw_reachable(x, z) && self.planar_reachable(h, y)
    }
}

/// One call of the batch kernel's body, as an operation the SIMD dispatcher can run at any level.
struct KernelBlocks<'a, 's, I, M, S> {
    device: &'a PhantomDevice,
    mapping: M,
    xs: &'a [f64],
    ys: &'a [f64],
    zs: &'a [f64],
    sink: &'s mut S,
    index: std::marker::PhantomData<I>,
}

impl<I: IndexFn, M: Mapping, S: Sink> pulp::WithSimd for KernelBlocks<'_, '_, I, M, S> {
    type Output = ();

    #[inline(always)]
    fn with_simd<V: pulp::Simd>(self, _: V) {
        self.device.kernel_blocks::<I, M, S>(self.mapping, self.xs, self.ys, self.zs, self.sink);
    }
}

/// Where the batch kernel puts each point's `(μ, reachable)`: a block of points at once, from point `first` on.
trait Sink {
    fn put_block(&mut self, first: usize, mu: &[f64], reachable: &[bool]);
}

/// Into output arrays.
struct Store<'a> {
    mu: &'a mut [f64],
    reachable: &'a mut [bool],
}

impl Sink for Store<'_> {
    #[inline(always)]
    fn put_block(&mut self, first: usize, mu: &[f64], reachable: &[bool]) {
        let n = mu.len().min(reachable.len());
        self.mu[first..first + n].copy_from_slice(&mu[..n]);
        self.reachable[first..first + n].copy_from_slice(&reachable[..n]);
    }
}

/// Into an in-order sum over the reachable points. Reachable μ are finite and ≥ 0, so adding +0.0 for the
/// others leaves the sum's bits as skipping them would (the sum starts at +0.0 or a positive value).
struct Sum {
    sum: f64,
    count: u64,
}

impl Sink for Sum {
    #[inline(always)]
    fn put_block(&mut self, _: usize, mu: &[f64], reachable: &[bool]) {
        // Locals, not the fields: a sum read and written through `self` on every point would make each addition
        // wait for the previous one's store.
        let (mut sum, mut count) = (self.sum, self.count);
        for (&mu, &reachable) in mu.iter().zip(reachable) {
            sum += if reachable { mu } else { 0.0 };
            count += u64::from(reachable);
        }
        (self.sum, self.count) = (sum, count);
    }
}

/// Points per task of [`PhantomDevice::par_manipulability_batch`]: fixed, so the split does not depend on the
/// thread count (each point's result depends on that point only anyway).
const PARALLEL_CHUNK: usize = 16 * 1024;

/// Points per block of the batch kernel: its per-point scratch (a few kB) stays in L1.
const BLOCK: usize = 256;

/// 2^52 + 0: the padded grid's index 0 (an outside corner) in the form of `PlanarReachGrid::padded_index`.
const MAGIC: f64 = 4_503_599_627_370_496.0;

/// The constants of the closed form of [`PhantomDevice::closed_form_singular_values`], each computed by the
/// same expression, and the form itself without `Option` and without a branch.
#[derive(Clone, Copy)]
struct ClosedForm {
    l1_sq: f64,
    l2_sq: f64,
    two_l1_l2: f64,
    l1_l2: f64,
    sum_sq: f64,
}

impl ClosedForm {
    fn new(l1: f64, l2: f64) -> Self {
        Self { l1_sq: l1 * l1, l2_sq: l2 * l2, two_l1_l2: 2.0 * l1 * l2, l1_l2: l1 * l2, sum_sq: l1 * l1 + l2 * l2 }
    }

    /// sin(θ3 − θ2) from L², as `closed_form_singular_values` computes it; the form is valid where it lies
    /// in [−1, 1] (and L² ≠ 0).
    #[inline(always)]
    fn sin_diff(&self, l_sq: f64) -> f64 {
        (l_sq - self.l1_sq - self.l2_sq) / self.two_l1_l2
    }

    /// `[s+, s−]` from sin(θ3 − θ2), as `closed_form_singular_values` computes them (meaningless where the
    /// form is not valid).
    #[inline(always)]
    fn planar(&self, sin_diff: f64) -> [f64; 2] {
        let product = self.l1_l2 * (1.0 - sin_diff * sin_diff).max(0.0).sqrt();
        let a = (self.sum_sq + 2.0 * product).sqrt();
        let b = (self.sum_sq - 2.0 * product).max(0.0).sqrt();
        [0.5 * (a + b), 0.5 * (a - b)]
    }
}

/// An index as a type, so that the batch kernel is compiled once per index with the index inlined. Each is
/// [`ManipulabilityIndex::from_singular_values`] for the closed form's `[H, s+, s−]` (finite and ≥ +0, never
/// −0, wherever the form is valid): on such values plain comparisons pick the same value as `f64::min` and
/// `f64::max` and compile to single vector instructions.
trait IndexFn {
    fn value(sv: [f64; 3]) -> f64;
}

#[inline(always)]
fn min3([a, b, c]: [f64; 3]) -> f64 {
    let ab = if b < a { b } else { a };
    if c < ab { c } else { ab }
}

#[inline(always)]
fn max3([a, b, c]: [f64; 3]) -> f64 {
    let ab = if b > a { b } else { a };
    if c > ab { c } else { ab }
}

struct InverseCondition;
struct Yoshikawa;
struct MinSingularValue;

impl IndexFn for InverseCondition {
    #[inline(always)]
    fn value(sv: [f64; 3]) -> f64 {
        let (min, max) = (min3(sv), max3(sv));
        // Divided first and selected after (a float division never traps): no branch, so the loop vectorises.
        let ratio = min / max;
        if max > 0.0 { ratio } else { 0.0 }
    }
}

impl IndexFn for Yoshikawa {
    #[inline(always)]
    fn value([a, b, c]: [f64; 3]) -> f64 {
        a * b * c
    }
}

impl IndexFn for MinSingularValue {
    #[inline(always)]
    fn value(sv: [f64; 3]) -> f64 {
        min3(sv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Device, DirectField, LimitTable, ManipulabilityField, PhantomParams, Point};

    fn devices() -> Vec<PhantomDevice> {
        let mut long = PhantomParams::omni();
        (long.l1, long.l2) = (150.0, 100.0);
        let mut wide = PhantomParams::omni();
        (wide.l1, wide.l2, wide.theta1_deg) = (90.0, 140.0, [-170.0, 170.0]);
        wide.limits =
            LimitTable::new(&[-30.0, 20.0, 90.0, 150.0], &[-60.0, -10.0, 30.0, 100.0], &[40.0, 95.0, 130.0, 160.0])
                .unwrap_or_else(|e| unreachable!("{e}"));
        let mut equal = PhantomParams::omni();
        (equal.l1, equal.l2) = (130.0, 130.0);
        [long, wide, equal]
            .into_iter()
            .map(|p| PhantomDevice::new(p).unwrap_or_else(|e| unreachable!("{e}")))
            .chain([PhantomDevice::omni()])
            .collect()
    }

    /// Random points over and around the reach, integer points (on cell edges of the reachability grid),
    /// the yaw axis, signed zeros and non-finite coordinates.
    fn points() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut xs, mut ys, mut zs) = (Vec::new(), Vec::new(), Vec::new());
        let mut state = 7_u64;
        let mut next = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..150_000 {
            xs.push(600.0 * next() - 300.0);
            ys.push(600.0 * next() - 300.0);
            zs.push(600.0 * next() - 300.0);
        }
        for k in 0..60_000 {
            let r = |v: f64| (v * 520.0 - 260.0).round() * if k % 3 == 0 { 0.5 } else { 1.0 };
            xs.push(if k % 4 == 0 { 0.0 } else { r(next()) });
            ys.push(r(next()));
            zs.push(r(next()));
        }
        let special = [0.0, -0.0, 1e-300, -1e-300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 129.0, 262.0, 4.0];
        for &x in &special {
            for &y in &special {
                for &z in &special {
                    xs.push(x);
                    ys.push(y);
                    zs.push(z);
                }
            }
        }
        (xs, ys, zs)
    }

    #[test]
    fn the_batch_kernel_is_the_point_by_point_call_bit_for_bit() {
        let (xs, ys, zs) = points();
        let n = xs.len();
        for device in devices() {
            for index in ManipulabilityIndex::ALL {
                let (mut mu, mut ok) = (vec![0.0; n], vec![false; n]);
                device.manipulability_batch(&xs, &ys, &zs, index, &mut mu, &mut ok);
                let mut reachable = 0;
                for i in 0..n {
                    let (value, r) = device.manipulability(&Point::new(xs[i], ys[i], zs[i]), index);
                    let value = value.unwrap_or(f64::NAN);
                    assert!(
                        mu[i].to_bits() == value.to_bits() && ok[i] == r,
                        "{} {index} at ({}, {}, {}): batch ({}, {}) vs ({value}, {r})",
                        device.name(),
                        xs[i],
                        ys[i],
                        zs[i],
                        mu[i],
                        ok[i]
                    );
                    reachable += usize::from(r);
                }
                assert!(reachable > 1000, "{reachable}");
            }
        }
    }

    #[test]
    fn every_instruction_set_level_gives_the_same_bits() {
        use crate::simd::{Level, with_level};
        let (xs, ys, zs) = points();
        let n = xs.len();
        let run = |device: &PhantomDevice, index| {
            let (mut mu, mut ok) = (vec![0.0; n], vec![false; n]);
            device.manipulability_batch(&xs, &ys, &zs, index, &mut mu, &mut ok);
            let mut sum = 0.0;
            let count = device.sum_reachable(Identity, &xs, &ys, &zs, index, &mut sum);
            (mu.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), ok, sum.to_bits(), count)
        };
        let mut compared = 0;
        for device in devices() {
            for index in ManipulabilityIndex::ALL {
                let Some(baseline) = with_level(Level::Baseline, || run(&device, index)) else {
                    unreachable!("the baseline always runs")
                };
                for &level in &Level::ALL[1..] {
                    if let Some(other) = with_level(level, || run(&device, index)) {
                        assert!(other == baseline, "{} {index}: {level:?} differs from the baseline", device.name());
                        compared += 1;
                    }
                }
            }
        }
        // On a processor with no wider level there is nothing to compare; say so in the test's output.
        if compared == 0 {
            println!("no vector level beyond the baseline on this processor");
        }
    }

    #[test]
    fn a_direct_field_batch_is_its_point_by_point_call_bit_for_bit() {
        let (xs, ys, zs) = points();
        let n = xs.len();
        for origin in [[0.0; 3], [0.0, 5.0, -60.0], [-0.0, 0.25, 0.0]] {
            let frame = UserFrame::new(origin);
            let direct = DirectField::new(PhantomDevice::omni(), frame, ManipulabilityIndex::InverseCondition);
            let shared =
                DirectField::new(std::sync::Arc::new(PhantomDevice::omni()), frame, ManipulabilityIndex::Yoshikawa);
            let fields: [&dyn ManipulabilityField; 2] = [&direct, &shared];
            for field in fields {
                let (mut mu, mut ok) = (vec![0.0; n], vec![false; n]);
                field.at_batch(&xs, &ys, &zs, &mut mu, &mut ok);
                for i in 0..n {
                    let at = field.at(&Point::new(xs[i], ys[i], zs[i]));
                    assert!(mu[i].to_bits() == at.mu.to_bits() && ok[i] == at.reachable, "at point {i}");
                }
            }
        }
    }

    #[test]
    fn a_direct_field_sum_is_the_point_by_point_sum_bit_for_bit() {
        let (xs, ys, zs) = points();
        for origin in [[0.0; 3], [0.0, 5.0, -60.0]] {
            for index in ManipulabilityIndex::ALL {
                let field = DirectField::new(std::sync::Arc::new(PhantomDevice::omni()), UserFrame::new(origin), index);
                for range in [0..xs.len(), 1000..1001, 5..133, 150_000..151_000] {
                    let (x, y, z) = (&xs[range.clone()], &ys[range.clone()], &zs[range.clone()]);
                    let (mut sum, mut expected) = (0.0, 0.0);
                    let count = field.sum_reachable(x, y, z, &mut sum);
                    let mut expected_count = 0;
                    for i in 0..x.len() {
                        let at = field.at(&Point::new(x[i], y[i], z[i]));
                        if at.reachable {
                            expected += at.mu;
                            expected_count += 1;
                        }
                    }
                    assert_eq!((sum.to_bits(), count), (expected.to_bits(), expected_count), "{index} {range:?}");
                }
            }
        }
    }

    #[test]
    fn the_user_frame_batch_is_evaluate_points_bit_for_bit() {
        let (xs, ys, zs) = points();
        let n = xs.len();
        let omni = PhantomDevice::omni();
        let list: Vec<Point> = (0..n).map(|i| Point::new(xs[i], ys[i], zs[i])).collect();
        for origin in [[0.0; 3], [0.0, 5.0, -60.0]] {
            let frame = UserFrame::new(origin);
            let expected = crate::evaluate_points(&omni, &frame, ManipulabilityIndex::InverseCondition, &list);
            let (mut mu, mut ok) = (vec![0.0; n], vec![false; n]);
            omni.par_manipulability_batch_user(
                &frame,
                &xs,
                &ys,
                &zs,
                ManipulabilityIndex::InverseCondition,
                &mut mu,
                &mut ok,
            );
            for i in 0..n {
                assert!(mu[i].to_bits() == expected[i].mu.to_bits() && ok[i] == expected[i].reachable, "point {i}");
            }
        }
    }

    #[test]
    fn the_parallel_batch_is_the_serial_one() {
        let (xs, ys, zs) = points();
        let n = xs.len();
        let omni = PhantomDevice::omni();
        let (mut mu, mut ok) = (vec![0.0; n], vec![false; n]);
        let (mut mu_par, mut ok_par) = (vec![0.0; n], vec![false; n]);
        omni.manipulability_batch(&xs, &ys, &zs, ManipulabilityIndex::InverseCondition, &mut mu, &mut ok);
        omni.par_manipulability_batch(&xs, &ys, &zs, ManipulabilityIndex::InverseCondition, &mut mu_par, &mut ok_par);
        assert!(mu.iter().zip(&mu_par).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(ok, ok_par);
    }
}
