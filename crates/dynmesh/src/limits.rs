//! Decoder limits: caps on what a stream may make the decoder allocate.

/// Caps checked against a stream's header before anything is allocated. The defaults
/// protect a server decoding files from strangers; raise them for trusted input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Most vertices per frame. Default: 2^22 (the decoder's state is about 100 bytes a
    /// vertex, up to 68 more for the rotation supports of a stream using `mvrot` or
    /// `mvrot-fast` and 136 more for `mvrot-fast`'s per-vertex moments, so the default
    /// caps it near 400 MiB to 1.2 GiB).
    pub max_vertices: u64,
    /// Most frames. Default: 2^22.
    pub max_frames: u64,
    /// Most faces. Default: 2^26.
    pub max_faces: u64,
    /// Most face corners (sum of face sizes). Default: 2^28.
    pub max_corners: u64,
    /// Most bytes of decoded positions a one-shot [`crate::decode`] may allocate
    /// (`frames * vertices * 12`). Default: 2^31 (2 GiB).
    pub max_output_bytes: u64,
    /// Most bytes of earlier frames a stream with long-term references (bitstream
    /// version 5) may make the decoder keep: `(reference_window - 1) * vertices * 24`.
    /// Default: 2^30 (1 GiB).
    pub max_reference_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_vertices: 1 << 22,
            max_frames: 1 << 22,
            max_faces: 1 << 26,
            max_corners: 1 << 28,
            max_output_bytes: 1 << 31,
            max_reference_bytes: 1 << 30,
        }
    }
}

impl Limits {
    /// No caps beyond what the format itself can express.
    pub fn none() -> Self {
        Limits {
            max_vertices: u64::MAX,
            max_frames: u64::MAX,
            max_faces: u64::MAX,
            max_corners: u64::MAX,
            max_output_bytes: u64::MAX,
            max_reference_bytes: u64::MAX,
        }
    }
}
