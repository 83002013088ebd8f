//! [`super::decode`]'s paths: front to back on one thread, the segments on several
//! threads as [`super::schedule`] plans them, or one segment's entropy stage and
//! reconstruction pipelined on two.

use super::frames::{fresh_state, DecodedResiduals};
use super::schedule::{self, Piece};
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

/// [`decode`]'s parallel path: `threads` workers decode the segments as planned
/// ([`super::schedule::plan`]), each segment by a copy of `dec` that starts at its key
/// frame, at most one segment split between two workers (the first frames decoded
/// first by one, then parked; the rest resumed by another). A worker whose plan is done
/// resumes a parked segment, or helps one still being decoded: it takes over that
/// segment's entropy stage for the frames left (a copy of the decoder as it stands),
/// and the segment's worker goes on with the reconstruction alone, the two pipelined.
/// Each segment must end where the next begins (and the last with the stream's end),
/// so that together they read exactly what front-to-back decoding reads.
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
/// time on the shared sequences) and then goes on with its plan, while each other
/// worker starts the first segment of its plan at once and runs the frames' entropy
/// stage alone, from `head` ([`Decoder::open_entropy_only`]: the entropy stage needs
/// only the vertex count), until the stencil is there. It then reconstructs the frames
/// it holds and goes on decoding both stages in one pass. The frames are the same bits
/// as front to back; held frames take at most the memory of their output. Returns
/// `open`'s decoder.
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
fn run_segments<'a: 'p, 'p>(
    ready: &OnceLock<Result<Decoder<'a>, DecodeError>>,
    early: Option<(&Decoder<'a>, Opener<'a>)>,
    offsets: &[u64],
    positions: &'p mut [f32],
    threads: usize,
) -> Result<(), DecodeError> {
    use std::sync::Mutex;
    let (head, open) = match early {
        Some((head, open)) => (Some(head), Some(open)),
        None => (None, None),
    };
    let (h, data) = match (head, ready.get()) {
        (Some(d), _) | (None, Some(Ok(d))) => (d.header().clone(), d.data),
        _ => return Err(DecodeError::Usage("no decoder".into())),
    };
    let (n, k) = (h.vertex_count as usize * 3, h.keyframe_interval as usize);
    let segments = h.segment_count() as usize;
    if offsets.len() != segments || k == 0 {
        return Err(DecodeError::Usage("segments went missing".into()));
    }
    let total_frames = positions.len() / n.max(1);
    // each segment's frames, taken by one worker
    let slots: Vec<Mutex<Option<&'p mut [f32]>>> = positions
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
    // Who decodes what: each segment's cost estimated from its frames and shared out so
    // that the workers finish together (`schedule::plan`), at most one segment split
    // between two workers (its first frames decoded first by one, parked, and the rest
    // resumed last by the other). Every worker decodes both stages of a frame in one
    // pass, as one thread does; where the estimate is off, the first to finish help.
    let frames: Vec<usize> = (0..segments)
        .map(|i| total_frames.saturating_sub(i * k).min(k))
        .collect();
    let costs = schedule::frame_costs(
        data,
        offsets,
        &frames,
        h.coding == crate::format::header::Coding::Predictive,
        h.reference_window,
    );
    // (with an early start worker 0 first opens the decoder; the plan leaves that out:
    // meanwhile the others run their first frames' entropy stage, frames which then
    // cost them about a quarter more, their two stages run apart, so the setup takes
    // worker 0 about twice what it costs each of the others, and helping evens it out;
    // counting it on worker 0 alone gave the others a prefix they must wait on)
    let plans = schedule::plan(&costs, threads);
    let opener = Mutex::new(open);
    let help = Help::new(segments);
    let ends: Vec<Result<Vec<(usize, usize)>, DecodeError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|w| {
                let (help, take, opener) = (&help, &take, &opener);
                let plan = plans.get(w).cloned().unwrap_or_default();
                s.spawn(move || -> Result<Vec<(usize, usize)>, DecodeError> {
                    let mut done = Vec::new();
                    let mut finish = |i: usize, outcome: Result<Outcome<'p>, DecodeError>| {
                        match outcome {
                            Ok(Outcome::Parked(job)) => {
                                help.offer(*job);
                                Ok(())
                            }
                            Ok(Outcome::Ended(end)) => {
                                help.segment_done();
                                done.push((i, end));
                                Ok(())
                            }
                            Err(e) => {
                                // (the others stop too: this worker's plan is left undone)
                                help.fail();
                                Err(e)
                            }
                        }
                    };
                    let open = match opener.lock() {
                        Ok(mut o) if w == 0 => o.take(),
                        _ => None,
                    };
                    if let Some(open) = open {
                        let guard = SetOnDrop(ready);
                        let _ = ready.set(open());
                        drop(guard);
                    }
                    for piece in plan {
                        if help.failed() {
                            return Ok(done);
                        }
                        let (i, park_at) = match piece {
                            Piece::Whole(i) => (i, None),
                            Piece::Prefix(i, f) => (i, Some(f)),
                        };
                        let last = i + 1 == segments;
                        let outcome = take(i).and_then(|out| match (ready.get(), head) {
                            (Some(Ok(dec)), _) => decode_segment(
                                dec.at_segment(offsets, i, k),
                                (i, out, last),
                                help,
                                park_at,
                            ),
                            (None, Some(head)) => decode_segment_early(
                                head.at_segment(offsets, i, k),
                                ready,
                                (i, out, last),
                                help,
                                park_at,
                            ),
                            _ => Err(DecodeError::Usage("the connectivity did not decode".into())),
                        });
                        finish(i, outcome)?;
                    }
                    // the plan done: resume a parked segment, or help the others, until
                    // every segment is decoded
                    while let Some(job) = help.wait_for_job() {
                        match job {
                            Job::Entropy(job) => job.run(),
                            Job::Resume(d, (i, out, last)) => {
                                finish(i, decode_segment(d, (i, out, last), help, None))?
                            }
                        }
                    }
                    Ok(done)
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

/// A segment's frames and where they go: its index, its output, and whether the
/// stream's end follows it.
type SegmentOut<'o> = (usize, &'o mut [f32], bool);

/// How a call of [`decode_segment`] ended: the segment decoded to its end (where it
/// ended in the stream), or parked to be resumed by another worker.
enum Outcome<'a> {
    Ended(usize),
    Parked(Box<Job<'a>>),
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
/// the segment is decoded by [`decode_segment`] with `d` made whole (and parked as
/// `park_at` says).
fn decode_segment_early<'a: 'o, 'o>(
    mut d: Decoder<'a>,
    ready: &OnceLock<Result<Decoder<'a>, DecodeError>>,
    (i, out, last): SegmentOut<'o>,
    help: &Help<'o>,
    park_at: Option<usize>,
) -> Result<Outcome<'o>, DecodeError> {
    let n = d.frame_len();
    let frames = out.len() / n.max(1);
    let mut unused = vec![0.0f32; n];
    let mut held = Vec::new();
    // (a prefix to park holds no more than its frames)
    let hold = park_at.map_or(frames, |at| at.min(frames));
    while held.len() < hold && ready.get().is_none() {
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
    let rest = out.split_at_mut(held_frames * n).1;
    let park_at = park_at.map(|at| at.saturating_sub(held_frames));
    decode_segment(d, (i, rest, last), help, park_at)
}

/// Frames a segment must have left for a helper to take over its entropy stage.
const HELP_MIN_FRAMES: usize = 4;

/// Decodes one segment, `d` at its key frame or where it was parked, into `out` (and
/// the stream's end after it when `last`); returns where `d` ended. Between frames,
/// when a worker is idle, it hands the entropy stage of the frames left to that worker.
/// With `park_at`, it parks the frames left once it has decoded that many (at least
/// one, and one left): a split segment's prefix ([`Piece::Prefix`]).
fn decode_segment<'a>(
    mut d: Decoder<'a>,
    (i, out, last): SegmentOut<'a>,
    help: &Help<'a>,
    park_at: Option<usize>,
) -> Result<Outcome<'a>, DecodeError> {
    let n = d.frame_len();
    let frames = out.len() / n.max(1);
    for f in 0..frames {
        if f > 0 && park_at.is_some_and(|at| f >= at) {
            let rest = out.split_at_mut(f * n).1;
            return Ok(Outcome::Parked(Box::new(Job::Resume(d, (i, rest, last)))));
        }
        if frames - f >= HELP_MIN_FRAMES && d.parser.frames.is_some() && help.reserve() {
            // the decoder parses on in the helper; this worker keeps what reconstruction
            // needs and reconstructs what it sends
            let (header, recon) = match defer(&mut d) {
                Ok(stages) => stages,
                Err(e) => {
                    help.unreserve();
                    return Err(e);
                }
            };
            let parser = d;
            let (tx, rx) = std::sync::mpsc::sync_channel(PIPELINE_DEPTH);
            let (back_tx, back_rx) = std::sync::mpsc::channel();
            help.offer(Job::Entropy(EntropyJob {
                parser,
                frames: Some((frames - f, last)),
                tx,
                back: back_rx,
            }));
            let rest = out[f * n..].chunks_exact_mut(n);
            let (end, received) = consume(&header, recon, rest, &rx, &back_tx)?;
            if received != frames - f {
                return Err(DecodeError::Usage("a segment ended early".into()));
            }
            return Ok(Outcome::Ended(end));
        }
        if !d.next_frame_into(&mut out[f * n..(f + 1) * n])? {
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
    Ok(Outcome::Ended(d.pos))
}

/// Work an idle worker takes.
enum Job<'a> {
    /// The entropy stage of frames left in a segment, offered by its worker.
    Entropy(EntropyJob<'a>),
    /// A parked segment's frames left, its decoder where it stopped.
    Resume(Decoder<'a>, SegmentOut<'a>),
}

/// The entropy stage of frames left in a segment (or to the stream's end), offered by
/// a segment's worker to an idle one.
struct EntropyJob<'a> {
    parser: Decoder<'a>,
    /// Frames to parse and whether the stream's end follows them; `None`: to the end.
    frames: Option<(usize, bool)>,
    tx: std::sync::mpsc::SyncSender<Message>,
    back: std::sync::mpsc::Receiver<Spent>,
}

impl EntropyJob<'_> {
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
    /// Workers promised to an entropy job not yet offered: none may leave while one
    /// is, or the job's segment would wait for it forever.
    promised: usize,
    /// Entropy jobs, each for a promised worker.
    jobs: Vec<EntropyJob<'a>>,
    /// Parked segments, for any idle worker.
    parked: Vec<Job<'a>>,
    /// Segments not yet decoded (jobs can come only from these).
    segments_left: usize,
    /// A worker met an error: the others stop.
    failed: bool,
}

