//! Per-tick cost of SYNC's controllers for one cylinder: the ARC motion
//! controller (chamber A: backstepping, d_F0 / d_pa0 adaptation, C_q RLS)
//! plus the ARC pressure controller (chamber B), f64 and f32.
//!
//! Inputs: 1024 ticks recorded from a closed loop (the two controllers on a
//! rodless-cylinder plant built here from pneu-core's models, RK4 at 10 kHz,
//! seeded sensor noise), along a sine reference whose period is the
//! recording, after a 3 s transient; the benchmarked controllers replay them,
//! so estimates and filters see realistic, consistent data.
//!
//! `cargo bench --bench control_arc -- --warm-up-time 1 --measurement-time 3`

mod support;

use criterion::Criterion;
use pneu::core::chamber::{Cylinder, Polytropic};
use pneu::core::consts::P_ATM;
use pneu::core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu::core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu::core::friction::{Piston, PistonConfig, Stribeck};
use pneu::core::trajectory::{Sine, SineConfig, Trajectory};
use pneu::core::valve::ChamberValve;
use pneu::core::Real;
use pneu_testkit::SplitMix64;
use std::hint::black_box;

const SAMPLES: usize = 1024;
const DT: f64 = 1.0e-3;

/// The nominal plant of the controllers' sync_paper presets: state
/// [x, v, p_a, p_b], supply 0.5 MPa gauge.
struct Plant {
    cyl: Cylinder<f64>,
    poly: Polytropic<f64>,
    valve: ChamberValve<f64>,
    friction: Stribeck<f64>,
    piston: Piston<f64>,
    p_s: f64,
    s: [f64; 4],
}

impl Plant {
    fn new(m: &ArcMotionConfig<f64>, s: [f64; 4]) -> Self {
        Self {
            cyl: Cylinder::new(m.cylinder).unwrap(),
            poly: Polytropic::new(m.gas).unwrap(),
            valve: ChamberValve::new(m.valve).unwrap(),
            friction: Stribeck::new(m.friction).unwrap(),
            piston: Piston::new(PistonConfig::rodless(m.cylinder.area, m.mass, 0.0)).unwrap(),
            p_s: P_ATM + 5.0e5,
            s,
        }
    }

    fn deriv(&self, s: &[f64; 4], u: [f64; 2]) -> [f64; 4] {
        let [x, v, pa, pb] = *s;
        let t = self.poly.config().temperature;
        let vol = self.cyl.volumes(x, v);
        // One chamber's pressure rate at command `u`, pressure `p`.
        let rate = |u, p, volume, volume_rate| {
            let f = self.valve.flow_command(u, self.p_s, P_ATM, p, t);
            self.poly
                .pressure_rate(p, f.inflow(), f.outflow(), volume, volume_rate)
        };
        let dpa = rate(u[0], pa, vol.volume_a, vol.volume_rate_a);
        let dpb = rate(u[1], pb, vol.volume_b, vol.volume_rate_b);
        let a = self.piston.motion(&self.friction, x, v, pa, pb, 0.0);
        [v, a.acceleration, dpa, dpb]
    }

