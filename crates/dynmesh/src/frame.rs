//! The per-frame predictive loop, shared by the encoder and the decoder: visit the
//! vertices in traversal order, predict each from reconstructed positions, and
//! quantise (encoder) or apply (decoder) its residual.
//!
//! The loops for `mvavg` and `angle` carry what they computed from this frame's
//! reconstruction into the next frame ([`Carry`]): the neighbour averages, and the
//! vertex's coordinates in its gate's local frame. A following frame with the same
//! predictor reads them instead of recomputing them from the previous positions. The
//! carried values are the very numbers the recomputation would give (the same
//! operations on the same inputs), so predictions are bit-identical either way; the
//! carry only halves the work.

use crate::predict::{self, angle, linear, rotation, Predictor, Support};
use crate::quantise as quant;
use crate::quantise::rdo::RdoQuantiser;
use crate::traversal::{Stencil, Traversal};

/// What a frame leaves for the next one, per coding position.
#[derive(Clone, Debug, Default)]
pub(crate) struct Carry {
    kind: CarryKind,
    /// `Averages`: the mean of the coded neighbours' positions; `AngleCoords`: the
    /// vertex's coordinates in its gate's local frame (when `valid`).
    values: Vec<[f64; 3]>,
    /// `AngleCoords`: false where the gate's local frame was degenerate.
    valid: Vec<bool>,
    /// `mvrot-fast`'s per-vertex fit terms of the frame (by vertex id): scratch, read by
    /// no other frame; kept only so that its buffer is reused.
    moments: Vec<rotation::Moments>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum CarryKind {
    #[default]
    Nothing,
    Averages,
    AngleCoords,
}

impl Carry {
    /// True when this carry holds values of `kind` for `n` coding positions.
    fn holds(&self, kind: CarryKind, n: usize) -> bool {
        self.kind == kind && self.values.len() == n
    }

    fn prepare(&mut self, kind: CarryKind, n: usize) {
        self.kind = kind;
        self.values.resize(n, [0.0; 3]);
        if kind == CarryKind::AngleCoords {
            self.valid.resize(n, false);
        }
    }
}

/// Reconstructed positions of the previous and the current frame, in `f64`, what each
/// frame carries to the next, and (with long-term references) the
/// frames before the previous one that a frame may predict from.
#[derive(Clone, Debug)]
pub(crate) struct FrameState {
    pub prev: Vec<f64>,
    pub cur: Vec<f64>,
    pub carry_prev: Carry,
    pub carry_cur: Carry,
    /// What frame `f - 2` carried (read by `mvavg2`).
    pub carry_prev2: Carry,
    /// True once a frame has been reconstructed (so `prev` is meaningful after a swap).
    pub has_prev: bool,
    /// Frames `f - 2, f - 3, ...` (newest first), at most `window - 1` of them.
    older: std::collections::VecDeque<Vec<f64>>,
    /// The farthest frame a frame may predict from (1: the previous one only).
    window: usize,
    /// Frames reconstructed so far.
    frames: usize,
}

impl FrameState {
    pub fn new(vertex_count: usize) -> Self {
        FrameState {
            prev: vec![0.0; vertex_count * 3],
            cur: vec![0.0; vertex_count * 3],
            carry_prev: Carry::default(),
            carry_cur: Carry::default(),
            carry_prev2: Carry::default(),
            has_prev: false,
            older: std::collections::VecDeque::new(),
            window: 1,
            frames: 0,
        }
    }

    /// Keeps the last `window` frames (at least 1) for the next frames to predict from.
    pub fn with_window(mut self, window: usize) -> Self {
        self.window = window.max(1);
        self
    }

    /// How far back the next frame may reach: `min(frames reconstructed, window)`.
    pub fn reach(&self) -> usize {
        self.frames.min(self.window)
    }

    /// The frame `distance` frames before the next one (1: the previous frame), or
    /// `None` beyond [`FrameState::reach`].
    pub fn reference(&self, distance: usize) -> Option<&[f64]> {
        match distance {
            0 => None,
            _ if distance > self.reach() => None,
            1 => Some(&self.prev),
            d => self.older.get(d - 2).map(|f| f.as_slice()),
        }
    }

