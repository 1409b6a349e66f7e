//! One source for one run and for many, in either precision. The controllers' arithmetic is
//! written once over [`Real`]: `f64` carries one run, [`Lanes`] carries `N` independent runs
//! side by side, one per SIMD lane, and `f32` carries one run in single precision, as a board
//! with a single-precision FPU computes it. Every operation of [`Lanes`] is the same correctly rounded IEEE operation
//! lane by lane (a fused multiply-add only where the source says `mul_add`, never a
//! reassociation), so a run gives bit for bit the same numbers in a lane of a batch as on its
//! own, whatever batch or lane it lands in, and on any processor.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// The number type of a controller's arithmetic: `f64`, [`Lanes`] of them, or `f32`.
///
/// Constants and lane values cross the trait as `f64` ([`Real::splat`], [`Real::lane`]): for
/// `f32` a constant is rounded to the nearest `f32` once, where it enters.
///
/// Comparisons return flags, 1.0 where they hold and 0.0 where not, so that branches become
/// arithmetic that vectorizes.
pub trait Real:
    kernels::Kernels
    + Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// How many runs a value carries.
    const LANES: usize;
    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// The value of lane `i` (`i < LANES`).
    fn lane(&self, i: usize) -> f64;
    /// `self * a + b` rounded once (IEEE fusedMultiplyAdd): one instruction where the
    /// processor has it, a correctly rounded library call where not; the same bits either way.
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// `|x|`.
    fn abs(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// The larger of the two, `other` where they are unordered: [`f64::max`] wherever
    /// `other` is not NaN (a NaN `other` propagates), in one instruction (`maxpd`).
    fn max(self, other: Self) -> Self;
    /// The smaller, `other` where unordered (`minpd`).
    fn min(self, other: Self) -> Self;
    /// [`f64::clamp`] (NaN stays NaN).
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// Round half away from zero ([`f64::round`]).
    fn round(self) -> Self;
    /// `sign(x)` with `sign(0) = 0` (docs/spec.md §3).
    fn sign(self) -> Self;
    /// 1.0 where `self < other`, else 0.0 (also for NaN).
    fn lt_flag(self, other: Self) -> Self;
    /// 1.0 where `|self| <= limit`, else 0.0 (also for NaN): the divergence test's flag.
    fn within_flag(self, limit: f64) -> Self;
    /// `f` of each lane: how code written over `Real` calls a function it does not have
    /// (a plant's `sin`, `cos` or `tanh`), with each lane's value exactly that of `f` alone.
    fn map_lanes(self, f: impl Fn(f64) -> f64) -> Self;
    /// `a` in each lane where `flag` is not 0, `b` where it is: each lane's bits those of
    /// the value chosen.
    fn select(flag: Self, a: Self, b: Self) -> Self;
}

/// What the controllers' loops need of a number type beyond arithmetic: the exponential's
/// bit trick, the neuron chunks a network loop works on. Public only in name (the module is
/// private), so that users of [`Real`] see its arithmetic and nothing of how the loops are
/// laid out; every `Real` is one of the crate's own types.
pub(crate) mod kernels {
    use super::Real;

    pub trait Kernels: Copy {
        /// Below this argument the exponential is 0 (see [`crate::EXP_FLOOR`]).
        const EXP_FLOOR: f64;
        /// `1.5·2^p`, `p` the mantissa's bits: adding it rounds to an integer held in the
        /// low mantissa bits.
        const EXP_SHIFT: f64;
        /// `ln 2` split in two, the high part with trailing zero bits so that `n LN2_HI` is
        /// exact for every `n` the exponential meets.
        const LN2_HI: f64;
        const LN2_LO: f64;
        /// `e^r` for `|r| <= ln2/2`, by its Taylor series to the degree this precision needs.
        fn exp_reduced(r: Self) -> Self;
        /// `2^n` from `t = n + EXP_SHIFT` holding the integer `n` in its low mantissa bits.
        fn pow2_of_shifted(t: Self) -> Self;
        /// `self` where `x >= floor`, 0 where `x < floor`; `self` finite.
        fn zero_below(self, x: Self, floor: f64) -> Self;

