//! A `disturbance` amplitude is range-checked against the span of the
//! signal it disturbs ([`pneu_sim::plant::PlantModel::signal_spans`]), on every measured
//! signal of every case of every built-in scenario, through
//! `Simulation::new` (what `pneu-sim run` and `pneu.simulate` call before
//! anything runs): an amplitude in `(0, span]` is accepted, one above the
//! span, non-finite, zero or negative is refused with the key
//! `faults[0].amplitude`, the range and the sensor's name. A signal without
//! a span of its own takes any finite amplitude `> 0`.

use pneu_sim::fault::{FaultEventConfig, FaultType};
use pneu_sim::scenario::builtin::BUILTIN;
use pneu_sim::scenario::{ScenarioConfig, Simulation};
use proptest::prelude::*;
use std::sync::OnceLock;

/// One measured signal of one case: the case config, the sensor's name and
/// its span (`None`: no bound of its own).
struct Target {
    case: ScenarioConfig,
    sensor: String,
    span: Option<f64>,
}

/// Every measured signal of every case of every built-in scenario (built
/// once).
fn targets() -> &'static [Target] {
    static TARGETS: OnceLock<Vec<Target>> = OnceLock::new();
    TARGETS.get_or_init(collect_targets)
}

fn collect_targets() -> Vec<Target> {
    let mut out = Vec::new();
    for b in BUILTIN {
        let cfg = ScenarioConfig::from_toml(b.toml, &[]).unwrap();
        for (_, case) in cfg.expand_cases().unwrap() {
            let sim = Simulation::new(&case).unwrap();
            let plant = case.plant.build().unwrap();
            let spans = plant.signal_spans();
            assert_eq!(spans.len(), plant.signal_names().len(), "{}", b.name);
            let measured = sim
                .channels()
                .into_iter()
                .find(|(topic, _)| *topic == "/measurement")
                .map(|(_, fields)| fields)
                .unwrap();
            assert!(!measured.is_empty(), "{}", b.name);
            for sensor in measured {
                let i = plant
                    .signal_names()
                    .iter()
                    .position(|n| *n == sensor)
                    .unwrap();
                out.push(Target {
                    case: case.clone(),
                    sensor,
                    span: spans[i],
                });
            }
        }
    }
    out
}

/// `Simulation::new` of the target's case with one disturbance of
/// `amplitude` on the target's sensor.
fn build(t: &Target, amplitude: f64) -> Result<(), pneu_sim::SimConfigError> {
    let mut case = t.case.clone();
    case.faults = vec![FaultEventConfig {
        kind: FaultType::Disturbance,
        target: t.sensor.clone(),
        start_s: 0.0,
        end_s: None,
        amplitude: Some(amplitude),
        probability: Some(0.5),
        value: None,
        fraction: None,
        cause: None,
    }];
    Simulation::new(&case).map(|_| ())
}

/// Refused with the key (zero, negative and non-finite amplitudes).
fn refused(t: &Target, amplitude: f64) {
    let e = build(t, amplitude).expect_err(&format!("{} accepted {amplitude}", t.sensor));
    assert_eq!(e.key, "faults[0].amplitude", "{e}");
}

#[test]
fn every_measured_signal_of_the_position_and_pressure_scenarios_has_a_span() {
    let targets = targets();
    for t in targets {
        if ["x", "p_a", "p_b", "tof", "theta", "pressure"].contains(&t.sensor.as_str()) {
            let span = t
                .span
                .unwrap_or_else(|| panic!("`{}` has no span", t.sensor));
            assert!(span.is_finite() && span > 0.0, "{}: {span}", t.sensor);
        }
    }
    assert!(targets.iter().any(|t| t.sensor == "tof"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Inside `(0, span]`: accepted; above the span (up to 1e300), zero,
    /// negative or non-finite: refused with the key.
    #[test]
    fn amplitudes_inside_the_span_are_accepted_and_outside_refused(
        fraction in 1e-9..=1.0f64,
        excess in prop_oneof![1e-6..1.0f64, 1.0..1e6f64, Just(1e300)],
        negative in 1e-12..1e300f64,
    ) {
        for t in targets() {
            match t.span {
                Some(span) => {
                    let inside = span * fraction;
                    prop_assert!(build(t, inside).is_ok(), "{} refused {inside}", t.sensor);
                    prop_assert!(build(t, span).is_ok(), "{} refused its span", t.sensor);
                    let outside = span * (1.0 + excess);
                    let e = build(t, outside).unwrap_err();
                    prop_assert_eq!(&e.key, "faults[0].amplitude");
                    prop_assert!(
                        e.reason.contains(&format!("(the span of sensor `{}`)", t.sensor)),
                        "{}", e
                    );
                    // The message states the interval 0 is outside of.
                    for refused_end in [0.0, outside] {
                        let e = build(t, refused_end).unwrap_err();
                        prop_assert!(e.reason.starts_with("must be in (0, "), "{}", e);
                    }
                }
                None => {
                    let any = fraction * 1e300;
                    prop_assert!(build(t, any).is_ok(), "{} refused {any}", t.sensor);
                }
            }
            for bad in [0.0, -negative, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                refused(t, bad);
            }
        }
    }
}
