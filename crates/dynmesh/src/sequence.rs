//! The data model: one fixed connectivity plus F frames of V positions.
//!
//! Faces are kept exactly as given (triangles and polygons, `u32` indices, in input
//! order, including degenerate and duplicate faces). Prediction works on triangles: a
//! polygon `(v0, v1, ..., vk)` is split into the fan `(v0, v1, v2), (v0, v2, v3), ...,
//! (v0, v(k-1), vk)`; see [`Connectivity::triangles`].

use std::fmt;

/// Polygon faces over vertex indices, stored flat (as given: order, winding and
/// repeated indices are all kept).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Connectivity {
    /// `face_starts[i]..face_starts[i + 1]` indexes `corners` for face `i`; its length is
    /// `face_count() + 1`.
    face_starts: Vec<usize>,
    corners: Vec<u32>,
}

impl Connectivity {
    /// An empty face list.
    pub fn new() -> Self {
        Connectivity {
            face_starts: vec![0],
            corners: Vec::new(),
        }
    }

    /// A face list made of triangles.
    pub fn from_triangles(triangles: &[[u32; 3]]) -> Self {
        let mut c = Connectivity::with_capacity(triangles.len(), triangles.len() * 3);
        for t in triangles {
            c.push_face(t);
        }
        c
    }

    /// A face list made of polygons of any size.
    pub fn from_polygons<F: AsRef<[u32]>>(faces: &[F]) -> Self {
        let mut c = Connectivity::new();
        for f in faces {
            c.push_face(f.as_ref());
        }
        c
    }

    /// An empty face list with room for `faces` faces and `corners` indices.
    pub fn with_capacity(faces: usize, corners: usize) -> Self {
        let mut face_starts = Vec::with_capacity(faces + 1);
        face_starts.push(0);
        Connectivity {
            face_starts,
            corners: Vec::with_capacity(corners),
        }
    }

    /// Appends one face. Its indices are checked by [`Sequence::new`], not here.
    pub fn push_face(&mut self, face: &[u32]) {
        self.corners.extend_from_slice(face);
        self.face_starts.push(self.corners.len());
    }

    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.face_starts.len() - 1
    }

    /// Total number of face corners (sum of face sizes).
    pub fn corner_count(&self) -> usize {
        self.corners.len()
    }

    /// The vertex indices of face `i`.
    ///
    /// # Panics
    /// When `i >= face_count()`.
    pub fn face(&self, i: usize) -> &[u32] {
        &self.corners[self.face_starts[i]..self.face_starts[i + 1]]
    }

    /// Iterates the faces in order.
    pub fn faces(&self) -> impl ExactSizeIterator<Item = &[u32]> + '_ {
        self.face_starts
            .windows(2)
            .map(move |w| &self.corners[w[0]..w[1]])
    }

    /// All corners of all faces, concatenated.
    pub fn corners(&self) -> &[u32] {
        &self.corners
    }

    /// The sizes of the faces, in order.
    pub fn face_sizes(&self) -> impl ExactSizeIterator<Item = usize> + '_ {
        self.face_starts.windows(2).map(|w| w[1] - w[0])
    }

    /// True when every face is a triangle.
    pub fn is_triangle_mesh(&self) -> bool {
        self.face_sizes().all(|s| s == 3)
    }

    /// Number of triangles of the fan triangulation: `sum(size - 2)` over faces of at
    /// least three corners.
    pub fn triangle_count(&self) -> usize {
        self.face_sizes().map(|s| s.saturating_sub(2)).sum()
    }

    /// The fan triangulation used for prediction: face `(v0, v1, ..., vk)` becomes
    /// `(v0, v(i), v(i+1))` for `i = 1..k`, in face order. Triangles keep their winding.
    /// Faces with fewer than three corners give no triangle.
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        let mut out = Vec::with_capacity(self.triangle_count());
        for f in self.faces() {
            for i in 1..f.len().saturating_sub(1) {
                out.push([f[0], f[i], f[i + 1]]);
            }
        }
        out
    }

    /// The largest vertex index used, if any face exists.
    pub fn max_index(&self) -> Option<u32> {
        self.corners.iter().copied().max()
    }
}

/// Optional timing of the frames, as point caches carry it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// The time (in frames of the host application) of the first frame.
    pub start: f32,
    /// Frames of the host application between two stored frames (PC2 "sample rate").
    pub step: f32,
}

