//! The peer decoders measured side by side, built as the size benchmark `bench/peers.py`
//! builds them, on dynmesh's quantisation grid, every frame's bytes through zstd (level
//! 19) as one stream:
//!
//! - [`MeshoptShip`], ship-grade (what gltfpack does): triangles in meshopt's
//!   vertex-cache order, vertices in its fetch order, positions as 16-bit integers in a
//!   stride of 8 bytes (`KHR_mesh_quantization`'s layout), frame deltas wrapped to 16
//!   bits, meshopt's vertex codec version 1; the index buffer through meshopt's index
//!   codec and zstd, once.
//! - [`MeshoptZstd`], the earlier configuration: int32 frame deltas in the input's
//!   vertex order, 12 bytes a vertex.
//!
//! Decoding is what a user of such a pipeline pays to get frames: zstd, then meshopt per
//! frame, the running sum and the conversion to `f32` (the ship-grade one also decodes
//! its index buffer, once).

use dynmesh::Sequence;
use meshopt::ffi;

const ZSTD_LEVEL: i32 = 19;
/// meshopt's vertex codec version (`meshopt_encodeVertexVersion`); 1 is decodable by
/// meshoptimizer 0.23 and later.
const VERTEX_CODEC_VERSION: i32 = 1;
/// meshopt's default compression level of that version (`meshopt_encodeVertexBuffer`'s).
const VERTEX_CODEC_LEVEL: i32 = 2;

/// Grid coordinates of `p` on `origin + k * step`.
fn quantise(p: f32, origin: f64, step: f64) -> i64 {
    ((f64::from(p) - origin) / step + 0.5).floor() as i64
}

/// Bytes through zstd.
struct Packed {
    compressed: Vec<u8>,
    raw_len: usize,
}

impl Packed {
    fn new(raw: &[u8]) -> Result<Self, String> {
        let compressed = zstd::bulk::compress(raw, ZSTD_LEVEL).map_err(|e| format!("zstd: {e}"))?;
        Ok(Packed {
            compressed,
            raw_len: raw.len(),
        })
    }

    fn unpack(&self) -> Result<Vec<u8>, String> {
        zstd::bulk::decompress(&self.compressed, self.raw_len).map_err(|e| format!("zstd: {e}"))
    }

    /// Appends one frame to the frames `raw`: `[u32 length][meshopt vertex buffer]`.
    fn push_frame<T>(raw: &mut Vec<u8>, vertices: &[T]) -> Result<(), String> {
        let b = meshopt::encode_vertex_buffer_level(
            vertices,
            VERTEX_CODEC_LEVEL,
            Some(VERTEX_CODEC_VERSION),
        )
        .map_err(|e| format!("meshopt: {e}"))?;
        raw.extend_from_slice(&(b.len() as u32).to_le_bytes());
        raw.extend_from_slice(&b);
        Ok(())
    }

    /// Decompresses frames made by `push_frame`, then calls `frame` with each frame
    /// decoded into `buf`.
    fn decode_frames<T>(
        &self,
        frames: usize,
        buf: &mut [T],
        mut frame: impl FnMut(&[T]),
    ) -> Result<(), String> {
        let raw = self.unpack()?;
        let mut off = 0;
        for _ in 0..frames {
            let len_bytes: [u8; 4] = raw
                .get(off..off + 4)
                .and_then(|b| b.try_into().ok())
                .ok_or("truncated meshopt frame")?;
            let n = u32::from_le_bytes(len_bytes) as usize;
            off += 4;
            let body = raw.get(off..off + n).ok_or("truncated meshopt frame")?;
            off += n;
            // SAFETY: `buf` holds `buf.len()` vertices of `size_of::<T>()` bytes; the
            // decoder writes exactly that many and reads at most `body.len()` bytes.
            let rc = unsafe {
                ffi::meshopt_decodeVertexBuffer(
                    buf.as_mut_ptr().cast(),
                    buf.len(),
                    size_of::<T>(),
                    body.as_ptr(),
                    body.len(),
                )
            };
            if rc != 0 {
                return Err(format!("meshopt: vertex buffer decode failed ({rc})"));
            }
            frame(buf);
        }
        Ok(())
    }
}

