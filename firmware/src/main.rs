//! pneu firmware-in-the-loop: replays `trace.bin` (recorded from a host
//! simulation by `cargo run --release --example firmware_trace` in the root
//! package) through pneu-core's soft rotary ARC and one cylinder's ARC
//! motion + pressure controllers in f32 on a Cortex-M4, and prints through
//! semihosting the `size_of` lines and then [`pneu_fw_replay::run`]'s lines
//! (commands as f32 bit patterns, final estimates, hash). Exits through
//! semihosting with status 0, or 1 if the replay failed or panicked.
//!
//! Run: `cd firmware && cargo run --release` (QEMU mps2-an386, see
//! `.cargo/config.toml`).
#![no_std]
#![no_main]

use core::panic::PanicInfo;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};

/// The recorded trace (format: `pneu_fw_replay::trace`).
static TRACE: &[u8] = include_bytes!("../trace.bin");

/// Semihosting writes are slow (one trap each): lines are gathered here.
struct Out {
    buf: [u8; 2048],
    len: usize,
    ok: bool,
}

impl Out {
    fn flush(&mut self) {
        if self.len > 0 {
            match hio::hstdout() {
                Ok(mut h) => self.ok &= h.write_all(&self.buf[..self.len]).is_ok(),
                Err(()) => self.ok = false,
            }
            self.len = 0;
        }
    }

    fn write(&mut self, b: &[u8]) {
        if self.len + b.len() > self.buf.len() {
            self.flush();
        }
        let n = b.len().min(self.buf.len());
        self.buf[self.len..self.len + n].copy_from_slice(&b[..n]);
        self.len += n;
    }
}

#[entry]
fn main() -> ! {
    let mut out = Out {
        buf: [0; 2048],
        len: 0,
        ok: true,
    };
    out.write(b"pneu-firmware: thumbv7em-none-eabihf, f32\n");
    pneu_fw_replay::write_sizes(&mut |b| out.write(b));
    let result = pneu_fw_replay::run(TRACE, &mut |b| out.write(b));
    if result.is_err() {
        out.write(b"error: replay failed\n");
    }
    out.flush();
    if result.is_ok() && out.ok {
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        debug::exit(debug::EXIT_FAILURE);
    }
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    if let Ok(mut h) = hio::hstdout() {
        let _ = h.write_all(b"\npanic\n");
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
