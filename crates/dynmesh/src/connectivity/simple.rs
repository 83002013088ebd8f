//! The simple `CONN` coding (`conn_coding = 0`, spec section 4.1), the fallback for face
//! lists the compressed coder cannot represent: for each face `varint(size - 3)`; then
//! every corner in face order as `varint(zigzag(index - previous index))`, the previous
//! index starting at 0.

use crate::error::DecodeError;
use crate::format::bytes::{unzigzag, zigzag, ByteReader, ByteWriter};
use crate::sequence::Connectivity;

/// Serialises the faces (all of at least three corners).
pub fn write(c: &Connectivity) -> Vec<u8> {
    let mut w = ByteWriter::default();
    for s in c.face_sizes() {
        w.varint(s.saturating_sub(3) as u64);
    }
    let mut prev: i64 = 0;
    for &i in c.corners() {
        w.varint(zigzag(i64::from(i) - prev));
        prev = i64::from(i);
    }
    w.bytes
}

/// Parses `face_count` faces of `corner_count` corners in total, every index below
/// `vertex_count`. The caller has checked the counts against its limits; each face and
/// corner takes at least one byte, which bounds the allocation by the payload length.
pub fn read(
    payload: &[u8],
    offset: usize,
    face_count: u32,
    corner_count: u32,
    vertex_count: u32,
) -> Result<Connectivity, DecodeError> {
    let min_bytes = u64::from(face_count) + u64::from(corner_count);
    if min_bytes > payload.len() as u64 {
        return Err(DecodeError::Format {
            what: format!(
                "CONN holds {} bytes, too few for {face_count} faces of {corner_count} corners",
                payload.len()
            ),
            offset,
        });
    }
    let mut r = ByteReader::new(payload, offset, "CONN");
    let mut sizes = Vec::with_capacity(face_count as usize);
    let mut total: u64 = 0;
    for f in 0..face_count {
        let at = r.offset();
        let extra = r.varint()?;
        let size = extra.saturating_add(3);
        total = total.saturating_add(size);
        if total > u64::from(corner_count) {
            return Err(DecodeError::Format {
                what: format!("face {f} takes the corner count past corner_count {corner_count}"),
                offset: at,
            });
        }
        sizes.push(size as u32);
    }
    if total != u64::from(corner_count) {
        return Err(DecodeError::Format {
            what: format!("face sizes add up to {total}, but corner_count is {corner_count}"),
            offset,
        });
    }
    let mut c = Connectivity::with_capacity(face_count as usize, corner_count as usize);
    let mut prev: i64 = 0;
    let mut face = Vec::new();
    for (f, &size) in sizes.iter().enumerate() {
        face.clear();
        for _ in 0..size {
            let at = r.offset();
            let d = unzigzag(r.varint()?);
            let idx = prev
                .checked_add(d)
                .filter(|&i| i >= 0 && i < i64::from(vertex_count));
            let Some(idx) = idx else {
                return Err(DecodeError::Format {
                    what: format!(
                        "face {f} has an index out of range (vertex_count {vertex_count})"
                    ),
                    offset: at,
                });
            };
            face.push(idx as u32);
            prev = idx;
        }
        c.push_face(&face);
    }
    if r.remaining() != 0 {
        return Err(DecodeError::Format {
            what: format!("{} bytes after the last corner in CONN", r.remaining()),
            offset: r.offset(),
        });
    }
    Ok(c)
}
