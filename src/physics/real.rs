//! The arithmetic the contact laws' formulas are written in, so that one
//! formula serves one contact (`f64`) and several at once in vector lanes (the
//! force pass's, see `sim::force`): every operation is IEEE's, correctly rounded
//! lane by lane, so a formula gives the same bits whichever type runs it.
//!
//! Multiplication and addition commute exactly in IEEE arithmetic (they do not
//! associate), so a formula may write `x * c` for the paper's `c x`.

use crate::Vec2;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real number, or several side by side.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Mul<f64, Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Where a comparison held.
    type Mask: Copy;
    fn splat(a: f64) -> Self;
    fn sqrt(self) -> Self;
    /// `self < o`, false where either is NaN.
    fn lt(self, o: Self) -> Self::Mask;
    /// `a` where `mask` holds, else `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether `mask` holds anywhere.
    fn any(mask: Self::Mask) -> bool;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(a: f64) -> f64 {
        a
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn lt(self, o: f64) -> bool {
        self < o
    }
    #[inline(always)]
    fn select(mask: bool, a: f64, b: f64) -> f64 {
        if mask { a } else { b }
    }
    #[inline(always)]
    fn any(mask: bool) -> bool {
        mask
    }
}

/// A vector in the plane over a [`Real`]: `Vec2`'s arithmetic, rounded as it rounds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V2<T> {
    pub x: T,
    pub y: T,
}

impl<T: Real> V2<T> {
    #[inline(always)]
    pub fn new(x: T, y: T) -> V2<T> {
        V2 { x, y }
    }
    #[inline(always)]
    pub fn splat(v: Vec2) -> V2<T> {
        V2::new(T::splat(v.x), T::splat(v.y))
    }
    /// `a` where `mask` holds, else `b`.
    #[inline(always)]
    pub fn select(mask: T::Mask, a: V2<T>, b: V2<T>) -> V2<T> {
        V2::new(T::select(mask, a.x, b.x), T::select(mask, a.y, b.y))
    }
    /// x x' + y y', as `Vec2::dot`.
    #[inline(always)]
    pub fn dot(self, o: V2<T>) -> T {
        self.x * o.x + self.y * o.y
    }
    /// The vector turned a quarter to the left, (-y, x).
    #[inline(always)]
    pub fn perp(self) -> V2<T> {
        V2::new(-self.y, self.x)
    }
}

impl<T: Real> Add for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn add(self, o: V2<T>) -> V2<T> {
        V2::new(self.x + o.x, self.y + o.y)
    }
}

impl<T: Real> Sub for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn sub(self, o: V2<T>) -> V2<T> {
        V2::new(self.x - o.x, self.y - o.y)
    }
}

/// Each component times a scalar.
impl<T: Real> Mul<T> for V2<T> {
    type Output = V2<T>;
    #[inline(always)]
    fn mul(self, s: T) -> V2<T> {
        V2::new(self.x * s, self.y * s)
    }
}

impl From<Vec2> for V2<f64> {
    #[inline(always)]
    fn from(v: Vec2) -> V2<f64> {
        V2::new(v.x, v.y)
    }
}

impl From<V2<f64>> for Vec2 {
    #[inline(always)]
    fn from(v: V2<f64>) -> Vec2 {
        Vec2::new(v.x, v.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `V2<f64>` rounds as nalgebra's `Vec2` does, which the energy ledger and
    /// the engines' comparisons were written against.
    #[test]
    fn v2_rounds_as_vec2() {
        let (a, b, s) = (Vec2::new(0.1, 0.7), Vec2::new(-0.3, 1.0 / 3.0), 0.37);
        let (p, q) = (V2::from(a), V2::from(b));
        assert_eq!(p.dot(q).to_bits(), a.dot(&b).to_bits());
        assert_eq!(Vec2::from(p * s), s * a);
        assert_eq!(Vec2::from(p + q - p * s), a + b - s * a);
        assert_eq!(Vec2::from(p.perp()), Vec2::new(-a.y, a.x));
        assert_eq!(f64::select(1.0.lt(f64::NAN), 1.0, 2.0), 2.0);
    }
}
