extern crate std;
use super::*;
use crate::filter::{StateVariableFilter, StateVariableFilterConfig};
use proptest::prelude::*;

const TAU: f64 = core::f64::consts::TAU;

/// Largest central-difference mismatch of each derivative over
/// `t in [t0, t1]`, relative to the largest magnitude of that derivative:
/// [vel vs d pos, acc vs d vel, jerk vs d acc].
fn fd_errors<Tr: Trajectory<f64>>(tr: &Tr, t0: f64, t1: f64, h: f64) -> [f64; 3] {
    let n = 4000;
    let mut err = [0.0f64; 3];
    let mut scale = [0.0f64; 3];
    for k in 0..=n {
        let t = t0 + (t1 - t0) * k as f64 / n as f64;
        let (a, b, c) = (tr.sample(t - h), tr.sample(t), tr.sample(t + h));
        let fd = [
            (c.pos - a.pos) / (2.0 * h),
            (c.vel - a.vel) / (2.0 * h),
            (c.acc - a.acc) / (2.0 * h),
        ];
        let an = [b.vel, b.acc, b.jerk];
        for i in 0..3 {
            err[i] = err[i].max((fd[i] - an[i]).abs());
            scale[i] = scale[i].max(an[i].abs());
        }
    }
    [err[0] / scale[0], err[1] / scale[1], err[2] / scale[2]]
}

/// Asserts that `traj` starts at 0 at rest (position, velocity and
/// acceleration exactly 0) with a jerk within `tol` of `jerk`.
fn assert_starts_at_rest(traj: &impl Trajectory<f64>, jerk: f64, tol: f64) {
    let s0 = traj.sample(0.0);
    assert_eq!((s0.pos, s0.vel, s0.acc), (0.0, 0.0, 0.0));
    assert!((s0.jerk - jerk).abs() < tol, "jerk {} vs {jerk}", s0.jerk);
}

#[test]
fn poly5_vert_paper_hits_its_end_point_at_rest() {
    let p = Poly5::new(Poly5Config::vert_paper()).unwrap();
    let (d, t_end): (f64, f64) = (0.2, 2.0);
    assert_starts_at_rest(&p, 60.0 * d / 8.0, 1e-15);
    // Exactly the end point, at rest, from T on.
    for t in [t_end, 2.5, 1e9, f64::INFINITY] {
        assert_eq!(p.sample(t), RefSample::at_rest(0.2), "{t}");
    }
    // And the polynomial approaches it continuously (no jump at T).
    let s = p.sample(t_end * (1.0 - 1e-9));
    assert!((s.pos - 0.2).abs() < 1e-15 && s.vel.abs() < 1e-15 && s.acc.abs() < 1e-8);
    // Before the start and NaN: start at rest.
    for t in [-1e-9, -5.0, f64::NEG_INFINITY, f64::NAN] {
        assert_eq!(p.sample(t), RefSample::at_rest(0.0), "{t}");
    }
    // Midpoint: half the stroke, peak velocity 15 D / (8 T), zero acc.
    let m = p.sample(1.0);
    assert!((m.pos - 0.1).abs() < 1e-16);
    assert!((m.vel - 15.0 * d / (8.0 * t_end)).abs() < 1e-15);
    assert!(m.acc.abs() < 1e-16);
    assert!((m.jerk + 30.0 * d / 8.0).abs() < 1e-15);
    // Peak acceleration 10 D / (sqrt 3 T^2) at tau = (3 - sqrt 3)/6.
    let tau = (3.0 - 3f64.sqrt()) / 6.0;
    let pk = p.sample(tau * t_end);
    assert!((pk.acc - 10.0 * d / (3f64.sqrt() * 4.0)).abs() < 1e-14);
    assert!(pk.jerk.abs() < 1e-13);
}

