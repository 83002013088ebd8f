//! [`super::decode`]'s paths: front to back on one thread, the segments on several
//! threads, or one segment's entropy stage and reconstruction pipelined on two.

use super::frames::{fresh_state, DecodedResiduals};
use super::Decoder;
use crate::error::DecodeError;
use crate::frame::FrameState;
use crate::grid::{GridResiduals, SegmentState, Stencil};
use std::sync::{Arc, OnceLock};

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
/// decoded by a copy of `dec` that starts at its key frame. A worker that finds no
/// segment left helps one still being decoded: it takes over that segment's entropy
/// stage for the frames left (a copy of the decoder as it stands), and the segment's
/// worker goes on with the reconstruction alone, the two pipelined. Each segment must
/// end where the next begins (and the last with the stream's end), so that together
/// they read exactly what front-to-back decoding reads.
pub(super) fn decode_segments(
    dec: &Decoder<'_>,
    positions: &mut [f32],
    threads: usize,
) -> Result<(), DecodeError> {
    let Some(offsets) = dec.segment_offsets() else {
        return Err(DecodeError::Usage("segments went missing".into()));
    };
    let ready = OnceLock::new();
    let _ = ready.set(Ok(dec.clone()));
    run_segments(&ready, None, offsets, positions, threads)
}

/// How a grid stream's decoder with its connectivity and stencil is opened on one
/// worker while the others start their segments ([`decode_with_early_start`]).
pub(super) type Opener<'a> = Box<dyn FnOnce() -> Result<Decoder<'a>, DecodeError> + Send + 'a>;

/// [`decode_segments`] for a grid stream with a seek index, started before the
/// connectivity is decoded: worker 0 runs `open` (the connectivity, the traversal and
/// the stencil: the setup every segment's reconstruction needs, 10-13% of one thread's
/// time on the shared sequences) and then decodes segment 0, while each other worker
/// takes a segment of its own at once and runs the frames' entropy stage alone, from
/// `head` ([`Decoder::open_entropy_only`]: the entropy stage needs only the vertex
/// count), until the stencil is there. It then reconstructs the frames it holds and goes
/// on decoding both stages in one pass. The frames are the same bits as front to back;
/// held frames take at most the memory of their output. Returns `open`'s decoder.
pub(super) fn decode_with_early_start<'a>(
    head: Decoder<'a>,
    open: Opener<'a>,
    positions: &mut [f32],
    threads: usize,
) -> Result<Decoder<'a>, DecodeError> {
    let segments = head.header().segment_count() as usize;
    let Some(offsets) = head.index().filter(|o| o.len() == segments) else {
        return Err(DecodeError::Usage("no seek index".into()));
    };
    let ready = OnceLock::new();
    run_segments(&ready, Some((&head, open)), &offsets, positions, threads)?;
    match ready.into_inner() {
        Some(dec) => dec,
        None => Err(DecodeError::Usage(
            "the connectivity was not decoded".into(),
        )),
    }
}

/// Sets the opened decoder, or an error if its worker stops without one, so that no
/// worker waits for it forever.
struct SetOnDrop<'r, 'a>(&'r OnceLock<Result<Decoder<'a>, DecodeError>>);

impl Drop for SetOnDrop<'_, '_> {
    fn drop(&mut self) {
        let _ = self.0.set(Err(DecodeError::Usage(
            "the connectivity was not decoded".into(),
        )));
    }
}

