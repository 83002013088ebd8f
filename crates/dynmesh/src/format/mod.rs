//! The container (spec `spec/README.md`): signature, format version, then chunks `HEAD`,
//! `CONN`, the frames in `FGRP` chunks of one or more frames each, the seek index
//! `SIDX` (optional) and `DEND`, each with a CRC-32.
//!
//! One file per part of the specification: [`chunk`] (framing and checksums),
//! [`header`] (`HEAD`), [`frame_group`] (how frames are put into chunks), [`index`]
//! (`SIDX`). What the chunks hold is coded by the stages: `CONN` by
//! [`crate::connectivity`], the frame payloads by the encoder and the decoder.

pub mod bytes;
pub mod chunk;
pub mod crc32;
pub mod frame_group;
pub mod header;
pub mod index;

/// The first eight bytes of every stream: `0x89 'D' 'M' 'C' CR LF SUB LF`. Like PNG's,
/// the signature detects transfers that mangle line endings or strip the high bit.
pub const SIGNATURE: [u8; 8] = [0x89, b'D', b'M', b'C', 0x0d, 0x0a, 0x1a, 0x0a];

/// The newest format version this library reads: `major * 256 + minor`, after the
/// signature as a little-endian `u16` (format 1.0: bytes `00 01`; 1.1: `01 01`). An
/// encoder writes the smallest version a stream needs ([`header::Header::version`]).
/// The pre-1.0 bitstream versions 1 to 11 read as 0.1 to 0.11 and are refused. The
/// format version is independent of the crate version; spec section 8 says how later
/// additions are versioned.
pub const FORMAT_VERSION: u16 = 0x0101;

/// Format 1.0: what every stream is unless it uses a 1.1 addition.
pub const VERSION_1_0: u16 = 0x0100;

/// Format 1.1: adds external connectivity (`conn_coding = 2`, spec section 4.3).
pub const VERSION_1_1: u16 = 0x0101;

/// A format version as `major.minor`.
pub fn version_name(version: u16) -> String {
    format!("{}.{}", version >> 8, version & 0xff)
}

/// True when `bytes` starts like a dynmesh stream (signature only).
pub fn is_dynmesh(bytes: &[u8]) -> bool {
    bytes.starts_with(&SIGNATURE)
}
