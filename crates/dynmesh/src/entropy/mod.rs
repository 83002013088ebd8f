//! Entropy coding: a byte-oriented range coder with adaptive order-0 models,
//! equiprobable raw bits and limited-length Golomb–Rice codes, and the residual coder
//! built from them.
//!
//! The codec codes each vertex's three quantised prediction residuals with one
//! [`ResidualCoder`] per axis: an adaptive 8-symbol model for the values `-3..=3` plus
//! an escape, and for escaped values a sign bit and a Rice code of `|v| - 4` whose
//! parameter the encoder chooses per frame ([`escape_rice_parameter`]). Models start
//! each frame from the previous frame's symbol histogram
//! ([`ResidualCoder::from_histogram`]) and keep adapting inside the frame.
//!
//! Everything is integer arithmetic and bit-exact; the normative description of the
//! bitstream is `spec/entropy.md`. The decoder accepts untrusted bytes: it never
//! panics, does bounded work per call and allocates nothing; reading past the end of
//! the input yields zero bytes and is reported by [`RangeDecoder::finish`].

mod counter;
mod decoder;
mod encoder;
mod golomb;
mod model;
mod rans;
mod residual;
#[cfg(test)]
pub(crate) mod testutil;

use std::fmt;

pub use counter::{entropy_bits, Order0Counter};
pub use decoder::RangeDecoder;
pub use encoder::{RangeEncoder, IMPLICIT_TAIL_BYTES, MAX_BITS_PER_STEP, MAX_TOTAL, RANGE_TOP};
pub use golomb::{
    best_rice_parameter, decode_rice, encode_rice, rice_length, RiceStats, RICE_ESCAPE, RICE_MAX_K,
};
pub use model::{AdaptiveModel, MAX_SYMBOLS, MODEL_INCREMENT, MODEL_INIT_LIMIT, MODEL_LIMIT};
pub use rans::{RansDecoder, RansEncoder, RansModel, LANES, PROB_BITS, RANS_L, STATE_BYTES};
pub use residual::{
    escape_rice_parameter, escape_value, symbol_of, ResidualCoder, ESCAPE_OFFSET, ESCAPE_SYMBOL,
    MAX_RESIDUAL, RESIDUAL_SYMBOLS,
};

/// A stream the entropy decoder cannot have been given by the encoder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum EntropyError {
    /// The decoder read past the end of the payload (more than the
    /// [`IMPLICIT_TAIL_BYTES`] every stream leaves implicit): the stream is truncated
    /// or corrupt.
    Overrun,
    /// The decoder did not use the whole payload (see
    /// [`RangeDecoder::finish_exact`]).
    TrailingBytes,
    /// The stream starts with bytes no encoder writes.
    InvalidStream,
    /// A Golomb–Rice escape carries a value short enough for the unary form.
    InvalidGolomb,
    /// A Rice parameter above [`RICE_MAX_K`].
    InvalidParameter,
    /// A decoded residual magnitude above [`MAX_RESIDUAL`].
    ResidualOutOfRange,
}

impl fmt::Display for EntropyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EntropyError::Overrun => write!(f, "entropy decoder read past the end of the payload"),
            EntropyError::TrailingBytes => {
                write!(f, "entropy payload has bytes the decoder did not use")
            }
            EntropyError::InvalidStream => write!(f, "invalid range coder stream"),
            EntropyError::InvalidGolomb => {
                write!(
                    f,
                    "Golomb-Rice escape holds a value too small for an escape"
                )
            }
            EntropyError::InvalidParameter => {
                write!(f, "Rice parameter above {RICE_MAX_K}")
            }
            EntropyError::ResidualOutOfRange => {
                write!(f, "decoded residual magnitude above {MAX_RESIDUAL}")
            }
        }
    }
}

impl std::error::Error for EntropyError {}

#[cfg(test)]
mod tests {
    use super::testutil::XorShift;
    use super::*;