impl<'a> Help<'a> {
    fn new(segments: usize) -> Self {
        Help {
            state: std::sync::Mutex::new(HelpState {
                idle: 0,
                promised: 0,
                jobs: Vec::new(),
                parked: Vec::new(),
                segments_left: segments,
                failed: false,
            }),
            wake: std::sync::Condvar::new(),
        }
    }

    /// Promises an idle worker to the caller's job, if one is idle.
    fn reserve(&self) -> bool {
        match self.state.lock() {
            Ok(mut s) if s.idle > 0 && !s.failed => {
                s.idle -= 1;
                s.promised += 1;
                true
            }
            _ => false,
        }
    }

    /// Gives a reserved worker its job, or queues a parked segment for any.
    fn offer(&self, job: Job<'a>) {
        if let Ok(mut s) = self.state.lock() {
            match job {
                Job::Entropy(job) => {
                    s.promised = s.promised.saturating_sub(1);
                    s.jobs.push(job);
                }
                parked => s.parked.push(parked),
            }
        }
        self.wake.notify_all();
    }

    /// Takes back a promise whose job will not come.
    fn unreserve(&self) {
        if let Ok(mut s) = self.state.lock() {
            s.promised = s.promised.saturating_sub(1);
            s.idle += 1;
        }
        self.wake.notify_all();
    }

