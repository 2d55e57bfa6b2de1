use super::*;
use crate::rk4::Rk4Config;

fn rk() -> Rk4 {
    Rk4::new(Rk4Config {
        control_rate_hz: 1000.0,
        substeps: 20,
    })
    .unwrap()
}

fn plant() -> SoftRotaryPlant {
    SoftRotaryPlant::new(&SoftRotaryPlantConfig::default_true()).unwrap()
}

#[test]
fn starts_on_the_loading_curve_at_rest() {
    let p = plant();
    let [pr, th] = p.state();
    assert!((th - 20.0 * DEG).abs() < 1e-9, "{th}");
    assert!(pr > P_ATM && pr < 2.0e5);
    // Closed valves, no load: nothing moves.
    let mut q = p.clone();
    let r = rk();
    for k in 0..500 {
        q.advance(&r, k as f64 * 1e-3, &[0.0, 0.0]).unwrap();
    }
    let [p2, th2] = q.state();
    assert!((p2 - pr).abs() < 1e-6 * pr, "{pr} -> {p2}");
    assert!((th2 - th).abs() < 1e-9);
    // Duties below the true dead duty K_c0/K_c1 (0.098) pass nothing.
    let mut q = p.clone();
    for k in 0..200 {
        q.advance(&r, k as f64 * 1e-3, &[0.09, 0.0]).unwrap();
    }
    assert!((q.state()[P] - pr).abs() < 1e-6 * pr);
}

#[test]
fn pressure_stays_between_atmosphere_and_regulator() {
    let r = rk();
    let mut p = plant();
    let mut rng = pneu_testkit::XorShift64(0x1234_5678_9abc_def1);
    let mut rnd = || rng.next_f64();
    let mut out = [0.0; 7];
    for k in 0..6000 {
        // Random full-range duty bursts, one valve at a time.
        let u = rnd();
        let cmd = if (k / 150) % 2 == 0 {
            [u, 0.0]
        } else {
            [0.0, u]
        };
        p.advance(&r, k as f64 * 1e-3, &cmd).unwrap();
        p.read_signals(&mut out);
        assert!(out[0] >= P_ATM * (1.0 - 1e-6) && out[0] <= 2.0e5 * (1.0 + 1e-6));
        assert!(out[3] > 0.0);
    }
    // Full charging reaches the regulator, full exhaust the atmosphere.
    for k in 0..3000 {
        p.advance(&r, k as f64 * 1e-3, &[1.0, 0.0]).unwrap();
    }
    assert!((p.state()[P] - 2.0e5).abs() < 500.0, "{}", p.state()[P]);
    for k in 0..3000 {
        p.advance(&r, k as f64 * 1e-3, &[0.0, 1.0]).unwrap();
    }
    assert!((p.state()[P] - P_ATM).abs() < 500.0, "{}", p.state()[P]);
}

/// Slow charge then discharge: the quasi-static rotation follows the
/// forward MPI of the true parameters (recomputed here on the same
/// pressure path), and the loop is hysteretic (at the same pressure the
/// rotation on the way down is larger than on the way up).
#[test]
fn quasi_static_rotation_follows_the_forward_mpi_with_hysteresis() {
    let r = rk();
    let cfg = SoftRotaryPlantConfig::default_true();
    let mut p = plant();
    let mut up = Vec::new();
    let mut down = Vec::new();
    let mut out = [0.0; 7];
    // Bang-bang with small duties: slow pressure ramps.
    let mut replay = Vec::new();
    for (phase, cmd) in [(0, [0.104, 0.0]), (1, [0.0, 0.11])] {
        for k in 0..15000 {
            p.advance(&r, k as f64 * 1e-3, &cmd).unwrap();
            p.read_signals(&mut out);
            replay.push(out[0]);
            if phase == 0 {
                up.push((out[0], out[1]));
            } else {
                down.push((out[0], out[1]));
            }
        }
    }
    let pmax = up.iter().map(|x| x.0).fold(0.0, f64::max);
    assert!(pmax > P_ATM + 60e3, "{pmax}");
    let pmin = down.iter().map(|x| x.0).fold(f64::INFINITY, f64::min);
    assert!(pmin < P_ATM + 15e3, "{pmin}");
    // Quasi-static: theta close to Psi(P) along the path.
    let mut fresh = Mpi::new(cfg.hysteresis()).unwrap();
    let p0g = MpiInverse::new(cfg.hysteresis())
        .unwrap()
        .inverse(20.0 * DEG);
    fresh.forward(p0g);
    // The plant lags Psi by tau_r = 50 ms: apply the same lag (exact
    // exponential step per tick) to the replayed Psi.
    let a = 1.0 - (-1e-3_f64 / 0.05).exp();
    let mut lagged = 20.0 * DEG;
    let mut worst: f64 = 0.0;
    for (i, pr) in replay.iter().enumerate() {
        let th_eq = fresh.forward(pr - P_ATM);
        lagged += a * (th_eq - lagged);
        let th = lagged;
        let actual = if i < up.len() {
            up[i].1
        } else {
            down[i - up.len()].1
        };
        worst = worst.max((th - actual).abs());
    }
    assert!(worst < 0.1 * DEG, "worst {} deg", worst / DEG);
    // Hysteresis: at mid pressure, unloading rotation > loading rotation.
    let mid = P_ATM + 40e3;
    let at = |v: &[(f64, f64)]| {
        v.iter()
            .min_by(|a, b| (a.0 - mid).abs().total_cmp(&(b.0 - mid).abs()))
            .unwrap()
            .1
    };
    let (th_up, th_down) = (at(&up), at(&down));
    assert!(
        th_down > th_up + 2.0 * DEG,
        "{} {}",
        th_up / DEG,
        th_down / DEG
    );
}

