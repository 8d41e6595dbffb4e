//! μ_v of a placed EW (docs/model.md#volumetric-average-manipulability): the hot score and the full report.

use muplace_core::{ManipulabilityField, ManipulabilityIndex};
use rayon::prelude::*;

use crate::{Placement, SampledWorkspace};

/// How unreachable EW points count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Unreachable {
    /// μ = 0 outside the real workspace; V_T is the EW's volume (the default).
    #[default]
    Zero,
    /// Left out; V_T is the reachable part of the EW (the paper's "intersection of both solids").
    Exclude,
}

impl Unreachable {
    /// Every policy, in documentation order.
    pub const ALL: [Self; 2] = [Self::Zero, Self::Exclude];

    /// The policy's name in specs, flags, query parameters and Python arguments (parsed back by the `FromStr`
    /// impl, which every edge uses).
    ///
    /// ```
    /// use muplace_geometry::Unreachable;
    /// for policy in Unreachable::ALL {
    ///     assert_eq!(policy.name().parse::<Unreachable>().ok(), Some(policy));
    /// }
    /// assert!("ignore".parse::<Unreachable>().is_err());
    /// ```
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Zero => "zero",
            Self::Exclude => "exclude",
        }
    }

    /// The names of [`Unreachable::ALL`], comma separated: the "expected one of" of a refused name.
    #[must_use]
    pub fn names() -> String {
        Self::ALL.map(Self::name).join(", ")
    }
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Unreachable {
    type Err = crate::GeometryError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|policy| policy.name() == s)
            .ok_or_else(|| crate::GeometryError::UnknownPolicy { name: s.to_owned() })
    }
}

/// Options of a μ_v evaluation besides the field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EvaluationOptions {
    /// The policy for unreachable points.
    pub unreachable: Unreachable,
    /// `0` for continuous μ, `N` to replace μ by the midpoint of its band [k/N, (k+1)/N) (the paper's coloured
    /// sub-volumes; inverse-condition only).
    pub bands: u32,
}

impl EvaluationOptions {
    #[inline]
    fn banded(self, mu: f64) -> f64 {
        if self.bands == 0 {
            mu
        } else {
            let n = f64::from(self.bands);
            ((mu * n).floor().clamp(0.0, n - 1.0) + 0.5) / n
        }
    }
}

/// μ_v and the reachable fraction: what the optimiser needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// Volumetric average manipulability.
    pub mu_v: f64,
    /// Reachable volume / EW volume.
    pub reachable_fraction: f64,
}

/// Samples per chunk of the deterministic parallel sums.
const CHUNK: usize = 4096;

/// Samples per block handed to the field at once: the block's device-frame points and results stay in L1, and
/// a block's in-order sum overlaps the next block's arithmetic.
const BLOCK: usize = 128;

/// Sum `(Σ μ over reachable, reachable count)` over samples `range` of `sampled` placed by `placement`.
///
/// Each sample is mapped as `R·p + t` with the rotation matrix's rows (the same products in the same order for
/// every sample) and the reachable μ are added in sample order: the sum of the point-by-point loop, bit for
/// bit. Without bands the field does it all in one call ([`ManipulabilityField::sum_reachable_moved`], fused
/// into the PHANToM kernel); with bands it is asked a block at a time ([`ManipulabilityField::at_batch`]).
#[inline]
#[expect(clippy::trivially_copy_pass_by_ref, reason = "the same `&EvaluationOptions` as the public `score` it serves")]
fn chunk_sum(
    sampled: &SampledWorkspace,
    field: &dyn ManipulabilityField,
    placement: &Placement,
    options: &EvaluationOptions,
    range: std::ops::Range<usize>,
) -> (f64, u64) {
    let r = placement.rotation.to_rotation_matrix();
    let m = r.matrix();
    let t = placement.position;
    let (xs, ys, zs) = (&sampled.xs[range.clone()], &sampled.ys[range.clone()], &sampled.zs[range]);
    let mut sum = 0.0;
    if options.bands == 0 {
        let rows = [0, 1, 2].map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]);
        let reachable = field.sum_reachable_moved(&rows, [t.x, t.y, t.z], xs, ys, zs, &mut sum);
        return (sum, reachable);
    }
    let mut reachable = 0u64;
    let (mut px, mut py, mut pz) = ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
    let (mut mu, mut ok) = ([0.0; BLOCK], [false; BLOCK]);
    for ((bx, by), bz) in xs.chunks(BLOCK).zip(ys.chunks(BLOCK)).zip(zs.chunks(BLOCK)) {
        let n = bx.len();
        let (by, bz) = (&by[..n], &bz[..n]);
        let (px, py, pz, mu, ok) = (&mut px[..n], &mut py[..n], &mut pz[..n], &mut mu[..n], &mut ok[..n]);
        for k in 0..n {
            let (x, y, z) = (bx[k], by[k], bz[k]);
            px[k] = m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z + t.x;
            py[k] = m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z + t.y;
            pz[k] = m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z + t.z;
        }
        field.at_batch(px, py, pz, mu, ok);
        // Reachable μ are finite and ≥ 0 and the sum starts at +0, so adding +0.0 for the unreachable points
        // leaves the sum's bits as skipping them would.
        for k in 0..n {
            sum += if ok[k] { options.banded(mu[k]) } else { 0.0 };
            reachable += u64::from(ok[k]);
        }
    }
    (sum, reachable)
}

