extern crate std;
use crate::chamber::{Cylinder, CylinderConfig, Polytropic, PolytropicConfig};
use crate::control::arc_pressure::{CylinderMeasurement, PressureReference};
use crate::friction::{Piston, PistonConfig, Stribeck, StribeckConfig};
use crate::num::Real;
use crate::valve::{ChamberValve, ProportionalValveConfig};

/// Plant parameters (true values).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlantConfig<T> {
    pub cylinder: CylinderConfig<T>,
    pub gas: PolytropicConfig<T>,
    pub valve_a: ProportionalValveConfig<T>,
    pub valve_b: ProportionalValveConfig<T>,
    pub friction: StribeckConfig<T>,
    pub mass: T,
    /// External force against +x \[N\].
    pub load: T,
    /// Additive pressure-rate disturbances [Pa/s].
    pub d_pa: T,
    pub d_pb: T,
    pub p_s: T,
    pub p_atm: T,
}

impl<T: Real> PlantConfig<T> {
    /// The nominal plant of `ArcMotionConfig::sync_paper()`: supply
    /// 0.5 MPa gauge.
    pub fn sync_paper() -> Self {
        let m = super::ArcMotionConfig::<T>::sync_paper();
        Self {
            cylinder: m.cylinder,
            gas: m.gas,
            valve_a: m.valve,
            valve_b: m.valve,
            friction: m.friction,
            mass: m.mass,
            load: T::zero(),
            d_pa: T::zero(),
            d_pb: T::zero(),
            p_s: T::of(5.0e5 + crate::consts::P_ATM),
            p_atm: T::of(crate::consts::P_ATM),
        }
    }

    /// Scales both valves' conductances (full opening and leak) by `f`.
    pub fn scale_conductance(mut self, f: T) -> Self {
        for v in [&mut self.valve_a, &mut self.valve_b] {
            v.flow.conductance *= f;
            v.leak_conductance *= f;
        }
        self
    }
}

/// State [x, v, p_a, p_b], RK4.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Plant<T> {
    pub cfg: PlantConfig<T>,
    cyl: Cylinder<T>,
    poly: Polytropic<T>,
    va: ChamberValve<T>,
    vb: ChamberValve<T>,
    fr: Stribeck<T>,
    piston: Piston<T>,
    pub state: [T; 4],
}

impl<T: Real> Plant<T> {
    pub fn new(cfg: PlantConfig<T>, state: [T; 4]) -> Self {
        Self {
            cfg,
            cyl: Cylinder::new(cfg.cylinder).unwrap(),
            poly: Polytropic::new(cfg.gas).unwrap(),
            va: ChamberValve::new(cfg.valve_a).unwrap(),
            vb: ChamberValve::new(cfg.valve_b).unwrap(),
            fr: Stribeck::new(cfg.friction).unwrap(),
            piston: Piston::new(PistonConfig {
                p_atm: cfg.p_atm,
                ..PistonConfig::rodless(cfg.cylinder.area, cfg.mass, T::zero())
            })
            .unwrap(),
            state,
        }
    }

    /// Acceleration at a state (for checks).
    pub fn deriv(&self, s: &[T; 4], u_a: T, u_b: T) -> [T; 4] {
        let c = &self.cfg;
        let [x, v, pa, pb] = *s;
        let temp = c.gas.temperature;
        let vol = self.cyl.volumes(x, v);
        let fa = self.va.flow_command(u_a, c.p_s, c.p_atm, pa, temp);
        let fb = self.vb.flow_command(u_b, c.p_s, c.p_atm, pb, temp);
        let dpa = self.poly.pressure_rate(
            pa,
            fa.inflow(),
            fa.outflow(),
            vol.volume_a,
            vol.volume_rate_a,
        ) + c.d_pa;
        let dpb = self.poly.pressure_rate(
            pb,
            fb.inflow(),
            fb.outflow(),
            vol.volume_b,
            vol.volume_rate_b,
        ) + c.d_pb;
        // End stops: stiff spring and damper outside [0, L].
        let (k_stop, c_stop) = (T::of(1.0e6), T::of(2.0e3));
        let l = c.cylinder.stroke;
        let stop = if x < T::zero() {
            k_stop * x + c_stop * v
        } else if x > l {
            k_stop * (x - l) + c_stop * v
        } else {
            T::zero()
        };
        let m = self.piston.motion(&self.fr, x, v, pa, pb, c.load + stop);
        [v, m.acceleration, dpa, dpb]
    }

