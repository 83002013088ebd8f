//! [`super::decode`]'s paths: front to back on one thread, the segments on several
//! threads, or one segment's entropy stage and reconstruction pipelined on two.

use super::frames::{fresh_state, DecodedResiduals};
use super::Decoder;
use crate::error::DecodeError;
use crate::frame::FrameState;
use crate::grid::{GridResiduals, SegmentState, Stencil};
use std::sync::Arc;

/// Decodes every frame front to back into `positions`, and the end of the stream.
pub(super) fn sequential(dec: &mut Decoder<'_>, positions: &mut [f32]) -> Result<(), DecodeError> {
    let n = dec.frame_len();
    for f in positions.chunks_exact_mut(n) {
        if !dec.next_frame_into(f)? {
            break;
        }
    }
    let mut tail = vec![0.0f32; n];
    if dec.next_frame_into(&mut tail)? {
        return Err(DecodeError::Usage(
            "more frames than the header says".into(),
        ));
    }
    Ok(())
}

/// [`decode`]'s parallel path: `threads` workers take the segments in turn, each
/// decoded by a copy of `dec` that starts at its key frame. Each segment must end where
/// the next begins (and the last with the stream's end), so that together they read
/// exactly what front-to-back decoding reads.
pub(super) fn decode_segments(
    dec: &Decoder<'_>,
    positions: &mut [f32],
    threads: usize,
) -> Result<(), DecodeError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let h = dec.header();
    let (n, k) = (dec.frame_len(), h.keyframe_interval as usize);
    let segments = h.segment_count() as usize;
    let Some(offsets) = dec.segment_offsets() else {
        return Err(DecodeError::Usage("segments went missing".into()));
    };
    if offsets.len() != segments || k == 0 {
        return Err(DecodeError::Usage("segments went missing".into()));
    }
    // each segment's frames, taken by one worker
    let slots: Vec<Mutex<Option<&mut [f32]>>> = positions
        .chunks_mut(k * n)
        .map(|c| Mutex::new(Some(c)))
        .collect();
    let next = AtomicUsize::new(0);
    let ends: Vec<Result<Vec<(usize, usize)>, DecodeError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                let (slots, next) = (&slots, &next);
                s.spawn(move || -> Result<Vec<(usize, usize)>, DecodeError> {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(slot) = slots.get(i) else {
                            return Ok(done);
                        };
                        let out = slot
                            .lock()
                            .map_err(|_| DecodeError::Usage("a segment's frames are lost".into()))?
                            .take()
                            .ok_or_else(|| DecodeError::Usage("a segment taken twice".into()))?;
                        let mut d = dec.clone();
                        d.parser.restart_at(offsets[i] as usize, (i * k) as u32);
                        d.pos = offsets[i] as usize;
                        for f in out.chunks_exact_mut(n) {
                            if !d.next_frame_into(f)? {
                                return Err(DecodeError::Usage("a segment ended early".into()));
                            }
                        }
                        if i + 1 == segments {
                            // the last segment reads the stream's end too
                            let mut tail = vec![0.0f32; n];
                            if d.next_frame_into(&mut tail)? {
                                return Err(DecodeError::Usage(
                                    "more frames than the header says".into(),
                                ));
                            }
                        }
                        done.push((i, d.pos));
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(DecodeError::Usage("a decoding thread failed".into())))
            })
            .collect()
    });
    for worker in ends {
        for (i, end) in worker? {
            // (the parser consumes an ancillary chunk only when it reads the group after
            // it: a segment ends right after its last group)
            if let Some(&next) = offsets.get(i + 1) {
                if end as u64 != next {
                    return Err(DecodeError::Usage("segments do not meet".into()));
                }
            }
        }
    }
    Ok(())
}

/// Below this many vertex-frames [`decode`] does not start a second thread.
pub(super) const PIPELINE_MIN_VERTEX_FRAMES: u64 = 1 << 16;

/// Frames in flight between the two stages of [`decode_pipelined`].
const PIPELINE_DEPTH: usize = 4;

/// A frame between the pipeline's two stages.
enum Deferred {
    Predictive(DecodedResiduals),
    /// Whether it is a key frame, and the frame.
    Grid(bool, GridResiduals),
}

/// A residual buffer going back to the parser for reuse.
enum Spent {
    Predictive(Vec<i32>),
    Grid(Vec<crate::grid::P>),
}

/// What the reconstructing thread holds: the traversal and frame state of a predictive
/// stream, or the stencil and kept frames of a grid stream.
enum Reconstruction {
    Predictive(Arc<crate::traversal::Traversal>, Box<FrameState>),
    Grid(Arc<Stencil>, SegmentState),
}

