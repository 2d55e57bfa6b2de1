use super::*;

/// dx/dt = f(t, x) given as a closure, input ignored.
struct Ode<F>(F);
impl<F: Fn(f64, &[f64; N]) -> [f64; N], const N: usize> System<N> for Ode<F> {
    type Input = ();
    fn derivative(&self, t: f64, x: &[f64; N], _u: &()) -> [f64; N] {
        (self.0)(t, x)
    }
}

/// Integrates from 0 to `t_end` with `n` plain RK4 steps.
fn integrate<S: System<N, Input = ()>, const N: usize>(
    sys: &S,
    x0: [f64; N],
    t_end: f64,
    n: u32,
) -> [f64; N] {
    let h = t_end / f64::from(n);
    let mut x = x0;
    for j in 0..n {
        x = rk4_step(sys, f64::from(j) * h, &x, &(), h);
    }
    x
}

fn rk(rate: f64, substeps: u32) -> Rk4 {
    Rk4::new(Rk4Config {
        control_rate_hz: rate,
        substeps,
    })
    .unwrap()
}

#[test]
fn fourth_order_convergence_on_nonlinear_odes_with_exact_solutions() {
    // x' = 1 + x^2, x(0) = 0: x = tan(t) (autonomous, nonlinear).
    let tan_ode = Ode(|_t: f64, x: &[f64; 1]| [1.0 + x[0] * x[0]]);
    // x' = x cos(t), x(0) = 1: x = exp(sin t) (the stage times matter).
    let exp_sin = Ode(|t: f64, x: &[f64; 1]| [x[0] * t.cos()]);
    let cases: [(&dyn Fn(u32) -> f64, f64); 2] = [
        (&|n| integrate(&tan_ode, [0.0], 1.2, n)[0], 1.2f64.tan()),
        (
            &|n| integrate(&exp_sin, [1.0], 3.0, n)[0],
            3.0f64.sin().exp(),
        ),
    ];
    for (solve, exact) in cases {
        let errs: Vec<f64> = [20, 40, 80, 160]
            .iter()
            .map(|&n| (solve(n) - exact).abs())
            .collect();
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                (12.0..=20.0).contains(&ratio),
                "ratio {ratio}, errors {errs:?}"
            );
        }
    }
}

/// A Duffing oscillator with a held input, no closed form: the substep
/// loop of `Rk4::advance` converges at order 4 against a fine-step run.
struct Duffing;
impl System<2> for Duffing {
    type Input = f64;
    fn derivative(&self, _t: f64, x: &[f64; 2], u: &f64) -> [f64; 2] {
        [x[1], -0.3 * x[1] - x[0] - 4.0 * x[0].powi(3) + u]
    }
}

fn run_duffing(substeps: u32) -> [f64; 2] {
    let r = rk(20.0, substeps);
    let mut x = [0.8, 0.0];
    for k in 0..20u64 {
        let u = if k < 10 { 1.0 } else { -0.5 };
        r.advance(&mut Duffing, r.tick_time(k), &mut x, &u).unwrap();
    }
    x
}

#[test]
fn substep_loop_converges_at_fourth_order_against_a_fine_solution() {
    let fine = run_duffing(4096);
    let err = |s| {
        let x = run_duffing(s);
        (x[0] - fine[0]).hypot(x[1] - fine[1])
    };
    let (e1, e2, e3) = (err(4), err(8), err(16));
    for ratio in [e1 / e2, e2 / e3] {
        assert!(
            (12.0..=20.0).contains(&ratio),
            "ratio {ratio}: {e1} {e2} {e3}"
        );
    }
}

