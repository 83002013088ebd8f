//! The grid coding (`HEAD` `coding = 2`, format 1.1, spec `spec/grid.md`): the fast
//! profile's decode-first frames.
//!
//! Positions are integers in sixteenths of a step (`origin + q * step / 16`), coded
//! closed loop: each residual is a whole number of steps (the nearest, every coordinate
//! within `step / 2`, or the encoder's rate-distortion choice, within one step), and
//! reconstruction is integer arithmetic, the same on every platform.
//! In the order of the traversal (spec `spec/README.md` section 5) each vertex is
//! predicted from its coded neighbours:
//! in a temporal frame, its position in a reference frame plus its neighbours' mean
//! motion since then ([`predict_temporal`]); in a spatial frame, its neighbours' mean.
//! The residuals' tokens go through three interleaved rANS lanes with one static table
//! per axis and frame ([`tables`], [`lanes`]), derived from the previous frame's token
//! counts or sent in the frame.

pub mod lanes;
pub mod tables;

use std::collections::VecDeque;

use crate::error::DecodeError;
use crate::format::bytes::{ByteReader, ByteWriter};
use crate::traversal::Traversal;
use lanes::{BitReader, BitWriter, LaneCounts, LaneStates, LaneTables, Lanes};
use tables::{tokenise, Counts, Table, TOKENS};

/// Positions are kept in units of `step / 2^FRACTION_BITS` (spec 2): predictions keep
/// a sixteenth of a step, residuals are whole steps.
pub const FRACTION_BITS: u32 = 4;

/// The largest grid positions the grid coding allows: `2^26` steps from the origin,
/// so that positions in sixteenths fit an `i32` with room to spare.
pub const MAX_STEPS: f64 = (1u64 << 26) as f64;

/// Mode byte bits 0-1, the predictor: spatial.
const MODE_SPATIAL: u8 = 0;
/// Temporal: from the frame `distance` back (a varint follows).
const MODE_TEMPORAL: u8 = 1;
/// Second order: from the extrapolation of the previous two frames.
const MODE_SECOND_ORDER: u8 = 2;
/// Mode byte bit 2: the frame sends its three tables.
const MODE_TABLES: u8 = 4;

/// A grid position (x y z), in sixteenths of a step.
pub type P = [i32; 3];

/// Each coding position's coded neighbours (as coding positions) and `65536 / k`.
#[derive(Clone, Debug)]
pub struct Stencil {
    /// The vertex of each coding position.
    pub order: Vec<u32>,
    starts: Vec<u32>,
    neighbours: Vec<u32>,
    /// `round(65536 / k)` for `k` coded neighbours, 0 for none (spec 1.3).
    inverse: Vec<u32>,
    /// The decoder's layout of the same, one stream read front to back: per position
    /// `inverse | 1 << 31` when the position coded just before it is one of its coded
    /// neighbours (`inverse` alone otherwise), the number of its other coded
    /// neighbours, then those. The frame loop keeps the previous position in a
    /// register instead of reading it back from memory, which breaks its chain
    /// through a store and a load.
    code: Vec<u32>,
}

impl Stencil {
    pub fn new(t: &Traversal) -> Stencil {
        let order = t.order().to_vec();
        let mut position = vec![0u32; order.len()];
        for (i, &v) in order.iter().enumerate() {
            position[v as usize] = i as u32;
        }
        let mut starts = Vec::with_capacity(order.len() + 1);
        starts.push(0);
        let mut neighbours = Vec::new();
        let mut inverse = Vec::with_capacity(order.len());
        let mut code = Vec::with_capacity(order.len() * 5);
        for i in 0..order.len() {
            let coded = t.coded_neighbours(i);
            let from = neighbours.len();
            neighbours.extend(coded.iter().map(|&n| position[n as usize]));
            starts.push(neighbours.len() as u32);
            let k = coded.len() as u32;
            let inv = (65536 + k / 2).checked_div(k).unwrap_or(0);
            inverse.push(inv);
            let previous = i.checked_sub(1).map(|p| p as u32);
            let head = code.len();
            code.extend([inv, 0]);
            for &n in &neighbours[from..] {
                if Some(n) == previous && code[head] == inv {
                    code[head] = inv | 1 << 31;
                } else {
                    code.push(n);
                }
            }
            code[head + 1] = (code.len() - head - 2) as u32;
        }
        Stencil {
            order,
            starts,
            neighbours,
            inverse,
            code,
        }
    }

    pub fn len(&self) -> usize {
        self.order.len()
    }

    #[inline(always)]
    fn of(&self, i: usize) -> (&[u32], i64) {
        let ns = &self.neighbours[self.starts[i] as usize..self.starts[i + 1] as usize];
        (ns, i64::from(self.inverse[i]))
    }

    /// `i`'s coded neighbours' sum of `v` (wrapping), and `65536 / k`.
    #[inline(always)]
    fn sum(&self, i: usize, v: &[P]) -> (P, i64) {
        let (ns, inv) = self.of(i);
        let mut d = [0i32; 3];
        for &n in ns {
            // (every neighbour precedes `i`: `Stencil::new` builds them so)
            let m = v[n as usize];
            d[0] = d[0].wrapping_add(m[0]);
            d[1] = d[1].wrapping_add(m[1]);
            d[2] = d[2].wrapping_add(m[2]);
        }
        (d, inv)
    }
}

/// `(d * inverse + 2^15) >> 16`: the mean of `k` values summing to `d` (spec 2.1).
#[inline(always)]
fn mean(d: i32, inverse: i64) -> i32 {
    ((i64::from(d) * inverse + (1 << 15)) >> 16) as i32
}