/// [`decode`]'s two-stage pipeline: a second thread runs the parser with the
/// reconstruction deferred (chunks, checksums and the entropy stage of every frame, in
/// order, as [`Decoder`] would), and this thread reconstructs the frames from their
/// residuals as they arrive. The entropy stage depends only on earlier entropy stages,
/// so the two overlap. Errors come out in stream order, exactly as from the sequential
/// loop: a frame's reconstruction error before any error the parser met later.
pub(super) fn decode_pipelined(
    dec: &mut Decoder<'_>,
    positions: &mut [f32],
) -> Result<(), DecodeError> {
    let n = dec.frame_len();
    // the reconstruction state moves to this thread (the parser no longer needs it);
    // the traversal or stencil is read by both
    let (header, mut recon) = match dec.parser.frames.as_mut() {
        Some(fd) => {
            fd.defer_reconstruction = true;
            let header = fd.header.clone();
            match (&fd.grid, &fd.traversal) {
                (Some(g), _) => {
                    let window = usize::from(header.reference_window);
                    let recon =
                        Reconstruction::Grid(Arc::clone(&g.stencil), SegmentState::new(window));
                    (header, recon)
                }
                (None, Some(t)) => {
                    let state = std::mem::replace(&mut fd.state, FrameState::new(0));
                    (
                        header,
                        Reconstruction::Predictive(Arc::clone(t), Box::new(state)),
                    )
                }
                (None, None) => return Err(DecodeError::Usage("not a predictive stream".into())),
            }
        }
        None => return Err(DecodeError::Usage("no frames to decode".into())),
    };
    let grid = (header.origin, header.step);
    std::thread::scope(|s| {
        let (tx, rx) =
            std::sync::mpsc::sync_channel::<Result<Deferred, DecodeError>>(PIPELINE_DEPTH);
        // residual buffers go back to the parser once reconstructed
        let (back_tx, back_rx) = std::sync::mpsc::channel::<Spent>();
        let producer = s.spawn(move || {
            // the parser writes nothing into this buffer while reconstruction is deferred
            let mut unused = vec![0.0f32; n];
            loop {
                if let (Ok(buf), Some(fd)) = (back_rx.try_recv(), dec.parser.frames.as_mut()) {
                    match buf {
                        Spent::Predictive(b) => fd.residuals = b,
                        Spent::Grid(b) => fd.grid_buffers.push(b),
                    }
                }
                let item = match dec.next_frame_into(&mut unused) {
                    Ok(true) => {
                        let fd = dec.parser.frames.as_mut();
                        match fd.and_then(|f| {
                            f.pending.take().map(Deferred::Predictive).or_else(|| {
                                f.pending_grid.take().map(|(k, g)| Deferred::Grid(k, g))
                            })
                        }) {
                            Some(frame) => Ok(frame),
                            None => Err(DecodeError::Usage("a frame went missing".into())),
                        }
                    }
                    // the end chunk, and nothing after it
                    Ok(false) => return,
                    Err(e) => Err(e),
                };
                let last = item.is_err();
                if tx.send(item).is_err() || last {
                    return;
                }
            }
        });
        let mut frames = positions.chunks_exact_mut(n);
        let result = loop {
            match rx.recv() {
                Ok(Ok(frame)) => {
                    let Some(out) = frames.next() else {
                        break Err(DecodeError::Usage(
                            "more frames than the header says".into(),
                        ));
                    };
                    let spent = match (frame, &mut recon) {
                        (Deferred::Predictive(frame), Reconstruction::Predictive(t, state)) => {
                            if frame.key && frame.frame > 0 {
                                **state = fresh_state(&header, true);
                            }
                            frame
                                .reconstruct(&header, t, state, out)
                                .map(|()| Spent::Predictive(frame.residuals))
                        }
                        (Deferred::Grid(key, frame), Reconstruction::Grid(stencil, state)) => {
                            if key {
                                *state = SegmentState::new(usize::from(header.reference_window));
                            }
                            crate::grid::reconstruct_frame(stencil, state, frame, grid, out)
                                .map(|(b, _)| Spent::Grid(b))
                        }
                        _ => Err(DecodeError::Usage("a frame of another coding".into())),
                    };
                    match spent {
                        Ok(b) => {
                            let _ = back_tx.send(b);
                        }
                        Err(e) => break Err(e),
                    }
                }
                Ok(Err(e)) => break Err(e),
                // the parser reached the end properly
                Err(_) => break Ok(()),
            }
        };
        drop(rx);
        if producer.join().is_err() {
            return Err(DecodeError::Usage("the decoding thread failed".into()));
        }
        result
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{encode, Connectivity, DecodeOptions, EncodeOptions, KeyframeInterval, Sequence};

    /// The parallel path itself (not [`super::super::decode`], which falls back to front
    /// to back on any error): it succeeds on streams with and without the seek index,
    /// and gives the front-to-back frames bit for bit.
    #[test]
    fn segments_decode_on_threads_with_and_without_the_index() {
        let n = 6u32;
        let tris: Vec<[u32; 3]> = (0..n - 1)
            .flat_map(|y| (0..n - 1).map(move |x| (x, y)))
            .flat_map(|(x, y)| {
                let v = y * n + x;
                [[v, v + 1, v + n + 1], [v, v + n + 1, v + n]]
            })
            .collect();
        let frames: Vec<Vec<f32>> = (0..23)
            .map(|t| {
                (0..n * n)
                    .flat_map(|v| {
                        let (x, y) = ((v % n) as f32, (v / n) as f32);
                        [x, y, (x * 0.7 + t as f32 * 0.3).sin()]
                    })
                    .collect()
            })
            .collect();
        let seq = Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap();
        for index in [true, false] {
            let options = EncodeOptions {
                keyframe_interval: KeyframeInterval::Frames(5),
                index,
                ..EncodeOptions::default()
            };
            let bytes = encode(&seq, &options).unwrap();
            let dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
            assert_eq!(dec.index().is_some(), index);
            let len = dec.frame_len() * frames.len();
            let (mut front, mut threaded) = (vec![0.0f32; len], vec![0.0f32; len]);
            sequential(&mut dec.clone(), &mut front).unwrap();
            for threads in [2, 3, 5] {
                decode_segments(&dec, &mut threaded, threads).unwrap();
                assert!(front
                    .iter()
                    .zip(&threaded)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
            }
        }
    }
}