    /// One coding operation of a test script.
    #[derive(Clone, Copy, Debug)]
    enum Op {
        Symbol(usize, usize),
        Bits(u32, u32),
        Rice(u32, u32),
        Residual(usize, i32, u32),
    }

    /// Skewed cumulative distributions over 8 symbols (scale 1000).
    const CDFS: [[u32; 8]; 3] = [
        [10, 40, 160, 760, 900, 960, 985, 1000],
        [1, 2, 3, 4, 5, 6, 7, 1000],
        [125, 250, 375, 500, 625, 750, 875, 1000],
    ];

    fn script(seed: u64, len: usize, mixed: bool) -> Vec<Op> {
        let mut rng = XorShift::new(seed);
        let cdf = CDFS[seed as usize % 3];
        (0..len)
            .map(|_| {
                let kind = if mixed { rng.below(10) } else { 0 };
                match kind {
                    0..=5 => Op::Symbol(rng.below(2) as usize, rng.pick(&cdf)),
                    6 => {
                        let n = rng.below(33);
                        let v = if n == 32 {
                            rng.next_u32()
                        } else {
                            rng.next_u32() & ((1u32 << n) - 1)
                        };
                        Op::Bits(v, n)
                    }
                    7 => {
                        let k = rng.below(RICE_MAX_K + 1);
                        let v = if rng.below(4) == 0 {
                            rng.next_u32()
                        } else {
                            rng.next_u32() >> (8 + rng.below(24))
                        };
                        Op::Rice(v, k)
                    }
                    _ => {
                        let k = rng.below(RICE_MAX_K + 1);
                        let v = match rng.below(5) {
                            0 => rng.below(2 * MAX_RESIDUAL as u32 + 1) as i32 - MAX_RESIDUAL,
                            1 => MAX_RESIDUAL * if rng.below(2) == 0 { 1 } else { -1 },
                            _ => rng.below(21) as i32 - 10,
                        };
                        Op::Residual(rng.below(3) as usize, v, k)
                    }
                }
            })
            .collect()
    }

    fn encode(ops: &[Op]) -> Vec<u8> {
        let mut enc = RangeEncoder::new();
        let mut models = [AdaptiveModel::new(8), AdaptiveModel::new(8)];
        let mut coders = [(); 3].map(|_| ResidualCoder::new());
        for &op in ops {
            match op {
                Op::Symbol(m, s) => enc.encode_symbol(&mut models[m], s),
                Op::Bits(v, n) => enc.encode_bits(v, n),
                Op::Rice(v, k) => encode_rice(&mut enc, v, k),
                Op::Residual(a, v, k) => coders[a].encode_residual(&mut enc, v, k),
            }
        }
        let expected = enc.bytes_so_far();
        let bytes = enc.finish();
        assert_eq!(bytes.len(), expected);
        bytes
    }

    /// Decodes with the script's operations; `Ok(true)` if every value matched.
    fn decode(ops: &[Op], bytes: &[u8]) -> Result<bool, EntropyError> {
        let mut dec = RangeDecoder::new(bytes);
        let mut models = [AdaptiveModel::new(8), AdaptiveModel::new(8)];
        let mut coders = [(); 3].map(|_| ResidualCoder::new());
        let mut same = true;
        for &op in ops {
            same &= match op {
                Op::Symbol(m, s) => dec.decode_symbol(&mut models[m]) == s,
                Op::Bits(v, n) => dec.decode_bits(n) == v,
                Op::Rice(v, k) => decode_rice(&mut dec, k)? == v,
                Op::Residual(a, v, k) => coders[a].decode_residual(&mut dec, k)? == v,
            };
        }
        dec.finish_exact()?;
        Ok(same)
    }

    #[test]
    fn round_trips_many_lengths() {
        let mut lengths: Vec<usize> = (0..40).collect();
        lengths.extend([100, 255, 256, 257, 1000, 4096, 20_000]);
        for (i, &len) in lengths.iter().enumerate() {
            for mixed in [false, true] {
                let ops = script(i as u64 * 2 + u64::from(mixed), len, mixed);
                let bytes = encode(&ops);
                assert_eq!(decode(&ops, &bytes), Ok(true), "len {len} mixed {mixed}");
                assert_eq!(encode(&ops), bytes, "encoder not deterministic");
            }
        }
    }