/// The workers of [`decode_segments`] and [`decode_with_early_start`]: `ready` holds the
/// decoder every segment starts from, or (with `early`) is set by worker 0 once it has
/// opened it.
fn run_segments<'a>(
    ready: &OnceLock<Result<Decoder<'a>, DecodeError>>,
    early: Option<(&Decoder<'a>, Opener<'a>)>,
    offsets: &[u64],
    positions: &mut [f32],
    threads: usize,
) -> Result<(), DecodeError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let (head, open) = match early {
        Some((head, open)) => (Some(head), Some(open)),
        None => (None, None),
    };
    let h = match (head, ready.get()) {
        (Some(d), _) | (None, Some(Ok(d))) => d.header().clone(),
        _ => return Err(DecodeError::Usage("no decoder".into())),
    };
    let (n, k) = (h.vertex_count as usize * 3, h.keyframe_interval as usize);
    let segments = h.segment_count() as usize;
    if offsets.len() != segments || k == 0 {
        return Err(DecodeError::Usage("segments went missing".into()));
    }
    // each segment's frames, taken by one worker
    let slots: Vec<Mutex<Option<&mut [f32]>>> = positions
        .chunks_mut(k * n)
        .map(|c| Mutex::new(Some(c)))
        .collect();
    let take = |i: usize| {
        slots[i]
            .lock()
            .map_err(|_| DecodeError::Usage("a segment's frames are lost".into()))?
            .take()
            .ok_or_else(|| DecodeError::Usage("a segment taken twice".into()))
    };
    // Segments left over after the rounds of one segment per worker (the third of three
    // on two threads) are decoded first, each by two workers pipelined: the entropy
    // stage runs ahead (the frames it holds take at most their output's memory), and
    // both workers go on to whole segments as their stage ends. At the end the workers
    // then finish whole segments together instead of one waiting on the last
    // segment's slower stage. (Not with an early start, whose setup unbalances the
    // rounds anyway.)
    let paired = match open {
        None if threads >= 2 && segments > threads => (segments % threads).min(threads / 2),
        _ => 0,
    };
    let whole = segments - paired;
    let pairs: Vec<_> = (0..paired)
        .map(|_| std::sync::mpsc::channel::<Handoff<'_>>())
        .collect();
    let (handoffs, pickups): (Vec<_>, Vec<_>) = pairs
        .into_iter()
        .map(|(tx, rx)| (Mutex::new(Some(tx)), Mutex::new(rx)))
        .unzip();
    // with an early start, segment 0 waits for worker 0
    let next = AtomicUsize::new(usize::from(open.is_some()));
    let opener = Mutex::new(open);
    let help = Help::new(segments);
    let ends: Vec<Result<Vec<(usize, usize)>, DecodeError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|w| {
                let (next, help, take, opener) = (&next, &help, &take, &opener);
                let (handoffs, pickups) = (&handoffs, &pickups);
                s.spawn(move || -> Result<Vec<(usize, usize)>, DecodeError> {
                    let mut done = Vec::new();
                    if let (Some(Ok(dec)), true) = (ready.get(), w < 2 * paired) {
                        let (p, i) = (w / 2, whole + w / 2);
                        if w % 2 == 1 {
                            // the entropy stage, handed to the pair's other worker
                            let handoff = handoffs[p].lock().ok().and_then(|mut h| h.take());
                            if let Some(handoff) = handoff {
                                let out = take(i)?;
                                produce_for(
                                    dec.at_segment(offsets, i, k),
                                    out,
                                    i + 1 == segments,
                                    handoff,
                                )?;
                            }
                        } else {
                            let result = match pickups[p].lock().map(|rx| rx.recv()) {
                                Ok(Ok(h)) => h.reconstruct(n),
                                _ => Err(DecodeError::Usage(
                                    "a segment's entropy stage did not start".into(),
                                )),
                            };
                            help.segment_done();
                            done.push((i, result?));
                        }
                    }
                    let open = match opener.lock() {
                        Ok(mut o) if w == 0 => o.take(),
                        _ => None,
                    };
                    if let Some(open) = open {
                        let guard = SetOnDrop(ready);
                        let _ = ready.set(open());
                        drop(guard);
                        let result = match ready.get() {
                            Some(Ok(dec)) => take(0).and_then(|out| {
                                decode_segment(
                                    dec.at_segment(offsets, 0, k),
                                    out,
                                    segments == 1,
                                    help,
                                )
                            }),
                            _ => Err(DecodeError::Usage("the connectivity did not decode".into())),
                        };
                        help.segment_done();
                        done.push((0, result?));
                    }
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= whole {
                            // no segment left: help the others until they are done
                            while let Some(job) = help.wait_for_job() {
                                job.run();
                            }
                            return Ok(done);
                        }
                        let last = i + 1 == segments;
                        let result = take(i).and_then(|out| match (ready.get(), head) {
                            (Some(Ok(dec)), _) => {
                                decode_segment(dec.at_segment(offsets, i, k), out, last, help)
                            }
                            (None, Some(head)) => decode_segment_early(
                                head.at_segment(offsets, i, k),
                                ready,
                                out,
                                last,
                                help,
                            ),
                            _ => Err(DecodeError::Usage("the connectivity did not decode".into())),
                        });
                        help.segment_done();
                        done.push((i, result?));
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

/// A segment whose entropy stage runs on one worker of a pair, handed to the other
/// for the reconstruction ([`run_segments`]).
struct Handoff<'o> {
    header: crate::Header,
    recon: Reconstruction,
    out: &'o mut [f32],
    rx: std::sync::mpsc::Receiver<Message>,
    back: std::sync::mpsc::Sender<Spent>,
}

impl Handoff<'_> {
    /// Reconstructs every frame of the segment as the entropy stage sends it; where the
    /// segment ended in the stream.
    fn reconstruct(self, n: usize) -> Result<usize, DecodeError> {
        let frames = self.out.len() / n.max(1);
        let (end, received) = consume(
            &self.header,
            self.recon,
            self.out.chunks_exact_mut(n),
            &self.rx,
            &self.back,
        )?;
        if received != frames {
            return Err(DecodeError::Usage("a segment ended early".into()));
        }
        Ok(end)
    }
}

/// The entropy stage of the segment `d` starts (into `out`, the stream's end after it
/// when `last`), its reconstruction sent through `to` to the pair's other worker; the
/// channel holds every frame of the segment, so that this worker runs ahead and goes
/// on to other segments as soon as its stage is done.
fn produce_for<'a, 'o>(
    mut d: Decoder<'a>,
    out: &'o mut [f32],
    last: bool,
    to: std::sync::mpsc::Sender<Handoff<'o>>,
) -> Result<(), DecodeError> {
    let frames = out.len() / d.frame_len().max(1);
    let (header, recon) = defer(&mut d)?;
    let (tx, rx) = std::sync::mpsc::sync_channel(frames + 1);
    let (back, back_rx) = std::sync::mpsc::channel();
    let handoff = Handoff {
        header,
        recon,
        out,
        rx,
        back,
    };
    if to.send(handoff).is_err() {
        return Err(DecodeError::Usage(
            "a segment's reconstruction did not start".into(),
        ));
    }
    produce(&mut d, Some((frames, last)), &tx, &back_rx);
    Ok(())
}

impl<'a> Decoder<'a> {
    /// A copy of this decoder at the start of segment `i` (key frame `i * k`).
    fn at_segment(&self, offsets: &[u64], i: usize, k: usize) -> Decoder<'a> {
        let mut d = self.clone();
        d.parser.restart_at(offsets[i] as usize, (i * k) as u32);
        d.pos = offsets[i] as usize;
        d
    }
}

/// A segment started before the stencil is there ([`decode_with_early_start`]): `d`, an
/// entropy-stage-only decoder at its key frame, decodes the frames' entropy stage until
/// `ready` holds the full decoder; then those frames are reconstructed, and the rest of
/// the segment is decoded by [`decode_segment`] with `d` made whole.
fn decode_segment_early<'a>(
    mut d: Decoder<'a>,
    ready: &OnceLock<Result<Decoder<'a>, DecodeError>>,
    out: &mut [f32],
    last: bool,
    help: &Help<'a>,
) -> Result<usize, DecodeError> {
    let n = d.frame_len();
    let frames = out.len() / n.max(1);
    let mut unused = vec![0.0f32; n];
    let mut held = Vec::new();
    while held.len() < frames && ready.get().is_none() {
        if !d.next_frame_into(&mut unused)? {
            return Err(DecodeError::Usage("a segment ended early".into()));
        }
        match d.parser.frames.as_mut().and_then(|f| f.pending_grid.take()) {
            Some((_, frame)) => held.push(frame),
            None => return Err(DecodeError::Usage("a frame went missing".into())),
        }
    }
    let stencil = match ready.wait() {
        Ok(full) => full
            .parser
            .frames
            .as_ref()
            .and_then(|f| f.grid.as_ref())
            .and_then(|g| g.stencil.clone()),
        Err(_) => None,
    };
    let (Some(stencil), Some(fd)) = (stencil, d.parser.frames.as_mut()) else {
        return Err(DecodeError::Usage("the connectivity did not decode".into()));
    };
    let header = fd.header.clone();
    let mut recon = SegmentState::new(usize::from(header.reference_window));
    let held_frames = held.len();
    for (frame, o) in held.into_iter().zip(out.chunks_exact_mut(n)) {
        crate::grid::reconstruct_frame(
            &stencil,
            &mut recon,
            frame,
            (header.origin, header.step),
            o,
        )?;
    }
    // both stages in one pass from here on
    let Some(g) = fd.grid.as_mut() else {
        return Err(DecodeError::Usage("not a grid stream".into()));
    };
    if held_frames > 0 && !g.segment.put_kept(recon) {
        return Err(DecodeError::Usage("a segment's stages disagree".into()));
    }
    g.stencil = Some(stencil);
    fd.defer_reconstruction = false;
    decode_segment(d, &mut out[held_frames * n..], last, help)
}