    /// Stops every worker at its next segment: one met an error, which the decode
    /// returns (after decoding front to back for the error one thread meets).
    fn fail(&self) {
        if let Ok(mut s) = self.state.lock() {
            s.failed = true;
        }
        self.wake.notify_all();
    }

    fn failed(&self) -> bool {
        self.state.lock().map_or(true, |s| s.failed)
    }

    fn segment_done(&self) {
        if let Ok(mut s) = self.state.lock() {
            s.segments_left -= 1;
        }
        self.wake.notify_all();
    }

    /// An idle worker's next job, or `None` once every segment is decoded: its promised
    /// entropy job, else a parked segment (when it is not promised: some idle worker is
    /// not).
    fn wait_for_job(&self) -> Option<Job<'a>> {
        let mut s = self.state.lock().ok()?;
        s.idle += 1;
        loop {
            if let Some(job) = s.jobs.pop() {
                return Some(Job::Entropy(job));
            }
            if s.idle > 0 {
                if let Some(job) = s.parked.pop() {
                    s.idle -= 1;
                    return Some(job);
                }
            }
            if (s.segments_left == 0 || s.failed) && s.promised == 0 {
                // (no longer idle: no job may be promised to it)
                s.idle = s.idle.saturating_sub(1);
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

    /// `seq` in segments of 5 frames, in the fast profile or the default, with or
    /// without the seek index.
    fn segments_of_five(seq: &Sequence, fast: bool, index: bool) -> Vec<u8> {
        let profile = if fast {
            EncodeOptions::fast()
        } else {
            EncodeOptions::default()
        };
        let options = EncodeOptions {
            keyframe_interval: KeyframeInterval::Frames(5),
            index,
            ..profile
        };
        encode(seq, &options).unwrap()
    }

    /// The parallel path itself (not [`super::super::decode`], which falls back to front
    /// to back on any error): it succeeds on streams with and without the seek index,
    /// in both profiles, with idle threads helping and a segment split between two
    /// workers (5 segments on 2 and 3 threads) or not, and gives the front-to-back
    /// frames bit for bit.
    #[test]
    fn segments_decode_on_threads_with_and_without_the_index() {
        let (seq, frame_count) = waves();
        for (index, fast) in [(true, false), (false, false), (true, true), (false, true)] {
            let bytes = segments_of_five(&seq, fast, index);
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

    /// A segment parked after its first frame and resumed on another thread decodes the
    /// front-to-back frames bit for bit and ends where the next segment starts, in both
    /// profiles: what a segment split between two workers does.
    #[test]
    fn a_parked_segment_resumes_on_another_thread() {
        let (seq, frame_count) = waves();
        for fast in [false, true] {
            let bytes = segments_of_five(&seq, fast, true);
            let dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
            let n = dec.frame_len();
            let mut front = vec![0.0f32; n * frame_count];
            sequential(&mut dec.clone(), &mut front).unwrap();
            let offsets = dec.segment_offsets().unwrap();
            // segment 1, frames 5 to 9, parked as soon as one frame is decoded
            let mut out = vec![f32::NAN; n * 5];
            let help = Help::new(1);
            let first = decode_segment(
                dec.at_segment(offsets, 1, 5),
                (1, &mut out, false),
                &help,
                Some(1),
            );
            let Ok(Outcome::Parked(job)) = first else {
                panic!("segment 1 was not parked");
            };
            let Job::Resume(d, rest) = *job else {
                panic!("segment 1 was not parked to be resumed");
            };
            assert_eq!((rest.0, rest.1.len(), rest.2), (1, n * 4, false));
            let resumed = std::thread::scope(|s| {
                s.spawn(|| decode_segment(d, rest, &help, None))
                    .join()
                    .unwrap()
            });
            let Ok(Outcome::Ended(end)) = resumed else {
                panic!("segment 1 did not end");
            };
            assert_eq!(end as u64, offsets[2], "fast {fast}");
            assert!(
                front[5 * n..10 * n]
                    .iter()
                    .zip(&out)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "fast {fast}"
            );
        }
    }

    /// The early start of a grid stream: the segments' entropy stage begins before the
    /// connectivity is decoded, with a setup slower than the segments (every frame held,
    /// then reconstructed) or immediate; the frames are front to back's bit for bit,
    /// and a setup that fails fails the whole decode.
    #[test]
    fn grid_segments_start_before_the_connectivity() {
        let (seq, frame_count) = waves();
        let bytes = segments_of_five(&seq, true, true);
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
