//! Numbers as text for the ASCII writers (OBJ, OFF, ASCII PLY), without the formatting
//! machinery of `write!`, which was most of writing a large OBJ file.
//!
//! [`push_f32`] writes exactly what `format!("{}", x)` writes (the shortest decimal
//! that reads back as the same `f32`, laid out without an exponent), so files are the
//! same byte for byte; the digits come from `zmij` (already in the tree through
//! `serde_json`), the layout is std's.

/// `"00"` to `"99"`.
const PAIRS: &[u8; 200] = b"\
0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

/// Appends `x` in decimal.
pub(crate) fn push_u64(out: &mut Vec<u8>, mut x: u64) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    while x >= 100 {
        let p = (x % 100) as usize * 2;
        x /= 100;
        i -= 2;
        buf[i..i + 2].copy_from_slice(&PAIRS[p..p + 2]);
    }
    if x >= 10 {
        let p = x as usize * 2;
        i -= 2;
        buf[i..i + 2].copy_from_slice(&PAIRS[p..p + 2]);
    } else {
        i -= 1;
        buf[i] = b'0' + x as u8;
    }
    out.extend_from_slice(&buf[i..]);
}

/// Appends `x` exactly as `format!("{}", x)` would: `NaN`, `inf`, `-inf`, `0`, `-0`, or
/// the shortest round-trip digits laid out without an exponent (`0.000123`, `1.5`,
/// `120000000`).
pub(crate) fn push_f32(out: &mut Vec<u8>, x: f32) {
    if !x.is_finite() || x == 0.0 {
        // rare: std's own text
        out.extend_from_slice(x.to_string().as_bytes());
        return;
    }
    let mut buf = zmij::Buffer::new();
    let text = buf.format_finite(x).as_bytes();
    // zmij's plain layout (`-0.0123`, `45.5`) is std's, unless it ends in `.0` (std
    // writes integers bare) or the value is a tie (below), which needs its lowest set
    // bit to weigh at least 2^-14; most coordinates take this path
    let plain = !text.iter().any(|&b| b == b'e' || b == b'E') && !text.ends_with(b".0");
    if plain && lowest_bit_exponent(x) < -14 {
        out.extend_from_slice(text);
        return;
    }
    // the shortest digits and the decimal exponent `k` of `0.d1 d2 ... dn * 10^k`,
    // whatever layout zmij chose (`-1.25`, `1e-7`, `1.5e20`, `0.001`)
    let body = text.strip_prefix(b"-").unwrap_or(text);
    let mut digits = [0u8; 24];
    let mut n = 0usize;
    // leading zeros move the exponent, not the digits
    let mut skipped = 0i32;
    // digits (and skipped zeros) before the decimal point, and the exponent's value
    let mut before = None;
    let mut exponent = 0;
    for (i, &b) in body.iter().enumerate() {
        match b {
            b'.' => before = Some(n as i32 + skipped),
            b'e' | b'E' => {
                exponent = exponent_of(&body[i + 1..]);
                break;
            }
            b'0' if n == 0 => skipped += 1,
            b'0'..=b'9' if n < digits.len() => {
                digits[n] = b;
                n += 1;
            }
            _ => {}
        }
    }
    let before = before.unwrap_or(n as i32 + skipped);
    while n > 1 && digits[n - 1] == b'0' {
        n -= 1;
    }
    let mut k = before - skipped + exponent;
    if halfway_below(x, &digits[..n], k) {
        // a tie between two shortest candidates: zmij takes the even one, std the
        // larger, one unit up in the last digit
        let mut i = n;
        loop {
            if i == 0 {
                // all nines: 10^n
                digits[0] = b'1';
                n = 1;
                k += 1;
                break;
            }
            i -= 1;
            if digits[i] == b'9' {
                digits[i] = b'0';
            } else {
                digits[i] += 1;
                break;
            }
        }
        while n > 1 && digits[n - 1] == b'0' {
            n -= 1;
        }
    }
    // laid out in a buffer, appended once: at most a sign, "0.", 44 zeros and the
    // digits (the smallest subnormal), or 39 digits (the largest float)
    let digits = &digits[..n];
    let mut o = [0u8; 72];
    let mut w = 0;
    let mut put = |bytes: &[u8]| {
        o[w..w + bytes.len()].copy_from_slice(bytes);
        w += bytes.len();
    };
    const ZEROS: &[u8; 48] = &[b'0'; 48];
    if x < 0.0 {
        put(b"-");
    }
    if k <= 0 {
        put(b"0.");
        put(&ZEROS[..k.unsigned_abs() as usize]);
        put(digits);
    } else if (k as usize) < n {
        put(&digits[..k as usize]);
        put(b".");
        put(&digits[k as usize..]);
    } else {
        put(digits);
        put(&ZEROS[..k as usize - n]);
    }
    out.extend_from_slice(&o[..w]);
}

/// `e` for the lowest set bit `2^e` of the finite, non-zero `x`.
fn lowest_bit_exponent(x: f32) -> i32 {
    let bits = x.to_bits();
    let biased = ((bits >> 23) & 0xff) as i32;
    let fraction = bits & 0x7f_ffff;
    // normal: (2^23 + fraction) * 2^(biased - 150); subnormal: fraction * 2^-149
    let (significand, exponent) = if biased == 0 {
        (fraction, -149)
    } else {
        (fraction | 0x80_0000, biased - 150)
    };
    exponent + significand.trailing_zeros() as i32
}