/// Frames a segment must have left for a helper to take over its entropy stage.
const HELP_MIN_FRAMES: usize = 4;

/// Decodes one segment, `d` at its key frame, into `out` (and the stream's end after
/// it when `last`); returns where `d` ended. Between frames, when a worker is idle, it
/// hands the entropy stage of the frames left to that worker.
fn decode_segment<'a>(
    mut d: Decoder<'a>,
    out: &mut [f32],
    last: bool,
    help: &Help<'a>,
) -> Result<usize, DecodeError> {
    let n = d.frame_len();
    let frames = out.len() / n.max(1);
    let mut chunks = out.chunks_exact_mut(n).enumerate();
    while let Some((f, frame)) = chunks.next() {
        if frames - f >= HELP_MIN_FRAMES && d.parser.frames.is_some() && help.reserve() {
            // the decoder parses on in the helper; this worker keeps what reconstruction
            // needs and reconstructs what it sends
            let (header, recon) = defer(&mut d)?;
            let parser = d;
            let (tx, rx) = std::sync::mpsc::sync_channel(PIPELINE_DEPTH);
            let (back_tx, back_rx) = std::sync::mpsc::channel();
            help.offer(Job {
                parser,
                frames: Some((frames - f, last)),
                tx,
                back: back_rx,
            });
            let rest = std::iter::once(frame).chain(chunks.map(|(_, c)| c));
            let left = frames - f;
            let (end, received) = consume(&header, recon, rest, &rx, &back_tx)?;
            if received != left {
                return Err(DecodeError::Usage("a segment ended early".into()));
            }
            return Ok(end);
        }
        if !d.next_frame_into(frame)? {
            return Err(DecodeError::Usage("a segment ended early".into()));
        }
    }
    if last {
        // the last segment reads the stream's end too
        let mut tail = vec![0.0f32; n];
        if d.next_frame_into(&mut tail)? {
            return Err(DecodeError::Usage(
                "more frames than the header says".into(),
            ));
        }
    }
    Ok(d.pos)
}