/// Why a sequence is not valid.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SequenceError {
    /// The sequence has no frames.
    NoFrames,
    /// The sequence has no vertices.
    NoVertices,
    /// A frame holds a different number of vertices than the first one.
    FrameVertexCount {
        /// The frame (from 0).
        frame: usize,
        /// The vertex count of frame 0.
        expected: usize,
        /// The vertex count of this frame.
        got: usize,
    },
    /// The flat position buffer is not `frames * vertices * 3` long.
    PositionBufferLength {
        /// Its length.
        got: usize,
        /// The vertex count it was paired with.
        vertices: usize,
    },
    /// A face refers to a vertex that does not exist.
    IndexOutOfRange {
        /// The face (from 0).
        face: usize,
        /// The index it holds.
        index: u32,
        /// The number of vertices.
        vertices: usize,
    },
    /// A face has fewer than three corners.
    FaceTooSmall {
        /// The face (from 0).
        face: usize,
        /// Its number of corners.
        corners: usize,
    },
    /// A coordinate is NaN or infinite.
    NonFinite {
        /// The frame (from 0).
        frame: usize,
        /// The vertex (from 0).
        vertex: usize,
    },
    /// More vertices than a `u32` index can address.
    TooManyVertices(usize),
}

impl fmt::Display for SequenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SequenceError::NoFrames => write!(f, "the sequence has no frames"),
            SequenceError::NoVertices => write!(f, "the sequence has no vertices"),
            SequenceError::FrameVertexCount {
                frame,
                expected,
                got,
            } => write!(
                f,
                "frame {frame} has {got} vertices, but frame 0 has {expected}"
            ),
            SequenceError::PositionBufferLength { got, vertices } => write!(
                f,
                "position buffer of {got} floats is not a whole number of frames of {vertices} vertices"
            ),
            SequenceError::IndexOutOfRange {
                face,
                index,
                vertices,
            } => write!(
                f,
                "face {face} refers to vertex {index}, but there are only {vertices} vertices"
            ),
            SequenceError::FaceTooSmall { face, corners } => {
                write!(f, "face {face} has {corners} corners; a face needs at least 3")
            }
            SequenceError::NonFinite { frame, vertex } => {
                write!(f, "frame {frame}, vertex {vertex}: coordinate is not finite")
            }
            SequenceError::TooManyVertices(n) => {
                write!(f, "{n} vertices do not fit 32-bit indices")
            }
        }
    }
}

impl std::error::Error for SequenceError {}

/// An animated mesh: one connectivity and `frame_count` frames of `vertex_count`
/// positions, stored frame after frame as `x, y, z` `f32` triples.
///
/// A `Sequence` is always valid: see [`Sequence::new`] for what is checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    vertex_count: usize,
    connectivity: Connectivity,
    positions: Vec<f32>,
    timing: Option<Timing>,
    frame_rate: Option<f32>,
}

impl Sequence {
    /// Builds a sequence from a flat buffer of `frames * vertex_count * 3` floats.
    ///
    /// Checks: at least one frame and one vertex; the buffer length; every face has at
    /// least three corners and indices below `vertex_count`; every coordinate is finite.
    /// Degenerate faces (repeated indices), duplicate faces and vertices in no face are
    /// legal and kept.
    pub fn new(
        vertex_count: usize,
        connectivity: Connectivity,
        positions: Vec<f32>,
    ) -> Result<Self, SequenceError> {
        let seq = Sequence::with_finite_positions(vertex_count, connectivity, positions)?;
        // one test for the whole buffer (the loop vectorises), then find the culprit
        if !seq.positions.iter().fold(true, |ok, c| ok & c.is_finite()) {
            let i = seq
                .positions
                .iter()
                .position(|c| !c.is_finite())
                .unwrap_or(0);
            return Err(SequenceError::NonFinite {
                frame: i / (vertex_count * 3),
                vertex: (i / 3) % vertex_count,
            });
        }
        Ok(seq)
    }

    /// [`Sequence::new`] for positions known to be finite (the decoder's, which checks
    /// every frame as it decodes it): the same checks but that one.
    pub(crate) fn with_finite_positions(
        vertex_count: usize,
        connectivity: Connectivity,
        positions: Vec<f32>,
    ) -> Result<Self, SequenceError> {
        if vertex_count == 0 {
            return Err(SequenceError::NoVertices);
        }
        if vertex_count > u32::MAX as usize {
            return Err(SequenceError::TooManyVertices(vertex_count));
        }
        if positions.is_empty() {
            return Err(SequenceError::NoFrames);
        }
        if !positions.len().is_multiple_of(vertex_count * 3) {
            return Err(SequenceError::PositionBufferLength {
                got: positions.len(),
                vertices: vertex_count,
            });
        }
        validate_faces(&connectivity, vertex_count)?;
        Ok(Sequence {
            vertex_count,
            connectivity,
            positions,
            timing: None,
            frame_rate: None,
        })
    }

