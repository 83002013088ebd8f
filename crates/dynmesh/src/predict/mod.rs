//! Vertex predictors (paper section 2.1; spec `spec/README.md`, section "Prediction").
//!
//! Every prediction is computed in `f64` from *reconstructed* positions: `cur` holds the
//! vertices of the current frame decoded so far, `prev` the whole previous frame. Only
//! IEEE basic operations and square root are used, in the fixed order written here, so
//! encoder and decoder compute bit-identical predictions on every platform.
//!
//! Spatial predictors use the current frame only; temporal ones the previous frame too.
//! A vertex whose stencil is not a full gate falls back as follows (spatial / temporal):
//! - [`Stencil::Start`]: the header's origin / the vertex's previous position;
//! - [`Stencil::Edge`] `{a}`: `a` / `a`'s motion added to the previous position;
//! - [`Stencil::Pair`] `{a, b}`: the midpoint / the midpoint's motion added to the
//!   previous position (motion-vector averaging over `a`, `b`).

pub(crate) mod angle;
pub(crate) mod linear;
pub(crate) mod rotation;

pub use rotation::MAX_ROTATION_SUPPORT;

use crate::traversal::Stencil;

/// A prediction rule, with the id the bitstream uses for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Predictor {
    /// `a + b - c`: completes the parallelogram of the supporting triangle.
    Parallelogram = 1,
    /// The mean of the neighbours already coded in this frame.
    Average = 2,
    /// Dynapack's extended Lorenzo predictor: `para(f) - para(f-1) + p(f-1)`.
    Elp = 3,
    /// Yang et al.'s motion-vector averaging: `avg(f) - avg(f-1) + p(f-1)`.
    Mvavg = 4,
    /// The paper's non-linear angle-preserving predictor (its Fig. 2).
    Angle = 5,
    /// Second-order motion-vector averaging: mvavg plus the change, from frame `f - 2`
    /// to `f - 1`, of the vertex's offset from its coded neighbours' mean (smooth
    /// deformation continues). Frames 2 and later of a segment, predicting from the
    /// previous frame.
    Mvavg2 = 7,
    /// Rotation-compensated motion-vector averaging: mvavg with the vertex's offset
    /// from its coded neighbours' mean turned by the rotation that best maps its wider
    /// coded neighbourhood from the reference frame onto this one, fitted from terms
    /// each vertex computes once a frame, by one step of inverse iteration from an
    /// upper bound of the eigenvalue. (Id 8 was a slower fit of the same rotation
    /// before format 1.0.)
    MvrotFast = 9,
    /// The mean of all the vertex's parallelograms whose three vertices are coded
    /// (the default's spatial predictor): one for every triangle
    /// around it with two coded corners whose edge lies on exactly one other triangle,
    /// with a coded third vertex, instead of the gate's triangle alone.
    MultiParallelogram = 10,
}

impl Predictor {
    /// Every predictor, by id.
    pub const ALL: [Predictor; 8] = [
        Predictor::Parallelogram,
        Predictor::Average,
        Predictor::Elp,
        Predictor::Mvavg,
        Predictor::Angle,
        Predictor::Mvavg2,
        Predictor::MvrotFast,
        Predictor::MultiParallelogram,
    ];

    /// The bitstream id.
    pub fn id(self) -> u8 {
        self as u8
    }

    /// The predictor with bitstream id `id`.
    pub fn from_id(id: u8) -> Option<Predictor> {
        Predictor::ALL.into_iter().find(|p| p.id() == id)
    }

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Predictor::Parallelogram => "parallelogram",
            Predictor::Average => "average",
            Predictor::Elp => "elp",
            Predictor::Mvavg => "mvavg",
            Predictor::Angle => "angle",
            Predictor::Mvavg2 => "mvavg2",
            Predictor::MvrotFast => "mvrot-fast",
            Predictor::MultiParallelogram => "multi-parallelogram",
        }
    }

    /// Parses a name as [`Predictor::name`] gives it.
    pub fn from_name(name: &str) -> Option<Predictor> {
        Predictor::ALL.into_iter().find(|p| p.name() == name)
    }

    /// True when the predictor uses only the current frame.
    pub fn is_spatial(self) -> bool {
        matches!(
            self,
            Predictor::Parallelogram | Predictor::Average | Predictor::MultiParallelogram
        )
    }

    /// Every predictor's names, for messages: `parallelogram, average, ...`.
    pub fn names() -> String {
        Predictor::ALL.map(Predictor::name).join(", ")
    }

    /// True when the predictor reads the frame before the previous one too (so it
    /// codes frames 2 and later only).
    pub fn is_second_order(self) -> bool {
        self == Predictor::Mvavg2
    }
}

