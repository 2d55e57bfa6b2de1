//! The float trait every model is generic over.
//!
//! [`Real`] is nalgebra's [`RealField`] (so the same type works in fixed-size
//! matrices) plus exact conversion from `f64` literals. Transcendental
//! functions (`sqrt`, `exp`, `tanh`, `powf`, ...) come from `RealField` and go
//! through `libm` in `no_std` builds.

use nalgebra::RealField;

pub mod sincos;

/// A real scalar: `f32` or `f64`.
pub trait Real: RealField + Copy + Default {
    /// Converts an `f64` constant (rounding to nearest for `f32`).
    fn of(x: f64) -> Self;
    /// Widens to `f64` (exact for both implementations).
    fn to_f64(self) -> f64;
    /// True for NaN (`RealField` offers `is_finite` but not this).
    fn is_nan(self) -> bool;
    /// `(sin x, cos x)` computed in the type's own precision: `RealField`'s
    /// `sin_cos` for `f64`, [`sincos::sin_cos`] for `f32` (no `f64`
    /// arithmetic, so no soft-float on a single-precision FPU).
    fn sin_cos_own(self) -> (Self, Self);
}

impl Real for f64 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
    #[inline(always)]
    fn sin_cos_own(self) -> (Self, Self) {
        nalgebra::ComplexField::sin_cos(self)
    }
}

impl Real for f32 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f32::is_nan(self)
    }
    #[inline(always)]
    fn sin_cos_own(self) -> (Self, Self) {
        sincos::sin_cos(self)
    }
}

/// Clamps `x` to `[lo, hi]` without the pitfalls of `f64::clamp`: a NaN `x`
/// gives `nan_to` (callers choose the safe value), and it never panics (if
/// `lo > hi` the result is `lo`). Bounds must be finite for the result to be.
#[inline]
pub fn clamp_or<T: Real>(x: T, lo: T, hi: T, nan_to: T) -> T {
    if x.is_nan() {
        nan_to
    } else if x > hi {
        if lo > hi {
            lo
        } else {
            hi
        }
    } else if x < lo {
        lo
    } else {
        x
    }
}

/// Sign of `x` as -1, 0 or +1 (0 for 0 and for NaN), unlike `signum`, which
/// gives +-1 at +-0.
#[inline]
pub fn sign<T: Real>(x: T) -> T {
    if x > T::zero() {
        T::one()
    } else if x < T::zero() {
        -T::one()
    } else {
        T::zero()
    }
}

/// Indexed access without a panic path, for the fixed-size loops of the
/// numerical code (`clippy::indexing_slicing` is denied in this crate).
///
/// Every caller indexes inside the bounds by construction (`0..N` loops over
/// `[T; N]`, `SVector<T, N>`, `SMatrix<T, N, N>`), so the fallbacks never act:
/// [`At::at`] gives `Default` (0, `false`) and [`At::put`] ignores an
/// out-of-range index instead of panicking. With constant `N` the compiler
/// removes the check exactly as it removes the one of `[]`.
pub(crate) trait At<I> {
    /// The element type.
    type Item;
    /// The element at `i`, or `Item::default()` if `i` is out of range.
    fn at(&self, i: I) -> Self::Item;
    /// Stores `v` at `i`; does nothing if `i` is out of range.
    fn put(&mut self, i: I, v: Self::Item);
}

impl<E: Copy + Default> At<usize> for [E] {
    type Item = E;
    #[inline(always)]
    fn at(&self, i: usize) -> E {
        self.get(i).copied().unwrap_or_default()
    }
    #[inline(always)]
    fn put(&mut self, i: usize, v: E) {
        if let Some(slot) = self.get_mut(i) {
            *slot = v;
        }
    }
}

impl<E: nalgebra::Scalar + Copy + Default, const R: usize, const C: usize> At<usize>
    for nalgebra::SMatrix<E, R, C>
{
    type Item = E;
    #[inline(always)]
    fn at(&self, i: usize) -> E {
        self.get(i).copied().unwrap_or_default()
    }
    #[inline(always)]
    fn put(&mut self, i: usize, v: E) {
        if let Some(slot) = self.get_mut(i) {
            *slot = v;
        }
    }
}

impl<E: nalgebra::Scalar + Copy + Default, const R: usize, const C: usize> At<(usize, usize)>
    for nalgebra::SMatrix<E, R, C>
{
    type Item = E;
    #[inline(always)]
    fn at(&self, ij: (usize, usize)) -> E {
        self.get(ij).copied().unwrap_or_default()
    }
    #[inline(always)]
    fn put(&mut self, ij: (usize, usize), v: E) {
        if let Some(slot) = self.get_mut(ij) {
            *slot = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_or_handles_nan_and_inverted_bounds() {
        assert_eq!(clamp_or(f64::NAN, -1.0, 1.0, 0.25), 0.25);
        assert_eq!(clamp_or(2.0, -1.0, 1.0, 0.0), 1.0);
        assert_eq!(clamp_or(-2.0, -1.0, 1.0, 0.0), -1.0);
        assert_eq!(clamp_or(0.5, -1.0, 1.0, 0.0), 0.5);
        assert_eq!(clamp_or(5.0, 1.0, -1.0, 0.0), 1.0);
        assert_eq!(clamp_or(f64::INFINITY, -1.0, 1.0, 0.0), 1.0);
    }

    #[test]
    fn sign_is_zero_at_zero_and_nan() {
        assert_eq!(sign(0.0f32), 0.0);
        assert_eq!(sign(-0.0f64), 0.0);
        assert_eq!(sign(f64::NAN), 0.0);
        assert_eq!(sign(-3.0f64), -1.0);
        assert_eq!(sign(3.0f32), 1.0);
    }

    #[test]
    fn conversions_round_trip() {
        assert_eq!(f32::of(0.1).to_f64(), 0.1f32 as f64);
        assert_eq!(f64::of(0.1), 0.1);
    }
}
