//! Per-tick cost of pneu-core's controllers on the Cortex-M4: runs
//! [`pneu_fw_replay::cost::run`] over `trace.bin` with the SysTick counter
//! (processor clock, 24 bits, counting down) as the clock, and prints its
//! lines through semihosting. Under QEMU with `-icount shift=0` the virtual
//! clock advances one nanosecond per executed instruction and mps2-an386's
//! processor clock is 25 MHz, so one SysTick count is 40 instructions;
//! `scripts/m4_cost.py` runs it that way and converts the counts.
//!
//! Run: `cd firmware && cargo build --release --bin pneu-cost`, then QEMU as
//! in `.cargo/config.toml` with `-icount shift=0` added.
#![no_std]
#![no_main]

use core::panic::PanicInfo;
use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};

/// The recorded trace (format: `pneu_fw_replay::trace`).
static TRACE: &[u8] = include_bytes!("../../trace.bin");

#[entry]
fn main() -> ! {
    let ok = match cortex_m::Peripherals::take() {
        Some(p) => {
            let mut syst = p.SYST;
            syst.set_clock_source(SystClkSource::Core);
            syst.set_reload(0x00FF_FFFF);
            syst.clear_current();
            syst.enable_counter();
            let mut text = [0u8; 2048];
            let mut len = 0usize;
            let mut push = |b: &[u8]| {
                let n = b.len().min(text.len() - len);
                text[len..len + n].copy_from_slice(&b[..n]);
                len += n;
            };
            let start = SYST::get_current();
            let result = pneu_fw_replay::cost::run(TRACE, &mut SYST::get_current, &mut push);
            let total = pneu_fw_replay::cost::elapsed_down24(start, SYST::get_current());
            pneu_fw_replay::cost::write_total(total, &mut push);
            let written = match hio::hstdout() {
                Ok(mut h) => h.write_all(&text[..len]).is_ok(),
                Err(()) => false,
            };
            result.is_ok() && written && len < text.len()
        }
        None => false,
    };
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
