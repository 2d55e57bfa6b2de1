//! The per-tick paths allocate nothing, the log's memory stays flat as the
//! run grows, and the scenario run loop allocates nothing per tick; counted
//! with pneu-testkit's counting global allocator (one binary for all: a
//! global allocator is per binary), each counting section serialised by
//! [`pneu_testkit::alloc`].

use pneu_sim::config::Override;
use pneu_sim::fault::{FaultEventConfig, FaultSchedule, FaultTargets, FaultType};
use pneu_sim::log::{LogOptions, McapLogger, SignalSink};
use pneu_sim::metrics::{MetricId, Metrics};
use pneu_sim::rk4::{Rk4, Rk4Config, System};
use pneu_sim::scenario::builtin::load_builtin;
use pneu_sim::scenario::{RunOptions, Simulation};
use pneu_sim::sensor::{Sensor, SensorConfig};
use pneu_testkit::alloc::{count_once, quietest};

pneu_testkit::counting_allocator!();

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

/// The hot-path objects.
struct Hot {
    rk: Rk4,
    plant: Plant,
    x: [f64; 4],
    s_tof: Sensor,
    s_x: Sensor,
    faults: FaultSchedule,
    flags: Vec<f64>,
    metrics: Metrics,
    err: MetricId,
    u_id: MetricId,
}

/// Builds the hot-path objects (allocating).
fn build() -> Hot {
    let rk = Rk4::new(Rk4Config {
        control_rate_hz: 1000.0,
        substeps: 10,
    })
    .unwrap();
    let tof = SensorConfig {
        resolution: 1e-3,
        noise_std: 2e-3,
        delay_ticks: 7,
        update_rate_hz: Some(30.0),
    };
    let s_tof = Sensor::new(&tof, rk.period(), 1).unwrap();
    let s_x = Sensor::new(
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
        ..FaultTargets::default()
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
    let faults = FaultSchedule::new(&cfgs, &targets, 3).unwrap();
    let flags = vec![0.0; 1];
    let mut metrics = Metrics::new();
    let err = metrics.tracking_error("cyl1", "m", 1.0).unwrap();
    let u_id = metrics.control_input("cyl1", "u").unwrap();
    Hot {
        rk,
        plant: Plant,
        x: [0.1, 0.0, 0.0, 0.0],
        s_tof,
        s_x,
        faults,
        flags,
        metrics,
        err,
        u_id,
    }
}

impl Hot {
    /// One simulated second of ticks; returns the fault transitions seen.
    fn one_second_of_ticks(&mut self) -> usize {
        let faults = &mut self.faults;
        let x = &mut self.x;
        let mut transitions = 0;
        for k in 0..1000u64 {
            let t = self.rk.tick_time(k);
            transitions += faults.update(t).len();
            let y = faults.apply_sensor(0, self.s_x.sample(x[0]));
            let d = faults.apply_sensor(1, self.s_tof.sample(x[2]));
            let u = faults.apply_command(0, -2.0 * (y.unwrap_or(0.0) - 0.2));
            let l = faults.load(0, 0.5);
            let p = faults.supply_pressure(0, 7e5, 1e5);
            self.flags[0] = faults.active().len() as f64;
            self.rk
                .advance(&mut self.plant, t, x, &[u, l + d.unwrap_or(0.0) + p * 1e-6])
                .unwrap();
            self.metrics.push(self.err, x[0] - 0.2);
            self.metrics.push(self.u_id, u);
        }
        transitions
    }
}

#[test]
fn hot_paths_do_not_allocate_and_the_log_stays_flat() {
    // The ticks are run three times and the quietest run must show zero: an
    // allocation on the hot path would show in every run.
    let change = quietest(3, build, |h| {
        let transitions = h.one_second_of_ticks();
        assert_eq!(transitions, 12, "every fault started and ended");
    });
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
    let groups: [(&str, &[&str]); 3] = [
        ("/plant", &["x", "v", "p_a", "p_b"]),
        ("/measurement", &["x", "p_a", "p_b"]),
        ("/command", &["u"]),
    ];
    let write_ticks = |(log, ids): &mut (McapLogger, Vec<_>), from: u64, to: u64| {
        for k in from..to {
            let t = k as f64 * 1e-3;
            let v = [t.sin(), t.cos(), 3e5 + t, 2e5 - t];
            for (id, (_, f)) in ids.iter().zip(groups) {
                log.write(*id, t, &v[..f.len()]).unwrap();
            }
        }
    };
    // Open the log and warm up past the first chunks, then measure 10 times
    // as many ticks.
    let open = || {
        let mut log = McapLogger::create_with(dir.path().join("long.mcap"), opts).unwrap();
        let ids: Vec<_> = groups
            .iter()
            .map(|(t, f)| log.add_channel(t, f).unwrap())
            .collect();
        let mut state = (log, ids);
        write_ticks(&mut state, 0, 10_000);
        state
    };
    let ((mut log, _), change) = count_once(open, |state| write_ticks(state, 10_000, 110_000));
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

/// Heap allocations and reallocations of the quietest of three runs of the
/// built-in `scenario` over `duration` seconds (setup outside the count;
/// the harness's own thread may allocate now and then, it can only add),
/// and the ticks run.
fn allocations(scenario: &str, duration: &str) -> (usize, u64) {
    // Noisy, quantised and delayed sensors exercise the sensor path too.
    let sets: Vec<String> = if scenario == "reference-cylinder" {
        vec![
            format!("duration_s={duration}"),
            "sensors.x.noise_std=1e-5".into(),
            "sensors.x.resolution=1e-6".into(),
            "sensors.v.delay_ticks=3".into(),
            "sensors.p_a.update_rate_hz=100".into(),
        ]
    } else {
        // The other built-ins already have noisy, quantised (and, for the
        // ToF, slower) sensors in their files.
        vec![format!("duration_s={duration}")]
    };
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let build = || Some(Simulation::new(&load_builtin(scenario, &o).unwrap()).unwrap());
    let mut ticks = 0;
    let stats = quietest(3, build, |sim| {
        if let Some(sim) = sim.take() {
            ticks = sim.run_unlogged(RunOptions::default()).unwrap().ticks;
        }
    });
    (stats.allocations + stats.reallocations, ticks)
}

#[test]
fn run_loop_allocations_do_not_grow_with_the_tick_count() {
    for scenario in [
        "reference-cylinder",
        "soft-rotary",
        "sync-step",
        "vertical-poly",
    ] {
        let (short, n_short) = allocations(scenario, "0.2");
        let (long, n_long) = allocations(scenario, "2.0");
        assert_eq!((n_short, n_long), (200, 2000));
        assert_eq!(
            short, long,
            "{scenario} allocations: {short} for 200 ticks, {long} for 2000"
        );
    }
}
