//! Framing and checking: a frame on the wire is `COBS(postcard(envelope) ‖ CRC-32C(LE)) 0x00`.
//!
//! postcard serialises the envelope; `crc`'s CRC-32/ISCSI (Castagnoli) over those bytes is
//! appended little-endian; COBS (postcard's flavor on encoding, the `cobs` crate on decoding)
//! removes every zero byte, so that the single `0x00` after a frame delimits it. No
//! allocation on either side.

use crate::frame::{Envelope, MAX_FRAME, Reject};
use crc::{CRC_32_ISCSI, Crc};
use postcard::ser_flavors::{Cobs, Slice, crc::CrcModifier};
use serde::{Deserialize, Serialize};

/// The frame check: CRC-32C (Castagnoli, CRC-32/ISCSI), table-driven (1 KiB of flash).
pub const CRC32C: Crc<u32> = Crc::<u32>::new(&CRC_32_ISCSI);

/// Why a frame could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The frame does not fit the buffer (never for a buffer of [`MAX_FRAME`] bytes).
    TooLong,
}

/// Why received bytes are not a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// Not valid COBS.
    Cobs,
    /// Shorter than the 4-byte CRC.
    Short,
    /// The CRC does not match: the frame was corrupted.
    Crc {
        /// CRC computed over the received bytes.
        computed: u32,
        /// CRC the frame carries.
        carried: u32,
    },
    /// CRC good, but the bytes are not a frame of this version (or have bytes left over).
    Decode,
    /// More bytes before the delimiter than a frame can have.
    TooLong,
}

impl DecodeError {
    /// The wire code of this error (what the board reports in [`crate::LinkFault::Rejected`]).
    pub fn reject(self) -> Reject {
        match self {
            DecodeError::Cobs => Reject::Cobs,
            DecodeError::Short => Reject::Short,
            DecodeError::Crc { .. } => Reject::Crc,
            DecodeError::Decode => Reject::Decode,
            DecodeError::TooLong => Reject::TooLong,
        }
    }
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DecodeError::Cobs => f.write_str("not valid COBS"),
            DecodeError::Short => f.write_str("shorter than its CRC"),
            DecodeError::Crc { computed, carried } => write!(
                f,
                "CRC mismatch (computed {computed:#010x}, frame carries {carried:#010x})"
            ),
            DecodeError::Decode => f.write_str("CRC good, but not a frame of this version"),
            DecodeError::TooLong => write!(f, "longer than {MAX_FRAME} bytes"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for DecodeError {}

/// Encodes `frame` into `buf`: COBS bytes and the trailing `0x00`. Returns the length.
pub fn encode<B: Serialize>(frame: &Envelope<B>, buf: &mut [u8]) -> Result<usize, EncodeError> {
    let cobs = Cobs::try_new(Slice::new(buf)).map_err(|_| EncodeError::TooLong)?;
    let out = postcard::serialize_with_flavor(frame, CrcModifier::new(cobs, CRC32C.digest()))
        .map_err(|_| EncodeError::TooLong)?;
    Ok(out.len())
}

/// Undoes COBS in place and checks the CRC of `frame` (the bytes before a delimiter, without
/// it). Returns the checked payload (the postcard bytes).
pub fn unframe(frame: &mut [u8]) -> Result<&[u8], DecodeError> {
    if frame.len() > MAX_FRAME {
        return Err(DecodeError::TooLong);
    }
    let n = cobs::decode_in_place(frame).map_err(|_| DecodeError::Cobs)?;
    let Some(body) = n.checked_sub(4) else {
        return Err(DecodeError::Short);
    };
    let (payload, tail) = frame[..n].split_at(body);
    let mut crc = [0u8; 4];
    crc.copy_from_slice(tail);
    let carried = u32::from_le_bytes(crc);
    let computed = CRC32C.checksum(payload);
    if computed != carried {
        return Err(DecodeError::Crc { computed, carried });
    }
    Ok(payload)
}

/// Deserialises a checked payload; every byte must be used.
pub fn parse<B: for<'de> Deserialize<'de>>(payload: &[u8]) -> Result<Envelope<B>, DecodeError> {
    match postcard::take_from_bytes::<Envelope<B>>(payload) {
        Ok((v, [])) => Ok(v),
        _ => Err(DecodeError::Decode),
    }
}

/// [`unframe`] then [`parse`].
pub fn decode<B: for<'de> Deserialize<'de>>(frame: &mut [u8]) -> Result<Envelope<B>, DecodeError> {
    parse(unframe(frame)?)
}

/// The frozen start of a handshake body, readable in every version: the envelope's
/// sequence number, the body's variant (0 = hello), magic and version.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub struct HandshakePrefix {
    /// The sender's sequence number.
    pub seq: u32,
    /// The body's variant index (a handshake is 0).
    pub variant: u32,
    /// The magic.
    pub magic: [u8; 4],
    /// The sender's version.
    pub version: u16,
}

/// The frozen start of a board's handshake answer, with its `accepted` flag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub struct AckPrefix {
    /// The frozen prefix.
    pub head: HandshakePrefix,
    /// Whether the board accepted.
    pub accepted: bool,
}

/// The handshake prefix of a checked payload that [`parse`] refused (a frame of another
/// version), if it is one.
pub fn handshake_prefix(payload: &[u8]) -> Option<HandshakePrefix> {
    match postcard::take_from_bytes::<HandshakePrefix>(payload) {
        Ok((p, _)) if p.variant == 0 => Some(p),
        _ => None,
    }
}

/// The board's handshake answer prefix of a checked payload, if it is one.
pub fn ack_prefix(payload: &[u8]) -> Option<AckPrefix> {
    match postcard::take_from_bytes::<AckPrefix>(payload) {
        Ok((p, _)) if p.head.variant == 0 => Some(p),
        _ => None,
    }
}

/// What one received byte completed.
#[derive(Debug, PartialEq, Eq)]
pub enum Push<'a> {
    /// Nothing yet.
    Pending,
    /// The bytes of a frame (before its delimiter), to [`decode`] in place.
    Frame(&'a mut [u8]),
    /// A frame longer than the buffer ended; its bytes were dropped.
    TooLong,
}

/// Collects received bytes up to each `0x00` delimiter, in a fixed buffer of `N` bytes.
/// Bytes past `N` are dropped until the next delimiter (then [`Push::TooLong`]); empty frames
/// (repeated delimiters) are skipped.
#[derive(Clone, Debug)]
pub struct Framer<const N: usize> {
    buf: [u8; N],
    len: usize,
    overflow: bool,
}

impl<const N: usize> Default for Framer<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Framer<N> {
    /// An empty framer.
    pub const fn new() -> Self {
        Self {
            buf: [0; N],
            len: 0,
            overflow: false,
        }
    }

    /// Takes one byte.
    #[inline]
    pub fn push(&mut self, byte: u8) -> Push<'_> {
        if byte == 0 {
            let n = core::mem::take(&mut self.len);
            if core::mem::take(&mut self.overflow) {
                return Push::TooLong;
            }
            if n == 0 {
                return Push::Pending;
            }
            return match self.buf.get_mut(..n) {
                Some(f) => Push::Frame(f),
                None => Push::TooLong,
            };
        }
        match self.buf.get_mut(self.len) {
            Some(slot) if !self.overflow => {
                *slot = byte;
                self.len += 1;
            }
            _ => self.overflow = true,
        }
        Push::Pending
    }

    /// Bytes of the frame being received.
    pub fn pending(&self) -> usize {
        self.len
    }

    /// Drops a partial frame.
    pub fn clear(&mut self) {
        self.len = 0;
        self.overflow = false;
    }
}
