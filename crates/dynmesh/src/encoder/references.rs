//! Long-term references, the encoder's plan: before coding, find
//! the frames that an earlier frame than the previous one predicts better, so that the
//! encoder tries that frame as well (the trial with the fewest bytes still decides).
//!
//! Looping clips are the case: a gallop or walk cycle repeats its poses every period,
//! so frame `f` is close to frame `f - period` while it moved since frame `f - 1`. The
//! plan compares, on a sample of vertices, what motion-vector averaging leaves: a
//! vertex's offset from the mean of its coded neighbours, in frame `f` against frame
//! `f - d`. That offset does not change under a translation of the whole
//! neighbourhood, which `mvavg` (and `angle`, which also follows rotations) predicts
//! anyway.
//!
//! Encoder only: the decoder reads each frame's reference from the stream.

use crate::traversal::Traversal;

/// The farthest reference the automatic choice considers.
pub(crate) const AUTO_MAX_WINDOW: usize = 64;

/// The most memory the automatic choice lets a decoder spend on kept frames (each
/// `f64` frame is `24 × V` bytes).
pub(crate) const AUTO_MAX_BYTES: usize = 64 << 20;

/// Vertices sampled per frame.
const SAMPLES: usize = 256;

/// A frame tries an older reference when that reference leaves less than this share of
/// the previous frame's squared offsets.
const CANDIDATE_RATIO: f64 = 0.7;

/// Which reference each frame also tries.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Plan {
    /// The farthest reference any frame tries (1: none; the stream then has no
    /// reference bytes and is written as before).
    pub window: usize,
    /// Per frame: the distance of the older reference to try (0: none).
    pub candidates: Vec<usize>,
}

/// The window the automatic choice allows for `vertex_count` vertices.
pub(crate) fn auto_max_window(vertex_count: usize) -> usize {
    let per_frame = vertex_count.max(1).saturating_mul(24);
    AUTO_MAX_WINDOW.min(AUTO_MAX_BYTES / per_frame)
}

/// Plans the references of `frames` (each `3 × V` coordinates), looking at most
/// `max_window` frames back (below 2: no plan).
pub(crate) fn plan<'a>(
    traversal: &Traversal,
    frames: impl Iterator<Item = &'a [f32]>,
    max_window: usize,
) -> Plan {
    let mut plan = Plan {
        window: 1,
        candidates: Vec::new(),
    };
    if max_window < 2 {
        return plan;
    }
    // the positions with coded neighbours (a region's seed is predicted from its own
    // past alone, and its raw position would count whole translations)
    let gates: Vec<usize> = (0..traversal.order().len())
        .filter(|&i| !traversal.coded_neighbours(i).is_empty())
        .collect();
    if gates.is_empty() {
        return plan;
    }
    let stride = gates.len().div_ceil(SAMPLES).max(1);
    let samples: Vec<usize> = gates.iter().copied().step_by(stride).collect();
    // the sampled offsets of the last `max_window` frames, newest first
    let mut past: std::collections::VecDeque<Vec<[f64; 3]>> = std::collections::VecDeque::new();
    for (f, frame) in frames.enumerate() {
        let offsets = offsets(traversal, &samples, frame);
        let mut candidate = 0;
        if f >= 2 {
            let to = |d: usize| distance(&offsets, &past[d - 1]);
            let previous = to(1);
            let mut best = (f64::INFINITY, 0);
            for d in 2..=past.len() {
                let e = to(d);
                if e < best.0 {
                    best = (e, d);
                }
            }
            if best.1 >= 2 && best.0 < CANDIDATE_RATIO * previous {
                candidate = best.1;
                plan.window = plan.window.max(candidate);
            }
        }
        plan.candidates.push(candidate);
        if past.len() == max_window {
            past.pop_back();
        }
        past.push_front(offsets);
    }
    plan
}

/// Each sampled vertex's position less the mean of its coded neighbours', in `frame`.
fn offsets(traversal: &Traversal, samples: &[usize], frame: &[f32]) -> Vec<[f64; 3]> {
    let at = |v: u32| -> [f64; 3] {
        let b = v as usize * 3;
        match frame.get(b..b + 3) {
            Some(p) => [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])],
            None => [0.0; 3],
        }
    };
    samples
        .iter()
        .map(|&i| {
            let p = at(traversal.order()[i]);
            let nb = traversal.coded_neighbours(i);
            let mut m = [0.0; 3];
            for &u in nb {
                let q = at(u);
                for k in 0..3 {
                    m[k] += q[k];
                }
            }
            let c = nb.len().max(1) as f64;
            [p[0] - m[0] / c, p[1] - m[1] / c, p[2] - m[2] / c]
        })
        .collect()
}

fn distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]) * (p[k] - q[k])).sum::<f64>())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::Connectivity;

    fn strip() -> (Connectivity, usize) {
        let mut tris = Vec::new();
        for i in 0..9u32 {
            tris.push([i, i + 1, i + 10]);
            tris.push([i + 1, i + 11, i + 10]);
        }
        (Connectivity::from_triangles(&tris), 20)
    }

    fn frame(t: usize, period: usize) -> Vec<f32> {
        let phase = (t % period) as f32 / period as f32;
        (0..20u32)
            .flat_map(|v| {
                let x = (v % 10) as f32;
                let y = (v / 10) as f32;
                // a bend that changes through the period, and a drift every frame
                [x + t as f32, y, (x * phase).sin() * y]
            })
            .collect()
    }

    #[test]
    fn a_repeating_clip_plans_its_period() {
        let (c, v) = strip();
        let t = Traversal::new(&c, v);
        let frames: Vec<Vec<f32>> = (0..20).map(|f| frame(f, 6)).collect();
        let p = plan(&t, frames.iter().map(|f| f.as_slice()), 16);
        assert_eq!(p.candidates.len(), 20);
        // the nearest exact repeat (a multiple of the period is as good, but farther)
        assert_eq!(p.window, 6, "{p:?}");
        for (f, &d) in p.candidates.iter().enumerate() {
            assert_eq!(d, if f >= 6 { 6 } else { 0 }, "frame {f}");
        }
        // nothing beyond the window, and no plan without one
        let p = plan(&t, frames.iter().map(|f| f.as_slice()), 5);
        assert!(
            p.window <= 5 && p.candidates.iter().all(|&d| d <= 5),
            "{p:?}"
        );
        let p = plan(&t, frames.iter().map(|f| f.as_slice()), 1);
        assert_eq!(
            p,
            Plan {
                window: 1,
                candidates: Vec::new()
            }
        );
    }

    #[test]
    fn a_clip_without_repeats_plans_nothing() {
        let (c, v) = strip();
        let t = Traversal::new(&c, v);
        let frames: Vec<Vec<f32>> = (0..20).map(|f| frame(f, 1000)).collect();
        let p = plan(&t, frames.iter().map(|f| f.as_slice()), 16);
        assert_eq!(p.window, 1, "{p:?}");
    }

    #[test]
    fn the_automatic_window_respects_the_memory_cap() {
        assert_eq!(auto_max_window(3000), AUTO_MAX_WINDOW);
        assert_eq!(auto_max_window(1 << 20), 2);
        assert_eq!(auto_max_window(1 << 22), 0);
        assert_eq!(auto_max_window(0), AUTO_MAX_WINDOW);
    }
}
