//! # cdpr-link
//!
//! The link between the host (the session, the high level) and the motor board (the low
//! level): protocol version [`VERSION`], specified byte by byte in docs/LINK.md.
//!
//! * [`frame`]: the frames (postcard-serialised, inside a sequence-numbered envelope);
//! * [`codec`]: framing and checking (COBS, CRC-32C), and a byte-by-byte [`codec::Framer`];
//! * [`board`]: the board's protocol state machine around `cdpr_controller::low::LowLevel`
//!   (what the firmware runs; no transport);
//! * [`adapter`]: the one place where frames meet `cdpr_controller::low`;
//! * `host` (feature `std`): [`host::BoardLink`] over any byte stream with timeouts, typed
//!   errors; `qemu` (feature `std`): boots the firmware in QEMU and returns a connected link;
//!   `serial` (feature `std`): a serial port (a board, or a pty QEMU wires a UART to).
//!
//! `no_std` and allocation-free without `std`, so the same code builds for the board
//! (`thumbv7em-none-eabihf`).
#![cfg_attr(not(feature = "std"), no_std)]

pub mod adapter;
pub mod board;
pub mod codec;
pub mod frame;
#[cfg(feature = "std")]
pub mod host;
#[cfg(feature = "std")]
pub mod qemu;
#[cfg(feature = "std")]
pub mod serial;

pub use frame::*;