/// The value of an exponent's text (`-7`, `20`, `+5`).
fn exponent_of(text: &[u8]) -> i32 {
    let (negative, digits) = match text.first() {
        Some(b'-') => (true, &text[1..]),
        Some(b'+') => (false, &text[1..]),
        _ => (false, text),
    };
    let e = digits
        .iter()
        .filter(|b| b.is_ascii_digit())
        .fold(0i32, |e, &b| {
            e.saturating_mul(10).saturating_add(i32::from(b - b'0'))
        });
    if negative {
        -e
    } else {
        e
    }
}

/// Appends the rows OFF and ASCII PLY share: `x y z` per vertex, then per face its
/// corner count and its (0-based) vertex indices.
pub(crate) fn push_rows(out: &mut Vec<u8>, positions: &[f32], conn: &dynmesh::Connectivity) {
    for p in positions.chunks_exact(3) {
        push_f32(out, p[0]);
        out.push(b' ');
        push_f32(out, p[1]);
        out.push(b' ');
        push_f32(out, p[2]);
        out.push(b'\n');
    }
    for f in conn.faces() {
        push_u64(out, f.len() as u64);
        for &i in f {
            out.push(b' ');
            push_u64(out, u64::from(i));
        }
        out.push(b'\n');
    }
}

/// Appends the text `bytes` (ASCII, as the functions above write) to `out`; into an
/// empty `out` without a copy.
pub(crate) fn append(out: &mut String, bytes: Vec<u8>) {
    match String::from_utf8(bytes) {
        Ok(text) if out.is_empty() => *out = text,
        Ok(text) => out.push_str(&text),
        // (never: the writers write ASCII)
        Err(e) => out.push_str(&String::from_utf8_lossy(e.as_bytes())),
    }
}

/// Whether `x` lies exactly halfway between `0.digits * 10^k` and the decimal one unit
/// above it in its last digit: a tie between two shortest candidates. A tie value is
/// `T * 10^q` for `T = 10 d + 5` (`d` the digits as an integer, `q = k - n - 1`); as an
/// `f32` it needs `5^(q + 1)` or `5^-q` to divide a significand below `2^24`, so
/// `-14 <= q <= 9` (and `x` a multiple of `2^-14`), where `10^|q|` and `T < 10^10` are
/// exact in `f64` and one correctly rounded multiplication or division meets `x`
/// exactly when the tie is real, and only then. (A tie with the decimal below needs nothing: zmij then took the even of the
/// two, which is the larger, as std does.)
fn halfway_below(x: f32, digits: &[u8], k: i32) -> bool {
    let q = k - digits.len() as i32 - 1;
    if !(-14..=9).contains(&q) {
        return false;
    }
    let d = digits
        .iter()
        .fold(0u64, |d, &b| d * 10 + u64::from(b - b'0'));
    let scale = crate::scan::POWERS_OF_TEN[q.unsigned_abs() as usize];
    let t = (10 * d + 5) as f64;
    let v = if q >= 0 { t * scale } else { t / scale };
    v == f64::from(x.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(x: f32) {
        let mut s = Vec::new();
        push_f32(&mut s, x);
        assert_eq!(
            String::from_utf8(s).unwrap(),
            format!("{x}"),
            "bits {:#010x}",
            x.to_bits()
        );
    }

    #[test]
    fn floats_are_written_as_std_writes_them() {
        for x in [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            0.5,
            0.1,
            1e-7,
            1.5e-7,
            123.456,
            1e20,
            1.5e20,
            3.4028235e38,
            -3.4028235e38,
            f32::MIN_POSITIVE,
            1e-45,
            -1e-45,
            16777216.0,
            16777217.0,
            100.0,
            1000000.0,
            0.001,
            0.012,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::EPSILON,
            std::f32::consts::PI,
        ] {
            check(x);
        }
        // powers of ten and their neighbours across the whole range
        for e in -45..=38 {
            // (`powi` of the smallest exponents may round to 0)
            let p = format!("1e{e}").parse::<f32>().unwrap();
            for x in [
                p,
                f32::from_bits(p.to_bits().saturating_add(1)),
                f32::from_bits(p.to_bits().saturating_sub(1)),
            ] {
                check(x);
                check(-x);
            }
        }
        // short dyadic values, as quantised coordinates are: exact decimals that often
        // end halfway between two shortest candidates
        for j in 0..48 {
            for m in 1..4096u32 {
                let x = m as f32 / (1u64 << j) as f32;
                check(x);
                check(-x);
                check(x * 1024.0);
            }
        }
        // a spread of bit patterns (xorshift), every exponent
        let mut rng = crate::test_util::Rng(0x9E37_79B9_7F4A_7C15);
        for _ in 0..200_000 {
            check(f32::from_bits(rng.next() as u32));
        }
    }

    /// Every `STRIDE`-th bit pattern (`DYNMESH_FLOAT_STRIDE`, default 4099): about a
    /// million floats; with a stride of 1, all four billion (several minutes).
    #[test]
    #[ignore]
    fn floats_in_a_stride_of_all_bit_patterns_are_written_as_std_writes_them() {
        let stride: u64 = std::env::var("DYNMESH_FLOAT_STRIDE")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(4099);
        let mut bits = 0u64;
        while bits <= u64::from(u32::MAX) {
            check(f32::from_bits(bits as u32));
            bits += stride;
        }
    }

    #[test]
    fn integers_are_written_in_decimal() {
        for x in [0u64, 1, 9, 10, 99, 100, 12345, u32::MAX as u64, u64::MAX] {
            let mut s = Vec::new();
            push_u64(&mut s, x);
            assert_eq!(s, x.to_string().as_bytes());
        }
    }
}
