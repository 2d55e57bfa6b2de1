use super::*;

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