#[test]
fn poly5_derivatives_agree_with_central_differences() {
    // h = 1e-5 s: truncation h^2/6 max|x^(k+3)| (at most 360 D/T^4, or
    // 720 D/T^5 for the jerk) plus rounding 1e-16 |x|/h, far below the
    // stated 1e-7 relative tolerance (measured: 2.6e-10, 2.6e-10, 5.8e-11).
    let p = Poly5::new(Poly5Config::vert_paper()).unwrap();
    let e = fd_errors(&p, 1e-4, 2.0 - 1e-4, 1e-5);
    std::println!("poly5 fd {e:?}");
    assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
    // A downward move with another duration.
    let p = Poly5::new(Poly5Config {
        start: 0.35,
        end: -0.05,
        duration: 0.7,
    })
    .unwrap();
    let e = fd_errors(&p, 1e-4, 0.7 - 1e-4, 1e-5);
    assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
    assert_eq!(p.sample(0.7), RefSample::at_rest(-0.05));
}

#[test]
fn smooth_step_sync_paper_is_a_monotone_step_to_0_3() {
    let s = SmoothStep::new(SmoothStepConfig::sync_paper()).unwrap();
    let (d, w): (f64, f64) = (0.3, 4.0);
    assert_starts_at_rest(&s, d * w * w * w, 1e-13);
    let mut prev = 0.0;
    let (mut peak_v, mut peak_a): (f64, f64) = (0.0, 0.0);
    for k in 1..=20_000 {
        let x = s.sample(k as f64 * 1e-3);
        assert!(x.pos >= prev && x.pos <= 0.3 && x.vel >= 0.0, "{k}");
        prev = x.pos;
        peak_v = peak_v.max(x.vel);
        peak_a = peak_a.max(x.acc);
    }
    // Peak velocity D w 2 e^-2 at a = 2; peak acceleration at
    // a = 2 - sqrt 2, as the preset's doc says (0.325 m/s, 1.1 m/s^2).
    assert!((peak_v - d * w * 2.0 * (-2.0f64).exp()).abs() < 1e-9);
    let a = 2.0 - 2f64.sqrt();
    let acc_pk = d * w * w * (-a).exp() * (a - a * a / 2.0);
    // (t = 0.1464 s is between grid points: a 1 ms grid misses the
    // quadratic top by 6e-6)
    assert!((peak_a - acc_pk).abs() < 1e-5, "{peak_a} {acc_pk}");
    assert!((peak_v - 0.325).abs() < 1e-3 && (peak_a - 1.107).abs() < 1e-3);
    // 2 % settling: 1 - e^-a (1 + a + a^2/2) = 0.98 at a = 7.52 -> 1.88 s.
    assert!(s.sample(1.87).pos < 0.98 * d && s.sample(1.89).pos > 0.98 * d);
    // Exactly at the end, at rest, from w t = 60 on; before: start.
    for t in [15.0, 1e6, f64::INFINITY] {
        assert_eq!(s.sample(t), RefSample::at_rest(0.3));
    }
    let near = s.sample(59.999 / w);
    assert!((near.pos - 0.3).abs() < 1e-16 && near.vel.abs() < 1e-20);
    for t in [-1.0, f64::NAN] {
        assert_eq!(s.sample(t), RefSample::at_rest(0.0));
    }
}

#[test]
fn smooth_step_does_not_start_below_its_start() {
    // e^-a (1 + a + a^2/2) rounded above 1 here before it was capped.
    let s = SmoothStep::new(SmoothStepConfig::<f64>::sync_paper()).unwrap();
    for t in [5.6635708100893295e-8, 1e-9, 1e-12, 1e-300, 0.0] {
        let x = s.sample(t);
        assert!(x.pos >= 0.0 && x.pos <= 0.3, "t = {t}: {x:?}");
    }
}