#[inline(always)]
fn zigzag(r: i32) -> u32 {
    ((r << 1) ^ (r >> 31)) as u32
}

#[inline(always)]
fn add(a: P, b: P) -> P {
    [
        a[0].wrapping_add(b[0]),
        a[1].wrapping_add(b[1]),
        a[2].wrapping_add(b[2]),
    ]
}

#[inline(always)]
fn sub(a: P, b: P) -> P {
    [
        a[0].wrapping_sub(b[0]),
        a[1].wrapping_sub(b[1]),
        a[2].wrapping_sub(b[2]),
    ]
}

/// The prediction of position `i` in a temporal frame (spec 3.2): its position in the
/// base frame plus the mean of its coded neighbours' `motion` (their position minus
/// their base position); without coded neighbours, plus the motion of the position
/// coded before it (none for the first).
#[inline(always)]
fn predict_temporal(s: &Stencil, i: usize, base: &[P], motion: &[P]) -> P {
    let (d, inv) = s.sum(i, motion);
    if inv == 0 {
        return if i == 0 {
            base[0]
        } else {
            add(base[i], motion[i - 1])
        };
    }
    add(base[i], [mean(d[0], inv), mean(d[1], inv), mean(d[2], inv)])
}

/// The prediction of position `i` in a spatial frame (spec 3.1): the mean of its coded
/// neighbours, or without any the position coded before it (0 for the first).
#[inline(always)]
fn predict_spatial(s: &Stencil, i: usize, cur: &[P]) -> P {
    let (d, inv) = s.sum(i, cur);
    if inv == 0 {
        return if i == 0 { [0; 3] } else { cur[i - 1] };
    }
    [mean(d[0], inv), mean(d[1], inv), mean(d[2], inv)]
}

/// What a segment's frames carry from one to the next, the same in encoder and
/// decoder: the kept frames (coding order, newest first) and the previous frame's
/// token counts.
#[derive(Clone, Debug)]
pub struct SegmentState {
    window: usize,
    /// Frames of the segment so far.
    frames: usize,
    kept: VecDeque<Vec<P>>,
    counts: Option<Box<Counts>>,
    spare: Vec<Vec<P>>,
    /// The motion of the frame being coded, and the second-order base: kept so that
    /// frames do not allocate.
    motion: Vec<P>,
    scratch: Vec<P>,
    /// The decoder's tables, rebuilt in place frame after frame.
    tables: Option<Box<LaneTables>>,
}

impl SegmentState {
    /// A segment's start: nothing kept; frames may predict from up to `window` back.
    pub fn new(window: usize) -> Self {
        SegmentState {
            window: window.max(1),
            frames: 0,
            kept: VecDeque::new(),
            counts: None,
            spare: Vec::new(),
            motion: Vec::new(),
            scratch: Vec::new(),
            tables: None,
        }
    }

    /// Frames a temporal frame may name (1 is the previous one): `min(g, W)`.
    pub fn references(&self) -> usize {
        self.frames.min(self.window)
    }

    fn reference(&self, distance: usize) -> &[P] {
        &self.kept[distance - 1]
    }

    /// A buffer of `len` positions (recycled; its contents are stale).
    fn buffer(&mut self, len: usize) -> Vec<P> {
        let mut b = self.spare.pop().unwrap_or_default();
        b.resize(len, [0; 3]);
        b
    }

    fn keep(&mut self, frame: Vec<P>, counts: Box<Counts>) {
        self.keep_frame(frame);
        self.counts = Some(counts);
    }

    /// Moves the kept frames (and the buffers that go with them) into a state of their
    /// own for a reconstruction that continues elsewhere; this one keeps the counts
    /// and the frame count, what the entropy stage needs.
    pub fn take_kept(&mut self) -> SegmentState {
        SegmentState {
            window: self.window,
            frames: self.frames,
            kept: std::mem::take(&mut self.kept),
            counts: None,
            spare: std::mem::take(&mut self.spare),
            motion: std::mem::take(&mut self.motion),
            scratch: std::mem::take(&mut self.scratch),
            tables: None,
        }
    }

    /// [`SegmentState::take_kept`] undone: `recon`, the reconstruction that went on
    /// elsewhere, hands its kept frames (and buffers) back to this state, which kept the
    /// entropy stage's counts; false (nothing moved) when the two are not at the same
    /// frame of the same segment.
    pub fn put_kept(&mut self, recon: SegmentState) -> bool {
        if recon.frames != self.frames || recon.window != self.window {
            return false;
        }
        self.kept = recon.kept;
        self.spare = recon.spare;
        self.motion = recon.motion;
        self.scratch = recon.scratch;
        true
    }

    /// The reconstruction's half of [`SegmentState::keep`].
    fn keep_frame(&mut self, frame: Vec<P>) {
        self.frames += 1;
        self.kept.push_front(frame);
        if self.kept.len() > self.window {
            if let Some(old) = self.kept.pop_back() {
                self.spare.push(old);
            }
        }
    }

    /// The base frame of `mode` (spec 3.2): the reference frame, or the previous two
    /// frames' extrapolation `2 r1 - r2` written to `scratch` (none for spatial).
    fn base<'a>(&'a self, mode: u8, distance: usize, scratch: &'a mut Vec<P>) -> &'a [P] {
        if mode == MODE_SPATIAL {
            &[]
        } else if mode == MODE_SECOND_ORDER {
            let (r1, r2) = (self.reference(1), self.reference(2));
            scratch.clear();
            scratch.extend(r1.iter().zip(r2).map(|(&a, &b)| sub(add(a, a), b)));
            scratch
        } else {
            self.reference(distance)
        }
    }

