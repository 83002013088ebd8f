//! Rate control for `encode` and `eval`: `--max-error E` and `--target-kg X` give the
//! smallest stream meeting the target.
//!
//! - `--max-error E`: the predictive loop is closed (every prediction is made from
//!   decoded positions), so each coordinate is decoded within `step / 2` of the input
//!   when residuals are rounded to the nearest index, within `step` with the encoder's
//!   rate-distortion optimisation. Both are tried (`step = 2E` rounding, `step = E`
//!   optimised) and the smaller stream is kept. The decoded result is checked (the `f32` output rounding can add half an ulp);
//!   if it misses, the step shrinks by twice the excess (then 4, 8, ... times) until it
//!   meets the bound.
//! - `--target-kg X` (`kg`, per-frame centroid): KG grows with the step (about in
//!   proportion) and the size shrinks with it, so the answer is the largest step whose KG
//!   is at most X. A first guess from a 12-bit encode (`step * X / kg`), a bracket by
//!   doubling or halving, then 12 geometric bisection steps (the bracket shrinks to
//!   `2^(1/4096)`, far below one quantisation level); the best stream meeting the target
//!   is kept. Each probe is a full encode and decode.

use dynmesh::{DecodeOptions, EncodeOptions, EncodeStats, Quantisation, ResidualCoding, Sequence};

use crate::input::encode_sequence;
use crate::CodecArgs;

type Encoded = (Vec<u8>, EncodeStats);

fn probe(
    seq: &Sequence,
    (options, rc): (&EncodeOptions, ResidualCoding),
    step: f64,
) -> Result<(Encoded, f64, f64), String> {
    let opts = EncodeOptions {
        quantisation: Quantisation::Step(step),
        ..options.clone()
    };
    let opts = EncodeOptions {
        residual_coding: rc,
        ..opts
    };
    let enc = dynmesh::Encoder::new(&opts)
        .encode(seq)
        .map_err(|e| e.to_string())?;
    let dec = dynmesh::decode(&enc.0, &DecodeOptions::default()).map_err(|e| e.to_string())?;
    let d = dynmesh::distortion(seq, &dec).ok_or("decoded sequence has other counts")?;
    Ok((enc, d.kg, d.max_error))
}

/// The stream at `step`, shrunk until every decoded coordinate is within `e`.
fn within_max_error(
    seq: &Sequence,
    o: (&EncodeOptions, ResidualCoding),
    mut step: f64,
    e: f64,
) -> Result<Encoded, String> {
    for i in 0..20 {
        let (enc, _, max) = probe(seq, o, step)?;
        if max <= e {
            return Ok(enc);
        }
        // the f32 output rounding adds up to half an ulp of a coordinate: shrink by
        // the excess, doubling the margin each time
        step -= 2.0 * (max - e) * f64::from(1u32 << i);
    }
    Err(format!("no step meets --max-error {e}"))
}

/// Encodes as `codec` asks: with a fixed quantisation, or to a target.
pub fn encode(
    seq: &Sequence,
    options: &EncodeOptions,
    codec: &CodecArgs,
) -> Result<Encoded, String> {
    // (encode_options has applied --residual-coding already)
    let rc = options.residual_coding;
    let o = (options, rc);
    if let Some(e) = codec.max_error {
        if !(e.is_finite() && e > 0.0) {
            return Err(format!("--max-error must be positive, not {e}"));
        }
        // rounding to the nearest index bounds the error by step/2; with the
        // rate-distortion optimisation the bound is one step: try both, keep the smaller
        let nearest = EncodeOptions {
            rdo: false,
            ..options.clone()
        };
        let mut best = within_max_error(seq, (&nearest, rc), 2.0 * e, e)?;
        if options.rdo && rc != ResidualCoding::V1 {
            let rdo = within_max_error(seq, o, e, e)?;
            if rdo.0.len() < best.0.len() {
                best = rdo;
            }
        }
        return Ok(best);
    }
    let Some(target) = codec.target_kg else {
        return encode_sequence(
            seq,
            &EncodeOptions {
                residual_coding: rc,
                ..options.clone()
            },
        );
    };
    if !(target.is_finite() && target > 0.0) {
        return Err(format!("--target-kg must be positive, not {target}"));
    }
    let first = dynmesh::Encoder::new(&EncodeOptions {
        quantisation: Quantisation::Bits(12),
        residual_coding: rc,
        ..options.clone()
    })
    .encode(seq)
    .map_err(|e| e.to_string())?;
    let (_, kg12, _) = probe(seq, o, first.1.step)?;
    let guess = if kg12 > 0.0 {
        first.1.step * target / kg12
    } else {
        first.1.step
    };
    // bracket: lo meets the target, hi does not
    let mut best: Option<Encoded> = None;
    let (mut lo, mut hi) = (guess, guess);
    let (enc, kg, _) = probe(seq, o, guess)?;
    if kg <= target {
        best = Some(enc);
        for _ in 0..40 {
            hi *= 2.0;
            let (enc, kg, _) = probe(seq, o, hi)?;
            if kg > target {
                break;
            }
            lo = hi;
            best = Some(enc);
        }
    } else {
        for _ in 0..40 {
            lo /= 2.0;
            let (enc, kg, _) = probe(seq, o, lo)?;
            if kg <= target {
                best = Some(enc);
                break;
            }
            hi = lo;
        }
    }
    let Some(mut best) = best else {
        return Err(format!("no step meets --target-kg {target}"));
    };
    for _ in 0..12 {
        let mid = (lo * hi).sqrt();
        let (enc, kg, _) = probe(seq, o, mid)?;
        if kg <= target {
            lo = mid;
            if enc.0.len() <= best.0.len() {
                best = enc;
            }
        } else {
            hi = mid;
        }
    }
    Ok(best)
}
