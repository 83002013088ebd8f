//! Tokens and numbers of the text readers (OBJ, OFF, ASCII PLY), read from byte slices.
//!
//! [`parse_f32`] gives exactly what `f32::from_str` gives, on every input: plain decimal
//! tokens of up to 19 significant digits with a decimal exponent within ±22, the form
//! nearly every coordinate in a mesh file takes, are converted here (unless their value
//! lies too near a rounding midpoint between two `f32`s), and every other token goes to
//! std. Parsing floats through
//! `str::from_utf8` and `f32::from_str` was a third of reading an OBJ sequence.

/// The lines of `bytes`, split at each `\n` (as `bytes.split(|&b| b == b'\n')`: a
/// final line without `\n` counts, and so does an empty one after a final `\n`).
pub(crate) fn lines(bytes: &[u8]) -> Lines<'_> {
    Lines { rest: Some(bytes) }
}

/// The iterator of [`lines`].
pub(crate) struct Lines<'a> {
    rest: Option<&'a [u8]>,
}

impl<'a> Iterator for Lines<'a> {
    type Item = &'a [u8];

    #[inline]
    fn next(&mut self) -> Option<&'a [u8]> {
        let rest = self.rest?;
        match memchr::memchr(b'\n', rest) {
            Some(end) => {
                self.rest = rest.get(end + 1..);
                Some(&rest[..end])
            }
            None => {
                self.rest = None;
                Some(rest)
            }
        }
    }
}

/// Splits a line into its tokens: the runs of bytes between ASCII whitespace (as
/// `u8::is_ascii_whitespace`: space, tab, line feed, form feed, carriage return).
pub(crate) fn tokens(line: &[u8]) -> Tokens<'_> {
    Tokens { rest: line }
}

/// The iterator of [`tokens`].
pub(crate) struct Tokens<'a> {
    rest: &'a [u8],
}

impl<'a> Tokens<'a> {
    /// The next token as a float: `None` at the end of the line, `Some(Err(token))`
    /// where [`parse_f32`] refuses it. The same as [`parse_f32`] of the next token, but
    /// a plain decimal is read in the same pass that finds its end.
    #[inline]
    pub(crate) fn next_f32(&mut self) -> Option<Result<f32, &'a [u8]>> {
        let start = self.rest.iter().position(|b| !b.is_ascii_whitespace())?;
        let rest = &self.rest[start..];
        if let Some((x, n)) = decimal_prefix(rest) {
            if rest.get(n).is_none_or(u8::is_ascii_whitespace) {
                self.rest = &rest[n..];
                return Some(Ok(x));
            }
        }
        self.rest = rest;
        let token = self.next()?;
        Some(parse_f32(token).ok_or(token))
    }
}

impl<'a> Iterator for Tokens<'a> {
    type Item = &'a [u8];

    #[inline]
    fn next(&mut self) -> Option<&'a [u8]> {
        let start = self.rest.iter().position(|b| !b.is_ascii_whitespace())?;
        let rest = &self.rest[start..];
        let end = rest
            .iter()
            .position(u8::is_ascii_whitespace)
            .unwrap_or(rest.len());
        let (token, after) = rest.split_at(end);
        self.rest = after;
        Some(token)
    }
}

