//! The dynmesh decoder for WebAssembly (`wasm32-unknown-unknown`), as plain `extern "C"`
//! exports over the module's linear memory: no bindings generator, so the module is
//! the decoder and a few hundred bytes of glue, and any JavaScript host (a browser, a
//! worker, Node) calls it directly.
//!
//! Memory: the host gets buffers with [`dm_alloc`] and gives them back with [`dm_free`].
//! Decoders are boxed and handed out as pointers; every function taking one checks it
//! for null and nothing else (the host keeps what it was given).
//!
//! Two decoders:
//! - the stream decoder ([`dm_stream_new`]): bytes pushed as they arrive
//!   ([`dm_stream_push`]), frames out as soon as they are complete ([`dm_stream_poll`]);
//! - the seeking decoder ([`dm_decoder_new`]): a whole stream, any frame in any order
//!   ([`dm_decoder_seek`], [`dm_decoder_next`]).
//!
//! Both give the native decoder's floats bit for bit (the JavaScript tests compare the
//! golden streams' hashes). Errors are the native decoder's messages
//! ([`dm_stream_error`], [`dm_decoder_error`]).

use dynmesh::{Connectivity, DecodeOptions, Decoder, Header, Poll, StreamDecoder};

/// A buffer of `len` bytes in linear memory (null for 0 or on failure).
#[no_mangle]
pub extern "C" fn dm_alloc(len: usize) -> *mut u8 {
    if len == 0 {
        return std::ptr::null_mut();
    }
    let mut v = Vec::<u8>::with_capacity(len);
    let p = v.as_mut_ptr();
    std::mem::forget(v);
    p
}

/// Gives back a buffer of [`dm_alloc`].
///
/// # Safety
/// `ptr` and `len` are what `dm_alloc` was given and returned.
#[no_mangle]
pub unsafe extern "C" fn dm_free(ptr: *mut u8, len: usize) {
    if !ptr.is_null() && len > 0 {
        drop(Vec::from_raw_parts(ptr, 0, len));
    }
}

/// What a poll or a step found.
const FRAME: i32 = 1;
const NEED_DATA: i32 = 0;
const END: i32 = 2;
const ERROR: i32 = -1;

/// Writes `[vertex_count, frame_count, face_count, corner_count, keyframe_interval,
/// frame_rate (f32 bits), coding]` to `out` (7 `u32`).
unsafe fn write_info(h: &Header, out: *mut u32) {
    let v = [
        h.vertex_count,
        h.frame_count,
        h.face_count,
        h.corner_count,
        h.keyframe_interval,
        h.frame_rate.unwrap_or(0.0).to_bits(),
        h.coding as u32,
    ];
    std::ptr::copy_nonoverlapping(v.as_ptr(), out, v.len());
}

/// Writes each face's size to `sizes` (`face_count` `u32`) and the corners to
/// `corners` (`corner_count` `u32`).
unsafe fn write_faces(c: &Connectivity, sizes: *mut u32, corners: *mut u32) {
    for (i, s) in c.face_sizes().enumerate() {
        *sizes.add(i) = s as u32;
    }
    std::ptr::copy_nonoverlapping(c.corners().as_ptr(), corners, c.corners().len());
}

/// The stream decoder and its last error.
pub struct Stream {
    dec: StreamDecoder,
    frame: Vec<f32>,
    error: String,
}

/// A stream decoder with no bytes yet.
#[no_mangle]
pub extern "C" fn dm_stream_new() -> *mut Stream {
    stream(StreamDecoder::new(&DecodeOptions::default()))
}

fn stream(dec: StreamDecoder) -> *mut Stream {
    Box::into_raw(Box::new(Stream {
        dec,
        frame: Vec::new(),
        error: String::new(),
    }))
}

/// The triangles of `len` indices at `ptr` (three per triangle), or `None` when `len`
/// is not a multiple of 3.
///
/// # Safety
/// `ptr..ptr + len` readable (`u32`s).
unsafe fn triangles(ptr: *const u32, len: usize) -> Option<Connectivity> {
    if !len.is_multiple_of(3) {
        return None;
    }
    let corners: &[u32] = if ptr.is_null() || len == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(ptr, len)
    };
    let mut c = Connectivity::with_capacity(len / 3, len);
    for t in corners.chunks_exact(3) {
        c.push_face(t);
    }
    Some(c)
}

/// A stream decoder for a stream of external connectivity (format 1.1): its faces are
/// the `tri_len / 3` triangles at `tri_ptr`. Null when `tri_len` is not a multiple of 3.
///
/// # Safety
/// `tri_ptr..tri_ptr + tri_len` readable (`u32`s).
#[no_mangle]
pub unsafe extern "C" fn dm_stream_new_external(
    tri_ptr: *const u32,
    tri_len: usize,
) -> *mut Stream {
    match triangles(tri_ptr, tri_len) {
        Some(c) => stream(StreamDecoder::with_connectivity(
            &DecodeOptions::default(),
            c,
        )),
        None => std::ptr::null_mut(),
    }
}

