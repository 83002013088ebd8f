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

const K: usize = 5;

/// Per-vertex prediction errors, carried from one `blend` frame to the next; encoder
/// and decoder keep identical copies.
#[derive(Clone, Debug)]
pub(crate) struct BlendState {
    /// By vertex id: squared errors of the candidates in the previous blend frame.
    prev: Vec<[f64; K]>,
    /// The same for the current frame (valid for vertices coded so far).
    cur: Vec<[f64; K]>,
    /// The candidate predictions of the vertex predicted last.
    last: [[f64; 3]; K],
    /// By vertex id: the signed error of angle and mvavg in the previous / current frame.
    dprev: Vec<[[f64; 3]; 2]>,
    dcur: Vec<[[f64; 3]; 2]>,
}

impl BlendState {
    pub fn new(vertex_count: usize) -> Self {
        BlendState {
            prev: vec![[0.0; K]; vertex_count],
            cur: vec![[0.0; K]; vertex_count],
            last: [[0.0; 3]; K],
            dprev: vec![[[0.0; 3]; 2]; vertex_count],
            dcur: vec![[[0.0; 3]; 2]; vertex_count],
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
            parallelograms: &[],
        };
        let pm = predict_temporal(Predictor::Mvavg, &s, prev, cur);
        if !matches!(s.stencil, Stencil::Gate { .. }) {
            self.last = [pm; K];
            return pm;
        }
        let pa = predict_temporal(Predictor::Angle, &s, prev, cur);
        let mid = [
            (pa[0] + pm[0]) * 0.5,
            (pa[1] + pm[1]) * 0.5,
            (pa[2] + pm[2]) * 0.5,
        ];
        let d = self.dprev[s.vertex as usize];
        let pa2 = [pa[0] + d[0][0], pa[1] + d[0][1], pa[2] + d[0][2]];
        let pm2 = [pm[0] + d[1][0], pm[1] + d[1][1], pm[2] + d[1][2]];
        self.last = [pa, pm, mid, pa2, pm2];
        let own = self.prev[s.vertex as usize];
        let mut score = own;
        let n = s.neighbours.len() as f64;
        for &u in s.neighbours {
            let e = self.cur[u as usize];
            for k in 0..K {
                score[k] += e[k] / n;
            }
        }
        let mut best = 0;
        for k in 1..K {
            if score[k] < score[best] {
                best = k;
            }
        }
        self.last[best]
    }

    /// Records the reconstruction of `vertex`, the one predicted last.
    pub fn record(&mut self, vertex: u32, cur: &[f64]) {
        let r = at(cur, vertex);
        let old = self.prev[vertex as usize];
        let mut e = [0.0; K];
        for k in 0..K {
            e[k] = dist2(r, self.last[k]);
            e[k] += old[k] * 0.5;
        }
        self.cur[vertex as usize] = e;
        let l = self.last;
        self.dcur[vertex as usize] = [
            [r[0] - l[0][0], r[1] - l[0][1], r[2] - l[0][2]],
            [r[0] - l[1][0], r[1] - l[1][1], r[2] - l[1][2]],
        ];
    }

    /// Ends a blend frame.
    pub fn end_frame(&mut self) {
        std::mem::swap(&mut self.prev, &mut self.cur);
        std::mem::swap(&mut self.dprev, &mut self.dcur);
    }
}
