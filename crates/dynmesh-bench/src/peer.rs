//! The peer decoder measured side by side: meshoptimizer's vertex codec on per-frame
//! deltas of positions on dynmesh's quantisation grid, the concatenation through zstd
//! (level 19), exactly as the size benchmark `bench/peers.py` builds it. Decoding is
//! zstd, then meshopt per frame, then the running sum and the conversion to `f32`: what
//! a user of that pipeline pays to get frames.

use dynmesh::Sequence;

/// A sequence coded as meshopt vertex buffers of int32 frame deltas, through zstd.
pub struct MeshoptZstd {
    compressed: Vec<u8>,
    raw_len: usize,
    vertices: usize,
    frames: usize,
    origin: [f64; 3],
    step: f64,
}

const ZSTD_LEVEL: i32 = 19;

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
                    let q = ((f64::from(p[k]) - origin[k]) / step + 0.5).floor() as i32;
                    delta[i][k] = q.wrapping_sub(prev[i][k]);
                    prev[i][k] = q;
                }
            }
            let b = meshopt::encode_vertex_buffer(&delta).map_err(|e| format!("meshopt: {e}"))?;
            raw.extend_from_slice(&(b.len() as u32).to_le_bytes());
            raw.extend_from_slice(&b);
        }
        let compressed =
            zstd::bulk::compress(&raw, ZSTD_LEVEL).map_err(|e| format!("zstd: {e}"))?;
        Ok(MeshoptZstd {
            compressed,
            raw_len: raw.len(),
            vertices: v,
            frames: seq.frame_count(),
            origin,
            step,
        })
    }

    /// Bytes of the coded frames.
    pub fn len(&self) -> usize {
        self.compressed.len()
    }

    /// Decodes every frame into `out` (one frame, reused), calling `sink` after each.
    pub fn decode(&self, out: &mut Vec<f32>, mut sink: impl FnMut(&[f32])) -> Result<(), String> {
        let raw = zstd::bulk::decompress(&self.compressed, self.raw_len)
            .map_err(|e| format!("zstd: {e}"))?;
        let mut acc = vec![[0i32; 3]; self.vertices];
        out.resize(self.vertices * 3, 0.0);
        let mut off = 0;
        for _ in 0..self.frames {
            let len_bytes: [u8; 4] = raw
                .get(off..off + 4)
                .and_then(|b| b.try_into().ok())
                .ok_or("truncated meshopt frame")?;
            let n = u32::from_le_bytes(len_bytes) as usize;
            off += 4;
            let body = raw.get(off..off + n).ok_or("truncated meshopt frame")?;
            off += n;
            let d: Vec<[i32; 3]> = meshopt::decode_vertex_buffer(body, self.vertices)
                .map_err(|e| format!("meshopt: {e}"))?;
            for ((a, d), o) in acc.iter_mut().zip(&d).zip(out.chunks_exact_mut(3)) {
                for k in 0..3 {
                    a[k] = a[k].wrapping_add(d[k]);
                    o[k] = (self.origin[k] + f64::from(a[k]) * self.step) as f32;
                }
            }
            sink(out);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dynmesh::Connectivity;

    #[test]
    fn decodes_the_quantised_sequence() {
        let c = Connectivity::from_triangles(&[[0, 1, 2], [0, 2, 3]]);
        let frames: Vec<[f32; 12]> = (0..5)
            .map(|f| {
                let t = f as f32 * 0.1;
                [0.0, t, 0.0, 1.0, 0.0, t, 1.0, 1.0, 0.0, -t, 1.0, 0.5]
            })
            .collect();
        let seq = Sequence::from_frames(c, &frames).unwrap();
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
}
