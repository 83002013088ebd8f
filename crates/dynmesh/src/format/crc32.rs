//! CRC-32 (ISO-HDLC / IEEE 802.3, as in PNG, gzip and zlib): polynomial `0xEDB88320`
//! reflected, initial value and final XOR `0xFFFFFFFF`.

/// Slicing by 16: `TABLES[0]` is the byte-at-a-time table, `TABLES[k][i]` the CRC of
/// byte `i` followed by `k` zero bytes, so that 16 bytes take 16 independent look-ups.
const fn make_tables() -> [[u32; 256]; 16] {
    let mut t = [[0u32; 256]; 16];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        t[0][i] = c;
        i += 1;
    }
    let mut k = 1;
    while k < 16 {
        let mut i = 0;
        while i < 256 {
            let prev = t[k - 1][i];
            t[k][i] = (prev >> 8) ^ t[0][(prev & 0xFF) as usize];
            i += 1;
        }
        k += 1;
    }
    t
}

static TABLES: [[u32; 256]; 16] = make_tables();

/// A running CRC-32.
#[derive(Clone, Copy, Debug)]
pub struct Crc32(u32);

impl Default for Crc32 {
    fn default() -> Self {
        Crc32(0xFFFF_FFFF)
    }
}

impl Crc32 {
    /// Feeds bytes.
    pub fn update(&mut self, bytes: &[u8]) {
        let t = &TABLES;
        let mut c = self.0;
        let (blocks, rest) = bytes.as_chunks::<16>();
        for b in blocks {
            let w = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
            let (a, b1, b2, b3) = (c ^ w(0), w(4), w(8), w(12));
            let byte = |x: u32, k: u32| ((x >> (8 * k)) & 0xFF) as usize;
            c = t[15][byte(a, 0)]
                ^ t[14][byte(a, 1)]
                ^ t[13][byte(a, 2)]
                ^ t[12][byte(a, 3)]
                ^ t[11][byte(b1, 0)]
                ^ t[10][byte(b1, 1)]
                ^ t[9][byte(b1, 2)]
                ^ t[8][byte(b1, 3)]
                ^ t[7][byte(b2, 0)]
                ^ t[6][byte(b2, 1)]
                ^ t[5][byte(b2, 2)]
                ^ t[4][byte(b2, 3)]
                ^ t[3][byte(b3, 0)]
                ^ t[2][byte(b3, 1)]
                ^ t[1][byte(b3, 2)]
                ^ t[0][byte(b3, 3)];
        }
        for &b in rest {
            c = t[0][((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8);
        }
        self.0 = c;
    }

    /// The checksum of everything fed.
    pub fn finish(self) -> u32 {
        self.0 ^ 0xFFFF_FFFF
    }
}

/// The CRC-32 of `bytes`.
#[cfg(test)]
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = Crc32::default();
    c.update(bytes);
    c.finish()
}

#[cfg(test)]
mod tests {
    #[test]
    fn check_value() {
        // the standard check value of CRC-32/ISO-HDLC
        assert_eq!(super::crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(super::crc32(b""), 0);
    }

    /// Bit at a time, straight from the definition.
    fn reference(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn sixteen_bytes_at_a_time_match_the_definition() {
        let bytes: Vec<u8> = (0..300u32).map(|i| (i * 7919 % 251) as u8).collect();
        for len in [1, 15, 16, 17, 31, 32, 33, 100, 300] {
            assert_eq!(
                super::crc32(&bytes[..len]),
                reference(&bytes[..len]),
                "{len}"
            );
            // fed in two parts, split anywhere
            for split in [0, 1, 7, 16, len / 2, len] {
                let mut c = super::Crc32::default();
                c.update(&bytes[..split.min(len)]);
                c.update(&bytes[split.min(len)..len]);
                assert_eq!(c.finish(), reference(&bytes[..len]), "{len} at {split}");
            }
        }
    }
}