    /// The newest frame (coding order).
    #[cfg(test)]
    pub fn latest(&self) -> Option<&[P]> {
        self.kept.front().map(Vec::as_slice)
    }
}

/// The tables a frame derives from the previous frame's counts.
fn derived_tables(counts: &Counts) -> [Table; 3] {
    [
        Table::derived(&counts[0]),
        Table::derived(&counts[1]),
        Table::derived(&counts[2]),
    ]
}

fn fitted_tables(counts: &Counts) -> [Table; 3] {
    [
        Table::fitted(&counts[0]),
        Table::fitted(&counts[1]),
        Table::fitted(&counts[2]),
    ]
}

// ---------------------------------------------------------------------------------
// decoding

/// The output of grid positions (spec 2.3): `f32(origin + q * step / 16)` in binary64.
struct Output {
    origin: [f64; 3],
    scale: f64,
    /// Every `i32` grid position gives a finite `f32` on every axis, so that no
    /// coordinate needs checking.
    always_finite: bool,
}

impl Output {
    fn new(origin: [f32; 3], step: f64) -> Output {
        let origin = origin.map(f64::from);
        let scale = step / f64::from(1u32 << FRACTION_BITS);
        let at = |o: f64, q: i32| (o + f64::from(q) * scale) as f32;
        // (the output is monotonic in q: the extremes bound every coordinate)
        let always_finite = origin
            .iter()
            .all(|&o| at(o, i32::MIN).is_finite() && at(o, i32::MAX).is_finite());
        Output {
            origin,
            scale,
            always_finite,
        }
    }

    #[inline(always)]
    fn write(&self, q: P, x: &mut [f32; 3]) {
        for a in 0..3 {
            x[a] = (self.origin[a] + f64::from(q[a]) * self.scale) as f32;
        }
    }
}

/// The next position's entry in [`Stencil`]'s `code`: its packed inverse and its
/// coded neighbours other than the previous position.
#[inline(always)]
fn next_stencil<'c>(code: &mut &'c [u32]) -> Option<(u32, &'c [u32])> {
    let [packed, count, rest @ ..] = *code else {
        return None;
    };
    let (others, rest) = rest.split_at_checked(*count as usize)?;
    *code = rest;
    Some((*packed, others))
}

/// Spec 3.1 and 3.2 as one rule: the mean of the coded neighbours' `m` (positions or
/// motions in `coded`, the previous position's `previous` when it is one of them),
/// or without a mean (inverse 0: no neighbour, so the sum and its mean are 0) the
/// previous position's; selected without a branch.
#[inline(always)]
fn mean_or_previous(packed: u32, others: &[u32], coded: &[P], previous: P) -> P {
    let with = -((packed >> 31) as i32);
    let mut d = [previous[0] & with, previous[1] & with, previous[2] & with];
    for &j in others {
        d = add(d, coded[j as usize]);
    }
    let inverse = i64::from(packed & 0x7fff_ffff);
    let alone = -i32::from(inverse == 0);
    [
        mean(d[0], inverse).wrapping_add(previous[0] & alone),
        mean(d[1], inverse).wrapping_add(previous[1] & alone),
        mean(d[2], inverse).wrapping_add(previous[2] & alone),
    ]
}

/// The frame loop: for each position in coding order its residuals from the lanes, its
/// prediction (spec 3.1 with `TEMPORAL` false, 3.2 with `base` otherwise), its grid
/// position into `cur` (and its motion into `motion`), its output into `out`. Returns
/// whether every output coordinate is finite, `None` where the raw bits fail.
///
/// Both predictions are "the mean of the coded neighbours' `m`, or the previous
/// position's `m`", with `m` the position itself (spatial) or its motion (temporal),
/// so the previous position's `m` is carried in a register.
#[inline(always)]
fn reconstruct<const TEMPORAL: bool, const CHECK: bool>(
    s: &Stencil,
    (lanes, (st, counts), raw): (
        &Lanes<'_>,
        (&mut LaneStates, &mut LaneCounts),
        &mut BitReader<'_>,
    ),
    (base, cur, motion): (&[P], &mut [P], &mut [P]),
    output: &Output,
    out: &mut [[f32; 3]],
) -> Option<bool> {
    let n = s.len();
    let (cur, motion) = (
        &mut cur[..n],
        if TEMPORAL { &mut motion[..n] } else { motion },
    );
    let base = if TEMPORAL { &base[..n] } else { base };
    let mut previous = [0i32; 3];
    let mut states = *st;
    let mut code = &s.code[..];
    let mut finite = true;
    for i in 0..n {
        let (packed, others) = next_stencil(&mut code)?;
        let r = lanes.residuals(&mut states, counts, raw)?;
        let coded: &[P] = if TEMPORAL { motion } else { cur };
        let m = add(
            mean_or_previous(packed, others, coded, previous),
            r.map(|r| r << FRACTION_BITS),
        );
        previous = m;
        let q = if TEMPORAL {
            motion[i] = m;
            add(base[i], m)
        } else {
            m
        };
        cur[i] = q;
        let x = &mut out[s.order[i] as usize];
        output.write(q, x);
        if CHECK {
            finite &= x.iter().all(|c| c.is_finite());
        }
    }
    *st = states;
    Some(finite)
}

/// A grid frame's fields up to its raw bits (spec 4.1 to 4.3), checked, with its
/// tables set in `state`'s table block.
struct FrameHead<'p> {
    mode: u8,
    distance: usize,
    mode_at: usize,
    states: [u32; 3],
    words_at: usize,
    raw_at: usize,
    raw: BitReader<'p>,
    words: Vec<u16>,
    tables: Box<LaneTables>,
}