/// A sequence coded as meshopt vertex buffers of int32 frame deltas, through zstd.
pub struct MeshoptZstd {
    frames: Packed,
    vertices: usize,
    frame_count: usize,
    origin: [f64; 3],
    step: f64,
}

impl MeshoptZstd {
    /// Quantises `seq` on the grid `origin + k * step` and codes it.
    pub fn encode(seq: &Sequence, origin: [f64; 3], step: f64) -> Result<Self, String> {
        let v = seq.vertex_count();
        let mut prev = vec![[0i32; 3]; v];
        let mut raw = Vec::new();
        let mut delta = vec![[0i32; 3]; v];
        for frame in seq.frames() {
            for (i, p) in frame.chunks_exact(3).enumerate() {
                for k in 0..3 {
                    let q = quantise(p[k], origin[k], step) as i32;
                    delta[i][k] = q.wrapping_sub(prev[i][k]);
                    prev[i][k] = q;
                }
            }
            Packed::push_frame(&mut raw, &delta)?;
        }
        Ok(MeshoptZstd {
            frames: Packed::new(&raw)?,
            vertices: v,
            frame_count: seq.frame_count(),
            origin,
            step,
        })
    }

    /// Bytes of the coded frames.
    pub fn len(&self) -> usize {
        self.frames.compressed.len()
    }

    /// Decodes every frame into `out` (one frame, reused), calling `sink` after each.
    pub fn decode(&self, out: &mut Vec<f32>, mut sink: impl FnMut(&[f32])) -> Result<(), String> {
        let mut acc = vec![[0i32; 3]; self.vertices];
        let mut d = vec![[0i32; 3]; self.vertices];
        out.resize(self.vertices * 3, 0.0);
        self.frames.decode_frames(self.frame_count, &mut d, |d| {
            for ((a, d), o) in acc.iter_mut().zip(d).zip(out.chunks_exact_mut(3)) {
                for k in 0..3 {
                    a[k] = a[k].wrapping_add(d[k]);
                    o[k] = (self.origin[k] + f64::from(a[k]) * self.step) as f32;
                }
            }
            sink(out);
        })
    }
}

/// A sequence coded ship-grade: meshopt's vertex-cache and vertex-fetch orders, 16-bit
/// positions in a stride of 8 bytes, frame deltas wrapped to 16 bits, meshopt's vertex
/// codec version 1, zstd; the index buffer by meshopt's index codec and zstd.
pub struct MeshoptShip {
    frames: Packed,
    index: Packed,
    index_count: usize,
    /// `remap[i]` = the coded position of input vertex `i`.
    remap: Vec<u32>,
    frame_count: usize,
    origin: [f32; 3],
    step: f32,
}

impl MeshoptShip {
    /// Quantises `seq` on the grid `origin + k * step` (every coordinate must fall in
    /// 0..65536, so at most 16 bits over the bounding box) and codes it.
    pub fn encode(seq: &Sequence, origin: [f64; 3], step: f64) -> Result<Self, String> {
        let v = seq.vertex_count();
        let mut indices: Vec<u32> = seq
            .connectivity()
            .triangles()
            .into_iter()
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .flatten()
            .collect();
        meshopt::optimize_vertex_cache_in_place(&mut indices, v);
        let remap = fetch_remap(&indices, v);
        for i in &mut indices {
            *i = remap[*i as usize];
        }
        let raw_index =
            meshopt::encode_index_buffer(&indices, v).map_err(|e| format!("meshopt: {e}"))?;
        let mut prev = vec![[0u16; 4]; v];
        let mut delta = vec![[0u16; 4]; v];
        let mut raw = Vec::new();
        for frame in seq.frames() {
            for (i, p) in frame.chunks_exact(3).enumerate() {
                let j = remap[i] as usize;
                for k in 0..3 {
                    let q = quantise(p[k], origin[k], step);
                    let q = u16::try_from(q).map_err(|_| {
                        format!("grid coordinate {q} does not fit 16 bits (step {step} too fine)")
                    })?;
                    delta[j][k] = q.wrapping_sub(prev[j][k]);
                    prev[j][k] = q;
                }
            }
            Packed::push_frame(&mut raw, &delta)?;
        }
        Ok(MeshoptShip {
            frames: Packed::new(&raw)?,
            index: Packed::new(&raw_index)?,
            index_count: indices.len(),
            remap,
            frame_count: seq.frame_count(),
            origin: origin.map(|o| o as f32),
            step: step as f32,
        })
    }

