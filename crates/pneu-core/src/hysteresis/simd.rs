//! The PI sum's per-sample step and the deadzone sum for `f64` on x86-64,
//! written two lanes at a time (SSE2 through `wide`'s `f64x2`): the play
//! updates of SOFT eq. 5a, the output sum of eq. 6 and the deadzone
//! sum of eq. 8, with the same operations in the same order as the generic
//! code in `play.rs` and `deadzone.rs`, so the results are the same bit for
//! bit (property tests there compare the two).
//!
//! Both sums keep two partial sums, started from their first terms
//! (`play::pairwise_sum`): one add less on each sum's chain than starting
//! from zero, and the same bits except that a sum whose terms are all
//! `-0.0` is `-0.0` rather than `+0.0` (a deadzone sum of two or more
//! operators never has only `-0.0` terms, its clamps give `+0.0`; a PI sum
//! only from initial play states of `-0.0` and an input of `-0.0`). The
//! deadzone sum is written here because the array-based generic sum would
//! otherwise be left to a slower vectorisation.
//!
//! Why not leave it to the compiler: for `N = 10` LLVM's vectoriser pairs
//! the generic loop's play states as (1, 2), (3, 4), ... to share them with
//! the Abel sum's differences `p_i - p_{i+1}`, with unaligned loads, lane
//! shuffles and one 16-byte load that spans two stores of the previous
//! sample (which the store buffer cannot forward). Here the states are
//! loaded, updated and stored as aligned pairs (0, 1), (2, 3), ..., and the
//! shifted pairs of the differences are built in registers, which takes
//! about a quarter fewer instructions per sample for the MPI forward +
//! inverse with 10 + 10 operators (`./scripts/instr_counts.sh mpi`;
//! BENCHMARKS.md has the current counts and times).
//!
//! Lanes: lane 0 of the accumulator is the generic code's `even` partial
//! sum (terms 0, 2, 4, ...), lane 1 its `odd` one; `wide`'s `fast_max` /
//! `fast_min` are `maxpd` / `minpd`, which return the second operand unless
//! the first is strictly greater / smaller, as `fmax` / `fmin` do (the
//! inputs are finite: the callers check).

use super::{fmax, fmin};
use core::any::Any;
use wide::f64x2;

/// The play step and output sum of [`super::play::Pi`] when `T` is `f64`
/// (otherwise `None`, and the caller runs its generic loop): moves the play
/// states `p` (thresholds `r`) to the finite input `x` and returns
/// `sum_i wo_i p_i` (`direct`) or the Abel form
/// `sum_{i<N-1} wo_i (p_i - p_{i+1}) + wo_{N-1} p_{N-1}`.
#[inline(always)]
pub(crate) fn play_step<T: Any + Copy, const N: usize>(
    p: &mut [T; N],
    r: &[T; N],
    wo: &[T; N],
    direct: bool,
    x: T,
) -> Option<T> {
    let p = (p as &mut dyn Any).downcast_mut::<[f64; N]>()?;
    let y = step_f64(p, f64s(r)?, f64s(wo)?, direct, to_f64(x)?);
    from_f64(y)
}

/// `a` as `f64`s when `T` is `f64` (resolved at compile time).
#[inline(always)]
fn f64s<T: Any, const N: usize>(a: &[T; N]) -> Option<&[f64; N]> {
    (a as &dyn Any).downcast_ref::<[f64; N]>()
}

/// `x` as an `f64` when `T` is `f64`.
#[inline(always)]
fn to_f64<T: Any + Copy>(x: T) -> Option<f64> {
    (&x as &dyn Any).downcast_ref::<f64>().copied()
}

/// `y` as a `T` when `T` is `f64`.
#[inline(always)]
fn from_f64<T: Any + Copy>(y: f64) -> Option<T> {
    (&y as &dyn Any).downcast_ref::<T>().copied()
}

/// Element `i` of `a` (in range by the callers' loop bounds; the check
/// folds away).
#[inline(always)]
fn at<const N: usize>(a: &[f64; N], i: usize) -> f64 {
    a.get(i).copied().unwrap_or_default()
}

