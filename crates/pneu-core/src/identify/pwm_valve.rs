//! The conductance line of the on/off valve from flow-versus-PWM data
//! (SOFT eq. 2 and 12, Fig. 4).
//!
//! # Model
//!
//! Each sample `k` is a steady flow measurement: duty `u_k` in [0, 1],
//! upstream and downstream pressures `p_up,k > p_down,k` [Pa abs] and the
//! mass flow `q_k` [kg/s] at the gas temperature `T` \[K\]. Like SOFT
//! Fig. 4b, the flow is first turned into a sonic conductance with the ISO
//! 6358 law of the valve (SOFT eq. 1, 4a):
//!
//! `C_k = q_k / g(p_up,k, p_down,k, T)`, with `g = rho0 sqrt(T0/T) p_up f(r)`
//! ([`Iso6358::flow_per_conductance`]),
//!
//! and the average conductance of eq. 2, `C(u) = max(K_c1 u - K_c0, 0)`, is
//! fitted to the `C_k` by least squares (residuals in m^3/(s Pa)), dead zone
//! included: it is a hinge `a (u - u_0)_+` with slope `a = K_c1 > 0` and
//! knot `u_0 = K_c0 / K_c1` in [0, 1). The fit is exact (the global minimum
//! over knots in `[0, max u]`): for a knot between two consecutive distinct
//! duties the samples above it are fitted by a straight line (a linear least
//! squares problem), and where that line's knot falls outside the interval
//! the constrained minimum sits at one of the interval's ends, which are
//! tried as fixed knots (one-parameter least squares). The cost is one pass
//! over the data per distinct duty (duty grids repeat, so this is small).
//!
//! # Bounds
//!
//! SOFT finds a single line insufficient across regulator pressures and
//! treats `gamma = [K_c1, K_c0]` as a bounded uncertain parameter (eq. 12).
//! [`fit_pwm_conductance`] fits one line per pressure set and reports the
//! componentwise minimum and maximum over the sets as `gamma_min`,
//! `gamma_max`, and the line fitted to all samples pooled as the nominal
//! config (with the RMSE of that pooled line).

use super::{check_finite, check_len, IdentifyError};
use crate::error::positive;
use crate::flow::{Iso6358, Iso6358Config};
use crate::num::{At, Real};
use crate::valve::PwmValveConfig;

/// Flow-versus-PWM measurements (all slices of one length; SI units).
#[derive(Debug, Clone, Copy)]
pub struct PwmFlowData<'a, T> {
    /// PWM duty `u` in [0, 1].
    pub duty: &'a [T],
    /// Upstream (supply or regulator) pressure [Pa abs], > 0.
    pub p_up: &'a [T],
    /// Downstream pressure [Pa abs], >= 0 and below `p_up` (a forward flow).
    pub p_down: &'a [T],
    /// Measured mass flow [kg/s] (noise may make dead-zone values negative).
    pub mass_flow: &'a [T],
}

/// A fitted conductance line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PwmValveFit<T> {
    /// The `law` passed to the fit with the fitted `k_c1`, `k_c0`
    /// [m^3/(s Pa)] (over all samples); a valid [`PwmValveConfig`].
    pub config: PwmValveConfig<T>,
    /// `[K_c1, K_c0]` lower bounds over the pressure sets [m^3/(s Pa)]
    /// (SOFT eq. 12's `gamma_min`); for one set, the fitted values.
    pub gamma_min: [T; 2],
    /// `[K_c1, K_c0]` upper bounds over the pressure sets [m^3/(s Pa)].
    pub gamma_max: [T; 2],
    /// RMSE of `C_k - C(u_k)` over all samples [m^3/(s Pa)].
    pub rmse: T,
    /// RMSE of the flow, `q_k - C(u_k) g_k`, over all samples [kg/s].
    pub rmse_flow: T,
    /// Number of samples.
    pub samples: usize,
    /// Number of pressure sets.
    pub sets: usize,
}

/// Fewest samples per set.
const MIN_SAMPLES: usize = 3;

/// Validated data: the ISO 6358 law and the temperature.
struct Prepared<'a, T: Real> {
    data: PwmFlowData<'a, T>,
    iso: Iso6358<T>,
    temp: T,
}

impl<T: Real> Prepared<'_, T> {
    /// Flow per unit conductance of sample `k` (> 0 after validation).
    fn g(&self, k: usize) -> T {
        self.iso
            .flow_per_conductance(self.data.p_up.at(k), self.data.p_down.at(k), self.temp)
    }

    /// `(u_k, C_k)`.
    fn point(&self, k: usize) -> (T, T) {
        (self.data.duty.at(k), self.data.mass_flow.at(k) / self.g(k))
    }
}

