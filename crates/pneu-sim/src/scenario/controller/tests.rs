use super::*;

/// One tick of `ctl` at time `t` \[s\] on plain slices: the reference and
/// measurements given, the commands, estimates and diagnostics written
/// (for the adapters' tests).
pub(crate) fn tick_into(
    ctl: &mut dyn Controller,
    t: f64,
    reference: &[f64],
    measurements: &[Option<f64>],
    commands: &mut [f64],
    estimates: &mut [f64],
    diagnostics: &mut [f64],
) {
    ctl.update(
        &ControlInput {
            t,
            reference,
            measurements,
        },
        &mut ControlOutput {
            commands,
            estimates,
            diagnostics,
        },
    );
}

#[test]
fn holds_for_max_hold_s_then_reports_the_reading_lost() {
    // 1 kHz: 50 ticks of hold.
    let mut h = HeldReading::new(1e-3);
    assert_eq!(h.limit_ticks(), 50);
    assert!(h.update(None).is_nan(), "nothing received yet");
    assert_eq!(h.update(Some(0.2)), 0.2);
    for k in 1..=50 {
        assert_eq!(h.update(None), 0.2, "missing tick {k}");
    }
    assert!(h.update(None).is_nan(), "the 51st missing tick");
    assert!(h.get().is_nan());
    // A reading ends the loss at once and restarts the count.
    assert_eq!(h.update(Some(0.3)), 0.3);
    assert_eq!(h.update(None), 0.3);
    // A NaN reading is passed on (the controller's guard sees it).
    assert!(h.update(Some(f64::NAN)).is_nan());
    // 100 Hz: 5 ticks; a bad period still gives a hold of one tick.
    assert_eq!(HeldReading::new(1e-2).limit_ticks(), 5);
    assert_eq!(HeldReading::new(f64::NAN).limit_ticks(), 1);
    assert_eq!(HeldReading::new(0.0).limit_ticks(), 1);
    assert_eq!(HeldReading::new(1.0).limit_ticks(), 1);
}

/// The benchmark PD on a plant taking `u`, with the reference `x_ref`.
fn reference_pd() -> super::reference_pd::ReferencePd {
    let refs = ["x_ref".to_owned()];
    let ctx = ControllerContext {
        control_period_s: 1e-3,
        reference_names: &refs,
        plant_signal_names: &["x", "v"],
        command_names: &["u"],
        seed: 0,
    };
    let config = super::reference_pd::ReferencePdConfig {
        kp: 100.0,
        kd: 2.0,
        u_min: -1.0,
        u_max: 1.0,
    };
    super::reference_pd::ReferencePd::new(&config, &ctx).unwrap()
}

proptest::proptest! {
    /// `ControlBuffers` has the lengths of the controller's name lists, a
    /// tick through it writes what a tick on plain slices writes, whatever
    /// the readings (NaN, infinities, missing), and `clear` forgets the
    /// measurements and outputs but keeps the references.
    #[test]
    fn control_buffers_tick_as_plain_slices_do(
        ticks in proptest::collection::vec(
            (
                proptest::num::f64::ANY,
                proptest::option::of(proptest::num::f64::ANY),
                proptest::option::of(proptest::num::f64::ANY),
            ),
            1..40,
        ),
    ) {
        let mut through_buffers = reference_pd();
        let mut on_slices = reference_pd();
        let mut b = ControlBuffers::new(&through_buffers, 1, 1);
        proptest::prop_assert_eq!(
            (b.reference.len(), b.measurements.len(), b.commands.len()),
            (1, 2, 1)
        );
        proptest::prop_assert_eq!((b.estimates.len(), b.diagnostics.len()), (0, 2));
        let (mut cmd, mut diag) = ([0.0], [0.0; 2]);
        for (k, (r, x, v)) in ticks.into_iter().enumerate() {
            let t = k as f64 * 1e-3;
            b.reference[0] = r;
            b.measurements.copy_from_slice(&[x, v]);
            b.update(&mut through_buffers, t);
            tick_into(&mut on_slices, t, &[r], &[x, v], &mut cmd, &mut [], &mut diag);
            proptest::prop_assert_eq!(b.commands[0].to_bits(), cmd[0].to_bits());
            for (a, d) in b.diagnostics.iter().zip(&diag) {
                proptest::prop_assert_eq!(a.to_bits(), d.to_bits());
            }
        }
        let reference = b.reference[0].to_bits();
        b.clear(f64::NAN);
        proptest::prop_assert_eq!(b.reference[0].to_bits(), reference);
        proptest::prop_assert!(b.measurements.iter().all(Option::is_none));
        proptest::prop_assert_eq!(b.commands[0], 0.0);
        proptest::prop_assert!(b.diagnostics.iter().all(|d| d.is_nan()));
    }
}