        /// What a loop over a network's neurons works on: one run's neurons four at a time for
        /// `f64` on processors with vectors (so that one run fills the vector registers too; one
        /// at a time elsewhere), one neuron of every run for [`Lanes`].
        type Chunk: Real;
        /// Neurons per [`Self::Chunk`].
        const CHUNK: usize;
        /// `self` in every neuron of a chunk.
        fn widen(self) -> Self::Chunk;
        /// The chunk of the first [`Self::CHUNK`] neurons of `values` (which has that many).
        fn load(values: &[Self]) -> Self::Chunk;
        /// Writes `chunk` into the first [`Self::CHUNK`] neurons of `values`.
        fn store(chunk: Self::Chunk, values: &mut [Self]);
        /// `self + c_0 + c_1 + …` over the chunk's neurons, in neuron order (a float sum is never
        /// reordered).
        fn add_in_order(self, chunk: Self::Chunk) -> Self;
        /// The sum of a chunk's neurons (for whole numbers, which add exactly in any order).
        fn sum_of(chunk: Self::Chunk) -> Self;
        /// The product of a chunk's neurons (for flags, 0.0 or 1.0).
        fn product_of(chunk: Self::Chunk) -> Self;

        /// `Σ |x|` over every value (and lane) of the four slices, in any order: the quick
        /// test of [`crate::Network::is_bounded`].
        fn abs_total(parts: [&[Self]; 4]) -> f64
        where
            Self: Real,
        {
            let mut total = 0.0;
            for x in parts.iter().flat_map(|p| p.iter()) {
                for i in 0..Self::LANES {
                    total += x.lane(i).abs();
                }
            }
            total
        }
    }
}

/// Neurons per chunk of a single run's network loop: four `f64` fill one AVX2 register (or
/// two SSE2 ones) on the processors that have vectors; one elsewhere, so that a board without
/// them computes no padding.
#[cfg(any(target_arch = "x86_64", target_arch = "x86", target_arch = "aarch64"))]
pub const NEURON_CHUNK: usize = 4;
/// Neurons per chunk of a single run's network loop: four `f64` fill one AVX2 register (or
/// two SSE2 ones) on the processors that have vectors; one elsewhere, so that a board without
/// them computes no padding.
#[cfg(not(any(target_arch = "x86_64", target_arch = "x86", target_arch = "aarch64")))]
pub const NEURON_CHUNK: usize = 1;

/// The chunk items of [`kernels::Kernels`] for a type whose network loop takes one neuron
/// at a time (a chunk is the value itself): `f32`, and [`Lanes`] (one neuron of every run).
macro_rules! chunk_of_one {
    () => {
        type Chunk = Self;
        const CHUNK: usize = 1;
        #[inline(always)]
        fn widen(self) -> Self {
            self
        }
        #[inline(always)]
        fn load(values: &[Self]) -> Self {
            values[0]
        }
        #[inline(always)]
        fn store(chunk: Self, values: &mut [Self]) {
            values[0] = chunk;
        }
        #[inline(always)]
        fn add_in_order(self, chunk: Self) -> Self {
            self + chunk
        }
        #[inline(always)]
        fn sum_of(chunk: Self) -> Self {
            chunk
        }
        #[inline(always)]
        fn product_of(chunk: Self) -> Self {
            chunk
        }
    };
}