fn prepare<'a, T: Real>(
    data: PwmFlowData<'a, T>,
    temp: T,
    law: &PwmValveConfig<T>,
) -> Result<Prepared<'a, T>, IdentifyError> {
    let n = data.duty.len();
    check_len("p_up", data.p_up, n)?;
    check_len("p_down", data.p_down, n)?;
    check_len("mass_flow", data.mass_flow, n)?;
    check_finite("duty", data.duty)?;
    check_finite("p_up", data.p_up)?;
    check_finite("p_down", data.p_down)?;
    check_finite("mass_flow", data.mass_flow)?;
    positive("temp", temp)?;
    // The law's k_c1, k_c0 are replaced by the fit: check the rest.
    PwmValveConfig {
        k_c1: T::one(),
        k_c0: T::zero(),
        ..*law
    }
    .validate()?;
    let iso = Iso6358::new(Iso6358Config {
        conductance: T::one(),
        b: law.b,
        m: law.m,
        laminar_ratio: law.laminar_ratio,
        t_ref: law.t_ref,
        rho_ref: law.rho_ref,
    })?;
    let prepared = Prepared { data, iso, temp };
    for k in 0..n {
        let u = data.duty.at(k);
        if !(T::zero()..=T::one()).contains(&u) {
            return Err(IdentifyError::OutOfRange {
                arg: "duty",
                index: k,
            });
        }
        if data.p_up.at(k) <= T::zero() {
            return Err(IdentifyError::OutOfRange {
                arg: "p_up",
                index: k,
            });
        }
        // p_down >= p_up (or negative) gives no forward flow to measure.
        if data.p_down.at(k) < T::zero() || prepared.g(k) <= T::zero() {
            return Err(IdentifyError::OutOfRange {
                arg: "p_down",
                index: k,
            });
        }
    }
    Ok(prepared)
}

/// Least-squares hinge `C ~ a (u - knot)_+` over the samples `range`;
/// returns `(K_c1, K_c0)`, or the name of the degenerate argument.
fn hinge<T: Real>(
    p: &Prepared<'_, T>,
    range: core::ops::Range<usize>,
) -> Result<(T, T), &'static str> {
    let zero = T::zero();
    let mut scale = zero;
    for k in range.clone() {
        let c = p.point(k).1.abs();
        if c > scale {
            scale = c;
        }
    }
    if !(scale > zero && scale.is_finite()) {
        return Err("mass_flow");
    }
    let inv = T::one() / scale;
    let duty = p.data.duty;
    // (sse, a, knot) of the best candidate, in scaled conductance units.
    let mut best: Option<(T, T, T)> = None;
    let mut consider = |sse: T, a: T, knot: T| {
        if a > zero && sse.is_finite() && best.is_none_or(|(s, _, _)| sse < s) {
            best = Some((sse, a, knot));
        }
    };
    let mut distinct_positive = 0usize;
    // Candidate knots: 0, then every distinct positive duty.
    for j in range.start..=range.end {
        let t = if j == range.end {
            zero
        } else {
            let t = duty.at(j);
            if t <= zero || duty.get(range.start..j).unwrap_or(&[]).contains(&t) {
                continue;
            }
            distinct_positive += 1;
            t
        };
        let (mut n, mut su, mut suu, mut sc, mut suc, mut scc_act, mut scc_in) =
            (zero, zero, zero, zero, zero, zero, zero);
        let mut t_next = T::of(f64::INFINITY);
        for k in range.clone() {
            let (u, c) = p.point(k);
            let c = c * inv;
            if u > t {
                n += T::one();
                su += u;
                suu += u * u;
                sc += c;
                suc += u * c;
                scc_act += c * c;
                if u < t_next {
                    t_next = u;
                }
            } else {
                scc_in += c * c;
            }
        }
        if n == zero {
            continue;
        }
        // Fixed knot at t: a = sum (u - t) c / sum (u - t)^2.
        let sdc = suc - t * sc;
        let sdd = suu - T::of(2.0) * t * su + n * t * t;
        if sdd > zero {
            let a = sdc / sdd;
            consider(scc_in + scc_act - sdc * sdc / sdd, a, t);
        }
        // Free line on the samples above t, kept if its knot is in [t, t_next].
        let suu_c = suu - su * su / n;
        if suu_c > zero {
            let suc_c = suc - su * sc / n;
            let a = suc_c / suu_c;
            if a > zero {
                let knot = (su * a - sc) / (n * a);
                if knot >= t && knot <= t_next {
                    let sse = scc_in + (scc_act - sc * sc / n - suc_c * suc_c / suu_c);
                    consider(sse, a, knot);
                }
            }
        }
    }
    if distinct_positive < 2 {
        return Err("duty");
    }
    match best {
        Some((_, a, knot)) if knot < T::one() => Ok((a * scale, a * knot * scale)),
        _ => Err("mass_flow"),
    }
}

/// `C(u) = max(k_c1 u - k_c0, 0)`.
fn line<T: Real>(k_c1: T, k_c0: T, u: T) -> T {
    let c = k_c1 * u - k_c0;
    if c > T::zero() {
        c
    } else {
        T::zero()
    }
}