#[test]
fn load_reduces_the_rotation_by_load_over_stiffness() {
    let r = rk();
    let mut p = plant();
    let th0 = p.state()[THETA];
    p.set_boundary(&[0.5], &[2.0e5]);
    for k in 0..1000 {
        p.advance(&r, k as f64 * 1e-3, &[0.0, 0.0]).unwrap();
    }
    // Closed chamber: the rotation drops towards th0 - 0.5/6 (less, since the
    // volume shrinks and the pressure rises, which pushes back).
    let th = p.state()[THETA];
    assert!(th < th0 && th > th0 - 0.5 / 6.0 - 1e-9, "{th0} {th}");
    assert!(
        p.state()[P]
            > SoftRotaryPlant::new(&SoftRotaryPlantConfig::default_true())
                .unwrap()
                .state()[P]
    );
}

#[test]
fn validation_names_the_key() {
    let ok = SoftRotaryPlantConfig::default_true();
    let e = SoftRotaryPlant::new(&SoftRotaryPlantConfig {
        k_c0_l_per_s_bar: 0.6,
        ..ok
    })
    .unwrap_err();
    assert_eq!(e.key, "k_c0_l_per_s_bar");
    let e = SoftRotaryPlant::new(&SoftRotaryPlantConfig { p_reg: 9e4, ..ok }).unwrap_err();
    assert_eq!(e.key, "p_reg");
    let e = SoftRotaryPlant::new(&SoftRotaryPlantConfig { k_l0: -1e-3, ..ok }).unwrap_err();
    assert_eq!(e.key, "k_l0");
    let p = plant();
    assert!(p.check_step(1e-4).is_ok());
    assert_eq!(p.check_step(0.02).unwrap_err().key, "rotation_lag");
}

/// The ballooning wall (`tof_per_pa`): the ToF distance and the volume
/// grow with the gauge pressure, and with the valves closed the chamber is
/// adiabatic, `P V^k` constant, while a load step moves the rotation (the
/// pressure rate divides by `V + k P K_l1 k_b`, module doc).
#[test]
fn ballooning_wall_keeps_the_closed_chamber_adiabatic() {
    let c = SoftRotaryPlantConfig::default_true();
    assert!(c.tof_per_pa > 0.0);
    let mut p = plant();
    let [p0, th0] = p.state();
    let m = *p.model();
    let gauge = p0 - c.p_atm;
    let l_rigid = c.tof_at_zero + c.tof_per_rad * th0;
    assert!((m.distance(th0, p0) - (l_rigid + c.tof_per_pa * gauge)).abs() < 1e-15);
    assert!(m.volume(th0, p0) > m.volume(th0, c.p_atm));
    // Below the atmosphere the wall does not shrink the chamber.
    assert_eq!(m.distance(th0, 0.5 * c.p_atm), m.distance(th0, c.p_atm));
    let k = 1.4;
    let inv0 = p0 * m.volume(th0, p0).powf(k);
    p.set_boundary(&[0.9], &[c.p_reg]);
    let r = rk();
    for i in 0..300 {
        p.advance(&r, i as f64 * 1e-3, &[0.0, 0.0]).unwrap();
    }
    let [p1, th1] = p.state();
    assert!(
        th0 - th1 > 1.0 * DEG,
        "the load moved the rotation: {th0} -> {th1}"
    );
    let inv1 = p1 * p.model().volume(th1, p1).powf(k);
    assert!((inv1 / inv0 - 1.0).abs() < 1e-6, "P V^k {inv0} -> {inv1}");
    // The rigid chamber (no ballooning) conserves it too.
    let rigid = SoftRotaryPlantConfig {
        tof_per_pa: 0.0,
        ..c
    };
    let mut q = SoftRotaryPlant::new(&rigid).unwrap();
    let [q0, tq0] = q.state();
    let invq0 = q0 * q.model().volume(tq0, q0).powf(k);
    q.set_boundary(&[0.9], &[c.p_reg]);
    for i in 0..300 {
        q.advance(&r, i as f64 * 1e-3, &[0.0, 0.0]).unwrap();
    }
    let [q1, tq1] = q.state();
    let invq1 = q1 * q.model().volume(tq1, q1).powf(k);
    assert!((invq1 / invq0 - 1.0).abs() < 1e-6);
    // The wall's capacitance softens the pressure change.
    assert!(
        (p1 - p0).abs() < (q1 - q0).abs(),
        "{p0}->{p1} vs {q0}->{q1}"
    );
}