/// μ_v and the reachable fraction of `sampled` at `placement`. Deterministic: chunk sums are added in order.
///
/// ```
/// use muplace_core::{DirectField, ManipulabilityIndex, PhantomDevice, UserFrame};
/// use muplace_geometry::*;
/// let cube = Part::new("ew", Shape::cuboid([100.0; 3])?, [0.0; 3], nalgebra::UnitQuaternion::identity(), Mode::Add);
/// let sampled = SampledWorkspace::new(&EffectiveWorkspace::new(vec![cube])?, 5.0)?;
/// let field = DirectField::new(PhantomDevice::omni(), UserFrame::default(), ManipulabilityIndex::InverseCondition);
/// let s = score(&sampled, &field, &Placement::new([0.0, 0.0, 150.0], nalgebra::UnitQuaternion::identity()),
///               &EvaluationOptions::default());
/// assert!(s.mu_v > 0.0 && s.mu_v < 1.0 && s.reachable_fraction < 1.0);
/// # Ok::<(), muplace_geometry::GeometryError>(())
/// ```
#[must_use]
pub fn score(
    sampled: &SampledWorkspace,
    field: &dyn ManipulabilityField,
    placement: &Placement,
    options: &EvaluationOptions,
) -> Score {
    let n = sampled.len();
    let chunks = n.div_ceil(CHUNK);
    let partial: Vec<(f64, u64)> = if chunks <= 1 {
        vec![chunk_sum(sampled, field, placement, options, 0..n)]
    } else {
        (0..chunks)
            .into_par_iter()
            .map(|c| chunk_sum(sampled, field, placement, options, c * CHUNK..((c + 1) * CHUNK).min(n)))
            .collect()
    };
    let (sum, reachable) = partial.iter().fold((0.0, 0u64), |(s, r), (a, b)| (s + a, r + b));
    let reachable_fraction = if n == 0 { 0.0 } else { reachable as f64 / n as f64 };
    let denominator = match options.unreachable {
        Unreachable::Zero => n as u64,
        Unreachable::Exclude => reachable,
    };
    let mu_v = if denominator == 0 { 0.0 } else { sum / denominator as f64 };
    Score { mu_v, reachable_fraction }
}

/// μ_v of one named sub-workspace.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "python", pyo3::pyclass(get_all, frozen, eq, name = "Part", module = "muplace._muplace"))]
#[cfg_attr(
    feature = "python",
    expect(
        clippy::unsafe_derive_deserialize,
        reason = "the unsafe methods are pyo3's generated getters; the data has no invariant"
    )
)]
pub struct PartEvaluation {
    /// The name.
    pub name: String,
    /// μ_v of the sub-workspace.
    pub mu_v: f64,
    /// Its reachable fraction.
    pub reachable_fraction: f64,
    /// Its volume, mm³.
    pub volume_mm3: f64,
}