    /// One RK4 step of `h` with the commands held.
    pub fn step(&mut self, u_a: T, u_b: T, h: T) {
        let s = self.state;
        let add = |a: &[T; 4], b: &[T; 4], f: T| -> [T; 4] {
            [
                a[0] + b[0] * f,
                a[1] + b[1] * f,
                a[2] + b[2] * f,
                a[3] + b[3] * f,
            ]
        };
        let half = h * T::of(0.5);
        let k1 = self.deriv(&s, u_a, u_b);
        let k2 = self.deriv(&add(&s, &k1, half), u_a, u_b);
        let k3 = self.deriv(&add(&s, &k2, half), u_a, u_b);
        let k4 = self.deriv(&add(&s, &k3, h), u_a, u_b);
        let sixth = h / T::of(6.0);
        for i in 0..4 {
            self.state[i] += sixth * (k1[i] + (k2[i] + k3[i]) * T::of(2.0) + k4[i]);
        }
    }

    /// Advances one control period `dt` in `n` RK4 substeps.
    pub fn advance(&mut self, u_a: T, u_b: T, dt: T, n: usize) {
        let h = dt / T::of(n as f64);
        for _ in 0..n {
            self.step(u_a, u_b, h);
        }
    }

    pub fn measure(&self) -> CylinderMeasurement<T> {
        let [x, v, p_a, p_b] = self.state;
        CylinderMeasurement {
            x,
            v,
            p_a,
            p_b,
            p_s: self.cfg.p_s,
        }
    }
}

/// The counter-pressure reference of the ARC tests: 0.2 MPa gauge,
/// constant.
pub(crate) fn p_bd<T: Real>() -> PressureReference<T> {
    PressureReference::constant_gauge(T::of(2.0e5), T::of(crate::consts::P_ATM))
}

/// One input of the ARC controllers' hostile property tests: mostly a
/// plausible magnitude (unit scale or a pressure), else any float, NaN or
/// zero.
pub(crate) fn any_input() -> impl proptest::strategy::Strategy<Value = f64> {
    use proptest::prelude::*;
    prop_oneof![
        3 => -1.0f64..1.0,
        3 => 0.0f64..8.0e5,
        1 => prop::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(0.0),
    ]
}

/// Asserts that `built` is the error at key path `path` of kind `kind`.
pub(crate) fn assert_error_at<C: core::fmt::Debug>(
    built: Result<C, crate::error::ConfigError>,
    path: &str,
    kind: crate::error::ErrorKind,
) {
    let e = built.unwrap_err();
    assert!(e.is_at(path), "{e} is not at {path}");
    assert_eq!(e.kind, kind, "{e}");
}

/// Runs of 1 to 39 ticks of `N` inputs each, every input [`any_input`].
pub(crate) fn hostile_ticks<const N: usize>(
) -> impl proptest::strategy::Strategy<Value = std::vec::Vec<[f64; N]>> {
    proptest::collection::vec(proptest::array::uniform(any_input()), 1..40)
}

/// The cylinder measurement `(x, v, p_a, p_b, p_s)` of `t[0..5]`.
pub(crate) fn measurement(t: &[f64]) -> CylinderMeasurement<f64> {
    CylinderMeasurement {
        x: t[0],
        v: t[1],
        p_a: t[2],
        p_b: t[3],
        p_s: t[4],
    }
}

/// The first bad ticks of an ARC controller `$ctl` that has run good ticks
/// at measurement `$meas` and reference `$r`: the bad measurement `$bad`
/// (flagged bad input and bad measurement) and a zero period (flagged bad
/// period) hold the last command; a NaN period latches (flagged) and gives
/// the safe command `$safe`. Evaluates to the output of the first.
macro_rules! assert_hold_then_latch {
    ($ctl:expr, $bad:expr, $meas:expr, $r:expr, $safe:expr) => {{
        use crate::control::fault::FaultFlags;
        let last = $ctl.last_command();
        let o1 = $ctl.update(&$bad, &$r, 1e-3);
        assert_eq!(o1.command, last);
        assert!(o1
            .diag
            .flags
            .contains(FaultFlags::BAD_INPUT | FaultFlags::BAD_MEASUREMENT));
        let o2 = $ctl.update(&$meas, &$r, 0.0);
        assert_eq!(o2.command, last);
        assert!(o2.diag.flags.contains(FaultFlags::BAD_PERIOD));
        let o3 = $ctl.update(&$meas, &$r, f64::NAN);
        assert!(o3
            .diag
            .flags
            .contains(FaultFlags::BAD_PERIOD | FaultFlags::LATCHED));
        assert_eq!(o3.command, $safe);
        o1
    }};
}
pub(crate) use assert_hold_then_latch;