#[test]
fn exact_for_cubic_polynomials_in_t() {
    // x' = 3 a t^2 + 2 b t + c: x = a t^3 + b t^2 + c t + x0, one big step.
    let (a, b, c, x0) = (1.7, -2.3, 0.9, 0.4);
    let poly = Ode(move |t: f64, _x: &[f64; 1]| [3.0 * a * t * t + 2.0 * b * t + c]);
    let exact = |t: f64| a * t.powi(3) + b * t * t + c * t + x0;
    for (t0, h) in [(0.0, 1.0), (0.5, 2.5), (-3.0, 0.7)] {
        let x = rk4_step(&poly, t0, &[exact(t0)], &(), h)[0];
        assert!((x - exact(t0 + h)).abs() <= 1e-12 * exact(t0 + h).abs().max(1.0));
    }
    // The chain x1' = x2, x2' = x3, x3' = 6 has x1 = t^3 (x depends on the
    // state now): RK4 is exact because the augmented system matrix is
    // nilpotent of order 4.
    let chain = Ode(|_t: f64, x: &[f64; 3]| [x[1], x[2], 6.0]);
    let r = rk(2.0, 3); // h = 1/6 s
    let mut x = [0.0, 0.0, 0.0];
    let mut s = chain;
    for k in 0..7u64 {
        r.advance(&mut s, r.tick_time(k), &mut x, &()).unwrap();
    }
    let t: f64 = 3.5;
    assert!((x[0] - t.powi(3)).abs() < 1e-12 * t.powi(3));
    assert!((x[1] - 3.0 * t * t).abs() < 1e-12 * 3.0 * t * t);
    assert!((x[2] - 6.0 * t).abs() < 1e-12 * 6.0 * t);
}

struct Harmonic(f64);
impl System<2> for Harmonic {
    type Input = ();
    fn derivative(&self, _t: f64, x: &[f64; 2], _u: &()) -> [f64; 2] {
        [x[1], -self.0 * self.0 * x[0]]
    }
}

#[test]
fn harmonic_oscillator_energy_drift_follows_the_rk4_amplification_factor() {
    // For x'' = -w^2 x, one RK4 step multiplies the energy by
    // |R(i th)|^2 = 1 - th^6/72 + th^8/576 (th = w h): the energy decays
    // monotonically, by n th^6/72 = T w th^5/72 over T, which is O(h^4)
    // and faster (h^5) for this linear oscillator.
    let w = 2.0 * std::f64::consts::PI;
    let energy = |x: &[f64; 2]| 0.5 * (x[1] * x[1] + w * w * x[0] * x[0]);
    let drift = |n: u32| {
        let x = integrate(&Harmonic(w), [1.0, 0.0], 10.0, n);
        let e0 = energy(&[1.0, 0.0]);
        let th = w * 10.0 / f64::from(n);
        let factor = 1.0 - th.powi(6) / 72.0 + th.powi(8) / 576.0;
        let predicted = 1.0 - factor.powi(n as i32);
        let measured = (e0 - energy(&x)) / e0;
        assert!(
            measured > 0.0,
            "RK4 dissipates energy of a linear oscillator"
        );
        assert!(
            (measured - predicted).abs() <= 1e-9 + 1e-6 * predicted,
            "n {n}: measured {measured}, predicted {predicted}"
        );
        measured
    };
    let (d1, d2, d3) = (drift(200), drift(400), drift(800));
    // Halving h divides the drift by ~2^5 = 32: at least the h^4 of the
    // brief (16) with margin.
    for ratio in [d1 / d2, d2 / d3] {
        assert!(
            (28.0..=36.0).contains(&ratio),
            "ratio {ratio}: {d1} {d2} {d3}"
        );
    }
}

struct Pendulum;
impl System<2> for Pendulum {
    type Input = ();
    fn derivative(&self, _t: f64, x: &[f64; 2], _u: &()) -> [f64; 2] {
        [x[1], -x[0].sin()]
    }
}

