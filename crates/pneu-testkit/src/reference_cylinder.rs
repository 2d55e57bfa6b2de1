//! The reference-cylinder benchmark's model written out with std math
//! (docs/reference-cylinder.md; the values of
//! `scenarios/reference-cylinder.toml`), independent of pneu's chamber,
//! flow and friction models: the plant's unit test compares its
//! right-hand side with [`rhs`] state by state, the benchmark test
//! integrates [`rhs`] with its own RK4.

/// `d/dt [x, v, p_a, p_b]` for the command `u` in [-1, 1] (u >= 0:
/// supply -> a, b -> exhaust; u < 0 the reverse). An open connection whose
/// downstream pressure is above its upstream one (a back flow, which the
/// benchmark's flow law leaves undefined) calls `back_flow` and carries no
/// flow.
pub fn rhs(s: [f64; 4], u: f64, back_flow: &mut impl FnMut()) -> [f64; 4] {
    // R [J/(kg K)], T and the ISO 6358 T0 [K], rho0 [kg/m^3]; supply and
    // exhaust [Pa abs], critical ratio b; area [m^2], stroke [m], dead
    // volume [m^3], mass [kg], end-stop stiffness [N/m]; the conductance at
    // |u| = 1 [m^3/(s Pa)].
    let (r, t, t0, rho0): (f64, f64, f64, f64) = (287.0, 293.15, 293.15, 1.185);
    let (ps, pe, b) = (6.0e5, 1.013e5, 0.3);
    let (a, l, v0, m, k) = (4.91e-4, 0.2, 1.0e-5, 1.0, 1.0e6);
    let [x, v, pa, pb] = s;
    let c = 1.0e-8 * u.abs();
    let mut q = |up: f64, down: f64| {
        if down > up {
            back_flow();
            return 0.0;
        }
        let ratio = down / up;
        let f = if ratio <= b {
            1.0
        } else {
            (1.0 - ((ratio - b) / (1.0 - b)).powi(2)).sqrt()
        };
        c * rho0 * (t0 / t).sqrt() * up * f
    };
    let (qa_in, qa_out, qb_in, qb_out) = if u >= 0.0 {
        (q(ps, pa), 0.0, 0.0, q(pb, pe))
    } else {
        (0.0, q(pa, pe), q(ps, pb), 0.0)
    };
    let va = v0 + a * x;
    let vb = v0 + a * (l - x);
    let dpa = r * t / va * (1.4 * qa_in - qa_out) - 1.2 * pa * a * v / va;
    let dpb = r * t / vb * (1.4 * qb_in - qb_out) + 1.2 * pb * a * v / vb;
    let friction = (20.0 + 10.0 * (-(v / 0.01).powi(2)).exp()) * (v / 1e-3).tanh() + 50.0 * v;
    let stop = if x < 0.0 {
        -k * x
    } else if x > l {
        -k * (x - l)
    } else {
        0.0
    };
    [v, (a * (pa - pb) - friction + stop) / m, dpa, dpb]
}