/// A histogram of volume fractions by μ.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "python", derive(Default))]
#[cfg_attr(feature = "python", pyo3::pyclass(get_all, frozen, eq, name = "Histogram", module = "muplace._muplace"))]
#[cfg_attr(
    feature = "python",
    expect(
        clippy::unsafe_derive_deserialize,
        reason = "the unsafe methods are pyo3's generated getters; the data has no invariant"
    )
)]
pub struct Histogram {
    /// Band edges (11 for 10 bands).
    pub edges: Vec<f64>,
    /// Fraction of V_T in each band.
    pub volume_fraction: Vec<f64>,
}

/// The full evaluation of a placement (docs/model.md#reports, `evaluate --json`, less the fields the caller knows).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "python", derive(Default))]
pub struct Evaluation {
    /// μ_v.
    pub mu_v: f64,
    /// Estimate of μ_v's discretisation error: |μ_v(h) − μ_v(2h)|.
    pub mu_v_error: f64,
    /// The fraction of V_T whose reachability the device's sampled map decides near its reach boundary
    /// ([`muplace_core::Device::on_map_boundary`]), where it may be wrong: a bound on the error the map adds to
    /// the reachable fraction (0 for a device in closed form).
    pub map_boundary_fraction: f64,
    /// Reachable volume / EW volume.
    pub reachable_fraction: f64,
    /// Volume of the sampled EW, mm³.
    pub volume_mm3: f64,
    /// Number of samples.
    pub samples: usize,
    /// Lowest μ over V_T.
    pub mu_min: f64,
    /// 5th percentile of μ over V_T.
    pub mu_p05: f64,
    /// Median μ over V_T.
    pub mu_p50: f64,
    /// Each named sub-workspace.
    pub parts: Vec<PartEvaluation>,
    /// Volume fractions by μ band.
    pub histogram: Histogram,
}

/// Per-sample μ (banded as the options say) and reachability at `placement`, in sample order.
///
/// Each sample is placed by [`Placement::apply`] and the field is asked a block at a time
/// ([`ManipulabilityField::at_batch`]): the values of the point-by-point calls, bit for bit.
#[must_use]
pub fn sample_values(
    sampled: &SampledWorkspace,
    field: &dyn ManipulabilityField,
    placement: &Placement,
    options: &EvaluationOptions,
) -> Vec<(f64, bool)> {
    let mut values = vec![(0.0, false); sampled.len()];
    values.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
        let (mut px, mut py, mut pz) = ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
        let (mut mu, mut ok) = ([0.0; BLOCK], [false; BLOCK]);
        for (b, out) in out.chunks_mut(BLOCK).enumerate() {
            let start = c * CHUNK + b * BLOCK;
            let n = out.len();
            for k in 0..n {
                let p = placement.apply(&sampled.relative(start + k));
                (px[k], py[k], pz[k]) = (p.x, p.y, p.z);
            }
            field.at_batch(&px[..n], &py[..n], &pz[..n], &mut mu[..n], &mut ok[..n]);
            for k in 0..n {
                out[k] = (if mu[k].is_finite() { options.banded(mu[k]) } else { f64::NAN }, ok[k]);
            }
        }
    });
    values
}

fn nearest_rank(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let rank = ((values.len() - 1) as f64 * q).floor() as usize;
    *values.select_nth_unstable_by(rank, f64::total_cmp).1
}