/// Parses an optionally signed decimal integer token of at most 18 digits.
pub(crate) fn parse_i64(tok: &[u8]) -> Option<i64> {
    let (neg, digits) = match tok.first() {
        Some(b'-') => (true, &tok[1..]),
        Some(b'+') => (false, &tok[1..]),
        _ => (false, tok),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut v: i64 = 0;
    for &b in digits {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v * 10 + i64::from(b - b'0');
    }
    Some(if neg { -v } else { v })
}

/// Parses an ASCII float token: what `f32::from_str` gives (any form it accepts,
/// `inf` and `NaN` included), `None` where it refuses.
#[inline]
pub(crate) fn parse_f32(tok: &[u8]) -> Option<f32> {
    match decimal_prefix(tok) {
        Some((x, n)) if n == tok.len() => Some(x),
        _ => std::str::from_utf8(tok).ok()?.parse::<f32>().ok(),
    }
}

/// `10^k` for `k` in `0..=22`: every one exact in `f64` (the float writer's tie test
/// reads them too).
pub(crate) const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The value of the longest prefix of `s` of the form
/// `[+-]digits[.digits][(e|E)[+-]digits]` (at least one mantissa digit), and its length,
/// when it has at most 19 significant digits, making an integer `w` and a decimal
/// exponent `e` in `-22..=22`, and the result is clear; `None` otherwise (the caller
/// then asks std). An `e` not followed by an exponent gives `None`.
///
/// Why this is `f32::from_str`'s answer: `10^|e|` is exact in `f64` and `w` is within
/// half an `f64` unit of its own value, so one multiplication or division gives a `d`
/// within 4.01 units in the last place (`f64`) of the token's value `x`. Every
/// midpoint between two adjacent `f32`s is an `f64`; where none lies within 16 units of
/// `d`, none lies between `x` and `d`, and `d as f32` (round to nearest) is the `f32`
/// nearest to `x`. Within the normal `f32` range that is the case unless the 29
/// mantissa bits of `d` below `f32` precision are within 16 of `1000...0` (about one
/// token in 16 million goes to std for that); outside it, std decides.
#[inline]
fn decimal_prefix(s: &[u8]) -> Option<(f32, usize)> {
    let (negative, body) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        Some((b'+', rest)) => (false, rest),
        _ => (false, s),
    };
    let sign = s.len() - body.len();
    // the mantissa's digits, before and after the point, into w (wrapping: w is only
    // used when at most 19 of them follow the leading zeros, and then never wraps)
    let mut w: u64 = 0;
    let mut i = digit_run(body, 0, &mut w);
    let whole = i;
    let mut fraction = 0;
    if body.get(i) == Some(&b'.') {
        let start = i + 1;
        i = digit_run(body, start, &mut w);
        fraction = i - start;
    }
    let digits = whole + fraction;
    if digits == 0 {
        return None;
    }
    if digits > 19 {
        let zeros = body[..i]
            .iter()
            .take_while(|&&b| b == b'0' || b == b'.')
            .filter(|&&b| b == b'0')
            .count();
        if digits - zeros > 19 {
            return None;
        }
    }
    let fraction = i32::try_from(fraction).ok()?;
    let mut exponent = 0i32;
    if let Some(b'e' | b'E') = body.get(i) {
        i += 1;
        let negative_exponent = match body.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let start = i;
        while let Some(&b) = body.get(i) {
            let digit = b.wrapping_sub(b'0');
            if digit > 9 {
                break;
            }
            if exponent > 1000 {
                return None;
            }
            exponent = exponent * 10 + i32::from(digit);
            i += 1;
        }
        if i == start {
            return None;
        }
        if negative_exponent {
            exponent = -exponent;
        }
    }
    let length = sign + i;
    if w == 0 {
        return Some((if negative { -0.0 } else { 0.0 }, length));
    }
    let e = exponent - fraction;
    if !(-22..=22).contains(&e) {
        return None;
    }
    let power = POWERS_OF_TEN[e.unsigned_abs() as usize];
    let d = if e >= 0 {
        w as f64 * power
    } else {
        w as f64 / power
    };
    // the normal f32s, below 2^127: the rounding neither overflows nor leaves them
    if !(f64::from(f32::MIN_POSITIVE)..2f64.powi(127)).contains(&d) {
        return None;
    }
    const BELOW_F32: u64 = (1 << 29) - 1;
    if (d.to_bits() & BELOW_F32).abs_diff(1 << 28) <= 16 {
        return None;
    }
    let x = d as f32;
    Some((if negative { -x } else { x }, length))
}

/// Appends the decimal digits of `s` from `i` on to `w` (wrapping) and returns where
/// they end: eight at a time while eight follow, then one at a time.
#[inline]
fn digit_run(s: &[u8], mut i: usize, w: &mut u64) -> usize {
    while let Some(chunk) = s.get(i..i + 8) {
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(chunk);
        let v = u64::from_le_bytes(bytes);
        // every byte 0x30..=0x39: its high nibble 3, and adding 6 keeps it 3
        const HIGH: u64 = 0xF0F0_F0F0_F0F0_F0F0;
        let carried = (v.wrapping_add(0x0606_0606_0606_0606) & HIGH) >> 4;
        if (v & HIGH) | carried != 0x3333_3333_3333_3333 {
            break;
        }
        *w = w.wrapping_mul(100_000_000).wrapping_add(eight_digits(v));
        i += 8;
    }
    while let Some(&b) = s.get(i) {
        let digit = b.wrapping_sub(b'0');
        if digit > 9 {
            break;
        }
        *w = w.wrapping_mul(10).wrapping_add(u64::from(digit));
        i += 1;
    }
    i
}