/// Appends `len` bytes at `ptr`.
///
/// # Safety
/// `s` from [`dm_stream_new`]; `ptr..ptr + len` readable.
#[no_mangle]
pub unsafe extern "C" fn dm_stream_push(s: *mut Stream, ptr: *const u8, len: usize) {
    if let (Some(s), false) = (s.as_mut(), ptr.is_null()) {
        s.dec.push(std::slice::from_raw_parts(ptr, len));
    }
}

/// No more bytes will come: an incomplete stream is then an error.
///
/// # Safety
/// `s` from [`dm_stream_new`].
#[no_mangle]
pub unsafe extern "C" fn dm_stream_finish(s: *mut Stream) {
    if let Some(s) = s.as_mut() {
        s.dec.finish_input();
    }
}

/// Decodes as far as the bytes allow: 1, a frame is ready ([`dm_stream_frame`]); 0,
/// more bytes are needed; 2, the stream ended properly; -1, an error
/// ([`dm_stream_error`]; every later poll returns it again).
///
/// # Safety
/// `s` from [`dm_stream_new`].
#[no_mangle]
pub unsafe extern "C" fn dm_stream_poll(s: *mut Stream) -> i32 {
    let Some(s) = s.as_mut() else { return ERROR };
    match s.dec.poll() {
        Ok(Poll::Frame(f)) => {
            s.frame.clear();
            s.frame.extend_from_slice(f);
            FRAME
        }
        Ok(Poll::NeedMoreData) => NEED_DATA,
        Ok(Poll::End) => END,
        Err(e) => {
            s.error = e.to_string();
            ERROR
        }
    }
}

/// The frame the last poll returned: `3 × vertex_count` `f32`, valid until the next
/// call on `s`.
///
/// # Safety
/// `s` from [`dm_stream_new`].
#[no_mangle]
pub unsafe extern "C" fn dm_stream_frame(s: *const Stream) -> *const f32 {
    s.as_ref().map_or(std::ptr::null(), |s| s.frame.as_ptr())
}

/// Writes the header's counts to `out` (7 `u32`, see the module docs of `write_info`)
/// and returns 1 once the header and faces have arrived, else 0.
///
/// # Safety
/// `s` from [`dm_stream_new`]; `out` holds 7 `u32`.
#[no_mangle]
pub unsafe extern "C" fn dm_stream_info(s: *const Stream, out: *mut u32) -> i32 {
    match s.as_ref().and_then(|s| s.dec.header()) {
        Some(h) if !out.is_null() && s.as_ref().is_some_and(|s| s.dec.connectivity().is_some()) => {
            write_info(h, out);
            1
        }
        _ => 0,
    }
}

/// Writes the faces (see [`dm_stream_info`] for their counts); 1 when they have arrived.
///
/// # Safety
/// `s` from [`dm_stream_new`]; `sizes` holds `face_count`, `corners` `corner_count`
/// `u32`.
#[no_mangle]
pub unsafe extern "C" fn dm_stream_faces(
    s: *const Stream,
    sizes: *mut u32,
    corners: *mut u32,
) -> i32 {
    match s.as_ref().and_then(|s| s.dec.connectivity()) {
        Some(c) if !sizes.is_null() && !corners.is_null() => {
            write_faces(c, sizes, corners);
            1
        }
        _ => 0,
    }
}

/// The last error's message (UTF-8, `*len` bytes).
///
/// # Safety
/// `s` from [`dm_stream_new`]; `len` writable.
#[no_mangle]
pub unsafe extern "C" fn dm_stream_error(s: *const Stream, len: *mut usize) -> *const u8 {
    let (p, n) = s
        .as_ref()
        .map_or((std::ptr::null(), 0), |s| (s.error.as_ptr(), s.error.len()));
    if !len.is_null() {
        *len = n;
    }
    p
}

/// Frees a stream decoder.
///
/// # Safety
/// `s` from [`dm_stream_new`], not used again.
#[no_mangle]
pub unsafe extern "C" fn dm_stream_drop(s: *mut Stream) {
    if !s.is_null() {
        drop(Box::from_raw(s));
    }
}

/// The seeking decoder over a whole stream it owns.
pub struct Seekable {
    // (declared first: dropped before the bytes it borrows)
    dec: Option<Decoder<'static>>,
    bytes: *mut [u8],
    error: String,
}

impl Drop for Seekable {
    fn drop(&mut self) {
        self.dec = None;
        // SAFETY: `bytes` came from `Box::into_raw` in `dm_decoder_new`, and the decoder
        // that borrowed it is gone
        unsafe { drop(Box::from_raw(self.bytes)) };
    }
}

/// A seeking decoder over a copy of the `len` bytes at `ptr` (a whole stream); null
/// with the error in [`dm_decoder_error`] of... nothing: on a bad header it returns a
/// decoder whose [`dm_decoder_ok`] is 0 and whose error says why.
///
/// # Safety
/// `ptr..ptr + len` readable.
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_new(ptr: *const u8, len: usize) -> *mut Seekable {
    seekable(ptr, len, None)
}