/// [`Real`] for a scalar float `$t`, one run: constants and lane values cross as `f64`
/// (exactly, or rounded once to `f32`), and `$fma`, `$sqrt` and `$round` are the type's
/// correctly rounded fused multiply-add, square root and rounding.
macro_rules! scalar_real {
    ($t:ty, $fma:path, $sqrt:path, $round:path) => {
        impl Real for $t {
            const LANES: usize = 1;
            #[inline(always)]
            fn splat(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn lane(&self, _i: usize) -> f64 {
                f64::from(*self)
            }
            #[inline(always)]
            fn map_lanes(self, f: impl Fn(f64) -> f64) -> Self {
                f(f64::from(self)) as $t
            }
            #[inline(always)]
            fn mul_add(self, a: Self, b: Self) -> Self {
                $fma(self, a, b)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                if self > other { self } else { other }
            }
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                if self < other { self } else { other }
            }
            #[inline(always)]
            fn clamp(self, lo: Self, hi: Self) -> Self {
                <$t>::clamp(self, lo, hi)
            }
            #[inline(always)]
            fn round(self) -> Self {
                $round(self)
            }
            #[inline(always)]
            fn sign(self) -> Self {
                if self > 0.0 {
                    1.0
                } else if self < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            #[inline(always)]
            fn lt_flag(self, other: Self) -> Self {
                if self < other { 1.0 } else { 0.0 }
            }
            #[inline(always)]
            fn select(flag: Self, a: Self, b: Self) -> Self {
                if flag != 0.0 { a } else { b }
            }
            #[inline(always)]
            fn within_flag(self, limit: f64) -> Self {
                // In f64, where the limit is exact.
                if f64::from(self).abs() <= limit {
                    1.0
                } else {
                    0.0
                }
            }
        }
    };
}

scalar_real!(
    f64,
    crate::scalar::fma,
    crate::scalar::sqrt,
    crate::scalar::round
);

impl kernels::Kernels for f64 {
    const EXP_FLOOR: f64 = crate::scalar::EXP_FLOOR;
    const EXP_SHIFT: f64 = 6_755_399_441_055_744.0;
    // fdlibm's constants.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    #[inline(always)]
    fn exp_reduced(r: Self) -> Self {
        taylor_exp_13(r)
    }
    #[inline(always)]
    fn pow2_of_shifted(t: Self) -> Self {
        const SHIFT_BITS: i64 = 0x4338_0000_0000_0000; // 1.5 * 2^52
        let n = (t.to_bits() as i64).wrapping_sub(SHIFT_BITS);
        f64::from_bits((n.wrapping_add(1023) as u64) << 52)
    }
    #[inline(always)]
    fn zero_below(self, x: Self, floor: f64) -> Self {
        // A product with a flag, not a choice: given the choice, LLVM computes `self` (an
        // exponential) behind a branch for each lane and no longer vectorizes it.
        self * if x < floor { 0.0 } else { 1.0 }
    }

    type Chunk = Lanes<NEURON_CHUNK>;
    const CHUNK: usize = NEURON_CHUNK;
    #[inline(always)]
    fn widen(self) -> Self::Chunk {
        Lanes::splat(self)
    }
    #[inline(always)]
    fn load(values: &[Self]) -> Self::Chunk {
        let mut chunk = Lanes::splat(0.0);
        if let Some(whole) = values.first_chunk::<NEURON_CHUNK>() {
            chunk.0 = *whole;
        }
        chunk
    }
    #[inline(always)]
    fn store(chunk: Self::Chunk, values: &mut [Self]) {
        if let Some(whole) = values.first_chunk_mut::<NEURON_CHUNK>() {
            *whole = chunk.0;
        }
    }
    #[inline(always)]
    fn add_in_order(self, chunk: Self::Chunk) -> Self {
        chunk.0.iter().fold(self, |acc, c| acc + c)
    }
    #[inline(always)]
    fn sum_of(chunk: Self::Chunk) -> Self {
        chunk.0.iter().sum()
    }
    #[inline(always)]
    fn product_of(chunk: Self::Chunk) -> Self {
        chunk.0.iter().product()
    }
    /// Four at a time, two operations a value; a slice's last one to three values into the
    /// first of the four sums. One array of four sums for the whole chunks and the tails
    /// took a fifth fewer instructions than four-lane sums beside a scalar one (21.5 M
    /// against 17.1 M in `paper-coupled`'s process); on AVX2 both still compile at half width.
    #[inline(always)]
    fn abs_total(parts: [&[Self]; 4]) -> f64 {
        let mut sum = [0.0f64; 4];
        for s in parts {
            let (whole, tail) = s.as_chunks::<4>();
            for four in whole {
                for k in 0..4 {
                    sum[k] += four[k].abs();
                }
            }
            for (k, x) in tail.iter().enumerate() {
                sum[k] += x.abs();
            }
        }
        (sum[0] + sum[1]) + (sum[2] + sum[3])
    }
}

/// A controller's number type for one run: `f64` or `f32`, the scalar [`Real`]s. The
/// controllers' own types ([`crate::Sample`], [`crate::Output`], [`crate::Controller`])
/// take it as their parameter, `f64` unless said otherwise.
pub trait Float: Real + PartialOrd + Default + core::fmt::Debug + Send + Sync + 'static {}

impl Float for f64 {}
impl Float for f32 {}

scalar_real!(
    f32,
    crate::scalar::fmaf,
    crate::scalar::sqrtf,
    crate::scalar::roundf
);

impl kernels::Kernels for f32 {
    /// `e^-64 ≈ 1.6e-28`: an activation that small changes no `f32` result, and the floor
    /// leaves ten orders of magnitude above the smallest normal `f32` (1.2e-38) for the
    /// products of an activation, which would otherwise fall to subnormals.
    const EXP_FLOOR: f64 = -64.0;
    const EXP_SHIFT: f64 = 12_582_912.0;
    // fdlibm's `expf` constants (the high part has nine trailing zero bits).
    const LN2_HI: f64 = f32::from_bits(0x3f31_7200) as f64;
    const LN2_LO: f64 = f32::from_bits(0x35bf_be8e) as f64;
    #[inline(always)]
    fn exp_reduced(r: Self) -> Self {
        taylor_exp_7(r)
    }
    #[inline(always)]
    fn pow2_of_shifted(t: Self) -> Self {
        const SHIFT_BITS: i32 = 0x4b40_0000; // 1.5 * 2^23
        let n = (t.to_bits() as i32).wrapping_sub(SHIFT_BITS);
        f32::from_bits((n.wrapping_add(127) as u32) << 23)
    }
    #[inline(always)]
    fn zero_below(self, x: Self, floor: f64) -> Self {
        self * if f64::from(x) < floor { 0.0 } else { 1.0 }
    }

    // A board's single-precision unit has no vectors: one neuron at a time.
    chunk_of_one!();
}

/// `N` independent `f64` values, one per run of a batch, operated on lane by lane.
///
/// ```
/// use supertwist_core::{Lanes, Real};
///
/// let x = Lanes([1.0, -4.0, 0.0, 9.0]);
/// assert_eq!(x.abs().sqrt(), Lanes([1.0, 2.0, 0.0, 3.0]));
/// assert_eq!(x.sign(), Lanes([1.0, -1.0, 0.0, 1.0]));
/// assert_eq!(x.lane(1), -4.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes<const N: usize>(pub [f64; N]);

impl<const N: usize> Default for Lanes<N> {
    /// Every lane 0.
    fn default() -> Self {
        Lanes([0.0; N])
    }
}

impl<const N: usize> Lanes<N> {
    /// The value of lane `i`.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> f64 {
        self.0[i]
    }

    /// Lane `i` of each value, from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Lanes(core::array::from_fn(f))
    }

    // `map` and `zip` index the arrays. Iterating an array by value (`array::IntoIter`)
    // compiled the coupled robot's RK4 partly at half width and through memory: `paper-coupled`
    // took 454 M instructions that way, 391 M indexed.
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = self.0;
        for i in 0..N {
            out[i] = f(out[i]);
        }
        Lanes(out)
    }

    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = self.0;
        for i in 0..N {
            out[i] = f(out[i], other.0[i]);
        }
        Lanes(out)
    }
}