    /// Makes the current frame the previous one (and the previous one the newest of
    /// the older frames, when the window keeps them).
    pub fn advance(&mut self) {
        if self.window > 1 && self.has_prev {
            // the oldest kept frame's buffer becomes the next current one
            let recycled = if self.older.len() + 1 >= self.window {
                self.older.pop_back()
            } else {
                None
            };
            let next = recycled.unwrap_or_else(|| vec![0.0; self.cur.len()]);
            let cur = std::mem::replace(&mut self.cur, next);
            let prev = std::mem::replace(&mut self.prev, cur);
            self.older.push_front(prev);
        } else {
            std::mem::swap(&mut self.prev, &mut self.cur);
        }
        // the carries move one frame back; the oldest one's buffers are reused
        std::mem::swap(&mut self.carry_prev2, &mut self.carry_prev);
        std::mem::swap(&mut self.carry_prev, &mut self.carry_cur);
        // mvrot-fast's scratch stays with the current frame: one buffer, not three
        std::mem::swap(&mut self.carry_cur.moments, &mut self.carry_prev.moments);
        self.has_prev = true;
        self.frames += 1;
    }
}

/// The parameters of one frame's prediction.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FrameParams {
    pub predictor: Predictor,
    pub step: f64,
    pub origin: [f64; 3],
}

/// Why a frame cannot be quantised with the chosen step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum QuantiseError {
    /// A residual of this vertex exceeds [`quant::MAX_RESIDUAL`] steps.
    ResidualRange(usize),
    /// A reconstruction of this vertex falls outside the `f32` range.
    Overflow(usize),
    /// The frame predicted from (or, for `mvavg2`, the one before it) is not kept.
    NoReference,
}

/// What happens to a vertex once predicted: the encoder quantises its input position,
/// the decoder applies its residual. Either way its reconstruction lands in `cur`.
trait Place {
    fn place(
        &mut self,
        i: usize,
        v: u32,
        pred: [f64; 3],
        cur: &mut [f64],
    ) -> Result<(), QuantiseError>;
}

struct Quantise<'a, 'r> {
    input: &'a [f32],
    step: f64,
    residuals: &'a mut Vec<i32>,
    rdo: Option<&'a mut RdoQuantiser<'r>>,
}

impl Place for Quantise<'_, '_> {
    #[inline]
    fn place(
        &mut self,
        i: usize,
        v: u32,
        pred: [f64; 3],
        cur: &mut [f64],
    ) -> Result<(), QuantiseError> {
        let base = v as usize * 3;
        // the residuals in steps, divided once for the rounding and the optimisation
        let mut x = [0.0; 3];
        let mut q = [0; 3];
        for k in 0..3 {
            x[k] = (f64::from(self.input[base + k]) - pred[k]) / self.step;
            q[k] = quant::quantise_steps(x[k]).ok_or(QuantiseError::ResidualRange(v as usize))?;
        }
        if let Some(rdo) = self.rdo.as_deref_mut() {
            q = rdo.choose(i, v, x, q);
        }
        for k in 0..3 {
            let q = q[k];
            let r = quant::reconstruct(pred[k], q, self.step);
            // the decoder outputs f32 and rejects non-finite values
            if !(r as f32).is_finite() {
                return Err(QuantiseError::Overflow(v as usize));
            }
            self.residuals.push(q);
            cur[base + k] = r;
        }
        Ok(())
    }
}

struct Apply<'a> {
    residuals: &'a [i32],
    step: f64,
}

impl Place for Apply<'_> {
    #[inline]
    fn place(
        &mut self,
        i: usize,
        v: u32,
        pred: [f64; 3],
        cur: &mut [f64],
    ) -> Result<(), QuantiseError> {
        let (Some(r), Some(out)) = (
            self.residuals.as_chunks::<3>().0.get(i),
            cur.as_chunks_mut::<3>().0.get_mut(v as usize),
        ) else {
            return Err(QuantiseError::ResidualRange(v as usize));
        };
        for k in 0..3 {
            out[k] = quant::reconstruct(pred[k], r[k], self.step);
        }
        Ok(())
    }
}

/// Encoder side: predicts, quantises and reconstructs every vertex of `input` into
/// `cur` (and what it carries into `carry`); returns the residuals in coding order (x,
/// y, z per vertex), or the vertex where the step does not work.
#[allow(clippy::too_many_arguments)]
pub(crate) fn quantise_frame(
    params: &FrameParams,
    traversal: &Traversal,
    input: &[f32],
    prev: &[f64],
    prev2: Option<(&[f64], &Carry)>,
    carried: &Carry,
    cur: &mut [f64],
    carry: &mut Carry,
    residuals: &mut Vec<i32>,
    mut rdo: Option<&mut RdoQuantiser<'_>>,
) -> Result<(), QuantiseError> {
    residuals.clear();
    if let Some(r) = rdo.as_deref_mut() {
        r.start();
    }
    let mut sink = Quantise {
        input,
        step: params.step,
        residuals,
        rdo,
    };
    run(
        params, traversal, prev, prev2, carried, cur, carry, &mut sink,
    )
}