/// The number written by eight ASCII digits, the first in the lowest byte of `v`:
/// pairs, then fours, then all eight combined by multiplications.
#[inline]
fn eight_digits(v: u64) -> u64 {
    let d = v - 0x3030_3030_3030_3030;
    // each even byte: the pair it starts (10 * first + second)
    let pairs = d.wrapping_mul(10).wrapping_add(d >> 8);
    const LOW_OF_EACH_FOUR: u64 = 0x0000_00FF_0000_00FF;
    // pairs 0 and 2 (bytes 0 and 4), pairs 1 and 3 (bytes 2 and 6), weighted so that
    // bits 32.. of the sum hold 10^6 p0 + 10^4 p1 + 10^2 p2 + p3
    let first = (pairs & LOW_OF_EACH_FOUR).wrapping_mul(100 + (1_000_000 << 32));
    let second = ((pairs >> 16) & LOW_OF_EACH_FOUR).wrapping_mul(1 + (10_000 << 32));
    first.wrapping_add(second) >> 32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::Rng;

    fn std_f32(tok: &[u8]) -> Option<f32> {
        std::str::from_utf8(tok).ok()?.parse::<f32>().ok()
    }

    fn check(tok: &[u8]) {
        let got = parse_f32(tok);
        let want = std_f32(tok);
        assert_eq!(
            got.map(f32::to_bits),
            want.map(f32::to_bits),
            "{:?}",
            String::from_utf8_lossy(tok)
        );
    }

    #[test]
    fn eight_digits_at_a_time() {
        for n in [
            0u64, 1, 9, 10, 12_345_678, 87_654_321, 99_999_999, 10_000_000, 1_000,
        ] {
            let text = format!("{n:08}");
            let v = u64::from_le_bytes(text.as_bytes().try_into().unwrap());
            assert_eq!(eight_digits(v), n, "{text}");
        }
        let mut w = 0;
        assert_eq!(digit_run(b"1234567890123456789x", 0, &mut w), 19);
        assert_eq!(w, 1_234_567_890_123_456_789);
        // a byte just outside the digits stops the eight
        for bad in [b'/', b':', b'.', b' ', 0x80, 0xb0] {
            let text = *b"12345678";
            for k in 0..8 {
                let mut t = text;
                t[k] = bad;
                let mut w = 0;
                assert_eq!(digit_run(&t, 0, &mut w), k);
                let want = text[..k]
                    .iter()
                    .fold(0, |a, &b| a * 10 + u64::from(b - b'0'));
                assert_eq!(w, want);
            }
        }
    }

    #[test]
    fn tokens_split_on_ascii_whitespace() {
        let line = b"  v 1.5\t-2 \x0c3e4\r\x0b ";
        let got: Vec<&[u8]> = tokens(line).collect();
        let want: Vec<&[u8]> = line
            .split(|b: &u8| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty())
            .collect();
        assert_eq!(got, want);
        assert_eq!(got, [&b"v"[..], b"1.5", b"-2", b"3e4", b"\x0b"]);
        assert_eq!(tokens(b"").count(), 0);
        assert_eq!(tokens(b" \t ").count(), 0);
    }

    #[test]
    fn lines_split_as_slice_split_does() {
        for text in [
            &b""[..],
            b"\n",
            b"a",
            b"a\n",
            b"a\nb",
            b"\n\na\r\n\nb\n\n",
            b"v 1 2 3\nf 1 2 3",
        ] {
            let want: Vec<&[u8]> = text.split(|&b| b == b'\n').collect();
            assert_eq!(lines(text).collect::<Vec<_>>(), want, "{text:?}");
        }
    }

    #[test]
    fn next_f32_reads_what_parse_f32_reads_of_each_token() {
        let pieces = [
            "1.5",
            "-2",
            "3e4",
            "1e",
            "1.5x",
            "x",
            "+.5",
            "inf",
            "-0",
            "1e5e5",
            "7.",
            "1/2",
            "0.12345678901234567890123",
            "1e-7",
            "12345678",
            "123456789",
            "1.2345678e-3",
        ];
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for _ in 0..20_000 {
            let x = rng.next();
            let mut line = String::new();
            for k in 0..(x % 6) {
                let piece = pieces[((x >> (8 + 5 * k)) % pieces.len() as u64) as usize];
                line.push_str([" ", "\t", "  ", "\r"][((x >> (40 + 2 * k)) % 4) as usize]);
                line.push_str(piece);
            }
            let want: Vec<Result<u32, &[u8]>> = tokens(line.as_bytes())
                .map(|t| parse_f32(t).map(f32::to_bits).ok_or(t))
                .collect();
            let mut toks = tokens(line.as_bytes());
            let mut got = Vec::new();
            while let Some(r) = toks.next_f32() {
                got.push(r.map(f32::to_bits));
            }
            assert_eq!(got, want, "{line:?}");
        }
    }

    #[test]
    fn edge_tokens_parse_as_std_parses_them() {
        for tok in [
            "0",
            "-0",
            "+0",
            "0.0",
            "-0.000",
            ".5",
            "5.",
            "-.5",
            "+5.",
            ".",
            "-",
            "+",
            "",
            "e5",
            ".e5",
            "1e",
            "1e+",
            "1e-",
            "1E5",
            "1e-5",
            "1.5e+3",
            "1..5",
            "1.5.",
            "1e5.",
            "1e5e5",
            "--1",
            "+-1",
            "1-",
            "0x10",
            "1_0",
            " 1",
            "1 ",
            "inf",
            "-inf",
            "NaN",
            "infinity",
            "nan",
            "1e22",
            "1e23",
            "1e-22",
            "1e-23",
            "9007199254740992",
            "9007199254740993",
            "9007199254740992e22",
            "1234567890123456789",
            "12345678901234567890",
            "0.1234567890123456789",
            "00000000000000000000001.5",
            "1.00000000000000000000",
            "3.4028235e38",
            "3.4028236e38",
            "1e39",
            "1e-45",
            "1.4e-45",
            "1e-46",
            "1.17549435e-38",
            "16777217",
            "16777219",
            "33554434",
            "0.1",
            "0.2",
            "0.3",
            "-123.456",
            "1e1001",
            "1e-1001",
            "1e99999999999",
            "0e99999999999",
            "0.000000000000000000000000000000001",
        ] {
            check(tok.as_bytes());
        }
    }

    #[test]
    fn halfway_values_parse_as_std_parses_them() {
        // 2^24 + 1, + 3 ... are halfway between two f32s: the fast path must leave
        // them to std (ties to even), as it must their neighbours' decimal forms
        for k in 0..2000u64 {
            for base in [1u64 << 24, 1 << 25, 1 << 30, 1 << 40, 1 << 52] {
                let step = base >> 23;
                let odd = base + (2 * k + 1) * (step / 2).max(1);
                check(odd.to_string().as_bytes());
                check(format!("{odd}.0").as_bytes());
                check(format!("{}e-3", odd).as_bytes());
            }
            // 0.5 + k ulp/2 around 1: decimal forms of exact f64 midpoints
            let mid = 1.0f64 + (2 * k + 1) as f64 * 2f64.powi(-24);
            check(format!("{mid}").as_bytes());
        }
    }

    #[test]
    fn random_decimal_tokens_parse_as_std_parses_them() {
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let mut next = || rng.next();
        for _ in 0..300_000 {
            let r = next();
            let digits = 1 + (r % 21) as usize;
            let mut tok = String::new();
            match (r >> 8) % 3 {
                0 => tok.push('-'),
                1 => tok.push('+'),
                _ => {}
            }
            let point = ((r >> 12) % (digits as u64 + 2)) as usize;
            let mut d = next();
            for j in 0..digits {
                if j == point {
                    tok.push('.');
                }
                tok.push(char::from(b'0' + (d % 10) as u8));
                d /= 10;
                if d == 0 {
                    d = next();
                }
            }
            if (r >> 20) % 3 == 0 {
                let e = ((r >> 24) % 61) as i64 - 30;
                tok.push_str(&format!("e{e}"));
            }
            check(tok.as_bytes());
        }
        // shortest round-trip forms of random f32 bit patterns, as writers write them
        for _ in 0..200_000 {
            let f = f32::from_bits(next() as u32);
            check(format!("{f}").as_bytes());
            check(format!("{f:e}").as_bytes());
            check(format!("{f:.6}").as_bytes());
        }
    }
}
