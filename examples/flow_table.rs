//! Prints flow tables of the catalogue-class valve presets: the ISO 6358
//! flow function, the mass flow of an MPYE-5-1/8-HF class 5/3 valve into
//! chamber A against the command at several chamber pressures, and the
//! inverse map (desired flow -> command) that the controllers use.
//!
//! Run: `cargo run --release --example flow_table`

use pneu::core::consts::{P_ATM, T_REF};
use pneu::core::flow::Iso6358;
use pneu::core::valve::{DirectionalValve, ProportionalValveConfig};

fn main() -> Result<(), pneu::core::ConfigError> {
    let cfg = ProportionalValveConfig::<f64>::mpye_5_1_8_hf();
    let valve = DirectionalValve::new(cfg)?;
    let iso = Iso6358::new(cfg.flow)?;
    let p_s = 6.0e5 + P_ATM; // 6 bar gauge supply
    let p_e = P_ATM;

    println!(
        "ISO 6358 flow function (b = {:.2}, m = {:.2}, laminar above {:.3})",
        cfg.flow.b, cfg.flow.m, cfg.flow.laminar_ratio
    );
    println!("{:>10} {:>10}", "p_d/p_u", "f");
    for i in 0..=10 {
        let r = i as f64 / 10.0;
        println!("{:>10.2} {:>10.5}", r, iso.flow_function(r));
    }

    println!();
    println!(
        "MPYE-5-1/8-HF class 5/3 valve, supply {:.1} bar abs, exhaust {:.3} bar abs, {:.2} K",
        p_s / 1e5,
        p_e / 1e5,
        T_REF
    );
    println!(
        "mass flow into chamber A [g/s] against command [V] and chamber pressure p_a [bar abs]"
    );
    let pressures = [1.5e5, 3.0e5, 4.5e5, 6.0e5];
    print!("{:>8}", "u [V]");
    for p in pressures {
        print!(" {:>10.1}", p / 1e5);
    }
    println!();
    for i in 0..=10 {
        let u = i as f64;
        print!("{:>8.1}", u);
        for p_a in pressures {
            let q = valve.flows_command(u, p_s, p_e, p_a, p_a, T_REF).into_a();
            print!(" {:>10.3}", q * 1e3);
        }
        println!();
    }

    println!();
    println!("inverse map at p_a = 3.0 bar abs: desired flow -> command (and back)");
    println!(
        "{:>12} {:>10} {:>10} {:>12}",
        "q_d [g/s]", "u [V]", "saturated", "q(u) [g/s]"
    );
    for q_gs in [-12.0, -6.0, -1.0, 0.0, 1.0, 6.0, 12.0, 40.0] {
        let q = q_gs * 1e-3;
        let inv = valve.command_for_flow_a(q, p_s, p_e, 3.0e5, T_REF);
        let back = valve
            .flows_command(inv.command, p_s, p_e, 3.0e5, 3.0e5, T_REF)
            .into_a();
        println!(
            "{:>12.2} {:>10.4} {:>10} {:>12.3}",
            q_gs,
            inv.command,
            inv.saturated,
            back * 1e3
        );
    }

    Ok(())
}
