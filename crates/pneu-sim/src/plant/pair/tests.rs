use super::*;
use crate::plant::cylinder::{FrictionParams, X};
use crate::rk4::Rk4Config;

fn pair() -> CylinderPairConfig {
    let mut cyl2 = CylinderPlantConfig::dgpil_25_500();
    if let FrictionParams::Stribeck(f) = &mut cyl2.friction {
        f.f_d = 50.0;
        f.f_s = 75.0;
    }
    cyl2.mass = 2.6;
    CylinderPairConfig {
        cyl1: CylinderPlantConfig::dgpil_25_500(),
        cyl2,
    }
}

#[test]
fn each_cylinder_moves_as_the_single_plant_with_its_commands() {
    let cfg = pair();
    let rk = Rk4::new(Rk4Config {
        control_rate_hz: 1000.0,
        substeps: 10,
    })
    .unwrap();
    let mut p = CylinderPairPlant::new(&cfg).unwrap();
    let mut one = CylinderPlant::new(&cfg.cyl1).unwrap();
    let mut two = CylinderPlant::new(&cfg.cyl2).unwrap();
    let mut sig = [0.0; 16];
    let mut s1 = [0.0; 8];
    let mut s2 = [0.0; 8];
    for k in 0..300 {
        let t = k as f64 * 1e-3;
        let u = [7.0, 3.5, 6.5 + (t * 20.0).sin(), 4.0];
        p.advance(&rk, t, &u).unwrap();
        one.advance(&rk, t, &u[..2]).unwrap();
        two.advance(&rk, t, &u[2..]).unwrap();
    }
    p.read_signals(&mut sig);
    one.read_signals(&mut s1);
    two.read_signals(&mut s2);
    assert_eq!(&sig[..8], &s1, "cylinder 1 is the single plant");
    assert_eq!(&sig[8..], &s2, "cylinder 2 is the single plant");
    // The heavier, stickier cylinder 2 has moved differently.
    assert!(sig[X] > 0.1 && sig[8 + X] > 0.1);
    assert_ne!(sig[X], sig[8 + X]);
    assert_eq!(p.signal_names().len(), sig.len());
    assert_eq!(p.state_names().len(), 2 * STATES);
    assert_eq!(p.nominal_loads(), [0.0, 0.0]);
    assert_eq!(p.nominal_supplies().len(), 2);
}

#[test]
fn divergence_of_cylinder_2_names_its_component() {
    let rk = Rk4::new(Rk4Config {
        control_rate_hz: 1000.0,
        substeps: 10,
    })
    .unwrap();
    let mut p = CylinderPairPlant::new(&pair()).unwrap();
    p.set_boundary(&[0.0, f64::NAN], &[6e5, 6e5]);
    let d = p.advance(&rk, 0.0, &[5.0; 4]).unwrap_err();
    // NaN force: the first non-finite component is cylinder 2's.
    assert!(d.component >= STATES, "{d}");
    assert!(p.state_names()[d.component].starts_with("cyl2_"));
}

#[test]
fn validation_names_the_cylinder() {
    let mut c = pair();
    c.cyl2.mass = -1.0;
    assert_eq!(CylinderPairPlant::new(&c).unwrap_err().key, "cyl2.mass");
    let mut c = pair();
    c.cyl1.valve.topology = ValveTopology::FiveThree;
    assert_eq!(
        CylinderPairPlant::new(&c).unwrap_err().key,
        "cyl1.valve.topology"
    );
}