    /// The test vector of `spec/entropy.md`.
    fn spec_vector() -> Vec<u8> {
        let mut enc = RangeEncoder::new();
        let mut m = AdaptiveModel::new(8);
        for s in [3, 3, 4, 2, 3, 7, 3, 3] {
            enc.encode_symbol(&mut m, s);
        }
        enc.encode_bits(5, 3);
        enc.encode_bits(0xDEAD_BEEF, 32);
        encode_rice(&mut enc, 37, 2);
        encode_rice(&mut enc, 1000, 0);
        let mut r = ResidualCoder::new();
        for v in [0, -1, 5, -300] {
            r.encode_residual(&mut enc, v, 3);
        }
        enc.finish()
    }

    #[test]
    fn known_stream_is_stable() {
        // Guards the bit-exact format: these bytes must never change.
        let bytes = spec_vector();
        let expected = [
            0x7B, 0x57, 0xCC, 0xB9, 0x9A, 0x21, 0x47, 0xF9, 0x3D, 0xDF, 0x7F, 0xFF, 0xA5, 0x40,
            0x01, 0x62, 0xA0, 0xE0, 0xDA, 0xCB, 0x01, 0xFE, 0xB8, 0x5E, 0x75, 0x7B,
        ];
        assert_eq!(bytes, expected);
        let mut dec = RangeDecoder::new(&bytes);
        let mut m = AdaptiveModel::new(8);
        for s in [3, 3, 4, 2, 3, 7, 3, 3] {
            assert_eq!(dec.decode_symbol(&mut m), s);
        }
        assert_eq!(dec.decode_bits(3), 5);
        assert_eq!(dec.decode_bits(32), 0xDEAD_BEEF);
        assert_eq!(decode_rice(&mut dec, 2), Ok(37));
        assert_eq!(decode_rice(&mut dec, 0), Ok(1000));
        let mut r = ResidualCoder::new();
        for v in [0, -1, 5, -300] {
            assert_eq!(r.decode_residual(&mut dec, 3), Ok(v));
        }
        dec.finish_exact().unwrap();
        let ops = script(12345, 64, true);
        let bytes = encode(&ops);
        let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
        });
        assert_eq!((bytes.len(), hash), (89, 327_307_657_262_628_263));
    }

    #[test]
    fn overhead_within_one_percent_of_entropy() {
        let n = 1_000_000;
        let mut rng = XorShift::new(1);
        let cdf = CDFS[0];
        let symbols: Vec<usize> = (0..n).map(|_| rng.pick(&cdf)).collect();
        let mut counter = Order0Counter::new();
        let mut enc = RangeEncoder::new();
        let mut model = AdaptiveModel::new(8);
        for &s in &symbols {
            counter.add(s);
            enc.encode_symbol(&mut model, s);
        }
        let bytes = enc.finish();
        let ideal = counter.entropy_bits();
        let actual = bytes.len() as f64 * 8.0;
        let overhead = actual / ideal - 1.0;
        println!(
            "{n} symbols: entropy {:.4} bits/symbol, coded {:.4} bits/symbol, overhead {:.3}%",
            ideal / n as f64,
            actual / n as f64,
            overhead * 100.0
        );
        assert!(overhead < 0.01, "overhead {overhead}");
        let mut dec = RangeDecoder::new(&bytes);
        let mut model = AdaptiveModel::new(8);
        assert!(symbols.iter().all(|&s| dec.decode_symbol(&mut model) == s));
        dec.finish_exact().unwrap();
    }

    #[test]
    fn garbage_and_empty_input_never_panic() {
        let mut rng = XorShift::new(77);
        for trial in 0..300 {
            let len = rng.below(300) as usize;
            let mut bytes: Vec<u8> = (0..len).map(|_| rng.next_u32() as u8).collect();
            if trial % 10 == 0 {
                bytes.iter_mut().for_each(|b| *b = 0xFF);
            }
            let ops = script(trial, 500, true);
            // Any outcome is fine as long as it returns; long inputs decoded with a
            // short script leave trailing bytes, short ones overrun.
            let r = decode(&ops, &bytes);
            if len < 20 {
                assert!(r.is_err() || r == Ok(false), "{len} bytes decoded cleanly");
            }
        }
        let mut dec = RangeDecoder::new(&[]);
        // the shortest stream is one byte: empty input is already an overrun
        assert_eq!(dec.finish(), Err(EntropyError::Overrun));
        let mut m = AdaptiveModel::new(8);
        for _ in 0..1000 {
            dec.decode_symbol(&mut m);
            let _ = decode_rice(&mut dec, 3);
            dec.decode_bits(32);
        }
        assert_eq!(dec.finish(), Err(EntropyError::Overrun));
    }

    #[test]
    fn every_truncation_is_detected() {
        for seed in 0..6 {
            let ops = script(seed, 3000, seed % 2 == 1);
            let bytes = encode(&ops);
            for cut in 0..bytes.len() {
                let r = decode(&ops, &bytes[..cut]);
                assert!(
                    r.is_err(),
                    "seed {seed}: cut to {cut} of {} gave {r:?}",
                    bytes.len()
                );
                if cut + IMPLICIT_TAIL_BYTES < bytes.len() {
                    // a decoder given a prefix always reads beyond it, or fails earlier
                    assert_ne!(r, Err(EntropyError::TrailingBytes));
                }
            }
        }
    }

    #[test]
    #[ignore = "timing; run with --release --ignored --nocapture"]
    fn speed() {
        use std::time::Instant;
        let n = 20_000_000;
        let mut rng = XorShift::new(5);
        let symbols: Vec<usize> = (0..n).map(|_| rng.pick(&CDFS[0])).collect();
        let t = Instant::now();
        let mut enc = RangeEncoder::with_capacity(n / 2);
        let mut model = AdaptiveModel::new(8);
        for &s in &symbols {
            enc.encode_symbol(&mut model, s);
        }
        let bytes = enc.finish();
        let te = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut dec = RangeDecoder::new(&bytes);
        let mut model = AdaptiveModel::new(8);
        let mut check = 0usize;
        for _ in 0..n {
            check += dec.decode_symbol(&mut model);
        }
        let td = t.elapsed().as_secs_f64();
        assert_eq!(check, symbols.iter().sum::<usize>());
        println!(
            "symbols: encode {:.1} M/s, decode {:.1} M/s",
            n as f64 / te / 1e6,
            n as f64 / td / 1e6
        );
        // residuals, 3 axes, realistic mix with ~5% escapes
        let m = 3_000_000;
        let vals: Vec<i32> = (0..m)
            .map(|_| {
                let s = rng.pick(&CDFS[0]) as i32;
                if s == 7 {
                    rng.below(200) as i32 - 100
                } else {
                    s - 3
                }
            })
            .collect();
        let k = escape_rice_parameter(&vals);
        let t = Instant::now();
        let mut enc = RangeEncoder::new();
        let mut c = [(); 3].map(|_| ResidualCoder::new());
        for (i, &v) in vals.iter().enumerate() {
            c[i % 3].encode_residual(&mut enc, v, k);
        }
        let bytes = enc.finish();
        let te = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut dec = RangeDecoder::new(&bytes);
        let mut c = [(); 3].map(|_| ResidualCoder::new());
        for (i, &v) in vals.iter().enumerate() {
            assert_eq!(c[i % 3].decode_residual(&mut dec, k), Ok(v));
        }
        let td = t.elapsed().as_secs_f64();
        println!(
            "residuals (k = {k}): encode {:.1} M/s, decode {:.1} M/s, {:.3} bits each",
            m as f64 / te / 1e6,
            m as f64 / td / 1e6,
            bytes.len() as f64 * 8.0 / m as f64
        );
    }
}