    /// Builds a sequence from separate frames, each `vertex_count * 3` floats; the
    /// vertex count is that of the first frame. Same checks as [`Sequence::new`], and
    /// every frame must have as many vertices as the first.
    pub fn from_frames<P: AsRef<[f32]>>(
        connectivity: Connectivity,
        frames: &[P],
    ) -> Result<Self, SequenceError> {
        let first = frames.first().ok_or(SequenceError::NoFrames)?.as_ref();
        let expected = first.len() / 3;
        let mut positions = Vec::with_capacity(first.len() * frames.len());
        for (i, fr) in frames.iter().enumerate() {
            let fr = fr.as_ref();
            if fr.len() != first.len() || !fr.len().is_multiple_of(3) {
                return Err(SequenceError::FrameVertexCount {
                    frame: i,
                    expected,
                    got: fr.len() / 3,
                });
            }
            positions.extend_from_slice(fr);
        }
        Sequence::new(expected, connectivity, positions)
    }

    /// Attaches frame timing (kept by the container and the point-cache writers).
    pub fn with_timing(mut self, timing: Option<Timing>) -> Self {
        self.timing = timing;
        self
    }

    /// Frame timing, when the source had one.
    pub fn timing(&self) -> Option<Timing> {
        self.timing
    }

    /// Attaches the playback rate in frames per second (kept by the container; `None`,
    /// or a value that is not positive and finite, leaves it unknown).
    pub fn with_frame_rate(mut self, fps: Option<f32>) -> Self {
        self.frame_rate = fps.filter(|f| f.is_finite() && *f > 0.0);
        self
    }

    /// The playback rate in frames per second, when the source had one.
    pub fn frame_rate(&self) -> Option<f32> {
        self.frame_rate
    }

    /// Number of vertices per frame.
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.positions.len() / (self.vertex_count * 3)
    }

    /// The faces.
    pub fn connectivity(&self) -> &Connectivity {
        &self.connectivity
    }

    /// Frame `f` as `vertex_count * 3` floats.
    ///
    /// # Panics
    /// When `f >= frame_count()`.
    pub fn frame(&self, f: usize) -> &[f32] {
        let n = self.vertex_count * 3;
        &self.positions[f * n..(f + 1) * n]
    }

    /// Iterates the frames in order.
    pub fn frames(&self) -> impl ExactSizeIterator<Item = &[f32]> + '_ {
        self.positions.chunks_exact(self.vertex_count * 3)
    }

    /// All positions, frame after frame.
    pub fn positions(&self) -> &[f32] {
        &self.positions
    }

    /// Takes the parts apart: vertex count, connectivity, positions.
    pub fn into_parts(self) -> (usize, Connectivity, Vec<f32>) {
        (self.vertex_count, self.connectivity, self.positions)
    }

    /// The axis-aligned bounding box over all frames: `(min, max)`.
    pub fn bounding_box(&self) -> ([f32; 3], [f32; 3]) {
        // four vertices at a time in twelve lanes (lane j holds axis j % 3), which
        // compile to vector min and max: 11 instructions a coordinate in order, 3.7 so
        // (the chicken). The positions are finite, so min and max are exact and the
        // lanes can disagree with the order only on the sign of a zero: where a bound
        // is zero, the bounds are taken in order
        let (blocks, rest) = self.positions.as_chunks::<12>();
        let mut lanes_lo = [f32::INFINITY; 12];
        let mut lanes_hi = [f32::NEG_INFINITY; 12];
        for b in blocks {
            for j in 0..12 {
                lanes_lo[j] = lanes_lo[j].min(b[j]);
                lanes_hi[j] = lanes_hi[j].max(b[j]);
            }
        }
        let (mut lo, mut hi) = bounds_in_order(rest);
        for j in 0..12 {
            lo[j % 3] = lo[j % 3].min(lanes_lo[j]);
            hi[j % 3] = hi[j % 3].max(lanes_hi[j]);
        }
        if lo.iter().chain(&hi).any(|&x| x == 0.0) {
            return bounds_in_order(&self.positions);
        }
        (lo, hi)
    }
}

