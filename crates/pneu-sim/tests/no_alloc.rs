//! The per-tick paths allocate nothing, and the log's memory stays flat as
//! the run grows. One test function: the allocation counters are
//! process-wide, and tests in parallel threads would disturb each other.

use pneu_sim::fault::{FaultEventConfig, FaultSchedule, FaultTargets, FaultType};
use pneu_sim::log::{LogOptions, McapLogger};
use pneu_sim::metrics::Metrics;
use pneu_sim::rk4::{Rk4, Rk4Config, System};
use pneu_sim::sensor::{Sensor, SensorConfig};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System as SystemAlloc;

#[global_allocator]
static GLOBAL: &StatsAlloc<SystemAlloc> = &INSTRUMENTED_SYSTEM;

/// A damped oscillator driven by the held input.
struct Plant;
impl System<4> for Plant {
    type Input = [f64; 2];
    fn derivative(&self, _t: f64, x: &[f64; 4], u: &[f64; 2]) -> [f64; 4] {
        [x[1], -x[0] - 0.1 * x[1] + u[0], x[3], -4.0 * x[2] + u[1]]
    }
    fn project(&mut self, _t: f64, x: &mut [f64; 4]) {
        x[0] = x[0].clamp(-1.0, 1.0);
    }
}

fn event(kind: FaultType, target: &str, start_s: f64) -> FaultEventConfig {
    FaultEventConfig {
        kind,
        target: target.into(),
        start_s,
        end_s: Some(start_s + 0.2),
        amplitude: None,
        probability: None,
        value: None,
        fraction: None,
        cause: None,
    }
}

/// Builds the hot-path objects (allocating), then runs one simulated second
/// of ticks inside a counting region; returns the fault transitions seen and
/// the allocation counts of the ticks alone.
fn one_second_of_ticks() -> (usize, stats_alloc::Stats) {
    // --- setup (allocates) ---
    let rk = Rk4::new(Rk4Config {
        control_rate_hz: 1000.0,
        substeps: 10,
    })
    .unwrap();
    let mut plant = Plant;
    let mut x = [0.1, 0.0, 0.0, 0.0];
    let tof = SensorConfig {
        resolution: 1e-3,
        noise_std: 2e-3,
        delay_ticks: 7,
        update_rate_hz: Some(30.0),
    };
    let mut s_tof = Sensor::new(&tof, rk.period(), 1).unwrap();
    let mut s_x = Sensor::new(
        &SensorConfig {
            resolution: 1e-7,
            ..SensorConfig::default()
        },
        rk.period(),
        2,
    )
    .unwrap();
    let targets = FaultTargets {
        sensors: &["x", "tof"],
        loads: &["load"],
        supplies: &["supply"],
        valves: &["u"],
    };
    let mut dist = event(FaultType::Disturbance, "tof", 0.1);
    dist.amplitude = Some(0.05);
    dist.probability = Some(0.5);
    let mut load = event(FaultType::LoadStep, "load", 0.3);
    load.value = Some(0.9);
    let mut supply = event(FaultType::SupplyDrop, "supply", 0.5);
    supply.fraction = Some(0.5);
    let cfgs = [
        event(FaultType::Dropout, "x", 0.05),
        event(FaultType::StuckSensor, "x", 0.4),
        dist,
        load,
        supply,
        event(FaultType::StuckValve, "u", 0.6),
    ];
    let mut faults = FaultSchedule::new(&cfgs, &targets, 3).unwrap();
    let mut flags = vec![0.0; cfgs.len()];
    let mut metrics = Metrics::new();
    let err = metrics.tracking_error("cyl1", "m", 1.0).unwrap();
    let u_id = metrics.control_input("cyl1", "u").unwrap();

    // --- one second of ticks: nothing may allocate ---
    let region = Region::new(GLOBAL);
    let mut transitions = 0;
    for k in 0..1000u64 {
        let t = rk.tick_time(k);
        transitions += faults.update(t).len();
        let y = faults.apply_sensor(0, s_x.sample(x[0]));
        let d = faults.apply_sensor(1, s_tof.sample(x[2]));
        let u = faults.apply_command(0, -2.0 * (y.unwrap_or(0.0) - 0.2));
        let l = faults.load(0, 0.5);
        let p = faults.supply_pressure(0, 7e5, 1e5);
        faults.write_flags(&mut flags);
        rk.advance(&mut plant, t, &mut x, &[u, l + d.unwrap_or(0.0) + p * 1e-6])
            .unwrap();
        metrics.push(err, x[0] - 0.2);
        metrics.push(u_id, u);
    }
    (transitions, region.change())
}