    /// One control period in 10 RK4 steps.
    fn advance(&mut self, u: [f64; 2]) {
        let h = DT / 10.0;
        for _ in 0..10 {
            let s = self.s;
            let at = |k: &[f64; 4], f: f64| core::array::from_fn(|i| s[i] + k[i] * f);
            let k1 = self.deriv(&s, u);
            let k2 = self.deriv(&at(&k1, h / 2.0), u);
            let k3 = self.deriv(&at(&k2, h / 2.0), u);
            let k4 = self.deriv(&at(&k3, h), u);
            for i in 0..4 {
                self.s[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
            }
        }
    }
}

type Tick = (CylinderMeasurement<f64>, ArcMotionReference<f64>);

/// Records the inputs of `SAMPLES` closed-loop ticks (see the module docs).
fn record() -> Vec<Tick> {
    let mc = ArcMotionConfig::<f64>::sync_paper();
    let mut motion = ArcMotion::new(mc).unwrap();
    let mut pressure = ArcPressure::new(ArcPressureConfig::<f64>::sync_paper()).unwrap();
    let counter = PressureReference::constant_gauge(2.0e5, P_ATM);
    let sine = Sine::new(SineConfig {
        amplitude: 0.1,
        frequency_hz: 1.0 / (SAMPLES as f64 * DT),
        phase: 0.0,
        offset: 0.25,
    })
    .unwrap();
    let mut plant = Plant::new(&mc, [0.25, 0.0, counter.p, counter.p]);
    let mut rng = SplitMix64(0x5EED_0000);
    let warmup = 3 * SAMPLES;
    let mut out = Vec::with_capacity(SAMPLES);
    for k in 0..warmup + SAMPLES {
        let [x, v, p_a, p_b] = plant.s;
        // MTS-class position noise (2 um), velocity 1 mm/s, pressures 300 Pa.
        let meas = CylinderMeasurement {
            x: x + 2.0e-6 * rng.next_signed(),
            v: v + 1.0e-3 * rng.next_signed(),
            p_a: p_a + 300.0 * rng.next_signed(),
            p_b: p_b + 300.0 * rng.next_signed(),
            p_s: plant.p_s + 300.0 * rng.next_signed(),
        };
        let reference = ArcMotionReference {
            motion: sine.sample(k as f64 * DT),
            counter,
        };
        let um = motion.update(&meas, &reference, DT).command;
        let up = pressure.update(&meas, &counter, DT).command;
        plant.advance([um, up]);
        if k >= warmup {
            out.push((meas, reference));
        }
    }
    out
}

fn convert<T: Real>(data: &[Tick]) -> Vec<(CylinderMeasurement<T>, ArcMotionReference<T>)> {
    data.iter()
        .map(|(m, r)| {
            (
                CylinderMeasurement {
                    x: T::of(m.x),
                    v: T::of(m.v),
                    p_a: T::of(m.p_a),
                    p_b: T::of(m.p_b),
                    p_s: T::of(m.p_s),
                },
                ArcMotionReference {
                    motion: pneu::core::trajectory::RefSample {
                        pos: T::of(r.motion.pos),
                        vel: T::of(r.motion.vel),
                        acc: T::of(r.motion.acc),
                        jerk: T::of(r.motion.jerk),
                    },
                    counter: PressureReference {
                        p: T::of(r.counter.p),
                        rate: T::of(r.counter.rate),
                    },
                },
            )
        })
        .collect()
}

/// The pair through the full `update`, in precision `name`.
fn bench_pair<T: Real>(c: &mut Criterion, name: &str) {
    let data = convert::<T>(&record());
    let mut motion = ArcMotion::new(ArcMotionConfig::<T>::sync_paper()).unwrap();
    let mut pressure = ArcPressure::new(ArcPressureConfig::<T>::sync_paper()).unwrap();
    let dt = T::of(DT);
    let id = format!("control_arc/motion+pressure {name}");
    support::cycled(c, &id, &data, |_, (meas, reference)| {
        let m = motion.update(black_box(meas), black_box(reference), black_box(dt));
        let p = pressure.update(
            black_box(meas),
            black_box(&reference.counter),
            black_box(dt),
        );
        // By reference: the outputs (with every diagnostic) stay in place
        // instead of being copied into the black box.
        black_box(&m);
        black_box(&p);
    });
}

/// The f64 pair through the commands-only `update_commands` (the same
/// commands and state as `update`, without the diagnostics), then the two
/// controllers' full `update` separately, to see where the time goes.
fn bench_commands_and_parts(c: &mut Criterion) {
    let data = record();
    let mut motion = ArcMotion::new(ArcMotionConfig::<f64>::sync_paper()).unwrap();
    let mut pressure = ArcPressure::new(ArcPressureConfig::<f64>::sync_paper()).unwrap();
    let id = "control_arc/motion+pressure commands-only f64";
    support::cycled(c, id, &data, |_, (meas, reference)| {
        let m = motion.update_commands(black_box(meas), black_box(reference), black_box(DT));
        let p = pressure.update_commands(
            black_box(meas),
            black_box(&reference.counter),
            black_box(DT),
        );
        black_box((m, p));
    });
    let mut motion = ArcMotion::new(ArcMotionConfig::<f64>::sync_paper()).unwrap();
    let mut pressure = ArcPressure::new(ArcPressureConfig::<f64>::sync_paper()).unwrap();
    support::cycled(
        c,
        "control_arc/motion only f64",
        &data,
        |_, (meas, reference)| {
            black_box(&motion.update(black_box(meas), black_box(reference), black_box(DT)));
        },
    );
    support::cycled(
        c,
        "control_arc/pressure only f64",
        &data,
        |_, (meas, reference)| {
            black_box(&pressure.update(
                black_box(meas),
                black_box(&reference.counter),
                black_box(DT),
            ));
        },
    );
}

support::full_and_commands_main!(bench_pair, bench_commands_and_parts);