/// The per-axis min and max of `positions` (x y z per vertex), taken in order.
fn bounds_in_order(positions: &[f32]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in positions.chunks_exact(3) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Checks face sizes and index ranges.
pub(crate) fn validate_faces(c: &Connectivity, vertex_count: usize) -> Result<(), SequenceError> {
    for (i, f) in c.faces().enumerate() {
        if f.len() < 3 {
            return Err(SequenceError::FaceTooSmall {
                face: i,
                corners: f.len(),
            });
        }
        if let Some(&bad) = f.iter().find(|&&v| v as usize >= vertex_count) {
            return Err(SequenceError::IndexOutOfRange {
                face: i,
                index: bad,
                vertices: vertex_count,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Connectivity {
        Connectivity::from_polygons(&[vec![0u32, 1, 2, 3]])
    }

    #[test]
    fn bounding_box_is_the_in_order_bounds_bit_for_bit() {
        // vertex counts around the four-vertex blocks; values of both signs, or only
        // zeros of either sign and positive (a zero min) or negative ones (a zero max)
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for vertices in [1usize, 3, 4, 5, 8, 13, 100] {
            for kind in 0..3 {
                let positions: Vec<f32> = (0..vertices * 3 * 2)
                    .map(|_| {
                        let r = next();
                        let x = (r >> 40) as f32 / 1000.0;
                        match (kind, r % 4) {
                            (0, _) => x - 8000.0,
                            (_, 0) => 0.0,
                            (_, 1) => -0.0,
                            (1, _) => x + 1.0,
                            _ => -x - 1.0,
                        }
                    })
                    .collect();
                let c = Connectivity::from_polygons(&[vec![0u32, 0, 0]]);
                let seq = Sequence::new(vertices, c, positions.clone()).unwrap();
                let (lo, hi) = seq.bounding_box();
                let (want_lo, want_hi) = bounds_in_order(&positions);
                let bits = |v: [f32; 3]| v.map(f32::to_bits);
                assert_eq!(bits(lo), bits(want_lo), "{vertices} {kind}");
                assert_eq!(bits(hi), bits(want_hi), "{vertices} {kind}");
            }
        }
    }

    #[test]
    fn fan_triangulation_keeps_winding() {
        let c = Connectivity::from_polygons(&[vec![0u32, 1, 2, 3, 4], vec![4, 3, 2]]);
        assert_eq!(
            c.triangles(),
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [4, 3, 2]]
        );
        assert_eq!(c.triangle_count(), 4);
        assert!(!c.is_triangle_mesh());
    }

    #[test]
    fn validation_names_the_problem() {
        let p = vec![0.0f32; 12];
        assert_eq!(
            Sequence::new(0, quad(), vec![]).unwrap_err(),
            SequenceError::NoVertices
        );
        assert_eq!(
            Sequence::new(4, quad(), vec![]).unwrap_err(),
            SequenceError::NoFrames
        );
        assert_eq!(
            Sequence::new(3, quad(), vec![0.0; 9]).unwrap_err(),
            SequenceError::IndexOutOfRange {
                face: 0,
                index: 3,
                vertices: 3
            }
        );
        let small = Connectivity::from_polygons(&[vec![0u32, 1]]);
        assert_eq!(
            Sequence::new(4, small, p.clone()).unwrap_err(),
            SequenceError::FaceTooSmall {
                face: 0,
                corners: 2
            }
        );
        let mut bad = [p.clone(), p.clone()].concat();
        bad[12 + 7] = f32::NAN;
        assert_eq!(
            Sequence::new(4, quad(), bad).unwrap_err(),
            SequenceError::NonFinite {
                frame: 1,
                vertex: 2
            }
        );
        let err = Sequence::from_frames(quad(), &[p.clone(), vec![0.0; 9]]).unwrap_err();
        assert_eq!(
            err,
            SequenceError::FrameVertexCount {
                frame: 1,
                expected: 4,
                got: 3
            }
        );
    }

    #[test]
    fn degenerate_and_unreferenced_are_legal() {
        let c = Connectivity::from_polygons(&[vec![0u32, 0, 1], vec![0, 1, 2], vec![0, 1, 2]]);
        let s = Sequence::new(5, c.clone(), vec![1.0; 15 * 2]).unwrap();
        assert_eq!(s.frame_count(), 2);
        assert_eq!(s.connectivity(), &c);
    }
}