fn bad(what: String, offset: usize) -> DecodeError {
    DecodeError::Format { what, offset }
}

fn read_head<'p>(
    state: &mut SegmentState,
    payload: &'p [u8],
    offset: usize,
) -> Result<FrameHead<'p>, DecodeError> {
    let mut r = ByteReader::new(payload, offset, "a grid frame");
    let mode_at = r.offset();
    let mode_byte = r.u8()?;
    let mode = mode_byte & 3;
    if mode_byte & !(3 | MODE_TABLES) != 0 || mode == 3 {
        return Err(bad(
            format!("unknown grid frame mode 0x{mode_byte:02x}"),
            mode_at,
        ));
    }
    let kept = state.references();
    let distance = match mode {
        MODE_TEMPORAL => {
            let at = r.offset();
            let d = r.varint()?;
            if d == 0 || d > kept as u64 {
                return Err(bad(
                    format!(
                        "a grid frame predicts from {d} frames back; {kept} kept in this segment"
                    ),
                    at,
                ));
            }
            d as usize
        }
        MODE_SECOND_ORDER if kept < 2 => {
            return Err(bad(
                format!("a second-order grid frame needs two frames; {kept} kept in this segment"),
                mode_at,
            ))
        }
        // (it reads two frames back)
        MODE_SECOND_ORDER => 2,
        _ => 0,
    };
    let freq = if mode_byte & MODE_TABLES != 0 {
        [
            Table::read_freq(&mut r)?,
            Table::read_freq(&mut r)?,
            Table::read_freq(&mut r)?,
        ]
    } else {
        match &state.counts {
            Some(c) => [0, 1, 2].map(|a| Table::derived_freq(&c[a])),
            None => {
                return Err(bad(
                    "the first frame of a segment must send its tables".into(),
                    mode_at,
                ))
            }
        }
    };
    // (rebuilt in place: a frame allocates no table)
    let mut tables = state.tables.take().unwrap_or_else(LaneTables::new);
    for (a, f) in freq.iter().enumerate() {
        tables.set(a, f);
    }
    let states = [r.u32()?, r.u32()?, r.u32()?];
    let word_count = r.varint()?;
    let words_at = r.offset();
    if word_count > (r.remaining() / 2) as u64 {
        return Err(DecodeError::Truncated {
            what: "a grid frame's rANS words",
            offset: words_at,
        });
    }
    let words: Vec<u16> = r
        .take(word_count as usize * 2)?
        .chunks_exact(2)
        .map(|w| u16::from_le_bytes([w[0], w[1]]))
        .collect();
    let raw_at = r.offset();
    Ok(FrameHead {
        mode,
        distance,
        mode_at,
        states,
        words_at,
        raw_at,
        raw: BitReader::new(r.rest()),
        words,
        tables,
    })
}

fn raw_bits_error(offset: usize) -> DecodeError {
    bad(
        "a grid frame's raw bits end early or name a residual beyond 32 bits".into(),
        offset,
    )
}

fn beyond_f32(offset: usize) -> DecodeError {
    bad(
        "a grid frame decodes to a coordinate beyond the float32 range".into(),
        offset,
    )
}

fn token_counts(counts: &LaneCounts) -> Box<Counts> {
    let mut c: Box<Counts> = Box::new([[0; TOKENS]; 3]);
    for a in 0..3 {
        c[a].copy_from_slice(&counts[a][..TOKENS]);
    }
    c
}

fn check_len(n: usize, out: &[f32]) -> Result<(), DecodeError> {
    if out.len() != 3 * n {
        return Err(DecodeError::Usage(format!(
            "a grid frame of {n} vertices decodes into {} floats",
            out.len()
        )));
    }
    Ok(())
}

/// Decodes one grid frame payload into `out` (the frame in the input's vertex order):
/// `origin + q * step / 16` per coordinate, both stages in one loop. Returns how many
/// frames back it predicted from (0 for a spatial frame).
pub fn decode_frame(
    s: &Stencil,
    state: &mut SegmentState,
    payload: &[u8],
    offset: usize,
    (origin, step): ([f32; 3], f64),
    out: &mut [f32],
) -> Result<usize, DecodeError> {
    let n = s.len();
    check_len(n, out)?;
    let FrameHead {
        mode,
        distance,
        mode_at,
        states,
        words_at,
        raw_at,
        mut raw,
        words,
        tables,
    } = read_head(state, payload, offset)?;
    let mut cur = state.buffer(n);
    let mut scratch = std::mem::take(&mut state.scratch);
    let mut motion = std::mem::take(&mut state.motion);
    motion.resize(n, [0; 3]);
    let lanes = Lanes::new(&tables, &words);
    let mut lane_states = LaneStates::new(states);
    let mut counts = [[0u32; 256]; 3];
    let output = Output::new(origin, step);
    let (out, _) = out.as_chunks_mut::<3>();
    let decoded = {
        let base = state.base(mode, distance, &mut scratch);
        let lanes = (&lanes, (&mut lane_states, &mut counts), &mut raw);
        match (mode == MODE_SPATIAL, output.always_finite) {
            (true, true) => {
                reconstruct::<false, false>(s, lanes, (&[], &mut cur, &mut []), &output, out)
            }
            (true, false) => {
                reconstruct::<false, true>(s, lanes, (&[], &mut cur, &mut []), &output, out)
            }
            (false, true) => {
                reconstruct::<true, false>(s, lanes, (base, &mut cur, &mut motion), &output, out)
            }
            (false, false) => {
                reconstruct::<true, true>(s, lanes, (base, &mut cur, &mut motion), &output, out)
            }
        }
    };
    let finite = decoded.ok_or_else(|| raw_bits_error(raw_at))?;
    let (ends, used) = lane_states.end();
    lanes::check_end(ends, used, words.len(), words_at)?;
    raw.finish(raw_at)?;
    if !finite {
        return Err(beyond_f32(mode_at));
    }
    state.scratch = scratch;
    state.motion = motion;
    state.tables = Some(tables);
    state.keep(cur, token_counts(&counts));
    Ok(if mode == MODE_SPATIAL { 0 } else { distance })
}