/// Decoder side: reconstructs every vertex into `state.cur` from residuals in coding
/// order (`3 × vertex count` of them), predicting from the frame `reference` frames
/// back (1: the previous one; the caller checks it against [`FrameState::reach`]);
/// fails only when there are fewer residuals.
pub(crate) fn reconstruct_frame(
    params: &FrameParams,
    traversal: &Traversal,
    residuals: &[i32],
    state: &mut FrameState,
    reference: usize,
) -> Result<(), QuantiseError> {
    let mut sink = Apply {
        residuals,
        step: params.step,
    };
    // what the previous frame carries describes the previous frame only
    let nothing = Carry::default();
    let (prev, carried) = match reference {
        0 | 1 => (&state.prev, &state.carry_prev),
        d => match state.older.get(d - 2) {
            Some(f) => (f, &nothing),
            None => return Err(QuantiseError::NoReference),
        },
    };
    // (second-order predictors: the frame before the previous one, and its carry)
    let prev2 = match reference {
        0 | 1 => state
            .older
            .front()
            .map(|f| (f.as_slice(), &state.carry_prev2)),
        _ => None,
    };
    run(
        params,
        traversal,
        prev,
        prev2,
        carried,
        &mut state.cur,
        &mut state.carry_cur,
        &mut sink,
    )
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn run<P: Place>(
    params: &FrameParams,
    traversal: &Traversal,
    prev: &[f64],
    prev2: Option<(&[f64], &Carry)>,
    carried: &Carry,
    cur: &mut [f64],
    carry: &mut Carry,
    sink: &mut P,
) -> Result<(), QuantiseError> {
    match params.predictor {
        Predictor::Mvavg | Predictor::MvrotFast => {
            let none = (&[][..], &Carry::default());
            let frames = (prev, none, carried);
            match params.predictor {
                Predictor::Mvavg => mvavg_frame::<P, MVAVG>(traversal, frames, cur, carry, sink),
                _ => mvavg_frame::<P, MVROT_FAST>(traversal, frames, cur, carry, sink),
            }
        }
        Predictor::Mvavg2 => match prev2 {
            Some(q) => mvavg_frame::<P, MVAVG2>(traversal, (prev, q, carried), cur, carry, sink),
            None => Err(QuantiseError::NoReference),
        },
        Predictor::Angle => angle_frame(traversal, prev, carried, cur, carry, sink),
        _ => {
            carry.kind = CarryKind::Nothing;
            for (i, &v) in traversal.order().iter().enumerate() {
                let pred = predict_generic(params, traversal, i, prev, cur);
                sink.place(i, v, pred, cur)?;
            }
            Ok(())
        }
    }
}

#[inline]
fn support(traversal: &Traversal, i: usize) -> Support<'_> {
    Support {
        vertex: traversal.order()[i],
        stencil: traversal.stencils()[i],
        neighbours: traversal.coded_neighbours(i),
        parallelograms: &[],
    }
}

#[inline]
fn predict_generic(
    params: &FrameParams,
    traversal: &Traversal,
    i: usize,
    prev: &[f64],
    cur: &[f64],
) -> [f64; 3] {
    let mut s = support(traversal, i);
    if params.predictor == Predictor::MultiParallelogram {
        s.parallelograms = traversal.parallelograms(i);
    }
    if params.predictor.is_spatial() {
        predict::predict_spatial(params.predictor, &s, cur, params.origin)
    } else {
        predict::predict_temporal(params.predictor, &s, prev, cur)
    }
}

/// [`mvavg_frame`]'s kinds: `mvavg`, `mvavg2`, `mvrot-fast`.
const MVAVG: u8 = 0;
const MVAVG2: u8 = 1;
const MVROT_FAST: u8 = 3;

