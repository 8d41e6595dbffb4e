//! Runtime choice of the vector instruction set of the batch kernels, through `pulp` (safe: `unsafe` stays out
//! of this crate).
//!
//! The binaries and the wheel are built for the baseline of their target (SSE2 on x86-64), so that they run on
//! any processor of it. A kernel written as a [`pulp::WithSimd`] operation whose body is `#[inline(always)]` is
//! compiled once more for AVX2 + FMA (x86-64-v3), and [`run`] takes the widest level the processor has (on
//! aarch64 NEON is the baseline). The code is the same at every level, the compiler never contracts `a·b + c`
//! into a fused multiply-add on its own, and IEEE addition, multiplication, division and square root round the
//! same at every vector width: every level gives the same bits (a unit test runs each level the processor has
//! on the same inputs). Where the compiler cannot vectorise a loop on its own (the serial family's voxel lookups,
//! whose index needs a float-to-integer conversion and a read per point), the operation also has code of its own
//! for AVX2, reached by downcasting the level to `pulp::x86::V3` and written with pulp's safe AVX2 operations, in
//! the same order as the scalar code, so that it too gives the same bits.
//!
//! The environment variable `MUPLACE_SIMD` (`baseline` or `avx2`), read once per process, pins the level (one
//! the processor lacks is ignored): for benchmarks of one level against another, and to rule the dispatch out
//! when chasing a problem.

use pulp::{Simd, WithSimd};

/// An instruction-set level of the batch kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    /// The target's baseline (SSE2 on x86-64), what the code is compiled for.
    Baseline,
    /// AVX2, FMA and the rest of x86-64-v3.
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Level {
    /// Every level this build knows, narrowest first.
    #[cfg(test)]
    pub(crate) const ALL: &[Self] = &[
        Self::Baseline,
        #[cfg(target_arch = "x86_64")]
        Self::Avx2,
    ];
}

/// Runs `op` at `level`, or returns `None` when the processor lacks it.
pub(crate) fn run_at<Op: WithSimd>(level: Level, op: Op) -> Option<Op::Output> {
    match level {
        Level::Baseline => Some(Simd::vectorize(pulp::Scalar::new(), op)),
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => pulp::x86::V3::try_new().map(|simd| Simd::vectorize(simd, op)),
    }
}

/// Does nothing, at a level: whether the processor has it.
struct Probe;

impl WithSimd for Probe {
    type Output = ();
    fn with_simd<S: Simd>(self, _: S) {}
}

/// The level `MUPLACE_SIMD` pins, if it names one the processor has.
fn pinned() -> Option<Level> {
    static PINNED: std::sync::OnceLock<Option<Level>> = std::sync::OnceLock::new();
    *PINNED.get_or_init(|| {
        let level = match std::env::var("MUPLACE_SIMD").ok()?.as_str() {
            "baseline" => Level::Baseline,
            #[cfg(target_arch = "x86_64")]
            "avx2" => Level::Avx2,
            _ => return None,
        };
        run_at(level, Probe).map(|()| level)
    })
}

/// Runs `op` at the widest level the processor has, or at the one `MUPLACE_SIMD` pins (in this crate's tests:
/// the level [`with_level`] set on the calling thread, if any).
#[inline]
pub(crate) fn run<Op: WithSimd>(op: Op) -> Op::Output {
    #[cfg(test)]
    let level = FORCED.get().or_else(pinned);
    #[cfg(not(test))]
    let level = pinned();
    if let Some(level) = level {
        return match run_at(level, op) {
            Some(out) => out,
            None => unreachable!("level {level:?} pinned on a processor without it"),
        };
    }
    pulp::Arch::new().dispatch(op)
}

#[cfg(test)]
thread_local! {
    static FORCED: std::cell::Cell<Option<Level>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` with every batch kernel call on this thread at `level`; `None` when the processor lacks it.
#[cfg(test)]
pub(crate) fn with_level<R>(level: Level, f: impl FnOnce() -> R) -> Option<R> {
    run_at(level, Probe)?;
    FORCED.set(Some(level));
    let out = f();
    FORCED.set(None);
    Some(out)
}