#[test]
fn smooth_step_derivatives_agree_with_central_differences() {
    let s = SmoothStep::new(SmoothStepConfig::sync_paper()).unwrap();
    // Away from t = 0, where the jerk jumps; h = 1e-5 s, tolerance 1e-7
    // relative (measured: 9.6e-10, 3.4e-9, 1.6e-9).
    let e = fd_errors(&s, 1e-3, 10.0, 1e-5);
    std::println!("smooth step fd {e:?}");
    assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
    // Position, velocity, acceleration continuous through t = 0.
    let (a, b) = (s.sample(-1e-12), s.sample(1e-9));
    assert!((a.pos - b.pos).abs() < 1e-15 && (a.vel - b.vel).abs() < 1e-15);
    assert!((a.acc - b.acc).abs() < 1e-7);
}

#[test]
fn smooth_step_is_the_prefilter_response() {
    // Cross-check against the discretised prefilter: the exact FOH state
    // variable filter with the same pole, fed a ramp r t, has
    // x_f' = r s(t) and x_f'' = r s'(t), s the unit step response.
    let w = 4.0;
    let step = SmoothStep::new(SmoothStepConfig {
        start: 0.0,
        end: 1.0,
        pole_rad_s: w,
    })
    .unwrap();
    let mut f = StateVariableFilter::new(StateVariableFilterConfig { pole_hz: w / TAU }).unwrap();
    let (r, dt) = (0.7, 1e-3);
    for k in 1..=8000 {
        let t = k as f64 * dt;
        let d = f.update(dt, r * t);
        let s = step.sample(t);
        assert!((d.vel - r * s.pos).abs() < 1e-11, "{t}");
        assert!((d.acc - r * s.vel).abs() < 1e-10, "{t}");
    }
}

#[test]
fn sine_values_derivatives_and_long_times() {
    let c = SineConfig {
        amplitude: 0.05,
        frequency_hz: 0.5,
        phase: 0.3,
        offset: 0.1,
    };
    let s = Sine::new(c).unwrap();
    let w = TAU * 0.5;
    let x0 = s.sample(0.0);
    assert!((x0.pos - (0.1 + 0.05 * 0.3f64.sin())).abs() < 1e-16);
    assert!((x0.vel - 0.05 * w * 0.3f64.cos()).abs() < 1e-15);
    assert!((x0.acc + 0.05 * w * w * 0.3f64.sin()).abs() < 1e-15);
    assert!((x0.jerk + 0.05 * w * w * w * 0.3f64.cos()).abs() < 1e-14);
    // h = 1e-5 s, tolerance 1e-7 relative (measured: 1.8e-10 each).
    let e = fd_errors(&s, 1e-4, 4.0, 1e-5);
    std::println!("sine fd {e:?}");
    assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
    // Long run: f t = 500000.25 exactly, the phase reduction keeps it.
    let far = s.sample(1_000_000.5);
    let q = s.sample(0.5);
    assert!((far.pos - q.pos).abs() < 1e-12 && (far.vel - q.vel).abs() < 1e-11);
    // No end: before the start, +-inf and NaN give the initial point.
    let init = RefSample::at_rest(0.1 + 0.05 * 0.3f64.sin());
    for t in [-1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(s.sample(t), init, "{t}");
    }
}

#[test]
fn config_errors_name_the_field() {
    use ErrorKind::*;
    let e = Poly5::new(Poly5Config {
        start: 0.0,
        end: 1.0,
        duration: 0.0,
    });
    assert_eq!(e.unwrap_err(), ConfigError::new("duration", NotPositive));
    let e = Poly5::new(Poly5Config {
        start: f64::NAN,
        end: 1.0,
        duration: 1.0,
    });
    assert_eq!(e.unwrap_err(), ConfigError::new("start", NotFinite));
    let e = Poly5::new(Poly5Config {
        start: -1e308,
        end: 1e308,
        duration: 1.0,
    });
    assert_eq!(e.unwrap_err(), ConfigError::new("end", NotFinite));
    let e = Poly5::<f32>::new(Poly5Config {
        start: 0.0,
        end: 1.0,
        duration: 1e-20,
    });
    assert_eq!(e.unwrap_err(), ConfigError::new("duration", NotFinite));
    let e = SmoothStep::new(SmoothStepConfig {
        start: 0.0,
        end: 0.3,
        pole_rad_s: -4.0,
    });
    assert_eq!(e.unwrap_err(), ConfigError::new("pole_rad_s", NotPositive));
    let e = Sine::new(SineConfig {
        amplitude: 1.0,
        frequency_hz: 0.0,
        phase: 0.0,
        offset: 0.0,
    });
    assert_eq!(
        e.unwrap_err(),
        ConfigError::new("frequency_hz", NotPositive)
    );
    let e = Sine::new(SineConfig {
        amplitude: 1.0,
        frequency_hz: 1.0,
        phase: f64::INFINITY,
        offset: 0.0,
    });
    assert_eq!(e.unwrap_err(), ConfigError::new("phase", NotFinite));
}

