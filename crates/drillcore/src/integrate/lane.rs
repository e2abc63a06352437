//! Lane types: the number type the step arithmetic and a right-hand side are written in, so one
//! code serves one case (`f64`) and `W` cases side by side ([`Lanes<W>`], one case per SIMD lane).
//!
//! Every arithmetic operation of [`Lanes<W>`] is the `f64` operation applied lane by lane, in
//! the same order, with no fused multiply–add and no reduction across lanes; the compiler turns
//! the lane loops into vector instructions where the calling function enables them (the
//! ensemble's kernels are compiled for AVX2 and AVX-512 and chosen at run time). The elementary
//! functions [`Lane::sin_cos`] and [`Lane::exp`] are `libm`'s at `f64` and the vector functions
//! of the `wide` crate in lanes, four lanes at a time: so a case's result does not depend on its
//! neighbours or on the lane width, and differs from the scalar engine's by what the two
//! function families' round-off grows to (docs/performance.md measures it). [`Lane::map`] applies
//! a scalar function per lane (bit for bit the `f64` result).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

use wide::f64x4;

/// A number type of the lane-generic code: `f64` or [`Lanes<W>`].
pub trait Lane:
    Copy
    + Debug
    + PartialEq
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// A per-lane truth value (`bool` for `f64`).
    type Mask: Copy;

    /// `x` in every lane.
    fn splat(x: f64) -> Self;

    /// Square root per lane (IEEE, correctly rounded).
    fn sqrt(self) -> Self;

    /// |x| per lane.
    fn abs(self) -> Self;

    /// `f64::max` per lane (a NaN operand gives the other one).
    fn max(self, other: Self) -> Self;

    /// The magnitude of `self` with the sign of `sign`, per lane.
    fn copysign(self, sign: Self) -> Self;

    /// (sin x, cos x): `libm::sincos` at `f64`; in [`Lanes<W>`] the vector functions of the
    /// `wide` crate, four lanes at a time (within 1 ulp of `libm` for |x| < 1e4, tested).
    fn sin_cos(self) -> (Self, Self);

    /// e^x: `f64::exp` at `f64`; in [`Lanes<W>`] `wide`'s vector exp (within 1 ulp, tested).
    fn exp(self) -> Self;

    /// The scalar function `f` applied per lane.
    fn map(self, f: impl Fn(f64) -> f64) -> Self;

    /// `self > other` per lane.
    fn gt(self, other: Self) -> Self::Mask;

    /// `self >= other` per lane.
    fn ge(self, other: Self) -> Self::Mask;

    /// Per lane: `then` where `mask`, else `otherwise`.
    fn select(mask: Self::Mask, then: Self, otherwise: Self) -> Self;

    /// Per lane: `then` where `mask`, else the scalar `f` of `self` (evaluated only there).
    fn select_else(self, mask: Self::Mask, then: Self, f: impl Fn(f64) -> f64) -> Self;

    /// Whether `mask` holds in any lane (lets `f64` code skip work a branch would skip).
    fn any(mask: Self::Mask) -> bool;

    /// Whether `mask` holds in every lane.
    fn all(mask: Self::Mask) -> bool;
}

impl Lane for f64 {
    type Mask = bool;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn ge(self, other: Self) -> bool {
        self >= other
    }
    #[inline(always)]
    fn select(mask: bool, then: Self, otherwise: Self) -> Self {
        if mask {
            then
        } else {
            otherwise
        }
    }
    #[inline(always)]
    fn select_else(self, mask: bool, then: Self, f: impl Fn(f64) -> f64) -> Self {
        if mask {
            then
        } else {
            f(self)
        }
    }
    #[inline(always)]
    fn any(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn all(mask: bool) -> bool {
        mask
    }
}

/// `W` values of `f64`, one per lane (one case per lane in the ensemble engine).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<const W: usize>(pub [f64; W]);

impl<const W: usize> Lanes<W> {
    /// Lane `i`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> f64 {
        self.0[i]
    }

