//! Sine and cosine of an `f32` in single precision only: a Cody-Waite
//! reduction by `pi/2` and the minimax polynomials of Cephes' `sinf` /
//! `cosf` on `[-pi/4, pi/4]`.
//!
//! libm's `sincosf` evaluates its kernels in `f64`, which a Cortex-M4F
//! (single-precision FPU) runs as double-precision soft-float calls: about
//! 2,000 instructions per call against about 60 here. The result is within
//! 2 ulp of 1 (absolute error <= 2.4e-7) of the exact value for
//! `|x| <= REDUCTION_LIMIT` (`sincos/tests.rs` checks it against `f64`);
//! beyond that, and for NaN and infinities, `RealField::sin_cos` (libm in
//! `no_std` builds) is used.

/// Largest `|x|` reduced here: `k pi/2` with `|k| <= 2^13` keeps the three
/// products `k * PIO2_i` exact enough (the first exactly).
pub const REDUCTION_LIMIT: f32 = 8192.0;

/// `pi/2` in three parts: `PIO2_1` has 8 significant bits (so `k PIO2_1`
/// is exact for `|k| < 2^16`), `PIO2_1 + PIO2_2 + PIO2_3 = pi/2` to about
/// 2^-49.
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837513e-4;
const PIO2_3: f32 = 7.54979e-8;

/// `(sin x, cos x)` (module docs).
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    // NaN fails the comparison too.
    if x.is_nan() || x.abs() > REDUCTION_LIMIT {
        return nalgebra::ComplexField::sin_cos(x);
    }
    let y = x * core::f32::consts::FRAC_2_PI;
    // Round to nearest (|y| < 2^13: the conversion cannot saturate).
    let k = if y >= 0.0 { y + 0.5 } else { y - 0.5 } as i32;
    let kf = k as f32;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let z = r * r;
    let s = r + r * z * (-1.6666655e-1 + z * (8.332161e-3 + z * -1.9515296e-4));
    let c = 1.0 - 0.5 * z + z * z * (4.1666646e-2 + z * (-1.3887316e-3 + z * 2.4433157e-5));
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests;
