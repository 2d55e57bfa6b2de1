//! The PI sum's per-sample step for `f64` on x86-64, written two lanes at a
//! time (SSE2 through `wide`'s `f64x2`): the play updates of seed 001 eq. 5a
//! and the output sum of eq. 6, with the same operations in the same order
//! as the generic loop in `play.rs`, so the results are the same bit for
//! bit (a property test there compares the two).
//!
//! Why not leave it to the compiler: for `N = 10` LLVM's vectoriser pairs
//! the generic loop's play states as (1, 2), (3, 4), ... to share them with
//! the Abel sum's differences `p_i - p_{i+1}`, with unaligned loads, lane
//! shuffles and one 16-byte load that spans two stores of the sample
//! before (which the store buffer cannot forward). Here the states are
//! loaded, updated and stored as aligned pairs (0, 1), (2, 3), ..., and the
//! shifted pairs of the differences are built in registers. Measured
//! (`./scripts/instr_counts.sh mpi`, MPI forward + inverse, 10 + 10
//! operators): 306 -> 228 instructions per sample; BENCHMARKS.md has the
//! times.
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
    let r = (r as &dyn Any).downcast_ref::<[f64; N]>()?;
    let wo = (wo as &dyn Any).downcast_ref::<[f64; N]>()?;
    let x = *(&x as &dyn Any).downcast_ref::<f64>()?;
    let y = step_f64(p, r, wo, direct, x);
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

    let mut acc = f64x2::ZERO;
    if direct {
        for k in 0..pairs {
            acc += pair(wo, 2 * k) * pair(p, 2 * k);
        }
    } else {
        // d_i = p_i - p_{i+1} (i < N - 1), d_{N-1} = p_{N-1}.
        for k in 0..pairs {
            let i = 2 * k;
            let (a, b) = (at(p, i), at(p, i + 1));
            let d_b = if i + 2 < N { b - at(p, i + 2) } else { b };
            acc += pair(wo, i) * f64x2::new([a - b, d_b]);
        }
    }
    let [mut even, odd] = acc.to_array();
    if N % 2 == 1 {
        even += at(wo, last) * at(p, last);
    }
    even + odd
}