/// Elements `i` and `i + 1` of `a` as a vector.
#[inline(always)]
fn pair<const N: usize>(a: &[f64; N], i: usize) -> f64x2 {
    f64x2::new([at(a, i), at(a, i + 1)])
}

/// [`play_step`] on `f64` arrays: the pairs (0, 1), (2, 3), ... of states
/// moved and summed in two lanes, an odd `N`'s last state alone.
#[inline(always)]
fn step_f64<const N: usize>(
    p: &mut [f64; N],
    r: &[f64; N],
    wo: &[f64; N],
    direct: bool,
    x: f64,
) -> f64 {
    let pairs = N / 2;
    let xv = f64x2::splat(x);
    for k in 0..pairs {
        let i = 2 * k;
        let rv = pair(r, i);
        let moved = (xv - rv).fast_max((xv + rv).fast_min(pair(p, i)));
        if let Some(slot) = p.get_mut(i..i + 2) {
            slot.copy_from_slice(&moved.to_array());
        }
    }
    // Odd N: the last state alone (an even term).
    let last = N.saturating_sub(1);
    if N % 2 == 1 {
        if let Some(pe) = p.get_mut(last) {
            let re = at(r, last);
            *pe = fmax(x - re, fmin(x + re, *pe));
        }
    }

    // The two partial sums start from their first terms, as in
    // `play::pairwise_sum` (with N = 1 the odd one is +0).
    let term = |k: usize| {
        let i = 2 * k;
        if direct {
            pair(wo, i) * pair(p, i)
        } else {
            // d_i = p_i - p_{i+1} (i < N - 1), d_{N-1} = p_{N-1}.
            let (a, b) = (at(p, i), at(p, i + 1));
            let d_b = if i + 2 < N { b - at(p, i + 2) } else { b };
            pair(wo, i) * f64x2::new([a - b, d_b])
        }
    };
    let mut acc = if pairs > 0 { term(0) } else { f64x2::ZERO };
    for k in 1..pairs {
        acc += term(k);
    }
    let [mut even, odd] = acc.to_array();
    if N % 2 == 1 {
        even += at(wo, last) * at(p, last);
    }
    even + odd
}

/// The deadzone sum of [`super::deadzone::Deadzone::apply`] when `T` is
/// `f64` (otherwise `None`): `sum_i wc_i min(max(y - d_i, lo_i), hi_i)`
/// for finite `y`, the terms in two lanes as in `play::pairwise_sum`
/// (lane 0 the even-indexed terms, lane 1 the odd ones, each started from
/// its first term, an odd `M`'s last term added to lane 0), so the result
/// is the generic loop's bit for bit.
#[inline(always)]
pub(crate) fn deadzone_sum<T: Any + Copy, const M: usize>(
    wc: &[T; M],
    d: &[T; M],
    lo: &[T; M],
    hi: &[T; M],
    y: T,
) -> Option<T> {
    let z = deadzone_sum_f64(f64s(wc)?, f64s(d)?, f64s(lo)?, f64s(hi)?, to_f64(y)?);
    from_f64(z)
}

/// [`deadzone_sum`] on `f64` arrays.
#[inline(always)]
fn deadzone_sum_f64<const M: usize>(
    wc: &[f64; M],
    d: &[f64; M],
    lo: &[f64; M],
    hi: &[f64; M],
    y: f64,
) -> f64 {
    let yv = f64x2::splat(y);
    let term = |i: usize| {
        pair(wc, i)
            * (yv - pair(d, i))
                .fast_max(pair(lo, i))
                .fast_min(pair(hi, i))
    };
    let pairs = M / 2;
    let mut acc = if pairs > 0 { term(0) } else { f64x2::ZERO };
    for k in 1..pairs {
        acc += term(2 * k);
    }
    let [mut even, odd] = acc.to_array();
    if M % 2 == 1 {
        let last = M - 1;
        even += at(wc, last) * fmin(fmax(y - at(d, last), at(lo, last)), at(hi, last));
    }
    even + odd
}