    /// Sets lane `i` to `x`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, x: f64) {
        self.0[i] = x;
    }

    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(std::array::from_fn(|i| f(self.0[i], other.0[i])))
    }

    /// `f` on every group of four lanes as a `wide::f64x4` (`W` is a multiple of 4).
    #[inline(always)]
    fn by_four<const K: usize>(self, f: impl Fn(f64x4) -> [f64x4; K]) -> [Self; K] {
        const { assert!(W.is_multiple_of(4), "lane counts are multiples of 4") };
        let mut out = [Self([0.0; W]); K];
        for g in (0..W).step_by(4) {
            let x = f64x4::new([self.0[g], self.0[g + 1], self.0[g + 2], self.0[g + 3]]);
            for (o, r) in out.iter_mut().zip(f(x)) {
                o.0[g..g + 4].copy_from_slice(&r.to_array());
            }
        }
        out
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const W: usize> $trait for Lanes<W> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                self.zip(other, |a, b| a $op b)
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const W: usize> Neg for Lanes<W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const W: usize> AddAssign for Lanes<W> {
    #[inline(always)]
    fn add_assign(&mut self, other: Self) {
        *self = *self + other;
    }
}

impl<const W: usize> Lane for Lanes<W> {
    type Mask = [bool; W];

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self([x; W])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.zip(other, f64::max)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        self.zip(sign, f64::copysign)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let [s, c] = self.by_four(|x| {
            let (s, c) = x.sin_cos();
            [s, c]
        });
        (s, c)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        let [e] = self.by_four(|x| [x.exp()]);
        e
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(std::array::from_fn(|i| f(self.0[i])))
    }
    #[inline(always)]
    fn gt(self, other: Self) -> [bool; W] {
        std::array::from_fn(|i| self.0[i] > other.0[i])
    }
    #[inline(always)]
    fn ge(self, other: Self) -> [bool; W] {
        std::array::from_fn(|i| self.0[i] >= other.0[i])
    }
    #[inline(always)]
    fn select(mask: [bool; W], then: Self, otherwise: Self) -> Self {
        Self(std::array::from_fn(|i| {
            if mask[i] {
                then.0[i]
            } else {
                otherwise.0[i]
            }
        }))
    }
    #[inline(always)]
    fn select_else(self, mask: [bool; W], then: Self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = then;
        for i in (0..W).filter(|&i| !mask[i]) {
            out.0[i] = f(self.0[i]);
        }
        out
    }
    #[inline(always)]
    fn any(mask: [bool; W]) -> bool {
        mask.iter().any(|&m| m)
    }
    #[inline(always)]
    fn all(mask: [bool; W]) -> bool {
        mask.iter().all(|&m| m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between `got` and `want`.
    fn ulps(got: f64, want: f64) -> f64 {
        let ulp = f64::from_bits(want.abs().to_bits() + 1) - want.abs();
        (got - want).abs() / ulp.max(f64::MIN_POSITIVE)
    }

    /// The vector sin/cos and exp against `libm`: at most 1 ulp apart on the arguments the
    /// model meets (bit angles up to 10⁴ rad, tanh arguments up to ±40; sin and cos near their
    /// zeros against the ulp of 1). (`wide`'s ln is not used: its ln 2 constant has 11 digits,
    /// a relative error up to 8e-14.)
    #[test]
    fn vector_functions_are_within_one_ulp_of_libm() {
        let (mut worst_sin, mut worst_cos, mut worst_exp) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..250_000 {
            let x = -1e4 + 2e4 * f64::from(k) / 250_000.0 + 1e-3 * f64::from(k % 7);
            let (s, c) = Lanes::<4>::splat(x).sin_cos();
            let (ws, wc) = libm::sincos(x);
            // Relative to the magnitude 1 of the functions near their zeros.
            worst_sin = worst_sin.max(ulps(s.get(0), ws).min(ulps(s.get(0) + 1.0, ws + 1.0)));
            worst_cos = worst_cos.max(ulps(c.get(0), wc).min(ulps(c.get(0) + 1.0, wc + 1.0)));
            let e = -80.0 + 160.0 * f64::from(k) / 250_000.0;
            worst_exp = worst_exp.max(ulps(Lanes::<4>::splat(e).exp().get(3), e.exp()));
        }
        assert!(
            worst_sin <= 1.0 && worst_cos <= 1.0,
            "{worst_sin} {worst_cos}"
        );
        assert!(worst_exp <= 1.0, "{worst_exp}");
        // Lanes are independent: a lane's value does not depend on the others.
        let (s, _) = Lanes([0.5, 1e3, -7.0, 2.0, 0.5, 3.0, 1e-9, 9e3]).sin_cos();
        assert_eq!(s.get(0).to_bits(), s.get(4).to_bits());
    }

    /// Lane `i` of every operation is the `f64` operation on lane `i`, bit for bit.
    #[test]
    fn lanes_are_the_scalar_operations() {
        let a = Lanes([1.5, -0.0, f64::NAN, 3e-310, 1e300, -7.25, 2.0, 0.1]);
        let b = Lanes([0.3, 2.0, 1.0, -1e-300, 1e10, f64::INFINITY, -2.0, 0.1]);
        let same = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
        for i in 0..8 {
            let (x, y) = (a.get(i), b.get(i));
            assert!(same((a + b).get(i), x + y));
            assert!(same((a - b).get(i), x - y));
            assert!(same((a * b).get(i), x * y));
            assert!(same((a / b).get(i), x / y));
            assert!(same((-a).get(i), -x));
            assert!(same(a.abs().get(i), x.abs()));
            assert!(same(a.max(b).get(i), x.max(y)));
            assert!(same(a.sqrt().get(i), x.sqrt()));
            assert!(same(a.map(f64::exp).get(i), x.exp()));
            assert_eq!(a.gt(b)[i], x > y);
            assert_eq!(a.ge(b)[i], x >= y);
            let s = Lanes::select(a.gt(b), a, b).get(i);
            assert!(same(s, if x > y { x } else { y }));
            let s = a.select_else(a.gt(b), b, f64::exp).get(i);
            assert!(same(s, if x > y { y } else { x.exp() }));
        }
        assert!(Lanes::<8>::any(a.gt(b)));
        for i in 0..8 {
            assert!(same(a.copysign(b).get(i), a.get(i).copysign(b.get(i))));
        }
        assert!(!Lanes::<8>::any(
            Lanes::<8>::splat(0.0).gt(Lanes::splat(1.0))
        ));
    }
}
