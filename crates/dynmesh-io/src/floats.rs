//! Arrays of 32-bit floats in binary files: the bodies of the point caches (PC2, MDD)
//! and binary PLY's positions.
//!
//! Written as copy loops over fixed-size words and a check without an early exit,
//! which compile to a `memcpy` (a vector byte swap for big-endian words) and a vector
//! loop: reading the chicken's PC2 file took 62 M instructions with a collected map
//! and a search for the first non-finite value, 9 M now; writing took 14 instructions
//! a word when each word's bytes were pushed.

/// The words of `bytes` as floats by `word` (a trailing partial word is ignored).
#[inline]
fn f32s(bytes: &[u8], word: impl Fn([u8; 4]) -> f32) -> Vec<f32> {
    let words = bytes.as_chunks::<4>().0;
    let mut out = vec![0.0f32; words.len()];
    for (x, &w) in out.iter_mut().zip(words) {
        *x = word(w);
    }
    out
}

/// Appends `xs` to `out` as words by `word`.
#[inline]
fn extend(out: &mut Vec<u8>, xs: &[f32], word: impl Fn(f32) -> [u8; 4]) {
    let start = out.len();
    out.resize(start + 4 * xs.len(), 0);
    for (w, &x) in out[start..].as_chunks_mut::<4>().0.iter_mut().zip(xs) {
        *w = word(x);
    }
}

/// The little-endian `f32` words of `bytes` (a trailing partial word is ignored).
pub(crate) fn f32s_le(bytes: &[u8]) -> Vec<f32> {
    f32s(bytes, f32::from_le_bytes)
}

/// The big-endian `f32` words of `bytes` (a trailing partial word is ignored).
pub(crate) fn f32s_be(bytes: &[u8]) -> Vec<f32> {
    f32s(bytes, f32::from_be_bytes)
}

/// Appends `xs` to `out` as little-endian `f32` words.
pub(crate) fn extend_le(out: &mut Vec<u8>, xs: &[f32]) {
    extend(out, xs, f32::to_le_bytes);
}

/// Appends `xs` to `out` as big-endian `f32` words.
pub(crate) fn extend_be(out: &mut Vec<u8>, xs: &[f32]) {
    extend(out, xs, f32::to_be_bytes);
}

/// The index of the first value of `xs` that is not finite, if any.
pub(crate) fn first_non_finite(xs: &[f32]) -> Option<usize> {
    if xs.iter().fold(true, |ok, x| ok & x.is_finite()) {
        return None;
    }
    xs.iter().position(|x| !x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_in_either_byte_order() {
        let values = [1.5f32, -0.0, f32::MIN_POSITIVE, 3.0e38, -7.25];
        let mut le: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
        let mut be: Vec<u8> = values.iter().flat_map(|x| x.to_be_bytes()).collect();
        // a trailing partial word is not a value
        le.extend_from_slice(&[1, 2, 3]);
        be.push(9);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&f32s_le(&le)), bits(&values));
        assert_eq!(bits(&f32s_be(&be)), bits(&values));
        assert!(f32s_le(&[0, 0]).is_empty());
        // and back, after what is already there
        let mut out = vec![7u8];
        extend_le(&mut out, &values);
        assert_eq!(out[1..], le[..le.len() - 3]);
        let mut out = vec![7u8];
        extend_be(&mut out, &values);
        assert_eq!(out[1..], be[..be.len() - 1]);
        assert_eq!(out[0], 7);
    }

    #[test]
    fn the_first_value_that_is_not_finite() {
        let mut xs = vec![0.5f32; 1000];
        assert_eq!(first_non_finite(&xs), None);
        assert_eq!(first_non_finite(&[]), None);
        xs[999] = f32::NEG_INFINITY;
        assert_eq!(first_non_finite(&xs), Some(999));
        xs[17] = f32::NAN;
        assert_eq!(first_non_finite(&xs), Some(17));
        xs[0] = f32::INFINITY;
        assert_eq!(first_non_finite(&xs), Some(0));
    }
}