    /// Bytes of the coded frames.
    pub fn len(&self) -> usize {
        self.frames.compressed.len()
    }

    /// Bytes of the coded index buffer.
    #[cfg(test)]
    pub fn index_len(&self) -> usize {
        self.index.compressed.len()
    }

    /// Where input vertex `i` is in the decoded frames.
    #[cfg(test)]
    pub fn remap(&self) -> &[u32] {
        &self.remap
    }

    /// Decodes the index buffer (triangles of the decoded frames' vertices).
    pub fn decode_indices(&self) -> Result<Vec<u32>, String> {
        let raw = self.index.unpack()?;
        meshopt::decode_index_buffer(&raw, self.index_count).map_err(|e| format!("meshopt: {e}"))
    }

    /// Decodes the index buffer, then every frame as the 16-bit grid coordinates a
    /// `KHR_mesh_quantization` renderer uploads (x, y, z, 0; the coded vertex order),
    /// calling `sink` after each: the decoder without the conversion to `f32`.
    pub fn decode_quantised(
        &self,
        mut sink: impl FnMut(&[u32], &[[u16; 4]]),
    ) -> Result<(), String> {
        let indices = self.decode_indices()?;
        let v = self.remap.len();
        let mut acc = vec![[0u16; 4]; v];
        let mut d = vec![[0u16; 4]; v];
        self.frames.decode_frames(self.frame_count, &mut d, |d| {
            for (a, d) in acc.iter_mut().zip(d) {
                for k in 0..4 {
                    a[k] = a[k].wrapping_add(d[k]);
                }
            }
            sink(&indices, &acc);
        })
    }

    /// Decodes the index buffer, then every frame into `out` (one frame, reused, in the
    /// coded vertex order), calling `sink` after each.
    pub fn decode(
        &self,
        out: &mut Vec<f32>,
        mut sink: impl FnMut(&[u32], &[f32]),
    ) -> Result<(), String> {
        let indices = self.decode_indices()?;
        let v = self.remap.len();
        let mut acc = vec![[0u16; 4]; v];
        let mut d = vec![[0u16; 4]; v];
        out.resize(v * 3, 0.0);
        self.frames.decode_frames(self.frame_count, &mut d, |d| {
            for ((a, d), o) in acc.iter_mut().zip(d).zip(out.chunks_exact_mut(3)) {
                for k in 0..3 {
                    a[k] = a[k].wrapping_add(d[k]);
                    o[k] = self.origin[k] + f32::from(a[k]) * self.step;
                }
            }
            sink(&indices, out);
        })
    }
}

/// meshopt's vertex-fetch order of the vertices `indices` use (`remap[old] = new`),
/// followed by the vertices no triangle uses, in their input order (gltfpack would drop
/// them; they are kept so that every codec codes every vertex).
fn fetch_remap(indices: &[u32], v: usize) -> Vec<u32> {
    let mut remap = vec![u32::MAX; v];
    // SAFETY: `remap` holds `v` entries and every index is below `v`.
    let mut next = unsafe {
        ffi::meshopt_optimizeVertexFetchRemap(
            remap.as_mut_ptr(),
            indices.as_ptr(),
            indices.len(),
            v,
        )
    } as u32;
    for r in &mut remap {
        if *r == u32::MAX {
            *r = next;
            next += 1;
        }
    }
    remap
}

#[cfg(test)]
mod tests {
    use super::*;
    use dynmesh::Connectivity;