macro_rules! lanewise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> $trait for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                self.zip(other, |a, b| a $op b)
            }
        }
    };
}

lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const N: usize> Real for Lanes<N> {
    const LANES: usize = N;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Lanes([x; N])
    }
    #[inline(always)]
    fn lane(&self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn map_lanes(self, f: impl Fn(f64) -> f64) -> Self {
        self.map(f)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        let mut out = self.0;
        for i in 0..N {
            out[i] = crate::scalar::fma(out[i], a.0[i], b.0[i]);
        }
        Lanes(out)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(<f64 as Real>::sqrt)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.zip(other, <f64 as Real>::max)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        self.zip(other, <f64 as Real>::min)
    }
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        let mut out = self.0;
        for i in 0..N {
            out[i] = f64::clamp(out[i], lo.0[i], hi.0[i]);
        }
        Lanes(out)
    }
    #[inline(always)]
    fn round(self) -> Self {
        self.map(<f64 as Real>::round)
    }
    #[inline(always)]
    fn sign(self) -> Self {
        self.map(<f64 as Real>::sign)
    }
    #[inline(always)]
    fn lt_flag(self, other: Self) -> Self {
        self.zip(other, <f64 as Real>::lt_flag)
    }
    #[inline(always)]
    fn within_flag(self, limit: f64) -> Self {
        self.map(|a| a.within_flag(limit))
    }
    #[inline(always)]
    fn select(flag: Self, a: Self, b: Self) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = if flag.0[i] != 0.0 { a.0[i] } else { b.0[i] };
        }
        Lanes(out)
    }
}

impl<const N: usize> kernels::Kernels for Lanes<N> {
    const EXP_FLOOR: f64 = <f64 as kernels::Kernels>::EXP_FLOOR;
    const EXP_SHIFT: f64 = <f64 as kernels::Kernels>::EXP_SHIFT;
    const LN2_HI: f64 = <f64 as kernels::Kernels>::LN2_HI;
    const LN2_LO: f64 = <f64 as kernels::Kernels>::LN2_LO;
    #[inline(always)]
    fn exp_reduced(r: Self) -> Self {
        taylor_exp_13(r)
    }
    #[inline(always)]
    fn pow2_of_shifted(t: Self) -> Self {
        t.map(<f64 as kernels::Kernels>::pow2_of_shifted)
    }
    #[inline(always)]
    fn zero_below(self, x: Self, floor: f64) -> Self {
        self.zip(x, |a, x| a.zero_below(x, floor))
    }

    chunk_of_one!();
}