/// [`dm_decoder_new`] for a stream of external connectivity (format 1.1): its faces are
/// the `tri_len / 3` triangles at `tri_ptr`. Null when `tri_len` is not a multiple of 3.
///
/// # Safety
/// `ptr..ptr + len` readable; `tri_ptr..tri_ptr + tri_len` readable (`u32`s).
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_new_external(
    ptr: *const u8,
    len: usize,
    tri_ptr: *const u32,
    tri_len: usize,
) -> *mut Seekable {
    match triangles(tri_ptr, tri_len) {
        Some(c) => seekable(ptr, len, Some(c)),
        None => std::ptr::null_mut(),
    }
}

unsafe fn seekable(ptr: *const u8, len: usize, faces: Option<Connectivity>) -> *mut Seekable {
    let copy: Box<[u8]> = if ptr.is_null() {
        Box::new([])
    } else {
        std::slice::from_raw_parts(ptr, len).into()
    };
    let bytes = Box::into_raw(copy);
    // SAFETY: `bytes` lives until `Seekable` drops, after the decoder (see `Drop`)
    let view: &'static [u8] = &*bytes;
    let o = DecodeOptions::default();
    let opened = match faces {
        Some(c) => Decoder::with_connectivity(view, &o, c),
        None => Decoder::new(view, &o),
    };
    let (dec, error) = match opened {
        Ok(d) => (Some(d), String::new()),
        Err(e) => (None, e.to_string()),
    };
    Box::into_raw(Box::new(Seekable { dec, bytes, error }))
}

/// 1 when the decoder read its header and faces, else 0 (see [`dm_decoder_error`]).
///
/// # Safety
/// `d` from [`dm_decoder_new`].
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_ok(d: *const Seekable) -> i32 {
    d.as_ref().is_some_and(|d| d.dec.is_some()) as i32
}

/// Writes the header's counts to `out` (7 `u32`, as [`dm_stream_info`]); 1 on success.
///
/// # Safety
/// `d` from [`dm_decoder_new`]; `out` holds 7 `u32`.
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_info(d: *const Seekable, out: *mut u32) -> i32 {
    match d.as_ref().and_then(|d| d.dec.as_ref()) {
        Some(dec) if !out.is_null() => {
            write_info(dec.header(), out);
            1
        }
        _ => 0,
    }
}

/// Writes the faces (as [`dm_stream_faces`]); 1 on success.
///
/// # Safety
/// `d` from [`dm_decoder_new`]; buffers as for [`dm_stream_faces`].
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_faces(
    d: *const Seekable,
    sizes: *mut u32,
    corners: *mut u32,
) -> i32 {
    match d.as_ref().and_then(|d| d.dec.as_ref()) {
        Some(dec) if !sizes.is_null() && !corners.is_null() => {
            write_faces(dec.connectivity(), sizes, corners);
            1
        }
        _ => 0,
    }
}

/// Goes to frame `frame` (from the key frame at or before it): 1 on success, -1 on an
/// error ([`dm_decoder_error`]).
///
/// # Safety
/// `d` from [`dm_decoder_new`].
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_seek(d: *mut Seekable, frame: u32) -> i32 {
    let Some(d) = d.as_mut() else { return ERROR };
    let Some(dec) = d.dec.as_mut() else {
        return ERROR;
    };
    match dec.seek(frame as usize) {
        Ok(()) => FRAME,
        Err(e) => {
            d.error = e.to_string();
            ERROR
        }
    }
}

/// Decodes the next frame into `out` (`3 × vertex_count` `f32`): 1, a frame; 2, the
/// end; -1, an error ([`dm_decoder_error`]).
///
/// # Safety
/// `d` from [`dm_decoder_new`]; `out` holds a frame.
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_next(d: *mut Seekable, out: *mut f32) -> i32 {
    let Some(d) = d.as_mut() else { return ERROR };
    let Some(dec) = d.dec.as_mut() else {
        return ERROR;
    };
    if out.is_null() {
        return ERROR;
    }
    let frame = std::slice::from_raw_parts_mut(out, dec.frame_len());
    match dec.next_frame_into(frame) {
        Ok(true) => FRAME,
        Ok(false) => END,
        Err(e) => {
            d.error = e.to_string();
            ERROR
        }
    }
}

/// The last error's message (UTF-8, `*len` bytes).
///
/// # Safety
/// `d` from [`dm_decoder_new`]; `len` writable.
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_error(d: *const Seekable, len: *mut usize) -> *const u8 {
    let (p, n) = d
        .as_ref()
        .map_or((std::ptr::null(), 0), |d| (d.error.as_ptr(), d.error.len()));
    if !len.is_null() {
        *len = n;
    }
    p
}

/// Frees a seeking decoder.
///
/// # Safety
/// `d` from [`dm_decoder_new`], not used again.
#[no_mangle]
pub unsafe extern "C" fn dm_decoder_drop(d: *mut Seekable) {
    if !d.is_null() {
        drop(Box::from_raw(d));
    }
}
