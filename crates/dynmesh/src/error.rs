//! Errors of the encoder and the decoder, split by who is at fault.

use std::fmt;

use crate::sequence::SequenceError;

/// Why a stream could not be decoded. Every variant is caused by the input bytes or by
/// the caller's limits; the decoder never panics.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// The stream does not start with the dynmesh signature.
    NotDynmesh,
    /// The stream's format version is not one this decoder reads.
    UnsupportedVersion {
        /// The version in the stream.
        found: u16,
        /// The newest version this decoder reads (`major * 256 + minor`).
        max: u16,
    },
    /// The stream ends inside `what`.
    Truncated {
        /// The part being read.
        what: &'static str,
        /// Byte offset where the stream ended.
        offset: usize,
    },
    /// A chunk's CRC-32 does not match its contents.
    Checksum {
        /// The chunk type.
        chunk: String,
        /// Byte offset of the chunk.
        offset: usize,
    },
    /// A field holds a value the specification does not allow.
    Format {
        /// What is wrong, naming the specification's field.
        what: String,
        /// Byte offset of the chunk or field.
        offset: usize,
    },
    /// The header claims more than the decode limits allow (or than the stream can
    /// hold); nothing was allocated.
    LimitExceeded {
        /// The quantity.
        what: &'static str,
        /// The value claimed.
        value: u64,
        /// The limit.
        limit: u64,
    },
    /// API misuse: an output buffer of the wrong size, say.
    Usage(String),
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::NotDynmesh => write!(f, "not a dynmesh stream (bad signature)"),
            DecodeError::UnsupportedVersion { found, max } => {
                let (name, max_name) = (
                    crate::format::version_name(*found),
                    crate::format::version_name(*max),
                );
                if found >> 8 == 0 {
                    write!(
                        f,
                        "bitstream version {name} (a pre-1.0 stream) is not supported; \
                         this decoder reads formats 1.0 to {max_name}"
                    )
                } else {
                    write!(
                        f,
                        "format version {name} is not supported; this decoder reads \
                         formats 1.0 to {max_name}"
                    )
                }
            }
            DecodeError::Truncated { what, offset } => {
                write!(
                    f,
                    "truncated stream: it ends at byte {offset}, inside {what}"
                )
            }
            DecodeError::Checksum { chunk, offset } => write!(
                f,
                "corrupt stream: checksum mismatch in chunk {chunk} at byte {offset}"
            ),
            DecodeError::Format { what, offset } => {
                write!(f, "malformed stream at byte {offset}: {what}")
            }
            DecodeError::LimitExceeded { what, value, limit } => {
                write!(f, "{what} {value} exceeds the limit of {limit}")
            }
            DecodeError::Usage(s) => write!(f, "{s}"),
        }
    }
}

impl std::error::Error for DecodeError {}

/// Why a sequence could not be encoded.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum EncodeError {
    /// The input is not a valid sequence.
    Sequence(SequenceError),
    /// The quantisation step is zero, negative or not finite.
    InvalidStep(f64),
    /// The step is so small that a residual would exceed the stream's range.
    StepTooSmall {
        /// The step.
        step: f64,
        /// The frame where it happened (from 0).
        frame: usize,
        /// The vertex.
        vertex: usize,
    },
    /// The step is so large that a reconstructed coordinate would leave the `f32`
    /// range (coordinates near `f32::MAX`).
    OutOfRange {
        /// The step.
        step: f64,
        /// The frame (from 0).
        frame: usize,
        /// The vertex.
        vertex: usize,
    },
    /// An option value is out of range or inconsistent.
    InvalidOption(String),
    /// The sequence is larger than the format can describe.
    TooLarge(String),
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::Sequence(e) => write!(f, "invalid sequence: {e}"),
            EncodeError::InvalidStep(s) => {
                write!(f, "quantisation step {s} is not a positive finite number")
            }
            EncodeError::StepTooSmall {
                step,
                frame,
                vertex,
            } => write!(
                f,
                "quantisation step {step} is too small: frame {frame}, vertex {vertex} needs a residual beyond 2^30 steps (use a larger step or fewer bits)"
            ),
            EncodeError::OutOfRange {
                step,
                frame,
                vertex,
            } => write!(
                f,
                "quantisation step {step} is too coarse for coordinates this large: frame {frame}, vertex {vertex} would be reconstructed beyond the float32 range (use a smaller step or --lossless)"
            ),
            EncodeError::InvalidOption(s) => write!(f, "invalid option: {s}"),
            EncodeError::TooLarge(s) => write!(f, "sequence too large: {s}"),
        }
    }
}

impl std::error::Error for EncodeError {}

impl From<SequenceError> for EncodeError {
    fn from(e: SequenceError) -> Self {
        EncodeError::Sequence(e)
    }
}
