//! Arrays of 32-bit floats in binary files: the bodies of the point caches (PC2, MDD)
//! and binary PLY's positions. The point caches' bodies are read and written a piece at
//! a time ([`BodyReader`], [`write_body`]), so that a cache never needs its bytes and
//! its floats in memory at once.
//!
//! Written as copy loops over fixed-size words and a check without an early exit,
//! which compile to a `memcpy` (a vector byte swap for big-endian words) and a vector
//! loop: reading the chicken's PC2 file took 62 M instructions with a collected map
//! and a search for the first non-finite value, 9 M now; writing took 14 instructions
//! a word when each word's bytes were pushed.

use std::io::{Read, Write};
use std::path::Path;

use crate::error::{ErrorKind, IoError};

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

/// A binary file read in pieces: its first bytes, then a body of `f32` words converted
/// piece by piece, so that a body of N bytes needs N bytes of memory (its floats), not
/// 2N. A file that changes length while it is read is refused, as a whole file of that
/// length would be.
pub(crate) struct BodyReader<'p> {
    path: &'p Path,
    file: std::io::BufReader<std::fs::File>,
    len: u64,
    read: u64,
}

/// A file opened by [`BodyReader::open`].
pub(crate) enum Opened<'p> {
    /// A regular file, to read in pieces.
    Pieces(BodyReader<'p>),
    /// Anything else, read whole.
    Whole(Vec<u8>),
}

/// The words converted at a time.
const PIECE_WORDS: usize = 1 << 16;

impl<'p> BodyReader<'p> {
    /// Opens `path`: a reader of its pieces where it is a regular file of a known length,
    /// else all its bytes (a pipe, or a file that reports no length, such as those of
    /// `/proc`: their length is not known before they are read).
    pub(crate) fn open(path: &'p Path) -> Result<Opened<'p>, IoError> {
        let fail = |e| IoError::io(path, "cannot read", e);
        let mut file = std::fs::File::open(path).map_err(fail)?;
        let meta = file.metadata().map_err(fail)?;
        if !meta.is_file() || meta.len() == 0 {
            let mut bytes = Vec::new();
            file.read_to_end(&mut bytes).map_err(fail)?;
            return Ok(Opened::Whole(bytes));
        }
        Ok(Opened::Pieces(BodyReader {
            path,
            file: std::io::BufReader::with_capacity(4 * PIECE_WORDS, file),
            len: meta.len(),
            read: 0,
        }))
    }

    /// The file's length when it was opened.
    pub(crate) fn len(&self) -> u64 {
        self.len
    }

    /// The next `n` bytes, or fewer where the file ends first.
    pub(crate) fn head(&mut self, n: usize) -> Result<Vec<u8>, IoError> {
        let mut out = Vec::with_capacity(n);
        (&mut self.file)
            .take(n as u64)
            .read_to_end(&mut out)
            .map_err(|e| IoError::io(self.path, "cannot read", e))?;
        self.read += out.len() as u64;
        Ok(out)
    }

    /// The next `count` words as floats by `word`, then the end of the file (the
    /// caller has checked that `count` words are what is left of its length).
    pub(crate) fn f32s(
        &mut self,
        count: usize,
        word: fn([u8; 4]) -> f32,
    ) -> Result<Vec<f32>, IoError> {
        let changed = |what: &str| {
            IoError::new(
                ErrorKind::Truncated,
                self.path,
                format!(
                    "the file {what} while it was read (it was {} bytes)",
                    self.len
                ),
            )
        };
        let mut out = Vec::with_capacity(count);
        let mut piece = vec![0u8; 4 * PIECE_WORDS.min(count)];
        while out.len() < count {
            let n = (count - out.len()).min(PIECE_WORDS);
            let bytes = &mut piece[..4 * n];
            self.file.read_exact(bytes).map_err(|e| match e.kind() {
                std::io::ErrorKind::UnexpectedEof => changed("got shorter"),
                _ => IoError::io(self.path, "cannot read", e),
            })?;
            out.extend(bytes.as_chunks::<4>().0.iter().map(|&w| word(w)));
        }
        self.read += 4 * count as u64;
        let mut more = [0u8; 1];
        match self.file.read(&mut more) {
            Ok(0) if self.read == self.len => Ok(out),
            Ok(_) => Err(changed("got longer")),
            Err(e) => Err(IoError::io(self.path, "cannot read", e)),
        }
    }
}

/// Writes `head` then the words of `xs` by `word` to `path`, piece by piece, so that no
/// copy of the whole body is made.
pub(crate) fn write_body(
    path: &Path,
    head: &[u8],
    xs: &[f32],
    word: fn(f32) -> [u8; 4],
) -> Result<(), IoError> {
    let fail = |e| IoError::io(path, "cannot write", e);
    let mut file = std::fs::File::create(path).map_err(fail)?;
    file.write_all(head).map_err(fail)?;
    let mut piece = Vec::with_capacity(4 * PIECE_WORDS.min(xs.len()));
    for part in xs.chunks(PIECE_WORDS) {
        piece.clear();
        extend(&mut piece, part, word);
        file.write_all(&piece).map_err(fail)?;
    }
    Ok(())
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