/// A grid frame after its entropy stage ([`decode_entropy`]): what
/// [`reconstruct_frame`] needs.
#[derive(Clone, Debug)]
pub struct GridResiduals {
    mode: u8,
    distance: usize,
    mode_at: usize,
    /// Each position's residuals in sixteenths of a step, in coding order.
    residuals: Vec<P>,
}

/// The entropy stage of one grid frame: its fields, tokens and raw bits, checked, and
/// its token counts into `state` for the next frame's tables. `state` keeps no frame:
/// the reconstruction's own [`SegmentState`] does.
pub fn decode_entropy(
    n: usize,
    state: &mut SegmentState,
    payload: &[u8],
    offset: usize,
    mut residuals: Vec<P>,
) -> Result<GridResiduals, DecodeError> {
    let FrameHead {
        mode,
        distance,
        mode_at,
        states,
        words_at,
        raw_at,
        mut raw,
        words,
        tables,
    } = read_head(state, payload, offset)?;
    let lanes = Lanes::new(&tables, &words);
    let mut lane_states = LaneStates::new(states);
    let mut counts = [[0u32; 256]; 3];
    residuals.resize(n, [0; 3]);
    for r in residuals.iter_mut() {
        let Some(x) = lanes.residuals(&mut lane_states, &mut counts, &mut raw) else {
            return Err(raw_bits_error(raw_at));
        };
        *r = x.map(|x| x << FRACTION_BITS);
    }
    let (ends, used) = lane_states.end();
    lanes::check_end(ends, used, words.len(), words_at)?;
    raw.finish(raw_at)?;
    state.tables = Some(tables);
    state.frames += 1;
    state.counts = Some(token_counts(&counts));
    Ok(GridResiduals {
        mode,
        distance,
        mode_at,
        residuals,
    })
}

/// The reconstruction stage of a frame [`decode_entropy`] decoded, into `out` as
/// [`decode_frame`] writes it, with `state` the segment's kept frames. Returns the
/// residuals' buffer for reuse, and how many frames back the frame predicted from.
pub fn reconstruct_frame(
    s: &Stencil,
    state: &mut SegmentState,
    frame: GridResiduals,
    (origin, step): ([f32; 3], f64),
    out: &mut [f32],
) -> Result<(Vec<P>, usize), DecodeError> {
    let n = s.len();
    check_len(n, out)?;
    let GridResiduals {
        mode,
        distance,
        mode_at,
        residuals,
    } = frame;
    if residuals.len() != n || state.kept.len() < distance.min(state.window) {
        return Err(DecodeError::Usage(
            "a grid frame reconstructed out of order".into(),
        ));
    }
    // (the residuals become the frame's positions in place)
    let mut cur = residuals;
    let mut scratch = std::mem::take(&mut state.scratch);
    let mut motion = std::mem::take(&mut state.motion);
    motion.resize(n, [0; 3]);
    let output = Output::new(origin, step);
    let (out, _) = out.as_chunks_mut::<3>();
    let finite = {
        let base = state.base(mode, distance, &mut scratch);
        let output = (&output, out);
        match (mode == MODE_SPATIAL, output.0.always_finite) {
            (true, true) => predict_all::<false, false>(s, &[], &mut cur, &mut [], output),
            (true, false) => predict_all::<false, true>(s, &[], &mut cur, &mut [], output),
            (false, true) => predict_all::<true, false>(s, base, &mut cur, &mut motion, output),
            (false, false) => predict_all::<true, true>(s, base, &mut cur, &mut motion, output),
        }
    };
    if !finite {
        return Err(beyond_f32(mode_at));
    }
    state.scratch = scratch;
    state.motion = motion;
    state.keep_frame(cur);
    let spent = state.spare.pop().unwrap_or_default();
    Ok((spent, if mode == MODE_SPATIAL { 0 } else { distance }))
}

/// [`reconstruct`] without the entropy stage: `cur` holds each position's residual in
/// sixteenths and gets its grid position, `motion` its motion (temporal only), `out`
/// its output; whether every output coordinate is finite (checked only with `CHECK`).
fn predict_all<const TEMPORAL: bool, const CHECK: bool>(
    s: &Stencil,
    base: &[P],
    cur: &mut [P],
    motion: &mut [P],
    (output, out): (&Output, &mut [[f32; 3]]),
) -> bool {
    let n = s.len();
    let (cur, motion) = (
        &mut cur[..n],
        if TEMPORAL { &mut motion[..n] } else { motion },
    );
    let base = if TEMPORAL { &base[..n] } else { base };
    let mut previous = [0i32; 3];
    let mut code = &s.code[..];
    let mut finite = true;
    for i in 0..n {
        let Some((packed, others)) = next_stencil(&mut code) else {
            return false;
        };
        let coded: &[P] = if TEMPORAL { motion } else { cur };
        let m = add(mean_or_previous(packed, others, coded, previous), cur[i]);
        previous = m;
        let q = if TEMPORAL {
            motion[i] = m;
            add(base[i], m)
        } else {
            m
        };
        cur[i] = q;
        let x = &mut out[s.order[i] as usize];
        output.write(q, x);
        if CHECK {
            finite &= x.iter().all(|c| c.is_finite());
        }
    }
    finite
}

