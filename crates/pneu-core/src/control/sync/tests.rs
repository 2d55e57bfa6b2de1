use super::*;
use crate::error::ErrorKind;

fn config() -> SyncConfig<f64> {
    SyncConfig {
        pid: PidConfig {
            kp: 200.0,
            ki: 2000.0,
            kd: 0.0,
            derivative_cutoff_hz: 50.0,
            out_min: -1.0,
            out_max: 1.0,
        },
    }
}

#[test]
fn error_and_correction_follow_eq_38_to_41() {
    let mut s = SyncPid::new(config()).unwrap();
    // Cylinder 1 ahead by 2 mm: positive e_s, positive correction that
    // is subtracted from cylinder 1.
    let out = s.update(0.003, 0.001, 1e-3);
    assert!((out.error - 0.002).abs() < 1e-15);
    let expected = 200.0 * 0.002 + 2000.0 * 0.002 * 1e-3;
    assert!((out.correction - expected).abs() < 1e-12);
    assert!(out.updated);
}

#[test]
fn bad_input_is_not_integrated() {
    let mut s = SyncPid::new(config()).unwrap();
    s.update(0.002, 0.0, 1e-3);
    let i = s.pid.integral();
    assert!(!s.update(f64::NAN, 0.0, 1e-3).updated);
    assert!(!s.update(0.002, 0.0, 0.0).updated);
    assert_eq!(s.pid.integral(), i);
}

#[test]
fn validation_names_the_nested_field() {
    let mut c = config();
    c.pid.kp = -1.0;
    let e = SyncPid::new(c).unwrap_err();
    assert!(e.is_at("pid.kp"), "{e}");
    assert_eq!(e.kind, ErrorKind::Negative);
}

/// Two first-order axes x_i' = b_i u_i with different gains (different
/// friction/valve behaviour) tracking the same ramp under the same P law:
/// the synchronisation term shrinks the largest synchronisation error.
#[test]
fn synchronisation_reduces_the_synchronisation_error() {
    fn run(with_sync: bool) -> f64 {
        let mut s = SyncPid::new(config()).unwrap();
        let (b1, b2) = (1.0, 0.6);
        let (mut x1, mut x2) = (0.0f64, 0.0f64);
        let dt = 1e-3;
        let mut worst = 0.0f64;
        for k in 0..2000 {
            let t = k as f64 * dt;
            let xd = 0.1 * t;
            let (e1, e2) = (x1 - xd, x2 - xd);
            let u_s = if with_sync {
                s.update(e1, e2, dt).correction
            } else {
                0.0
            };
            let u1 = (-20.0 * e1 + 0.1 - u_s).clamp(-1.0, 1.0);
            let u2 = (-20.0 * e2 + 0.1 + u_s).clamp(-1.0, 1.0);
            x1 += b1 * u1 * dt;
            x2 += b2 * u2 * dt;
            worst = worst.max((e1 - e2).abs());
        }
        worst
    }
    let (off, on) = (run(false), run(true));
    assert!(on < 0.5 * off, "with sync {on}, without {off}");
}