#[test]
fn hot_paths_do_not_allocate_and_the_log_stays_flat() {
    // The counters are process-wide and the test harness's main thread may
    // allocate now and then while the test runs, so the ticks are run three
    // times and the quietest run must show zero: an allocation on the hot
    // path would show in every run.
    let runs: Vec<_> = (0..3).map(|_| one_second_of_ticks()).collect();
    for (transitions, _) in &runs {
        assert_eq!(*transitions, 12, "every fault started and ended");
    }
    let change = runs
        .iter()
        .map(|(_, c)| *c)
        .min_by_key(|c| (c.allocations, c.reallocations, c.bytes_allocated))
        .unwrap();
    assert_eq!(
        (
            change.allocations,
            change.reallocations,
            change.bytes_allocated
        ),
        (0, 0, 0),
        "{change:?}"
    );

    // --- the log: flat memory over a long run ---
    let dir = tempfile::tempdir().unwrap();
    // 256 KiB chunks: many chunks in a short (debug-build) test.
    let opts = LogOptions {
        chunk_size_bytes: 256 << 10,
        ..LogOptions::default()
    };
    let mut log = McapLogger::create_with(dir.path().join("long.mcap"), opts).unwrap();
    let groups: [(&str, &[&str]); 3] = [
        ("/plant", &["x", "v", "p_a", "p_b"]),
        ("/measurement", &["x", "p_a", "p_b"]),
        ("/command", &["u"]),
    ];
    let ids: Vec<_> = groups
        .iter()
        .map(|(t, f)| log.add_channel(t, f).unwrap())
        .collect();
    let write_ticks = |log: &mut McapLogger, from: u64, to: u64| {
        for k in from..to {
            let t = k as f64 * 1e-3;
            let v = [t.sin(), t.cos(), 3e5 + t, 2e5 - t];
            for (id, (_, f)) in ids.iter().zip(groups) {
                log.write(*id, t, &v[..f.len()]).unwrap();
            }
        }
    };
    // Warm up past the first chunks, then measure 10 times as many ticks.
    write_ticks(&mut log, 0, 10_000);
    let region = Region::new(GLOBAL);
    write_ticks(&mut log, 10_000, 110_000);
    let change = region.change();
    // stats_alloc books reallocation growth and shrinkage into these two.
    let net = change.bytes_allocated as i64 - change.bytes_deallocated as i64;
    let summary = log.finish().unwrap();
    assert_eq!(summary.messages["/plant"], 110_000);
    eprintln!("log, 100000 ticks x 3 channels: {change:?}, net {net} bytes");
    // 100k ticks x ~190 bytes of JSON is ~75 chunks of 256 KiB; the 19 MB
    // of JSON written stay on disk, not in memory. What may differ between
    // the start and the end of the window: the chunk index (about a
    // hundred bytes per chunk) and the buffers of the chunk being filled
    // (records, compressed bytes, message indexes), each under a chunk's
    // size. Measured: a net change of -11 kB (debug).
    assert!(net < 1536 * 1024, "net growth {net} bytes: {change:?}");
    // Allocations happen per chunk (buffers, message-index vectors), not
    // per message: measured 1546 allocations and 6541 reallocations for
    // 300000 messages in ~75 chunks.
    assert!(
        change.allocations + change.reallocations < 300_000 / 20,
        "{change:?}"
    );
}