// ---------------------------------------------------------------------------------
// encoding

/// The rate-distortion choice of a frame's residuals (encoder only; spec section 4 is
/// unchanged): `lambda`, in squared steps per bit, and the bits of each token per axis
/// ([`Table::token_bits`]) of the tables the frame is expected to code with.
struct Rate {
    lambda: f64,
    bits: [[f64; TOKENS]; 3],
}

impl Rate {
    fn of(lambda: f64, tables: &[Table; 3]) -> Rate {
        Rate {
            lambda,
            bits: [0, 1, 2].map(|a| tables[a].token_bits()),
        }
    }

    /// Of `r`, the whole number of steps nearest `e` (the input less the prediction, in
    /// steps), and the one a step towards 0, the residual of axis `a` with the smaller
    /// `(e - r)^2 + lambda * bits(r)`, the other only while it stays within one step
    /// of `e` (as the default's `crate::quantise::rdo` chooses).
    #[inline]
    fn choose(&self, a: usize, e: f64, r: i32) -> i32 {
        if r == 0 {
            return r;
        }
        let toward = r - r.signum();
        let far = e - f64::from(toward);
        if far.abs() > 1.0 {
            return r;
        }
        let near = e - f64::from(r);
        let bits = |r: i32| self.bits[a][tokenise(zigzag(r)).0 as usize];
        if far * far + self.lambda * bits(toward) < near * near + self.lambda * bits(r) {
            toward
        } else {
            r
        }
    }
}

/// Codes the positions `x` (in steps, coding order) closed loop with the prediction of
/// `mode` from `base`: each residual is the whole number of steps nearest the input
/// minus the prediction (every coordinate within half a step) or, with `rate`, the
/// rate-distortion choice of [`Rate::choose`] (within one step); `recon` gets the
/// positions the decoder reconstructs. Returns the zigzag residuals' token counts.
#[inline(always)]
fn code_closed_loop(
    s: &Stencil,
    x: &[[f64; 3]],
    base: Option<&[P]>,
    rate: Option<&Rate>,
    recon: &mut [P],
    motion: &mut [P],
    out: &mut Vec<u32>,
) -> Counts {
    out.clear();
    let mut counts = [[0u32; TOKENS]; 3];
    let scale = 1.0 / f64::from(1u32 << FRACTION_BITS);
    for i in 0..s.len() {
        let p = match base {
            Some(b) => predict_temporal(s, i, b, motion),
            None => predict_spatial(s, i, recon),
        };
        let mut q = [0; 3];
        for a in 0..3 {
            let e = x[i][a] - f64::from(p[a]) * scale;
            let r = (e + 0.5).floor();
            let mut r = r.clamp(-MAX_STEPS * 4.0, MAX_STEPS * 4.0) as i32;
            if let Some(rate) = rate {
                r = rate.choose(a, e, r);
            }
            q[a] = p[a].wrapping_add(r << FRACTION_BITS);
            let z = zigzag(r);
            counts[a][tokenise(z).0 as usize] += 1;
            out.push(z);
        }
        recon[i] = q;
        if let Some(b) = base {
            motion[i] = sub(q, b[i]);
        }
    }
    counts
}

/// The tables a frame codes `counts` with: those derived from the previous frame's
/// counts, or its own, sent (their bytes returned too), whichever takes fewer bits.
fn choose_tables(counts: &Counts, derived: Option<[Table; 3]>) -> ([Table; 3], Option<Vec<u8>>) {
    let fitted = fitted_tables(counts);
    let mut table_bytes = ByteWriter::default();
    for t in &fitted {
        t.write(&mut table_bytes);
    }
    let own: f64 = (0..3).map(|a| fitted[a].cost(&counts[a])).sum::<f64>()
        + 8.0 * (table_bytes.bytes.len() as f64);
    match derived {
        Some(d) if (0..3).map(|a| d[a].cost(&counts[a])).sum::<f64>() <= own => (d, None),
        _ => (fitted, Some(table_bytes.bytes)),
    }
}

/// A quick guess of a mode's bits (smaller is better): the open-loop residuals of a
/// sample of the positions (every fourth, predicted from the input itself), each
/// costing about twice its magnitude's bit length.
fn guess(s: &Stencil, x: &[[f64; 3]], base: Option<&[P]>) -> f64 {
    let scale = 1.0 / f64::from(1u32 << FRACTION_BITS);
    let mut bits = 0.0;
    for i in (0..s.len()).step_by(4) {
        let (ns, inv) = s.of(i);
        let k = ns.len() as f64;
        for a in 0..3 {
            let p = match base {
                Some(b) => {
                    let m: f64 = ns
                        .iter()
                        .map(|&n| x[n as usize][a] - f64::from(b[n as usize][a]) * scale)
                        .sum();
                    let seed = match i {
                        0 => 0.0,
                        _ => x[i - 1][a] - f64::from(b[i - 1][a]) * scale,
                    };
                    f64::from(b[i][a]) * scale + if inv == 0 { seed } else { m / k }
                }
                None if inv == 0 => {
                    if i == 0 {
                        0.0
                    } else {
                        x[i - 1][a]
                    }
                }
                None => ns.iter().map(|&n| x[n as usize][a]).sum::<f64>() / k,
            };
            bits += 2.0 * (1.0 + (x[i][a] - p).abs()).log2();
        }
    }
    bits
}

