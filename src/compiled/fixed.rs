//! Fixed point for the FPGA decision core, and the error analysis that bounds it.
//!
//! `Q<N>` is unsigned fixed point with N fraction bits in a `u64` (value = raw / 2^N,
//! N <= 60): node values lie in [0, 1] (a sum of probabilities of disjoint events), so one
//! integer bit holds them and the rounding excess; adjoints reach about 7 on the case study
//! (`compile::range` bounds them exactly), so the u64 keeps 4 integer bits. Addition is exact
//! (no rounding, saturating only beyond what the range analysis allows). Multiplication
//! and division round to nearest, ties
//! up: `(a * b + 2^(N-1)) >> N` and `((a << N) + b / 2) / b`, in u128. A constant is the
//! nearest representable value. So every rounding costs at most 2^-(N+1).
//!
//! `Tracked<N>` runs the same code (`Mission::step`, hence `forward`, `backward`, the
//! normalisation) on pairs (value, error bound): the value in f64 and a bound on how far
//! `Q<N>` can be from it after the same operations. Add: errors add; multiply:
//! |a|e_b + |b|e_a + e_a e_b + 2^-(N+1); divide: (|a| e_b + |b| e_a) / (|b| (|b| - e_b)) +
//! 2^-(N+1) (infinite when |b| <= e_b). Because the bound follows the very operations the
//! fixed-point core executes, in order, it is a worst-case bound for those inputs (the f64
//! value's own rounding, about 1e-16 relative, is added to every bound as slack).

use super::{Num, Real};

/// Unsigned Q1.N fixed point in a u64 (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(transparent)]
pub struct Q<const N: u32>(pub u64);

impl<const N: u32> Q<N> {
    /// Half a unit in the last place, as a raw value: the rounding constant.
    const HALF: u64 = if N == 0 { 0 } else { 1 << (N - 1) };

    /// The largest error one rounding can make: 2^-(N+1).
    pub fn half_ulp() -> f64 {
        libm::ldexp(1.0, -(N as i32) - 1)
    }
}

impl<const N: u32> Num for Q<N> {
    fn zero() -> Self {
        Q(0)
    }
    fn one() -> Self {
        Q(1 << N)
    }
    fn add(self, other: Self) -> Self {
        Q(self.0.saturating_add(other.0))
    }
    fn mul(self, other: Self) -> Self {
        let p = (self.0 as u128 * other.0 as u128 + Self::HALF as u128) >> N;
        Q(u64::try_from(p).unwrap_or(u64::MAX))
    }
}

impl<const N: u32> Real for Q<N> {
    /// 0x100 + N: unsigned Q1.N in a u64.
    const FORMAT: u32 = 0x100 + N;
    fn div(self, other: Self) -> Self {
        if other.0 == 0 {
            return Q(u64::MAX);
        }
        let q = (((self.0 as u128) << N) + (other.0 as u128 >> 1)) / other.0 as u128;
        Q(u64::try_from(q).unwrap_or(u64::MAX))
    }
    fn ln(self) -> f64 {
        libm::log(self.to_f64())
    }
    fn from_f64(x: f64) -> Self {
        if x.is_nan() || x <= 0.0 {
            return Q(0);
        }
        let r = libm::round(libm::ldexp(x, N as i32));
        Q(if r >= u64::MAX as f64 { u64::MAX } else { r as u64 })
    }
    fn to_f64(self) -> f64 {
        libm::ldexp(self.0 as f64, -(N as i32))
    }
    fn is_finite(self) -> bool {
        true
    }
}

/// A value with a bound on the fixed-point error `Q<N>` makes computing it (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct Tracked<const N: u32> {
    /// The value (f64).
    pub x: f64,
    /// |Q<N> result - x| is at most this.
    pub e: f64,
}

// SAFETY: two f64s in `repr(C)`: no padding, every bit pattern valid, zero is all zeros
// (the derive cannot see through the const parameter).
#[allow(unsafe_code)]
unsafe impl<const N: u32> bytemuck::Zeroable for Tracked<N> {}
#[allow(unsafe_code)]
unsafe impl<const N: u32> bytemuck::Pod for Tracked<N> {}