/// The full report of a placement.
///
/// # Panics
/// Never: every index is bounded by the sample count.
#[must_use]
pub fn evaluate(
    sampled: &SampledWorkspace,
    field: &dyn ManipulabilityField,
    placement: &Placement,
    options: &EvaluationOptions,
) -> Evaluation {
    let values = sample_values(sampled, field, placement, options);
    let fine = score(sampled, field, placement, options);
    let mu_v_error =
        sampled.coarse().map_or(0.0, |coarse| (score(coarse, field, placement, options).mu_v - fine.mu_v).abs());
    let boundary = (0..sampled.len())
        .into_par_iter()
        .with_min_len(CHUNK)
        .filter(|&i| field.on_map_boundary(&placement.apply(&sampled.relative(i))))
        .count();
    let map_boundary_fraction = if sampled.is_empty() { 0.0 } else { boundary as f64 / sampled.len() as f64 };
    let population = |members: &dyn Fn(usize) -> bool| -> Vec<f64> {
        values
            .iter()
            .enumerate()
            .filter(|(i, _)| members(*i))
            .filter_map(|(_, &(mu, reachable))| match (reachable, options.unreachable) {
                (true, _) => Some(mu),
                (false, Unreachable::Zero) => Some(0.0),
                (false, Unreachable::Exclude) => None,
            })
            .collect()
    };
    let mut all = population(&|_| true);
    let top = if field.index() == ManipulabilityIndex::InverseCondition {
        1.0
    } else {
        all.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE)
    };
    let edges: Vec<f64> = (0..=10).map(|k| top * f64::from(k) / 10.0).collect();
    let mut volume_fraction = vec![0.0; 10];
    for mu in &all {
        let band = ((mu / top) * 10.0).floor().clamp(0.0, 9.0) as usize;
        volume_fraction[band] += 1.0;
    }
    if !all.is_empty() {
        let total = all.len() as f64;
        for f in &mut volume_fraction {
            *f /= total;
        }
    }
    let mu_min = all.iter().copied().fold(f64::INFINITY, f64::min);
    let mu_p05 = nearest_rank(&mut all, 0.05);
    let mu_p50 = nearest_rank(&mut all, 0.5);
    let cell = sampled.cell_volume_mm3();
    let parts = sampled
        .names
        .iter()
        .enumerate()
        .filter_map(|(k, name)| {
            let members: Vec<usize> = (0..sampled.len()).filter(|&i| sampled.in_name(i, k)).collect();
            if members.is_empty() {
                return None;
            }
            let reachable = members.iter().filter(|&&i| values[i].1).count();
            let sum: f64 = members.iter().filter(|&&i| values[i].1).map(|&i| values[i].0).sum();
            let denominator = match options.unreachable {
                Unreachable::Zero => members.len(),
                Unreachable::Exclude => reachable,
            };
            Some(PartEvaluation {
                name: name.clone(),
                mu_v: if denominator == 0 { 0.0 } else { sum / denominator as f64 },
                reachable_fraction: reachable as f64 / members.len() as f64,
                volume_mm3: members.len() as f64 * cell,
            })
        })
        .collect();
    Evaluation {
        mu_v: fine.mu_v,
        mu_v_error,
        map_boundary_fraction,
        reachable_fraction: fine.reachable_fraction,
        volume_mm3: sampled.volume_mm3(),
        samples: sampled.len(),
        mu_min: if mu_min.is_finite() { mu_min } else { 0.0 },
        mu_p05,
        mu_p50,
        parts,
        histogram: Histogram { edges, volume_fraction },
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use muplace_core::{DirectField, ManipulabilityMap, PhantomDevice, Point, UserFrame};
    use nalgebra::{UnitQuaternion, Vector3};

    use super::*;
    use crate::{EffectiveWorkspace, Mode, Part, Shape};

    /// The point-by-point μ_v sum that `chunk_sum` replaced: the definition the fast paths must match bit for bit.
    #[expect(clippy::trivially_copy_pass_by_ref, reason = "the signature of `chunk_sum`, which it stands for")]
    fn reference(
        sampled: &SampledWorkspace,
        field: &dyn ManipulabilityField,
        placement: &Placement,
        options: &EvaluationOptions,
    ) -> Score {
        let m = *placement.rotation.to_rotation_matrix().matrix();
        let t = placement.position;
        let n = sampled.len();
        let mut partial = Vec::new();
        for c in 0..n.div_ceil(CHUNK) {
            let (mut sum, mut reachable) = (0.0, 0u64);
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let (x, y, z) = (sampled.xs[i], sampled.ys[i], sampled.zs[i]);
                let p = Point::new(
                    m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z + t.x,
                    m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z + t.y,
                    m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z + t.z,
                );
                let at = field.at(&p);
                if at.reachable {
                    sum += options.banded(at.mu);
                    reachable += 1;
                }
            }
            partial.push((sum, reachable));
        }
        let (sum, reachable) = partial.iter().fold((0.0, 0u64), |(s, r), (a, b)| (s + a, r + b));
        let denominator = match options.unreachable {
            Unreachable::Zero => n as u64,
            Unreachable::Exclude => reachable,
        };
        Score {
            mu_v: if denominator == 0 { 0.0 } else { sum / denominator as f64 },
            reachable_fraction: reachable as f64 / n as f64,
        }
    }

    #[test]
    fn sample_values_are_the_point_by_point_values() {
        let identity = UnitQuaternion::identity();
        let ball = EffectiveWorkspace::new(vec![Part::new(
            "ew",
            Shape::sphere(60.0).unwrap_or_else(|e| unreachable!("{e}")),
            [0.0; 3],
            identity,
            Mode::Add,
        )])
        .unwrap_or_else(|e| unreachable!("{e}"));
        let sampled = SampledWorkspace::sample(&ball, 1.5).unwrap_or_else(|e| unreachable!("{e}"));
        let field = DirectField::new(
            Arc::new(PhantomDevice::omni()),
            UserFrame::new([0.0, 5.0, -60.0]),
            muplace_core::ManipulabilityIndex::InverseCondition,
        );
        let placement =
            Placement::new([10.0, 80.0, 200.0], UnitQuaternion::from_scaled_axis(Vector3::new(0.2, 0.5, -0.3)));
        for bands in [0, 7] {
            let options = EvaluationOptions { unreachable: Unreachable::Zero, bands };
            let values = sample_values(&sampled, &field, &placement, &options);
            assert_eq!(values.len(), sampled.len());
            for (i, (mu, reachable)) in values.iter().enumerate() {
                let at = field.at(&placement.apply(&sampled.relative(i)));
                let expected = if at.mu.is_finite() { options.banded(at.mu) } else { f64::NAN };
                assert!(mu.to_bits() == expected.to_bits() && *reachable == at.reachable, "sample {i}");
            }
        }
    }

    #[test]
    fn score_is_the_point_by_point_sum_bit_for_bit() {
        fn ok<T>(r: Result<T, crate::GeometryError>) -> T {
            r.unwrap_or_else(|e| unreachable!("{e}"))
        }
        let identity = UnitQuaternion::identity();
        let cube = ok(EffectiveWorkspace::new(vec![Part::new(
            "ew",
            ok(Shape::cuboid([100.0; 3])),
            [0.0; 3],
            identity,
            Mode::Add,
        )]));
        let ball = ok(EffectiveWorkspace::new(vec![Part::new(
            "ew",
            ok(Shape::sphere(40.0)),
            [3.0, 1.0, 0.0],
            identity,
            Mode::Add,
        )]));
        let samplings = [ok(SampledWorkspace::sample(&cube, 3.0)), ok(SampledWorkspace::sample(&ball, 1.7))];
        let omni = Arc::new(PhantomDevice::omni());
        let frame = UserFrame::new([0.0, 5.0, -60.0]);
        let index = muplace_core::ManipulabilityIndex::InverseCondition;
        let map =
            ManipulabilityMap::build(omni.clone(), frame, index, 2.0, false).unwrap_or_else(|e| unreachable!("{e}"));
        let direct = DirectField::new(omni.clone(), UserFrame::default(), index);
        let shifted = DirectField::new(PhantomDevice::omni(), frame, muplace_core::ManipulabilityIndex::Yoshikawa);
        let fields: [&dyn ManipulabilityField; 3] = [&direct, &shifted, &map];
        let placements = [
            Placement::new([-10.0, 94.0, 151.0], identity),
            Placement::new([0.0, 0.0, 150.0], UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.7, 1.1))),
            Placement::new([40.0, 160.0, 120.0], UnitQuaternion::from_scaled_axis(Vector3::new(2.0, 0.1, -0.4))),
            Placement::new([0.0, 0.0, 0.0], identity),
        ];
        for sampled in &samplings {
            for field in fields {
                for placement in &placements {
                    for unreachable in [Unreachable::Zero, Unreachable::Exclude] {
                        for bands in [0, 5] {
                            let options = EvaluationOptions { unreachable, bands };
                            let (fast, slow) = (
                                score(sampled, field, placement, &options),
                                reference(sampled, field, placement, &options),
                            );
                            assert_eq!(fast.mu_v.to_bits(), slow.mu_v.to_bits(), "{placement:?} {options:?}");
                            assert_eq!(fast.reachable_fraction.to_bits(), slow.reachable_fraction.to_bits());
                        }
                    }
                }
            }
        }
    }
}
