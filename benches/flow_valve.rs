//! Per-call latency of the flow and valve models (f64 and f32): one ISO 6358
//! evaluation, one 5/3 valve flow evaluation (four metering edges) and one
//! inverse map (desired flow into chamber A -> command).
//!
//! Inputs cycle through a fixed table of operating points (choked, subsonic
//! and laminar, both spool directions) so that branch prediction does not see
//! a single constant input.

use criterion::{criterion_group, criterion_main, Criterion};
use pneu::core::flow::{Iso6358, Iso6358Config};
use pneu::core::valve::{DirectionalValve, ProportionalValveConfig};
use pneu::core::Real;
use std::hint::black_box;

/// (command [V], p_a, p_b [Pa abs], demanded flow into A [kg/s]).
const POINTS: [(f64, f64, f64, f64); 8] = [
    (7.5, 3.0e5, 2.0e5, 2.0e-3),
    (2.0, 4.0e5, 1.5e5, -3.0e-3),
    (10.0, 5.99e5, 1.02e5, 1.0e-5),
    (5.0, 3.0e5, 3.0e5, 0.0),
    (6.2, 1.2e5, 5.5e5, 5.0e-3),
    (3.9, 5.0e5, 2.2e5, -1.0e-3),
    (8.8, 2.5e5, 4.0e5, 4.0e-3),
    (0.5, 1.5e5, 5.9e5, -5.0e-4),
];

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let iso = Iso6358::new(
        Iso6358Config::with_conductance_l_per_s_bar(T::of(2.6), T::of(0.4))
            .with_laminar_ratio(T::of(0.995)),
    )
    .unwrap();
    let valve = DirectionalValve::new(ProportionalValveConfig::<T>::mpye_5_1_8_hf()).unwrap();
    let pts: Vec<[T; 4]> = POINTS
        .iter()
        .map(|&(u, pa, pb, q)| [T::of(u), T::of(pa), T::of(pb), T::of(q)])
        .collect();
    let (ps, pe, temp) = (T::of(6.0e5), T::of(1.013e5), T::of(293.15));

    cycled(c, &format!("iso6358_mass_flow_bidir_{name}"), &pts, |p| {
        iso.mass_flow_bidir(black_box(ps), black_box(p[1]), black_box(temp))
    });
    cycled(c, &format!("directional_valve_flows_{name}"), &pts, |p| {
        valve.flows_command(
            black_box(p[0]),
            black_box(ps),
            black_box(pe),
            black_box(p[1]),
            black_box(p[2]),
            black_box(temp),
        )
    });
    cycled(
        c,
        &format!("directional_valve_inverse_a_{name}"),
        &pts,
        |p| {
            valve.command_for_flow_a(
                black_box(p[3]),
                black_box(ps),
                black_box(pe),
                black_box(p[1]),
                black_box(temp),
            )
        },
    );
}

/// Benchmarks `f` on the 8 points in turn (the index advances by one per
/// iteration, wrapping with a mask).
fn cycled<P, R>(c: &mut Criterion, id: &str, pts: &[P], mut f: impl FnMut(&P) -> R) {
    assert_eq!(pts.len(), 8);
    let mut i = 0usize;
    c.bench_function(id, |b| {
        b.iter(|| {
            i = (i + 1) & 7;
            black_box(f(&pts[i]))
        })
    });
}

fn benches(c: &mut Criterion) {
    bench_type::<f64>(c, "f64");
    bench_type::<f32>(c, "f32");
}

criterion_group!(flow_valve, benches);
criterion_main!(flow_valve);