    fn sequence() -> Sequence {
        // vertex 4 is in no triangle
        let c = Connectivity::from_triangles(&[[0, 1, 2], [0, 2, 3], [3, 2, 2]]);
        let frames: Vec<[f32; 15]> = (0..5)
            .map(|f| {
                let t = f as f32 * 0.1;
                [
                    0.0, t, 0.0, 1.0, 0.0, t, 1.0, 1.0, 0.0, -t, 1.0, 0.5, 0.3, 0.3, -t,
                ]
            })
            .collect();
        Sequence::from_frames(c, &frames).unwrap()
    }

    #[test]
    fn decodes_the_quantised_sequence() {
        let seq = sequence();
        let step = 0.001;
        let code = MeshoptZstd::encode(&seq, [-1.0, -1.0, -1.0], step).unwrap();
        let mut out = Vec::new();
        let mut f = 0;
        code.decode(&mut out, |frame| {
            for (a, b) in frame.iter().zip(seq.frame(f)) {
                assert!((a - b).abs() <= step as f32 / 2.0 + 1e-6, "{a} vs {b}");
            }
            f += 1;
        })
        .unwrap();
        assert_eq!(f, 5);
    }

    #[test]
    fn ship_grade_decodes_the_quantised_sequence_in_fetch_order() {
        let seq = sequence();
        let step = 0.001;
        let code = MeshoptShip::encode(&seq, [-1.0, -1.0, -1.0], step).unwrap();
        let remap = code.remap().to_vec();
        // a permutation, the unused vertex last
        let mut sorted = remap.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, [0, 1, 2, 3, 4]);
        assert_eq!(remap[4], 4);
        let mut out = Vec::new();
        let mut f = 0;
        code.decode(&mut out, |indices, frame| {
            // the two proper triangles, renumbered, the degenerate one dropped
            let mut tris: Vec<[u32; 3]> = indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect();
            assert_eq!(tris.len(), 2);
            for t in &mut tris {
                let m = t.iter().position(|x| x == t.iter().min().unwrap()).unwrap();
                t.rotate_left(m);
            }
            tris.sort_unstable();
            let mut want: Vec<[u32; 3]> = [[0, 1, 2], [0, 2, 3]]
                .iter()
                .map(|t| t.map(|i| remap[i as usize]))
                .collect();
            for t in &mut want {
                let m = t.iter().position(|x| x == t.iter().min().unwrap()).unwrap();
                t.rotate_left(m);
            }
            want.sort_unstable();
            assert_eq!(tris, want);
            for (i, p) in seq.frame(f).chunks_exact(3).enumerate() {
                let j = remap[i] as usize;
                for k in 0..3 {
                    let a = frame[3 * j + k];
                    assert!(
                        (a - p[k]).abs() <= step as f32 / 2.0 + 1e-5,
                        "{a} vs {}",
                        p[k]
                    );
                }
            }
            f += 1;
        })
        .unwrap();
        assert_eq!(f, 5);
        assert!(code.len() > 0 && code.index_len() > 0);
    }

    #[test]
    fn ship_grade_quantised_frames_are_the_f32_frames_on_the_grid() {
        let seq = sequence();
        let code = MeshoptShip::encode(&seq, [-1.0, -1.0, -1.0], 0.001).unwrap();
        let mut frames = Vec::new();
        let mut out = Vec::new();
        code.decode(&mut out, |_, f| frames.push(f.to_vec()))
            .unwrap();
        let mut f = 0;
        code.decode_quantised(|_, q| {
            for (p, o) in q.iter().zip(frames[f].chunks_exact(3)) {
                assert_eq!(p[3], 0);
                for k in 0..3 {
                    assert_eq!(-1.0 + f32::from(p[k]) * 0.001, o[k]);
                }
            }
            f += 1;
        })
        .unwrap();
        assert_eq!(f, 5);
    }

    #[test]
    fn ship_grade_refuses_a_grid_finer_than_16_bits() {
        let seq = sequence();
        let e = MeshoptShip::encode(&seq, [-1.0, -1.0, -1.0], 1e-6)
            .err()
            .unwrap();
        assert!(e.contains("16 bits"), "{e}");
    }
}