/// The entropy stage of frames left in a segment (or to the stream's end), offered by
/// a segment's worker to an idle one.
struct Job<'a> {
    parser: Decoder<'a>,
    /// Frames to parse and whether the stream's end follows them; `None`: to the end.
    frames: Option<(usize, bool)>,
    tx: std::sync::mpsc::SyncSender<Message>,
    back: std::sync::mpsc::Receiver<Spent>,
}

impl Job<'_> {
    fn run(mut self) {
        produce(&mut self.parser, self.frames, &self.tx, &self.back);
    }
}

/// Idle workers and the jobs offered to them.
struct Help<'a> {
    state: std::sync::Mutex<HelpState<'a>>,
    wake: std::sync::Condvar,
}

struct HelpState<'a> {
    /// Idle workers not yet promised to a job.
    idle: usize,
    jobs: Vec<Job<'a>>,
    /// Segments not yet decoded (jobs can come only from these).
    segments_left: usize,
}

impl<'a> Help<'a> {
    fn new(segments: usize) -> Self {
        Help {
            state: std::sync::Mutex::new(HelpState {
                idle: 0,
                jobs: Vec::new(),
                segments_left: segments,
            }),
            wake: std::sync::Condvar::new(),
        }
    }

    /// Promises an idle worker to the caller's job, if one is idle.
    fn reserve(&self) -> bool {
        match self.state.lock() {
            Ok(mut s) if s.idle > 0 => {
                s.idle -= 1;
                true
            }
            _ => false,
        }
    }

    /// Gives a reserved worker its job.
    fn offer(&self, job: Job<'a>) {
        if let Ok(mut s) = self.state.lock() {
            s.jobs.push(job);
        }
        self.wake.notify_all();
    }

    fn segment_done(&self) {
        if let Ok(mut s) = self.state.lock() {
            s.segments_left -= 1;
        }
        self.wake.notify_all();
    }

    /// An idle worker's next job, or `None` once every segment is decoded.
    fn wait_for_job(&self) -> Option<Job<'a>> {
        let mut s = self.state.lock().ok()?;
        s.idle += 1;
        loop {
            if let Some(job) = s.jobs.pop() {
                return Some(job);
            }
            if s.segments_left == 0 {
                return None;
            }
            s = self.wake.wait(s).ok()?;
        }
    }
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