fn sequence() -> PiecewiseConfig<f64, 4> {
    PiecewiseConfig {
        pieces: [
            PieceConfig {
                start_time: 1.0,
                segment: SegmentConfig::Poly5(Poly5Config::vert_paper()),
            },
            PieceConfig {
                start_time: 4.0,
                segment: SegmentConfig::Sine(SineConfig {
                    amplitude: 0.01,
                    frequency_hz: 1.0,
                    phase: 0.0,
                    offset: 0.2,
                }),
            },
            PieceConfig {
                start_time: 7.0,
                segment: SegmentConfig::Hold(0.2),
            },
            PieceConfig {
                start_time: 8.0,
                segment: SegmentConfig::SmoothStep(SmoothStepConfig {
                    start: 0.2,
                    end: 0.05,
                    pole_rad_s: 5.0,
                }),
            },
        ],
    }
}

#[test]
fn piecewise_evaluates_each_piece_in_its_local_time() {
    let c = sequence();
    let p = Piecewise::new(c).unwrap();
    let poly = Poly5::new(Poly5Config::vert_paper()).unwrap();
    let SegmentConfig::Sine(sc) = c.pieces[1].segment else {
        unreachable!()
    };
    let sine = Sine::new(sc).unwrap();
    let SegmentConfig::SmoothStep(stc) = c.pieces[3].segment else {
        unreachable!()
    };
    let step = SmoothStep::new(stc).unwrap();
    // Before the first start and NaN: first segment's initial point.
    for t in [0.0, 0.999, -1e9, f64::NAN, f64::NEG_INFINITY] {
        assert_eq!(p.sample(t), RefSample::at_rest(0.0), "{t}");
    }
    assert_eq!(p.sample(1.0), poly.sample(0.0));
    assert_eq!(p.sample(2.3), poly.sample(2.3 - 1.0));
    // The polynomial ended at 3 s and holds its end until the sine.
    assert_eq!(p.sample(3.5), RefSample::at_rest(0.2));
    assert_eq!(p.sample(4.0), sine.sample(0.0));
    assert_eq!(p.sample(5.3), sine.sample(5.3 - 4.0));
    assert_eq!(p.sample(7.5), RefSample::at_rest(0.2));
    assert_eq!(p.sample(8.4), step.sample(8.4 - 8.0));
    // After the end: the last segment's end point at rest.
    for t in [30.0, 1e12, f64::INFINITY] {
        assert_eq!(p.sample(t), RefSample::at_rest(0.05), "{t}");
    }
    // Designed joins are continuous: the poly ends where the hold is.
    let (a, b) = (p.sample(3.0 - 1e-9), p.sample(3.0 + 1e-9));
    assert!((a.pos - b.pos).abs() < 1e-15 && a.vel.abs() < 1e-15);
}