/// Motion-vector averaging (`predict_temporal` for `Mvavg`) and its two refinements,
/// which share its neighbour averages: with `MVAVG2` and `prev2` (frame `f - 2`), the
/// second order (plus the change of the vertex's offset from its coded neighbours'
/// mean between frames `f - 2` and `f - 1`); with `MVROT_FAST`, the offset turned by
/// the rotation of the vertex's rotation support from the previous frame to this one,
/// fitted from each vertex's [`rotation::Moments`], kept in `carry.moments` by vertex
/// id as the vertices are reconstructed. The neighbour
/// averages of the previous frame (and of frame `f - 2`) are carried where those frames
/// computed them. Stencils other than a gate predict as `mvavg`.
fn mvavg_frame<P: Place, const KIND: u8>(
    traversal: &Traversal,
    (prev, (prev2, carried2), carried): (&[f64], (&[f64], &Carry), &Carry),
    cur: &mut [f64],
    carry: &mut Carry,
    sink: &mut P,
) -> Result<(), QuantiseError> {
    let n = traversal.order().len();
    let have = carried.holds(CarryKind::Averages, n);
    // frame f - 2's own neighbour averages, when it computed them
    let have2 = KIND == MVAVG2 && carried2.holds(CarryKind::Averages, n);
    carry.prepare(CarryKind::Averages, n);
    let moments = &mut carry.moments;
    // the frames' origins: the first vertex in coding order
    let (mut origin_prev, mut origin_cur) = ([0.0; 3], [0.0; 3]);
    if KIND == MVROT_FAST {
        // every entry a fit reads is written earlier in this frame (supports hold coded
        // vertices only), so the buffer is not cleared
        moments.resize(cur.len() / 3, rotation::Moments::default());
        if let Some(&first) = traversal.order().first() {
            origin_prev = predict::at(prev, first);
        }
    }
    for (i, (&v, &stencil)) in traversal
        .order()
        .iter()
        .zip(traversal.stencils())
        .enumerate()
    {
        let pred = if let Stencil::Gate { .. } = stencil {
            let nb = traversal.coded_neighbours(i);
            let now = linear::average(cur, nb);
            let before = if have {
                carried.values[i]
            } else {
                linear::average(prev, nb)
            };
            carry.values[i] = now;
            let p = predict::at(prev, v);
            if KIND == MVAVG2 {
                let older = if have2 {
                    carried2.values[i]
                } else {
                    linear::average(prev2, nb)
                };
                predict::second_order(now, before, older, p, predict::at(prev2, v))
            } else if KIND == MVROT_FAST {
                rotation::predict_fast(moments, traversal.rotation_support(i), now, before, p)
            } else {
                predict::motion(now, before, p)
            }
        } else {
            predict::predict_temporal(Predictor::Mvavg, &support(traversal, i), prev, cur)
        };
        sink.place(i, v, pred, cur)?;
        if KIND == MVROT_FAST {
            let c = predict::at(cur, v);
            if i == 0 {
                origin_cur = c;
            }
            if let Some(m) = moments.get_mut(v as usize) {
                *m = rotation::moments(predict::at(prev, v), c, (origin_prev, origin_cur));
            }
        }
    }
    Ok(())
}

