//! The per-vertex adaptive predictor `blend` (id 6, spec `spec/prediction-v2.md`): a
//! weighted mean of the angle-preserving and the motion-vector-averaging predictions,
//! with weights inferred by the decoder from errors it already knows (no side
//! information): each predictor's squared error on this vertex in the previous `blend`
//! frame plus the mean of its squared errors on the vertex's neighbours already coded
//! in this frame. The weight of a predictor is the other's error over their sum.

use super::{at, predict_temporal, Predictor, Support};
use crate::traversal::{Stencil, Traversal};

#[inline]
fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Per-vertex prediction errors, carried from one `blend` frame to the next; encoder
/// and decoder keep identical copies.
#[derive(Clone, Debug)]
pub(crate) struct BlendState {
    /// By vertex id: squared errors of (angle, mvavg) in the previous blend frame.
    prev: Vec<[f64; 2]>,
    /// The same for the current frame (valid for vertices coded so far).
    cur: Vec<[f64; 2]>,
    /// The two predictions of the vertex predicted last.
    last: [[f64; 3]; 2],
}

impl BlendState {
    pub fn new(vertex_count: usize) -> Self {
        BlendState {
            prev: vec![[0.0; 2]; vertex_count],
            cur: vec![[0.0; 2]; vertex_count],
            last: [[0.0; 3]; 2],
        }
    }

    /// Predicts the vertex at coding position `i`.
    pub fn predict(
        &mut self,
        traversal: &Traversal,
        i: usize,
        prev: &[f64],
        cur: &[f64],
    ) -> [f64; 3] {
        let s = Support {
            vertex: traversal.order()[i],
            stencil: traversal.stencils()[i],
            neighbours: traversal.coded_neighbours(i),
        };
        let pm = predict_temporal(Predictor::Mvavg, &s, prev, cur);
        if !matches!(s.stencil, Stencil::Gate { .. }) {
            self.last = [pm, pm];
            return pm;
        }
        let pa = predict_temporal(Predictor::Angle, &s, prev, cur);
        self.last = [pa, pm];
        let own = self.prev[s.vertex as usize];
        let (mut na, mut nm) = (0.0f64, 0.0f64);
        for &u in s.neighbours {
            let e = self.cur[u as usize];
            na += e[0];
            nm += e[1];
        }
        let n = s.neighbours.len() as f64;
        let ea = own[0] + na / n;
        let em = own[1] + nm / n;
        let sum = ea + em;
        let wa = if sum > 0.0 { em / sum } else { 0.5 };
        [
            pm[0] + (pa[0] - pm[0]) * wa,
            pm[1] + (pa[1] - pm[1]) * wa,
            pm[2] + (pa[2] - pm[2]) * wa,
        ]
    }

    /// Records the reconstruction of `vertex`, the one predicted last.
    pub fn record(&mut self, vertex: u32, cur: &[f64]) {
        let r = at(cur, vertex);
        self.cur[vertex as usize] = [dist2(r, self.last[0]), dist2(r, self.last[1])];
    }

    /// Ends a blend frame.
    pub fn end_frame(&mut self) {
        std::mem::swap(&mut self.prev, &mut self.cur);
    }
}