/// What the parsing side sends: a frame (or the error it met), or, done, where it
/// ended in the stream.
enum Message {
    Frame(Result<Deferred, DecodeError>),
    End(usize),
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

/// Sets `dec` to stop each frame after its entropy stage, and moves out what the
/// reconstruction needs (the parser no longer does: no frame is copied); the traversal
/// or stencil is shared.
fn defer(dec: &mut Decoder<'_>) -> Result<(crate::Header, Reconstruction), DecodeError> {
    let Some(fd) = dec.parser.frames.as_mut() else {
        return Err(DecodeError::Usage("no frames to decode".into()));
    };
    fd.defer_reconstruction = true;
    let header = fd.header.clone();
    let recon = match (&fd.grid, &fd.traversal) {
        (Some(_), _) => {
            // the segment's kept frames so far; the parser keeps only its counts
            let Some(g) = fd.grid.as_mut() else {
                return Err(DecodeError::Usage("not a grid stream".into()));
            };
            let Some(stencil) = &g.stencil else {
                return Err(DecodeError::Usage("no stencil yet".into()));
            };
            Reconstruction::Grid(Arc::clone(stencil), g.segment.take_kept())
        }
        (None, Some(t)) => {
            let state = std::mem::replace(&mut fd.state, FrameState::new(0));
            Reconstruction::Predictive(Arc::clone(t), Box::new(state))
        }
        (None, None) => return Err(DecodeError::Usage("not a predictive stream".into())),
    };
    Ok((header, recon))
}

/// The parsing side: the entropy stage of `frames` frames (then the stream's end when
/// told so), or of every frame to the stream's end, each sent as it is done.
fn produce(
    dec: &mut Decoder<'_>,
    frames: Option<(usize, bool)>,
    tx: &std::sync::mpsc::SyncSender<Message>,
    back: &std::sync::mpsc::Receiver<Spent>,
) {
    // the parser writes nothing into this buffer while reconstruction is deferred
    let mut unused = vec![0.0f32; dec.frame_len()];
    let mut sent = 0usize;
    loop {
        if let (Ok(buf), Some(fd)) = (back.try_recv(), dec.parser.frames.as_mut()) {
            match buf {
                Spent::Predictive(b) => fd.residuals = b,
                Spent::Grid(b) => fd.grid_buffers.push(b),
            }
        }
        let at_limit = frames.is_some_and(|(count, _)| sent == count);
        if at_limit && !frames.is_some_and(|(_, last)| last) {
            let _ = tx.send(Message::End(dec.pos));
            return;
        }
        let item = match dec.next_frame_into(&mut unused) {
            Ok(true) if at_limit => Err(DecodeError::Usage(
                "more frames than the header says".into(),
            )),
            Ok(true) => {
                let fd = dec.parser.frames.as_mut();
                match fd.and_then(|f| {
                    f.pending
                        .take()
                        .map(Deferred::Predictive)
                        .or_else(|| f.pending_grid.take().map(|(key, g)| Deferred::Grid(key, g)))
                }) {
                    Some(frame) => Ok(frame),
                    None => Err(DecodeError::Usage("a frame went missing".into())),
                }
            }
            // the end chunk, and nothing after it
            Ok(false) => {
                let _ = tx.send(Message::End(dec.pos));
                return;
            }
            Err(e) => Err(e),
        };
        let failed = item.is_err();
        sent += 1;
        if tx.send(Message::Frame(item)).is_err() || failed {
            return;
        }
    }
}

/// The reconstructing side: each frame `rx` brings into the next of `out`; where the
/// parser ended, and how many frames came.
fn consume<'o>(
    header: &crate::Header,
    mut recon: Reconstruction,
    mut out: impl Iterator<Item = &'o mut [f32]>,
    rx: &std::sync::mpsc::Receiver<Message>,
    back: &std::sync::mpsc::Sender<Spent>,
) -> Result<(usize, usize), DecodeError> {
    let grid = (header.origin, header.step);
    let mut received = 0;
    loop {
        let frame = match rx.recv() {
            Ok(Message::Frame(Ok(frame))) => frame,
            Ok(Message::Frame(Err(e))) => return Err(e),
            Ok(Message::End(pos)) => return Ok((pos, received)),
            Err(_) => return Err(DecodeError::Usage("the decoding thread failed".into())),
        };
        let Some(out) = out.next() else {
            return Err(DecodeError::Usage(
                "more frames than the header says".into(),
            ));
        };
        let spent = match (frame, &mut recon) {
            (Deferred::Predictive(frame), Reconstruction::Predictive(t, state)) => {
                if frame.key && frame.frame > 0 {
                    **state = fresh_state(header, true);
                }
                frame
                    .reconstruct(header, t, state, out)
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
        let _ = back.send(spent?);
        received += 1;
    }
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
    let (header, recon) = defer(dec)?;
    std::thread::scope(|s| {
        let (tx, rx) = std::sync::mpsc::sync_channel(PIPELINE_DEPTH);
        // residual buffers go back to the parser once reconstructed
        let (back_tx, back_rx) = std::sync::mpsc::channel();
        let producer = s.spawn(move || produce(dec, None, &tx, &back_rx));
        let result = consume(&header, recon, positions.chunks_exact_mut(n), &rx, &back_tx);
        drop(rx);
        if producer.join().is_err() {
            return Err(DecodeError::Usage("the decoding thread failed".into()));
        }
        result.map(|_| ())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{encode, Connectivity, DecodeOptions, EncodeOptions, KeyframeInterval, Sequence};

    /// A 6 x 6 grid of 23 frames, its z a moving sine.
    fn waves() -> (Sequence, usize) {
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
        (seq, frames.len())
    }

    /// The parallel path itself (not [`super::super::decode`], which falls back to front
    /// to back on any error): it succeeds on streams with and without the seek index,
    /// in both profiles, with idle threads helping and a leftover segment pipelined
    /// first (5 segments on 2 and 3 threads) or not, and gives the front-to-back frames
    /// bit for bit.
    #[test]
    fn segments_decode_on_threads_with_and_without_the_index() {
        let (seq, frame_count) = waves();
        for (index, fast) in [(true, false), (false, false), (true, true), (false, true)] {
            let options = EncodeOptions {
                keyframe_interval: KeyframeInterval::Frames(5),
                index,
                ..if fast {
                    EncodeOptions::fast()
                } else {
                    EncodeOptions::default()
                }
            };
            let bytes = encode(&seq, &options).unwrap();
            let dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
            assert_eq!(dec.index().is_some(), index);
            let len = dec.frame_len() * frame_count;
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

    /// The early start of a grid stream: the segments' entropy stage begins before the
    /// connectivity is decoded, with a setup slower than the segments (every frame held,
    /// then reconstructed) or immediate; the frames are front to back's bit for bit,
    /// and a setup that fails fails the whole decode.
    #[test]
    fn grid_segments_start_before_the_connectivity() {
        let (seq, frame_count) = waves();
        let options = EncodeOptions {
            keyframe_interval: KeyframeInterval::Frames(5),
            ..EncodeOptions::fast()
        };
        let bytes = encode(&seq, &options).unwrap();
        let opts = DecodeOptions::default();
        let dec = Decoder::new(&bytes, &opts).unwrap();
        let len = dec.frame_len() * frame_count;
        let mut front = vec![0.0f32; len];
        sequential(&mut dec.clone(), &mut front).unwrap();
        for (threads, delay) in [(2, 0), (2, 30), (3, 30), (5, 0), (5, 30)] {
            let head = Decoder::open_entropy_only(&bytes, &opts).unwrap().unwrap();
            let bytes = &bytes;
            let open: Opener<'_> = Box::new(move || {
                std::thread::sleep(std::time::Duration::from_millis(delay));
                Decoder::new(bytes, &opts)
            });
            let mut threaded = vec![f32::NAN; len];
            let opened = decode_with_early_start(head, open, &mut threaded, threads).unwrap();
            assert_eq!(opened.connectivity(), dec.connectivity());
            assert!(
                front
                    .iter()
                    .zip(&threaded)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{threads} threads, setup {delay} ms"
            );
        }
        let head = Decoder::open_entropy_only(&bytes, &opts).unwrap().unwrap();
        let open: Opener<'_> = Box::new(|| Err(DecodeError::Usage("no faces".into())));
        let mut threaded = vec![0.0f32; len];
        assert!(decode_with_early_start(head, open, &mut threaded, 2).is_err());
        // the predictive coding does not start early
        let predictive = encode(&seq, &EncodeOptions::default()).unwrap();
        assert!(Decoder::open_entropy_only(&predictive, &opts)
            .unwrap()
            .is_none());
    }
}
