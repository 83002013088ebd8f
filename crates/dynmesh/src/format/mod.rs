//! The container (spec `spec/README.md`): signature, bitstream version, then chunks
//! `HEAD`, `CONN`, the frames (one `FRAM` per frame, or from version 11 `FGRP` chunks of
//! several frames each), and `DEND`, each with a CRC-32.
//!
//! One file per part of the specification: [`chunk`] (framing and checksums),
//! [`header`] (`HEAD`), [`connectivity`] (`CONN`), [`frame_group`] (how frames are put
//! into chunks); frame payloads are written by the encoder and read by the decoder.

pub mod bytes;
pub mod chunk;
pub mod conn_coder;
pub mod connectivity;
pub mod crc32;
mod edge_table;
pub mod frame_group;
pub mod header;

/// The first eight bytes of every stream: `0x89 'D' 'M' 'C' CR LF SUB LF`. Like PNG's,
/// the signature detects transfers that mangle line endings or strip the high bit.
pub const SIGNATURE: [u8; 8] = [0x89, b'D', b'M', b'C', 0x0d, 0x0a, 0x1a, 0x0a];

/// The bitstream version this library writes, and the newest it reads. It changes
/// whenever what an existing stream decodes to would change; it is independent of the
/// crate version.
/// Version 2 adds the compressed connectivity (`conn_coding`, spec `spec/README.md`
/// section 4.2), predictor ids 6 and 7 and `residual_coding` (spec
/// `spec/prediction-v2.md`); version 1 streams decode as before. Version 3 adds
/// `conn_coding = 2` (degree-driven connectivity contexts, spec section 4.2.7) and
/// `residual_coding = 2` (rANS, spec `spec/residuals-rans.md`); a stream is written as
/// version 3 only when it uses one of them. Version 4 adds `residual_coding = 3` (rANS
/// with neighbour shifts, spec `spec/residuals-rans.md` section 7). Version 5 adds
/// long-term references (`HEAD` flags bit 1 and the reference window, a reference byte
/// in every predictive frame; spec `spec/README.md` sections 3 and 7).
/// Version 6 adds predictor id 7, `mvavg2` (second-order motion-vector averaging,
/// spec section 6.3). Version 7 adds predictor id 8, `mvrot` (rotation-compensated
/// motion-vector averaging, spec section 6.3), and `HEAD` flags bit 2 with the
/// `predictor_set_high` byte that names it. Version 8 adds predictor id 9,
/// `mvrot-fast` (the same prediction with a cheaper fit, spec section 6.3). Version 9
/// adds predictor id 10, `multi-parallelogram` (the mean of a vertex's parallelograms,
/// spec sections 5.3 and 6.2), as a spatial predictor and in the predictor set.
/// Version 10 adds `residual_coding` 4 (temporal shifts: each residual less a per-frame
/// share of the same coding position's residual in the previous frame, then coded as
/// residual coding 3; spec `spec/residuals-rans.md` section 8). Version 11 adds
/// frame groups (`HEAD` flags bit 3: the frames travel in `FGRP` chunks of one or more
/// frames, each with a varint length, instead of one `FRAM` chunk per frame; spec
/// `spec/README.md` section 7.4). What the frames decode to is unchanged.
pub const BITSTREAM_VERSION: u16 = 11;

/// True when `bytes` starts like a dynmesh stream (signature only).
pub fn is_dynmesh(bytes: &[u8]) -> bool {
    bytes.starts_with(&SIGNATURE)
}