#[test]
fn piecewise_validation_names_the_pieces() {
    use ErrorKind::*;
    let mut c = sequence();
    c.pieces[2].start_time = 4.0;
    assert_eq!(
        Piecewise::new(c).unwrap_err(),
        ConfigError::new("pieces.start_time", NotSorted)
    );
    let mut c = sequence();
    c.pieces[0].start_time = f64::NAN;
    assert_eq!(
        Piecewise::new(c).unwrap_err(),
        ConfigError::new("pieces.start_time", NotFinite)
    );
    let mut c = sequence();
    c.pieces[0].segment = SegmentConfig::Poly5(Poly5Config {
        start: 0.0,
        end: 0.2,
        duration: -2.0,
    });
    assert_eq!(
        Piecewise::new(c).unwrap_err(),
        ConfigError::new("pieces.segment.duration", NotPositive)
    );
    let mut c = sequence();
    c.pieces[2].segment = SegmentConfig::Hold(f64::INFINITY);
    assert_eq!(
        Piecewise::new(c).unwrap_err(),
        ConfigError::new("pieces.segment", NotFinite)
    );
    let empty: PiecewiseConfig<f64, 0> = PiecewiseConfig { pieces: [] };
    assert_eq!(
        Piecewise::new(empty).unwrap_err(),
        ConfigError::new("pieces", OutOfRange)
    );
    // Strictly increasing start times can be negative.
    let mut c = sequence();
    c.pieces[0].start_time = -3.0;
    assert!(Piecewise::new(c).is_ok());
}

#[test]
fn f32_trajectories_hit_their_ends() {
    let p = Poly5::<f32>::new(Poly5Config::vert_paper()).unwrap();
    assert_eq!(p.sample(2.0), RefSample::at_rest(0.2f32));
    let m = p.sample(1.0);
    assert!((m.pos - 0.1).abs() < 1e-7 && (m.vel - 0.1875).abs() < 1e-7);
    let s = SmoothStep::<f32>::new(SmoothStepConfig::sync_paper()).unwrap();
    assert_eq!(s.sample(20.0), RefSample::at_rest(0.3f32));
    assert!(s.sample(f32::NAN) == RefSample::at_rest(0.0));
    // Central differences in f32 with h = 1e-2 s: 1e-3 relative.
    let h = 1e-2f32;
    for k in 1..100 {
        let t = k as f32 * 0.019;
        let fd = (p.sample(t + h).pos - p.sample(t - h).pos) / (2.0 * h);
        assert!((fd - p.sample(t).vel).abs() < 1e-3 * 0.1875, "{t}");
    }
}

proptest! {
    #[test]
    fn poly5_is_monotone_and_bounded(
        start in -1.0f64..1.0, stroke in -1.0f64..1.0, dur in 0.01f64..10.0,
        ts in proptest::collection::vec(-1.0f64..12.0, 1..50),
    ) {
        let p = Poly5::new(Poly5Config { start, end: start + stroke, duration: dur }).unwrap();
        let (lo, hi) = (start.min(start + stroke), start.max(start + stroke));
        let vmax = 15.0 * stroke.abs() / (8.0 * dur);
        let mut ts = ts;
        ts.sort_by(f64::total_cmp);
        let mut prev = p.sample(ts[0]).pos;
        for t in ts {
            let x = p.sample(t);
            prop_assert!(x.pos >= lo - 1e-15 && x.pos <= hi + 1e-15);
            prop_assert!(x.vel.abs() <= vmax * (1.0 + 1e-12));
            prop_assert!(x.vel * stroke >= 0.0);
            prop_assert!((x.pos - prev) * stroke >= -1e-15);
            prev = x.pos;
        }
        let end = p.sample(dur);
        prop_assert_eq!(end, RefSample::at_rest(start + stroke));
    }

    #[test]
    fn smooth_step_never_overshoots(
        start in -1.0f64..1.0, stroke in -1.0f64..1.0, w in 0.1f64..100.0,
        t in -1.0f64..100.0,
    ) {
        let s = SmoothStep::new(SmoothStepConfig { start, end: start + stroke, pole_rad_s: w }).unwrap();
        let x = s.sample(t);
        let (lo, hi) = (start.min(start + stroke), start.max(start + stroke));
        prop_assert!(x.pos >= lo - 1e-15 && x.pos <= hi + 1e-15);
        prop_assert!(x.vel * stroke >= 0.0);
        prop_assert!(x.jerk.is_finite() && x.acc.is_finite());
    }
}