/// The angle-preserving predictor (`predict_temporal` for `Angle`), with the previous
/// frame's local coordinates carried.
fn angle_frame<P: Place>(
    traversal: &Traversal,
    prev: &[f64],
    carried: &Carry,
    cur: &mut [f64],
    carry: &mut Carry,
    sink: &mut P,
) -> Result<(), QuantiseError> {
    let n = traversal.order().len();
    let have = carried.holds(CarryKind::AngleCoords, n);
    carry.prepare(CarryKind::AngleCoords, n);
    for (i, (&v, &stencil)) in traversal
        .order()
        .iter()
        .zip(traversal.stencils())
        .enumerate()
    {
        let Stencil::Gate { a, b, c } = stencil else {
            let pred =
                predict::predict_temporal(Predictor::Angle, &support(traversal, i), prev, cur);
            sink.place(i, v, pred, cur)?;
            continue;
        };
        let now = [
            predict::at(cur, a),
            predict::at(cur, b),
            predict::at(cur, c),
        ];
        let frame = angle::local_frame(now[0], now[1], now[2]);
        let before = if have {
            carried.valid[i].then_some(carried.values[i])
        } else {
            angle::local_frame(
                predict::at(prev, a),
                predict::at(prev, b),
                predict::at(prev, c),
            )
            .map(|f| angle::coordinates(predict::at(prev, v), &f))
        };
        let pred = match (&frame, before) {
            (Some(f), Some(q)) => angle::place(f, q),
            _ => linear::elp(
                [
                    predict::at(prev, a),
                    predict::at(prev, b),
                    predict::at(prev, c),
                    predict::at(prev, v),
                ],
                now,
            ),
        };
        sink.place(i, v, pred, cur)?;
        match frame {
            Some(f) => {
                carry.values[i] = angle::coordinates(predict::at(cur, v), &f);
                carry.valid[i] = true;
            }
            None => carry.valid[i] = false,
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::Connectivity;

    /// A 6 × 6 grid whose vertices move non-rigidly, with a degenerate (zero-length)
    /// gate edge in some frames.
    fn scene(frames: usize) -> (Traversal, Vec<Vec<f32>>) {
        let n = 6u32;
        let mut tris = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = j * n + i;
                tris.push([a, a + 1, a + n + 1]);
                tris.push([a, a + n + 1, a + n]);
            }
        }
        let c = Connectivity::from_triangles(&tris);
        let v = (n * n) as usize;
        let t = Traversal::new(&c, v);
        let frames = (0..frames)
            .map(|f| {
                let mut p = Vec::with_capacity(v * 3);
                for k in 0..v {
                    let (x, y) = ((k % 6) as f32, (k / 6) as f32);
                    let w = f as f32 * 0.37 + x * 0.3;
                    p.extend_from_slice(&[x + 0.1 * w.sin(), y * (1.0 + 0.05 * f as f32), w.cos()]);
                }
                if f % 3 == 1 {
                    // collapse an edge: the angle predictor's degenerate case
                    let (a, b) = (7 * 3, 8 * 3);
                    let q = [p[a], p[a + 1], p[a + 2]];
                    p[b..b + 3].copy_from_slice(&q);
                }
                p
            })
            .collect();
        (t, frames)
    }

    /// Encodes and decodes with the carry, and again with it dropped before every frame
    /// (so that everything is recomputed from the previous positions): the residuals
    /// and reconstructions must be bit-identical.
    #[test]
    fn carried_values_equal_recomputed_ones() {
        use Predictor::*;
        let plan = [
            Parallelogram,
            Angle,
            Angle,
            Mvavg,
            Mvavg,
            Angle,
            Elp,
            Angle,
            Mvavg,
            Angle,
            Mvavg2,
            Mvavg2,
            Mvavg,
            Mvavg2,
            Angle,
        ];
        let (t, frames) = scene(plan.len());
        let mut results = Vec::new();
        for keep in [true, false] {
            let v = t.order().len();
            // (mvavg2 reads the frame before the previous one)
            let mut enc = FrameState::new(v).with_window(2);
            let mut dec = FrameState::new(v).with_window(2);
            let mut out = Vec::new();
            for (f, &p) in plan.iter().enumerate() {
                if !keep {
                    enc.carry_prev = Carry::default();
                    dec.carry_prev = Carry::default();
                    enc.carry_prev2 = Carry::default();
                    dec.carry_prev2 = Carry::default();
                }
                let params = FrameParams {
                    predictor: p,
                    step: 0.01,
                    origin: [0.0; 3],
                };
                let mut res = Vec::new();
                let prev2 = enc.reference(2).map(<[f64]>::to_vec);
                let carry2 = enc.carry_prev2.clone();
                quantise_frame(
                    &params,
                    &t,
                    &frames[f],
                    &enc.prev,
                    prev2.as_deref().map(|q| (q, &carry2)),
                    &enc.carry_prev,
                    &mut enc.cur,
                    &mut enc.carry_cur,
                    &mut res,
                    None,
                )
                .unwrap();
                reconstruct_frame(&params, &t, &res, &mut dec, 1).unwrap();
                assert_eq!(enc.cur, dec.cur, "frame {f}");
                out.push((res, dec.cur.clone()));
                enc.advance();
                dec.advance();
            }
            results.push(out);
        }
        assert_eq!(results[0], results[1]);
    }

    #[test]
    fn too_few_residuals_is_an_error() {
        let (t, _) = scene(1);
        let mut s = FrameState::new(t.order().len());
        let params = FrameParams {
            predictor: Predictor::Parallelogram,
            step: 0.01,
            origin: [0.0; 3],
        };
        assert!(reconstruct_frame(&params, &t, &[0; 5], &mut s, 1).is_err());
    }
}