fn finish<T: Real>(
    p: &Prepared<'_, T>,
    law: &PwmValveConfig<T>,
    (k_c1, k_c0): (T, T),
    gamma_min: [T; 2],
    gamma_max: [T; 2],
    sets: usize,
) -> Result<PwmValveFit<T>, IdentifyError> {
    let config = PwmValveConfig { k_c1, k_c0, ..*law };
    config
        .validate()
        .map_err(|_| IdentifyError::Degenerate { arg: "mass_flow" })?;
    let n = p.data.duty.len();
    let (mut se, mut se_flow) = (T::zero(), T::zero());
    for k in 0..n {
        let g = p.g(k);
        let (u, c) = p.point(k);
        let r = c - line(k_c1, k_c0, u);
        se += r * r;
        let rq = p.data.mass_flow.at(k) - line(k_c1, k_c0, u) * g;
        se_flow += rq * rq;
    }
    let nn = T::of(n as f64);
    Ok(PwmValveFit {
        config,
        gamma_min,
        gamma_max,
        rmse: (se / nn).sqrt(),
        rmse_flow: (se_flow / nn).sqrt(),
        samples: n,
        sets,
    })
}

/// Fits `C(u) = max(K_c1 u - K_c0, 0)` to one set of flow data (see the
/// [module doc](self)). `temp` is the gas temperature \[K\] (> 0); `law`
/// supplies `b`, `m`, `laminar_ratio`, `t_ref`, `rho_ref` (its `k_c1`,
/// `k_c0` are replaced).
///
/// Errors (each naming the argument): a slice whose length differs from
/// `duty`'s (`LengthMismatch`); fewer than 3 samples (`TooFewPoints`,
/// `"duty"`); NaN or infinite entries (`NotFinite`); a duty outside [0, 1],
/// `p_up <= 0`, or `p_down` not below `p_up` (`OutOfRange`); fewer than two
/// distinct positive duties (`Degenerate`, `"duty"`); all flows zero or no
/// line with a positive slope fits (`Degenerate`, `"mass_flow"`); an invalid `temp` or
/// `law` field (`Config`).
pub fn fit_pwm_conductance_set<T: Real>(
    data: PwmFlowData<'_, T>,
    temp: T,
    law: &PwmValveConfig<T>,
) -> Result<PwmValveFit<T>, IdentifyError> {
    let p = prepare(data, temp, law)?;
    let n = data.duty.len();
    if n < MIN_SAMPLES {
        return Err(IdentifyError::TooFewPoints {
            arg: "duty",
            found: n,
            needed: MIN_SAMPLES,
        });
    }
    let fit = hinge(&p, 0..n).map_err(|arg| IdentifyError::Degenerate { arg })?;
    finish(&p, law, fit, [fit.0, fit.1], [fit.0, fit.1], 1)
}

/// Fits the conductance line to flow data measured at several supply
/// pressures and bounds `gamma = [K_c1, K_c0]` over the sets (SOFT
/// eq. 12, Fig. 4; see the [module doc](self)).
///
/// The samples are stored set after set: the first `set_lengths[0]` samples
/// form set 0, and so on; `set_lengths` must sum to the data length. Each
/// set is fitted on its own (its line gives one `[K_c1, K_c0]`, and the
/// bounds are the componentwise extremes over the sets); the config is the
/// line fitted to all samples, and the RMSEs are those of that line.
///
/// Errors as [`fit_pwm_conductance_set`], plus: `set_lengths` empty or a set
/// with fewer than 3 samples (`TooFewPoints`, `"set_lengths"`), a sum other
/// than the data length (`LengthMismatch`, `"set_lengths"`), a set that
/// cannot determine its line (`Degenerate`).
pub fn fit_pwm_conductance<T: Real>(
    data: PwmFlowData<'_, T>,
    set_lengths: &[usize],
    temp: T,
    law: &PwmValveConfig<T>,
) -> Result<PwmValveFit<T>, IdentifyError> {
    let p = prepare(data, temp, law)?;
    let n = data.duty.len();
    if set_lengths.is_empty() {
        return Err(IdentifyError::TooFewPoints {
            arg: "set_lengths",
            found: 0,
            needed: 1,
        });
    }
    let total = set_lengths
        .iter()
        .try_fold(0usize, |a, &l| a.checked_add(l))
        .unwrap_or(usize::MAX);
    if total != n {
        return Err(IdentifyError::LengthMismatch {
            arg: "set_lengths",
            len: total,
            expected: n,
        });
    }
    if let Some(&found) = set_lengths.iter().find(|&&l| l < MIN_SAMPLES) {
        return Err(IdentifyError::TooFewPoints {
            arg: "set_lengths",
            found,
            needed: MIN_SAMPLES,
        });
    }
    let inf = T::of(f64::INFINITY);
    let (mut lo, mut hi) = ([inf, inf], [-inf, -inf]);
    let mut start = 0;
    for &len in set_lengths {
        let (k_c1, k_c0) =
            hinge(&p, start..start + len).map_err(|arg| IdentifyError::Degenerate { arg })?;
        for ((l, h), v) in lo.iter_mut().zip(hi.iter_mut()).zip([k_c1, k_c0]) {
            if v < *l {
                *l = v;
            }
            if v > *h {
                *h = v;
            }
        }
        start += len;
    }
    let fit = hinge(&p, 0..n).map_err(|arg| IdentifyError::Degenerate { arg })?;
    finish(&p, law, fit, lo, hi, set_lengths.len())
}

#[cfg(test)]
mod tests;
