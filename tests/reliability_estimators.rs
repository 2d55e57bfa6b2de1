//! Reliability properties of the estimators, filters, hysteresis models and
//! trajectories of pneu-core (RELIABILITY.md, "Core"): any float input
//! (NaN, +-inf, subnormal, huge) and any period never panics; estimates stay
//! finite and inside their bounds at every step; RLS covariances stay
//! symmetric, positive definite and under their trace bound; filter and
//! hysteresis states stay finite.

mod rel_common;

use pneu_core::adapt::{proj, proj_gamma, Projection, ProjectionConfig};
use pneu_core::filter::{
    LowPass1, LowPass1Config, LowPass2, LowPass2Config, RegressorFilter, RegressorFilterConfig,
    StateVariableFilter, StateVariableFilterConfig,
};
use pneu_core::hysteresis::{Deadzone, DeadzoneParams, Mpi, MpiInverse, MpiParams};
use pneu_core::hysteresis::{Pi, PiParams, Play};
use pneu_core::rls::Rls;
use pneu_core::rls::{SMatrix, SVector};
use pneu_core::trajectory::{
    Poly5, Poly5Config, RefSample, Sine, SineConfig, SmoothStep, SmoothStepConfig, Trajectory,
};
use pneu_core::volume::{VolumeEstimator, VolumeEstimatorConfig};
use proptest::prelude::*;
use rel_common::{any_f64, config, inside, period, wild};

fn vec3() -> impl Strategy<Value = SVector<f64, 3>> {
    [wild(-10.0, 10.0), wild(-10.0, 10.0), wild(-10.0, 10.0)].prop_map(SVector::from)
}

fn proj_cfg(full: bool) -> ProjectionConfig<f64, 3> {
    let mut c = ProjectionConfig::diagonal(
        [2.0, 0.5, 10.0],
        [-1.0, 0.0, 2.0],
        [1.0, 5.0, 2.0],
        [0.0, 1.0, 2.0],
    );
    if full {
        c.gamma = SMatrix::<f64, 3, 3>::new(2.0, 0.5, 0.1, 0.5, 1.0, -0.3, 0.1, -0.3, 3.0);
    }
    c
}

fn in_box(x: &SVector<f64, 3>, lo: &SVector<f64, 3>, hi: &SVector<f64, 3>) -> bool {
    (0..3).all(|j| inside(x[j], lo[j], hi[j]))
}

/// `P` symmetric (exactly), positive definite (Cholesky succeeds), finite,
/// `tr P <= p_max` (a few ulps of slack).
fn covariance_ok(r: &Rls<f64, 2>) -> Result<(), TestCaseError> {
    let p = r.covariance();
    prop_assert!(p.iter().all(|x| x.is_finite()), "P not finite: {p}");
    prop_assert_eq!(p[(0, 1)], p[(1, 0)], "P not symmetric: {}", p);
    prop_assert!(p.cholesky().is_some(), "P not positive definite: {}", p);
    prop_assert!(
        p.trace() <= r.config().p_max * (1.0 + 1e-12),
        "tr P {}",
        p.trace()
    );
    let c = r.config();
    let t = r.estimate();
    prop_assert!(
        (0..2).all(|j| inside(t[j], c.theta_min[j], c.theta_max[j])),
        "estimate {t}"
    );
    Ok(())
}