/// A product of bounds where 0 times infinity is 0: a term |a| e_b with a exactly 0 and
/// e_a = 0 contributes nothing however unbounded b is.
fn m(p: f64, q: f64) -> f64 {
    if p == 0.0 || q == 0.0 { 0.0 } else { p * q }
}

/// Relative slack for the f64 value's own rounding.
const F64_SLACK: f64 = 4.0 * f64::EPSILON;

impl<const N: u32> Tracked<N> {
    fn round(x: f64, e: f64) -> Self {
        Tracked { x, e: e + Q::<N>::half_ulp() + F64_SLACK * libm::fabs(x) }
    }
}

impl<const N: u32> PartialOrd for Tracked<N> {
    fn partial_cmp(&self, other: &Self) -> Option<core::cmp::Ordering> {
        self.x.partial_cmp(&other.x)
    }
}

impl<const N: u32> Num for Tracked<N> {
    fn zero() -> Self {
        Tracked { x: 0.0, e: 0.0 }
    }
    fn one() -> Self {
        Tracked { x: 1.0, e: 0.0 }
    }
    fn add(self, o: Self) -> Self {
        let x = self.x + o.x;
        Tracked { x, e: self.e + o.e + F64_SLACK * libm::fabs(x) }
    }
    fn mul(self, o: Self) -> Self {
        // Products with an exact 0 or 1 (indicators, constants) round nothing.
        let exact = (self.e == 0.0 && (self.x == 0.0 || self.x == 1.0)) || (o.e == 0.0 && (o.x == 0.0 || o.x == 1.0));
        let e = m(libm::fabs(self.x), o.e) + m(libm::fabs(o.x), self.e) + m(self.e, o.e);
        if exact { Tracked { x: self.x * o.x, e } } else { Self::round(self.x * o.x, e) }
    }
}

impl<const N: u32> Real for Tracked<N> {
    /// 0x200 + N: the analysis of Q1.N (host tables only).
    const FORMAT: u32 = 0x200 + N;
    fn div(self, o: Self) -> Self {
        let b = libm::fabs(o.x);
        if b <= o.e {
            return Tracked { x: self.x / o.x, e: f64::INFINITY };
        }
        let e = (m(libm::fabs(self.x), o.e) + m(b, self.e)) / (b * (b - o.e));
        Self::round(self.x / o.x, e)
    }
    fn ln(self) -> f64 {
        libm::log(self.x)
    }
    fn from_f64(x: f64) -> Self {
        // The constant's own rounding, exactly.
        let q = Q::<N>::from_f64(x).to_f64();
        Tracked { x, e: libm::fabs(q - x) }
    }
    fn to_f64(self) -> f64 {
        self.x
    }
    fn is_finite(self) -> bool {
        self.x.is_finite()
    }
    fn at_most_one(self) -> Self {
        // The exact value is a probability, so the clamp keeps the error bound.
        Tracked { x: self.x.min(1.0), e: self.e }
    }
}

/// Something to run at a fraction width chosen at run time (`Q<N>` needs it at compile time).
pub trait AtFracBits {
    /// What it returns.
    type Out;
    /// Runs in Q1.N.
    fn run<const N: u32>(self) -> Self::Out;
}

/// The widths the generators support: 8 to 30 fraction bits, so a value in [0, 4) is one
/// 32-bit word in the vectors and the hardware.
pub const FRAC_BITS: core::ops::RangeInclusive<u32> = 8..=30;

/// Runs `f` in Q1.`frac_bits`; `None` outside `FRAC_BITS`.
pub fn at_frac_bits<F: AtFracBits>(frac_bits: u32, f: F) -> Option<F::Out> {
    macro_rules! dispatch {
        ($($n:literal)*) => {
            match frac_bits {
                $($n => Some(f.run::<$n>()),)*
                _ => None,
            }
        };
    }
    dispatch!(8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30)
}