#[test]
fn pendulum_energy_error_is_fourth_order() {
    // A nonlinear oscillator: the energy error at a fixed time behaves as
    // the global error, O(h^4). Amplitude 2 rad, T = 7.3 s, 400 to 1600
    // steps (energy errors 7.5e-10 to 2.4e-12, well above rounding).
    let energy = |x: &[f64; 2]| 0.5 * x[1] * x[1] - x[0].cos();
    let x0 = [2.0, 0.0];
    let err = |n| (energy(&integrate(&Pendulum, x0, 7.3, n)) - energy(&x0)).abs();
    let (e1, e2, e3) = (err(400), err(800), err(1600));
    for ratio in [e1 / e2, e2 / e3] {
        // Measured: 18.1 and 17.1 (24.6 and 22.0 at 50/100/200 steps,
        // still pre-asymptotic).
        assert!(
            (12.0..=20.0).contains(&ratio),
            "ratio {ratio}: {e1} {e2} {e3}"
        );
    }
}

/// A mass pushed against a wall at x = 0.1 by a constant force, with a
/// projection that stops it there.
struct Wall {
    hits: u32,
}
impl System<2> for Wall {
    type Input = f64;
    fn derivative(&self, _t: f64, x: &[f64; 2], u: &f64) -> [f64; 2] {
        [x[1], *u]
    }
    fn project(&mut self, _t: f64, x: &mut [f64; 2]) {
        if x[0] > 0.1 {
            x[0] = 0.1;
            x[1] = x[1].min(0.0);
            self.hits += 1;
        }
    }
}

#[test]
fn projection_runs_after_every_substep() {
    let r = rk(100.0, 10);
    let mut sys = Wall { hits: 0 };
    let mut x = [0.0, 0.0];
    for k in 0..100u64 {
        r.advance(&mut sys, r.tick_time(k), &mut x, &1.0).unwrap();
        assert!(x[0] <= 0.1);
    }
    // x = t^2 / 2 reaches 0.1 at t = sqrt(0.2) = 0.447 s, after which
    // every one of the remaining substeps is projected.
    assert_eq!(x, [0.1, 0.0]);
    let first_hit = (0.2f64.sqrt() / r.step_size()).ceil() as u32;
    assert_eq!(sys.hits, 1000 - first_hit + 1);
}

struct Blowup;
impl System<1> for Blowup {
    type Input = ();
    fn derivative(&self, _t: f64, x: &[f64; 1], _u: &()) -> [f64; 1] {
        [x[0] * x[0] * 1e300]
    }
}

#[test]
fn divergence_stops_at_the_last_finite_state() {
    let r = rk(1.0, 100);
    let mut x = [1.0];
    let e = r.advance(&mut Blowup, 0.0, &mut x, &()).unwrap_err();
    assert_eq!(e.component, 0);
    assert!(x[0].is_finite());
    assert_eq!(e.t, 0.0, "the first substep already overflows");
    assert!(e.to_string().contains("component 0"));
    // A NaN initial state diverges at once and is left as it was.
    let mut y = [f64::NAN];
    assert!(r.advance(&mut Blowup, 0.0, &mut y, &()).is_err());
    assert!(y[0].is_nan());
}

#[test]
fn config_validation_names_the_field() {
    let bad = |rate, substeps| {
        Rk4::new(Rk4Config {
            control_rate_hz: rate,
            substeps,
        })
        .unwrap_err()
    };
    assert_eq!(bad(0.0, 10).key, "control_rate_hz");
    assert_eq!(bad(f64::NAN, 10).key, "control_rate_hz");
    assert_eq!(bad(2e6, 10).key, "control_rate_hz");
    let e = bad(1000.0, 0);
    assert_eq!(e.key, "substeps");
    assert_eq!(e.reason, "must be in [1, 100000], got 0");
    let r = rk(1000.0, 10);
    assert_eq!(r.period(), 1e-3);
    assert!((r.step_size() - 1e-4).abs() < 1e-20);
    assert_eq!(r.tick_time(1000), 1.0);
}

#[test]
fn config_reads_from_toml_and_rejects_unknown_keys() {
    let c: Rk4Config = toml::from_str("control_rate_hz = 1000.0\nsubsteps = 10").unwrap();
    assert_eq!(c.substeps, 10);
    let e =
        toml::from_str::<Rk4Config>("control_rate_hz = 1000.0\nsubsteps = 10\nh = 1").unwrap_err();
    assert!(e.to_string().contains("unknown field `h`"), "{e}");
}