proptest! {
    #![proptest_config(config("reliability_estimators", 128))]

    #[test]
    fn projection_estimate_stays_in_box(
        full in any::<bool>(),
        s in prop::collection::vec((vec3(), period()), 1..300),
    ) {
        let cfg = proj_cfg(full);
        let mut p = Projection::new(cfg).unwrap();
        for (tau, dt) in s {
            let before = *p.estimate();
            let st = p.update(&tau, dt);
            prop_assert!(in_box(p.estimate(), &cfg.min, &cfg.max), "estimate {}", p.estimate());
            prop_assert_eq!(st.estimate, *p.estimate());
            if !st.updated {
                prop_assert_eq!(before, *p.estimate());
            }
            prop_assert!(st.rate.iter().all(|x| x.is_finite()));
        }
    }

    /// SOFT eq. 15a-b: on a bound the projected rate never points outward,
    /// whatever the rate (finite) and the estimate (any float).
    #[test]
    fn projection_rates_never_point_outward(theta in vec3(), xi in [-1e6..1e6f64, -1e6..1e6f64, -1e6..1e6f64]) {
        let cfg = proj_cfg(true);
        let xi = SVector::from(xi);
        for (v, _) in [proj(&theta, &xi, &cfg.min, &cfg.max), proj_gamma(&theta, &xi, &cfg.gamma, &cfg.min, &cfg.max)] {
            for j in 0..3 {
                prop_assert!(!v[j].is_nan());
                if theta[j] >= cfg.max[j] { prop_assert!(v[j] <= 0.0, "outward at max: {v}"); }
                if theta[j] <= cfg.min[j] { prop_assert!(v[j] >= 0.0, "outward at min: {v}"); }
            }
        }
    }

    #[test]
    fn rls_covariance_symmetric_pd_bounded(
        s in prop::collection::vec((
            [wild(-100.0, 100.0), wild(-100.0, 100.0)],
            wild(-1e3, 1e3),
            period(),
            any::<bool>(),
        ), 1..300),
    ) {
        let mut r = Rls::new(rel_common::rls_config()).unwrap();
        for (phi, y, dt, cont) in s {
            let phi = SVector::from(phi);
            let before = (*r.estimate(), *r.covariance());
            let st = if cont { r.update_continuous(&phi, y, dt) } else { r.update(&phi, y) };
            covariance_ok(&r)?;
            prop_assert!(st.error.is_finite() && st.forgetting.is_finite());
            if !st.updated && !st.reset {
                prop_assert_eq!(before, (*r.estimate(), *r.covariance()));
            }
        }
    }

    /// Poor excitation (a constant regressor, then zero) with forgetting:
    /// the trace bound holds at every step (no wind-up).
    #[test]
    fn rls_no_windup_without_excitation(phi in [-1e-3..1e-3f64, -1e-3..1e-3f64], n in 1usize..3000) {
        let mut r = Rls::new(rel_common::rls_config()).unwrap();
        let phi = SVector::from(phi);
        for k in 0..n {
            let f = if k % 2 == 0 { phi } else { SVector::zeros() };
            r.update(&f, 0.0);
            r.update_continuous(&f, 0.0, 1e-3);
            covariance_ok(&r)?;
        }
    }

    #[test]
    fn filters_state_finite(
        s in prop::collection::vec((wild(-1e3, 1e3), period()), 1..300),
        reset in any_f64(),
    ) {
        let mut lp1 = LowPass1::new(LowPass1Config { cutoff_hz: 20.0 }).unwrap();
        let mut lp2 = LowPass2::new(LowPass2Config { natural_freq_hz: 20.0, damping: 0.7 }).unwrap();
        let mut svf = StateVariableFilter::new(StateVariableFilterConfig { pole_hz: 150.0 }).unwrap();
        let mut rf = RegressorFilter::<f64, 2>::new(RegressorFilterConfig { cutoff_hz: 5.0 }).unwrap();
        lp1.reset(reset);
        lp2.reset(reset);
        svf.reset(reset);
        rf.reset(&[reset, reset]);
        for (u, dt) in s {
            let y1 = lp1.update(dt, u);
            prop_assert!(y1.is_finite() && y1 == lp1.output(), "low-pass 1: {y1}");
            let y2 = lp2.update(dt, u);
            prop_assert!(y2.is_finite() && lp2.rate().is_finite(), "low-pass 2: {y2}");
            let d = svf.update(dt, u);
            prop_assert!(d.pos.is_finite() && d.vel.is_finite() && d.acc.is_finite(), "svf {d:?}");
            let f = rf.update(dt, &[u, -u]);
            prop_assert!(f.value.iter().chain(f.derivative.iter()).all(|x| x.is_finite()), "{f:?}");
        }
    }

    #[test]
    fn hysteresis_forward_inverse_finite(
        s in prop::collection::vec(wild(-2.0e5, 2.0e5), 1..400),
    ) {
        let params = MpiParams::<f64, 10, 10>::soft_table2_si();
        let mut fwd = Mpi::new(params).unwrap();
        let mut inv = MpiInverse::new(params).unwrap();
        let mut play = Play::new(1.0e4, 0.0).unwrap();
        let mut pi = Pi::new(PiParams::at_rest(params.r_h, params.w_h)).unwrap();
        for x in s {
            let z = fwd.forward(x);
            let xi = inv.inverse(x * 1e-5);
            let y = play.update(x);
            let yp = pi.update(x);
            if x.is_finite() && x.abs() < 1e300 {
                prop_assert!(z.is_finite(), "forward({x}) = {z}");
                prop_assert!(y.is_finite() && yp.is_finite());
                prop_assert!(xi.is_finite(), "inverse({}) = {xi}", x * 1e-5);
            } else if !x.is_finite() {
                prop_assert!(z.is_nan() && y.is_nan() && yp.is_nan() && xi.is_nan());
            }
            prop_assert!(fwd.state().iter().all(|v| v.is_finite()));
            prop_assert!(inv.state().iter().all(|v| v.is_finite()));
            prop_assert!(pi.state().iter().all(|v| v.is_finite()));
            prop_assert!(play.output().is_finite());
        }
    }

    #[test]
    fn volume_estimate_bounded(
        s in prop::collection::vec((period(), prop::option::weighted(0.7, wild(0.0, 0.12))), 1..400),
    ) {
        let cfg = VolumeEstimatorConfig::<f64>::soft_paper();
        let mut v = VolumeEstimator::new(cfg).unwrap();
        for (dt, z) in s {
            v.step(dt, z);
            let e = v.estimate();
            prop_assert!(inside(e.distance, cfg.distance_min, cfg.distance_max), "distance {}", e.distance);
            prop_assert!(e.volume.is_finite() && e.volume > 0.0, "volume {}", e.volume);
            prop_assert!(e.distance_rate.is_finite() && e.volume_rate.is_finite());
            prop_assert!(inside(e.distance_var, 0.0, cfg.var_max_distance), "var {}", e.distance_var);
            prop_assert!(inside(e.rate_var, 0.0, cfg.var_max_rate), "rate var {}", e.rate_var);
        }
    }

    #[test]
    fn trajectories_finite_for_any_time(t in any_f64()) {
        let finite = |r: RefSample<f64>| r.pos.is_finite() && r.vel.is_finite() && r.acc.is_finite() && r.jerk.is_finite();
        let p = Poly5::new(Poly5Config::<f64>::vert_paper()).unwrap().sample(t);
        prop_assert!(finite(p) && inside(p.pos, 0.0, 0.2), "poly5({t}) = {p:?}");
        let s = SmoothStep::new(SmoothStepConfig::<f64>::sync_paper()).unwrap().sample(t);
        prop_assert!(finite(s) && inside(s.pos, 0.0, 0.3), "smooth step({t}) = {s:?}");
        let cfg = SineConfig { amplitude: 0.1, frequency_hz: 0.5, phase: 0.3, offset: 0.2 };
        let w = Sine::new(cfg).unwrap().sample(t);
        prop_assert!(finite(w) && inside(w.pos, 0.1 - 1e-12, 0.3 + 1e-12), "sine({t}) = {w:?}");
    }

    #[test]
    fn deadzone_finite_for_finite_input(y in any_f64()) {
        let params = MpiParams::<f64, 10, 10>::soft_table2_si();
        let dz = Deadzone::new(DeadzoneParams { d: params.d, w: params.w_d }).unwrap();
        let inv = dz.inverse();
        let z = dz.apply(y);
        if !y.is_finite() {
            prop_assert!(z.is_nan());
        } else if y.abs() < 1e250 {
            prop_assert!(z.is_finite(), "D({y}) = {z}");
            // The inverse deadzone undoes the forward one (SOFT eq. 25).
            let back = inv.apply(z);
            prop_assert!(back.is_finite());
            prop_assert!((back - y).abs() <= 1e-9 * (1.0 + y.abs()), "D^-1(D({y})) = {back}");
        }
    }
}
