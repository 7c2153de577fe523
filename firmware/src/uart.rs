//! The CMSDK APB UART of the MPS2 boards (ARM CoreLink SDK, as emulated by QEMU's
//! `cmsdk-apb-uart`; UART0 of mps2-an386 at 0x4000_4000): a one-byte transmit and receive
//! buffer each, polled.
//!
//! Registers (32-bit, offsets from the base): DATA 0x00 (read: the received byte; write:
//! send a byte), STATE 0x04 (bit 0 TX buffer full, bit 1 RX buffer full, bits 2/3 TX/RX
//! overrun, write 1 to clear), CTRL 0x08 (bit 0 TX enable, bit 1 RX enable, bits 2–5
//! interrupt enables), INTSTATUS/INTCLEAR 0x0C, BAUDDIV 0x10 (≥ 16; baud = PCLK / BAUDDIV).

use core::ptr::{read_volatile, write_volatile};

const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
const BAUDDIV: usize = 0x10;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const STATE_OVERRUNS: u32 = 0b1100;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;

/// UART0 of mps2-an386.
pub const UART0: usize = 0x4000_4000;

/// A CMSDK APB UART at a fixed address.
pub struct Uart {
    base: usize,
}

impl Uart {
    /// The UART at `base`, enabled for both directions with `bauddiv` (≥ 16), interrupts off.
    ///
    /// # Safety
    /// `base` must be the address of a CMSDK APB UART, used by nothing else.
    pub unsafe fn new(base: usize, bauddiv: u32) -> Self {
        let u = Self { base };
        u.write(CTRL, 0);
        u.write(BAUDDIV, bauddiv.max(16));
        u.write(STATE, STATE_OVERRUNS);
        u.write(CTRL, CTRL_TX_EN | CTRL_RX_EN);
        u
    }

    fn read(&self, reg: usize) -> u32 {
        // SAFETY: `new`'s contract: a UART register block at `base`.
        unsafe { read_volatile((self.base + reg) as *const u32) }
    }

    fn write(&self, reg: usize, v: u32) {
        // SAFETY: as in `read`.
        unsafe { write_volatile((self.base + reg) as *mut u32, v) }
    }

    /// The received byte, if one is waiting.
    #[inline]
    pub fn try_read(&self) -> Option<u8> {
        if self.read(STATE) & STATE_RX_FULL != 0 {
            Some(self.read(DATA) as u8)
        } else {
            None
        }
    }

    /// Sends `bytes`, waiting for room before each.
    pub fn write_all(&self, bytes: &[u8]) {
        for b in bytes {
            while self.read(STATE) & STATE_TX_FULL != 0 {}
            self.write(DATA, u32::from(*b));
        }
    }
}