/// A frame coded closed loop, before its entropy coding ([`CodedFrame::payload`]): all
/// that the payload needs, owned, so that it can be written on another thread while
/// the next frame is coded.
pub struct CodedFrame {
    mode: u8,
    distance: usize,
    /// The zigzag residuals, three a position in coding order.
    residuals: Vec<u32>,
    counts: Counts,
    derived: Option<[Table; 3]>,
}

impl CodedFrame {
    /// How many frames back the frame predicts from (0: spatial).
    pub fn distance(&self) -> usize {
        if self.mode == MODE_SPATIAL {
            0
        } else {
            self.distance
        }
    }

    /// The frame's payload: its tables (derived or sent, whichever is smaller), the
    /// tokens through the rANS lanes and the escapes' raw bits (spec section 4).
    pub fn payload(self) -> Vec<u8> {
        let (tables, send) = choose_tables(&self.counts, self.derived);
        let mut tokens = Vec::with_capacity(self.residuals.len());
        let mut raw = BitWriter::default();
        for &v in &self.residuals {
            let (t, bits, value) = tokenise(v);
            tokens.push(t as u8);
            raw.put(value, bits);
        }
        let (states, words) = lanes::encode(&tokens, &tables);
        let mut w = ByteWriter::default();
        w.u8(self.mode | if send.is_some() { MODE_TABLES } else { 0 });
        if self.mode == MODE_TEMPORAL {
            w.varint(self.distance as u64);
        }
        if let Some(t) = &send {
            w.bytes.extend_from_slice(t);
        }
        for st in states {
            w.u32(st);
        }
        w.varint(words.len() as u64);
        for word in &words {
            w.u16(*word);
        }
        w.bytes.extend_from_slice(&raw.finish());
        w.bytes
    }
}

/// Codes frame `x` (positions in steps from the origin, coding order; see
/// [`to_steps`]) closed loop: its mode and residuals, its reconstruction kept in
/// `state` for the next frame; [`CodedFrame::payload`] then writes it. `key`: the
/// first frame of a segment (always spatial). `lambda` (squared steps per bit) above 0
/// chooses the residuals by rate and distortion (every coordinate within one step),
/// priced with the tables derived from the previous frame's counts, or in a frame
/// without them with the tables of its own nearest residuals (a first pass); 0 takes
/// the nearest (within half a step).
pub fn code_frame(
    s: &Stencil,
    state: &mut SegmentState,
    x: &[[f64; 3]],
    key: bool,
    lambda: f64,
) -> CodedFrame {
    let n = s.len();
    let kept = state.references();
    // the candidates: (mode, distance)
    let mut candidates = vec![(MODE_SPATIAL, 0usize)];
    if !key && kept > 0 {
        candidates.push((MODE_TEMPORAL, 1));
        if kept >= 2 {
            candidates.push((MODE_SECOND_ORDER, 2));
        }
        candidates.extend(nearest_older(state, x).map(|d| (MODE_TEMPORAL, d)));
    }
    let mut scratch = std::mem::take(&mut state.scratch);
    let (mode, distance) = if candidates.len() == 1 {
        candidates[0]
    } else {
        let mut best = (f64::INFINITY, candidates[0]);
        for &(m, d) in &candidates {
            let base = (m != MODE_SPATIAL).then(|| state.base(m, d, &mut scratch));
            let g = guess(s, x, base);
            if g < best.0 {
                best = (g, (m, d));
            }
        }
        best.1
    };
    let derived = state.counts.as_ref().map(|c| derived_tables(c));
    let mut z = Vec::with_capacity(n * 3);
    let mut recon = state.buffer(n);
    let mut motion = std::mem::take(&mut state.motion);
    motion.resize(n, [0; 3]);
    let counts = {
        let base = (mode != MODE_SPATIAL).then(|| state.base(mode, distance, &mut scratch));
        let rate = match &derived {
            _ if lambda <= 0.0 => None,
            Some(tables) => Some(Rate::of(lambda, tables)),
            None => {
                let nearest = code_closed_loop(s, x, base, None, &mut recon, &mut motion, &mut z);
                Some(Rate::of(lambda, &fitted_tables(&nearest)))
            }
        };
        code_closed_loop(s, x, base, rate.as_ref(), &mut recon, &mut motion, &mut z)
    };
    state.scratch = scratch;
    state.motion = motion;
    state.keep(recon, Box::new(counts));
    CodedFrame {
        mode,
        distance,
        residuals: z,
        counts,
        derived,
    }
}

/// The older frame worth a trial: the kept frame (2 back or more) nearest `x` on a
/// sample of the vertices, if nearer than the previous one.
fn nearest_older(state: &SegmentState, x: &[[f64; 3]]) -> Option<usize> {
    let scale = 1.0 / f64::from(1u32 << FRACTION_BITS);
    let distance = |f: &[P]| -> f64 {
        (0..x.len())
            .step_by(7)
            .map(|j| {
                (0..3)
                    .map(|a| (x[j][a] - f64::from(f[j][a]) * scale).abs())
                    .sum::<f64>()
            })
            .sum()
    };
    let previous = distance(state.reference(1));
    (2..=state.references())
        .map(|d| (distance(state.reference(d)), d))
        .filter(|&(e, _)| e < previous)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, d)| d)
}