/// `1/n!` for `n = 0 … 13`: the Taylor coefficients of `e^r`.
const INVERSE_FACTORIALS: [f64; 14] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `1 + r + r²/2! + … + r^13/13!` (remainder below 1e-17 for `|r| <= ln2/2`) by Estrin's
/// scheme in fused multiply-adds: four dependent steps instead of Horner's 13, so the
/// neurons' exponentials overlap in the pipeline.
#[inline(always)]
fn taylor_exp_13<T: Real>(r: T) -> T {
    const C: [f64; 14] = INVERSE_FACTORIALS;
    let c = T::splat;
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let q = |i: usize| c(C[i + 1]).mul_add(r, c(C[i]));
    let s0 = q(2).mul_add(r2, q(0));
    let s1 = q(6).mul_add(r2, q(4));
    let s2 = q(10).mul_add(r2, q(8));
    let s3 = q(12);
    s3.mul_add(r4, s2).mul_add(r8, s1.mul_add(r4, s0))
}

/// `1 + r + … + r^7/7!` (remainder below 1e-8 for `|r| <= ln2/2`, under `f32`'s half ulp
/// 6e-8), by Estrin's scheme: three dependent steps.
#[inline(always)]
fn taylor_exp_7<T: Real>(r: T) -> T {
    const C: &[f64] = INVERSE_FACTORIALS.split_at(8).0;
    let c = T::splat;
    let r2 = r * r;
    let r4 = r2 * r2;
    let q = |i: usize| c(C[i + 1]).mul_add(r, c(C[i]));
    let s0 = q(2).mul_add(r2, q(0));
    let s1 = q(6).mul_add(r2, q(4));
    s1.mul_add(r4, s0)
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::kernels::Kernels;
    use super::*;

    #[test]
    fn every_operation_is_the_scalar_one_lane_by_lane() {
        let xs = [0.3, -0.0, -7.25, 2.5, -2.5, f64::NAN, 1e300, -1e-310];
        let ys = [-0.3, 0.0, 4.0, 2.5, 1.0, 1.0, f64::NAN, 3.0];
        let x = Lanes(xs);
        let y = Lanes(ys);
        let same = |have: Lanes<8>, want: &dyn Fn(f64, f64) -> f64| {
            for i in 0..8 {
                let (h, w) = (have.lane(i), want(xs[i], ys[i]));
                assert!(
                    h.to_bits() == w.to_bits() || (w.is_nan() && h.is_nan()),
                    "lane {i}: {h} vs {w}"
                );
            }
        };
        // `max` and `min` agree with `f64::max` and `min` where `other` is not NaN, up to
        // the sign of a zero (which `f64::max` leaves open).
        let same_value = |have: Lanes<8>, want: &dyn Fn(f64, f64) -> f64| {
            for i in 0..8 {
                let (h, w) = (have.lane(i), want(xs[i], ys[i]));
                let nan_other = ys[i].is_nan() && h.is_nan();
                assert!(
                    h == w || (w.is_nan() && h.is_nan()) || nan_other,
                    "lane {i}: {h} vs {w}"
                );
            }
        };
        same(x + y, &|a, b| a + b);
        same(x - y, &|a, b| a - b);
        same(x * y, &|a, b| a * b);
        same(x / y, &|a, b| a / b);
        same(-x, &|a, _| -a);
        same(x.abs().sqrt(), &|a, _| a.abs().sqrt());
        same_value(x.max(y), &|a, b| a.max(b));
        same_value(x.min(y), &|a, b| a.min(b));
        same(x.round(), &|a, _| a.round());
        same(x.sign(), &|a, _| crate::scalar::sign(a));
        same(x.lt_flag(y), &|a, b| if a < b { 1.0 } else { 0.0 });
        same(x.within_flag(1e6), &|a, _| {
            if a.abs() <= 1e6 { 1.0 } else { 0.0 }
        });
        same(x.zero_below(y, 0.5), &|a, b| Kernels::zero_below(a, b, 0.5));
        // For a finite value: the value, or +-0 below the floor.
        for (a, b) in xs.iter().zip(ys).filter(|(a, _)| a.is_finite()) {
            let z = Kernels::zero_below(*a, b, 0.5);
            assert!(if b < 0.5 {
                z == 0.0
            } else {
                z.to_bits() == a.to_bits()
            });
        }
        let lo = Lanes::splat(-1.0);
        let hi = Lanes::splat(1.0);
        same(x.clamp(lo, hi), &|a, _| a.clamp(-1.0, 1.0));
        assert_eq!(
            Lanes::<2>::pow2_of_shifted(Lanes([
                6_755_399_441_055_744.0 - 3.0,
                6_755_399_441_055_744.0
            ])),
            Lanes([0.125, 1.0])
        );
    }
}