/// What a prediction may read: the frames and the vertex's support.
pub(crate) struct Support<'a> {
    /// The vertex being predicted.
    pub vertex: u32,
    /// Its stencil.
    pub stencil: Stencil,
    /// Its neighbours coded before it.
    pub neighbours: &'a [u32],
    /// Its parallelograms ([`crate::traversal::Traversal::parallelograms`]); read by
    /// `multi-parallelogram` only, empty for the other predictors.
    pub parallelograms: &'a [[u32; 3]],
}

#[inline]
pub(crate) fn at(frame: &[f64], v: u32) -> [f64; 3] {
    frame.as_chunks::<3>().0[v as usize]
}

#[inline]
fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a - b + c`, evaluated as `(a - b) + c`.
#[inline]
pub(crate) fn motion(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    add(sub(a, b), c)
}

/// How much of the change of a vertex's offset from its neighbours' mean `mvavg2`
/// carries forward: 3/4, measured (full extrapolation doubles the reconstruction noise
/// of two frames; 3/4 coded 1-3% smaller than 1 and than 1/2 on walking cat, lowpoly
/// cat and houdini at 12 bits).
pub(crate) const SECOND_ORDER_WEIGHT: f64 = 0.75;

/// Second-order motion-vector averaging at a gate: with `now`, `before`, `older` the
/// coded neighbours' means in this frame, the previous one and the one before, `p` and
/// `q` the vertex in the previous frame and the one before,
/// `((now - before) + p) + ((p - before) - (q - older)) * 0.75` (per coordinate).
#[inline]
pub(crate) fn second_order(
    now: [f64; 3],
    before: [f64; 3],
    older: [f64; 3],
    p: [f64; 3],
    q: [f64; 3],
) -> [f64; 3] {
    let d = sub(sub(p, before), sub(q, older));
    add(
        motion(now, before, p),
        [
            d[0] * SECOND_ORDER_WEIGHT,
            d[1] * SECOND_ORDER_WEIGHT,
            d[2] * SECOND_ORDER_WEIGHT,
        ],
    )
}

/// Predicts a vertex of the first frame (or of a frame coded with a spatial predictor).
/// `predictor` must be spatial.
pub(crate) fn predict_spatial(
    predictor: Predictor,
    s: &Support<'_>,
    cur: &[f64],
    origin: [f64; 3],
) -> [f64; 3] {
    match s.stencil {
        Stencil::Start => origin,
        Stencil::Edge { a } => at(cur, a),
        Stencil::Pair { a, b } => linear::midpoint(at(cur, a), at(cur, b)),
        Stencil::Gate { a, b, c } => match predictor {
            Predictor::Average => linear::average(cur, s.neighbours),
            Predictor::MultiParallelogram if !s.parallelograms.is_empty() => {
                linear::parallelograms(cur, s.parallelograms)
            }
            _ => linear::parallelogram(at(cur, a), at(cur, b), at(cur, c)),
        },
    }
}

/// Predicts a vertex from the current and the previous frame. `predictor` must be
/// temporal.
pub(crate) fn predict_temporal(
    predictor: Predictor,
    s: &Support<'_>,
    prev: &[f64],
    cur: &[f64],
) -> [f64; 3] {
    let v_prev = at(prev, s.vertex);
    match s.stencil {
        Stencil::Start => v_prev,
        Stencil::Edge { a } => motion(at(cur, a), at(prev, a), v_prev),
        Stencil::Pair { a, b } => motion(
            linear::midpoint(at(cur, a), at(cur, b)),
            linear::midpoint(at(prev, a), at(prev, b)),
            v_prev,
        ),
        Stencil::Gate { a, b, c } => match predictor {
            // (mvavg2 without the frame before the previous one: mvavg)
            Predictor::Mvavg | Predictor::Mvavg2 => motion(
                linear::average(cur, s.neighbours),
                linear::average(prev, s.neighbours),
                v_prev,
            ),
            Predictor::Angle => angle::predict(
                [at(prev, a), at(prev, b), at(prev, c), v_prev],
                [at(cur, a), at(cur, b), at(cur, c)],
            ),
            _ => linear::elp(
                [at(prev, a), at(prev, b), at(prev, c), v_prev],
                [at(cur, a), at(cur, b), at(cur, c)],
            ),
        },
    }
}

impl std::fmt::Display for Predictor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Predictor {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Predictor::from_name(s)
            .ok_or_else(|| format!("unknown predictor {s:?} (one of {})", Predictor::names()))
    }
}

#[cfg(test)]
mod tests;