/// `frame` (the input's vertex order) in coding order, in steps from the origin.
pub fn to_steps(s: &Stencil, frame: &[f32], origin: [f32; 3], step: f64, out: &mut Vec<[f64; 3]>) {
    out.clear();
    for &v in &s.order {
        let p = &frame[v as usize * 3..v as usize * 3 + 3];
        out.push([0, 1, 2].map(|a| (f64::from(p[a]) - f64::from(origin[a])) / step));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::Connectivity;

    #[test]
    fn frames_round_trip_exactly() {
        // the nearest residuals (within half a step), then the rate-distortion choice
        // (within one step)
        round_trip(0.0, 0.5);
        round_trip(crate::quantise::rdo::GRID_RDO_LAMBDA, 1.0);
    }

    #[test]
    fn rate_distortion_choice_trades_error_for_bits() {
        // a 12 x 12 grid drifting with noise of about half a step: the choice codes the
        // frames in fewer bytes than the nearest residuals, each coordinate within one
        // step, at a mean squared error of at most 1/4 step^2
        let s = Stencil::new(&crate::residual::rans::tests::grid(12));
        let n = s.len();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut noise = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let frames: Vec<Vec<[f64; 3]>> = (0..10)
            .map(|f| {
                (0..n)
                    .map(|i| [0, 1, 2].map(|a| (i * 3 + a) as f64 * 0.7 + f as f64 * 2.3 + noise()))
                    .collect()
            })
            .collect();
        let code = |lambda: f64| {
            let mut state = SegmentState::new(2);
            let (mut bytes, mut squared) = (0, 0.0);
            for (f, x) in frames.iter().enumerate() {
                bytes += code_frame(&s, &mut state, x, f == 0, lambda)
                    .payload()
                    .len();
                for (q, x) in state.latest().unwrap().iter().zip(x) {
                    for a in 0..3 {
                        let e = f64::from(q[a]) / 16.0 - x[a];
                        assert!(e.abs() <= if lambda > 0.0 { 1.0 } else { 0.5 }, "{e}");
                        squared += e * e;
                    }
                }
            }
            (bytes, squared / (frames.len() * n * 3) as f64)
        };
        let (nearest, nearest_error) = code(0.0);
        let (chosen, chosen_error) = code(crate::quantise::rdo::GRID_RDO_LAMBDA);
        assert!(chosen < nearest, "{chosen} bytes against {nearest}");
        assert!(
            chosen_error > nearest_error && chosen_error <= 0.25,
            "{chosen_error}"
        );
    }

    /// Frames coded with `lambda` decode to what the encoder reconstructed, within
    /// `bound` steps of the input.
    fn round_trip(lambda: f64, bound: f64) {
        let mut tris = Vec::new();
        for i in 0..10u32 {
            tris.push([2 * i, 2 * i + 1, 2 * i + 3]);
            tris.push([2 * i, 2 * i + 3, 2 * i + 2]);
        }
        let c = Connectivity::from_triangles(&tris);
        let t = Traversal::new(&c, 22);
        let s = Stencil::new(&t);
        let (mut enc, mut dec) = (SegmentState::new(3), SegmentState::new(3));
        let step = 0.01;
        let mut x = Vec::new();
        for f in 0..12 {
            let frame: Vec<f32> = (0..22)
                .flat_map(|v| {
                    let u = (v / 2) as f32 + (f as f32 * 0.3 + v as f32).sin();
                    let far = if v == 21 { 1e4 * f as f32 } else { 0.0 };
                    [u, (v % 2) as f32 + f as f32 * 0.1, far + (f % 3) as f32]
                })
                .collect();
            to_steps(&s, &frame, [-2.0; 3], step, &mut x);
            let payload = code_frame(&s, &mut enc, &x, f == 0, lambda).payload();
            let mut out = vec![0.0f32; 66];
            let before = dec.clone();
            decode_frame(&s, &mut dec, &payload, 0, ([-2.0; 3], step), &mut out).unwrap();
            assert_eq!(dec.latest(), enc.latest(), "frame {f}");
            for (a, b) in out.iter().zip(&frame) {
                let tol = step * bound + f64::from(b.abs()) * 1e-6;
                assert!(f64::from((a - b).abs()) <= tol, "frame {f}: {a} vs {b}");
            }
            // the same frame with every table varint in its longest form decodes alike
            if payload[0] & MODE_TABLES != 0 {
                let mut r = ByteReader::new(&payload, 0, "test");
                let mode = r.u8().unwrap();
                let mut padded = vec![mode];
                if mode & 3 == MODE_TEMPORAL {
                    padded.push(r.u8().unwrap());
                }
                let long = |v: u64, out: &mut Vec<u8>| {
                    for k in 0..9 {
                        out.push(((v >> (7 * k)) & 0x7f) as u8 | 0x80);
                    }
                    out.push((v >> 63) as u8);
                };
                for _ in 0..3 {
                    let n = r.varint().unwrap();
                    long(n, &mut padded);
                    for _ in 0..n {
                        long(r.varint().unwrap(), &mut padded);
                    }
                }
                padded.extend_from_slice(r.rest());
                let mut st = before.clone();
                let mut again = vec![0.0f32; 66];
                decode_frame(&s, &mut st, &padded, 0, ([-2.0; 3], step), &mut again).unwrap();
                assert_eq!(again, out, "frame {f}: padded tables");
            }
            // every cut is an error, never a panic
            for cut in 0..payload.len() {
                let mut st = before.clone();
                let r = decode_frame(&s, &mut st, &payload[..cut], 0, ([-2.0; 3], step), &mut out);
                assert!(r.is_err(), "frame {f} cut at {cut}");
            }
        }
    }
}
