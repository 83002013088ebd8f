//! The frame encoder: codes one segment's frames one after the other, each by trials
//! (one per candidate predictor and reference) that are quantised, estimated and
//! entropy coded, the smallest kept; candidates that keep losing rest for a while.

use crate::format::header::ResidualCoding;
use crate::frame::{self, Carry, FrameParams, FrameState, QuantiseError};
use crate::predict::Predictor;
use crate::quantise::rdo::{RateTable, RdoQuantiser};
use crate::residual::{EncodeBuffers, ResidualState};
use crate::traversal::Traversal;

/// Codes frames one after the other, keeping the reconstruction and model state.
#[derive(Clone)]
pub(super) struct FrameEncoder<'t> {
    traversal: &'t Traversal,
    step: f64,
    origin: [f64; 3],
    spatial: Predictor,
    candidates: Vec<Predictor>,
    state: FrameState,
    /// one set of trial buffers per candidate
    scratch: Vec<Scratch>,
    /// threads for a frame's trials (1: all on the calling thread)
    pub(super) threads: usize,
    pub(super) counts: Vec<(Predictor, usize)>,
    /// The residual coding's state.
    residual: ResidualState,
    /// The rate-distortion multiplier (0: off).
    pub(super) rdo_lambda: f64,
    entropy_bits: f64,
    raw_bits: u64,
    pub(super) residual_bits: u64,
    /// Per frame: the older reference to try as well (0: none; see `references`).
    pub(super) plan: Vec<usize>,
    /// Frames coded so far.
    frame: usize,
    pub(super) long_term_frames: usize,
    /// Trials quantised so far ([`EncodeStats::quantised_trials`]).
    pub(super) quantised_trials: usize,
    /// The farthest reference a coded frame used (1: the previous frame only).
    pub(super) farthest_reference: usize,
    /// Frames whose temporal share is still trusted without a check
    /// ([`TEMPORAL_TRUST`]).
    temporal_trusted: u32,
    /// Frames still coded without temporal share, after a check
    /// found that it did not pay.
    temporal_off: u32,
    /// Per candidate: when it is tried again, and why ([`rest_losers`]).
    rest: Vec<Rest>,
    /// The last frame's payload, in bytes ([`WAKE_JUMP`]).
    last_size: usize,
}

impl<'t> FrameEncoder<'t> {
    pub(super) fn new(
        traversal: &'t Traversal,
        step: f64,
        origin: [f32; 3],
        spatial: Predictor,
        candidates: Vec<Predictor>,
        window: usize,
        coding: ResidualCoding,
    ) -> Self {
        let n = traversal.order().len();
        FrameEncoder {
            traversal,
            step,
            origin: origin.map(f64::from),
            spatial,
            candidates,
            state: FrameState::new(n).with_window(window),
            scratch: Vec::new(),
            threads: 1,
            counts: Predictor::ALL.iter().map(|&p| (p, 0)).collect(),
            residual: ResidualState::new(coding, n),
            rdo_lambda: 0.0,
            entropy_bits: 0.0,
            raw_bits: 0,
            residual_bits: 0,
            plan: Vec::new(),
            frame: 0,
            long_term_frames: 0,
            quantised_trials: 0,
            temporal_trusted: 0,
            temporal_off: 0,
            farthest_reference: 1,
            rest: Vec::new(),
            last_size: usize::MAX,
        }
    }

    /// Codes one frame, or says which vertex the step does not work for. Each
    /// candidate predictor is a trial: quantised, then (with the rate-distortion
    /// optimisation, on frames of [`ESTIMATE_MIN_VERTICES`] or more, only where its
    /// estimated bits are within [`ESTIMATE_MARGIN`] of the smallest estimate) entropy
    /// coded; the coded trial with the fewest bytes wins, the first on a tie. On such
    /// frames a candidate that keeps losing by far rests for a few frames, and one that
    /// has stopped winning for longer ([`rest_losers`]). With more than one candidate
    /// the trials run on up to `threads` threads; the result does not depend on how
    /// many. Given the `next` frame's input, a small frame whose two smallest trials
    /// are close looks ahead ([`FrameEncoder::look_ahead`], [`LOOKAHEAD_MARGIN`]).
    pub(super) fn encode_frame(
        &mut self,
        input: &[f32],
        next: Option<&[f32]>,
    ) -> Result<Vec<u8>, QuantiseError> {
        // (predictor, reference distance): the previous frame's trials first, so that a
        // tie keeps the previous frame
        // a second-order predictor needs the frame before the previous one
        let prev2 = self.state.reference(2);
        // estimates (below) need the optimisation's rate table; small frames are coded
        // exhaustively
        let estimating =
            self.rdo_lambda > 0.0 && self.traversal.order().len() >= ESTIMATE_MIN_VERTICES;
        self.rest.resize(self.candidates.len(), Rest::default());
        let usable = |p: &Predictor| prev2.is_some() || !p.is_second_order();
        // the older reference the plan names for this frame, and its trials
        let older = self.plan.get(self.frame).copied().unwrap_or(0);
        let long = self.state.reference(older).filter(|_| older >= 2);
        let long_choices: Vec<Choice> = match long {
            // (a spatial predictor does not read the reference)
            Some(_) => self
                .candidates
                .iter()
                .filter(|p| !p.is_spatial() && !p.is_second_order())
                .map(|&p| (p, older))
                .collect(),
            None => Vec::new(),
        };
        let mut choices: Vec<Choice> = if self.state.has_prev {
            let awake: Vec<Choice> = self
                .candidates
                .iter()
                .zip(&self.rest)
                .filter(|(p, r)| usable(p) && !(estimating && self.frame < r.until))
                .map(|(&p, _)| (p, 1))
                .collect();
            if awake.is_empty() && long_choices.is_empty() {
                // (all resting, and no older reference to try: the last frame's best
                // was an older reference)
                self.candidates
                    .iter()
                    .filter(|p| usable(p))
                    .map(|&p| (p, 1))
                    .collect()
            } else {
                // (empty where all rest while the older reference's trials run: a
                // repeat, such as the second cycle of a loop, where the previous frame
                // predicts hundreds of times worse)
                awake
            }
        } else {
            vec![(self.spatial, 1)]
        };
        if choices.is_empty() && long_choices.is_empty() {
            choices.push((Predictor::Mvavg, 1));
        }
        choices.extend(long_choices);
        if self.scratch.len() < choices.len() {
            self.scratch.resize_with(choices.len(), Scratch::default);
        }
        // (the optimisation needs the rANS coding's models: the paper's coding rounds
        // to the nearest index)
        let rate = self.residual.rate_table().filter(|_| self.rdo_lambda > 0.0);
        let shared = TrialInputs {
            rate: rate.as_ref().map(|(t, p)| (t, *p, self.rdo_lambda)),
            traversal: self.traversal,
            step: self.step,
            origin: self.origin,
            input,
            prev: &self.state.prev,
            prev2: prev2.map(|q| (q, &self.state.carry_prev2)),
            carried: &self.state.carry_prev,
            long,
            residual: &self.residual,
            temporal_off: self.temporal_off > 0,
        };
        let parallel = self.threads > 1
            && choices.len() > 1
            && self.traversal.order().len() >= PARALLEL_MIN_VERTICES;
        let threads = if parallel { self.threads } else { 1 };
        // every candidate is quantised; with the optimisation's rate table each gets an
        // estimate of its bits, and only those within ESTIMATE_MARGIN of the smallest
        // estimate are entropy coded (the rest could only win if the estimate were that
        // far off); the smallest coded trial wins, the first on a tie
        let all: Vec<usize> = (0..choices.len()).collect();
        // (a trial cannot panic on valid state; should one, it fails the frame)
        let panicked = QuantiseError::ResidualRange(0);
        // (one candidate needs no estimate)
        let estimate = estimating && choices.len() > 1;
        let quantised = on_threads(threads, &all, &choices, &mut self.scratch, |c, sc| {
            quantise_trial(&shared, c, sc, estimate)
        })
        .ok_or(panicked)?;
        self.quantised_trials += choices.len();
        let mut estimates = Vec::with_capacity(choices.len());
        for r in quantised {
            estimates.push(r?);
        }
        // (small frames are coded exhaustively: their estimates err more, and coding
        // them costs little)
        let least = estimates.iter().copied().fold(f64::INFINITY, f64::min);
        let coded: Vec<usize> = (0..choices.len())
            .filter(|&j| {
                let e = estimates[j];
                !estimating || e.is_nan() || e <= least * (1.0 + ESTIMATE_MARGIN)
            })
            .collect();
        if estimating && self.state.has_prev {
            let losses = choices
                .iter()
                .zip(&estimates)
                .map(|(&(p, d), &e)| (p, d, e / least));
            rest_losers(&mut self.rest, &self.candidates, self.frame, losses);
        }
        let trials = on_threads(threads, &coded, &choices, &mut self.scratch, |c, sc| {
            code_trial(&shared, c, sc)
        })
        .ok_or(panicked)?;
        // the smallest trial, the first on a tie (and the runner-up, for a look ahead)
        let mut ranked: Vec<(usize, Trial)> = coded.iter().copied().zip(trials).collect();
        ranked.sort_by_key(|(_, t)| t.payload.len());
        let mut ranked = ranked.into_iter();
        let Some(first) = ranked.next() else {
            return Err(QuantiseError::ResidualRange(0));
        };
        let (j, t) = match (next, ranked.next()) {
            (Some(next), Some(second))
                if self.traversal.order().len() < LOOKAHEAD_MAX_VERTICES
                    && second.1.payload.len() as f64
                        <= first.1.payload.len() as f64 * (1.0 + LOOKAHEAD_MARGIN) =>
            {
                self.look_ahead(first, second, &choices, next)
            }
            _ => first,
        };
        // a frame much larger than the last: the motion changed, and a resting
        // candidate may now be the better one
        let size = t.payload.len();
        if size as f64 > self.last_size as f64 * (1.0 + WAKE_JUMP) {
            for r in &mut self.rest {
                r.until = 0;
            }
        }
        self.last_size = size;
        Ok(self.commit(j, t, choices[j].1))
    }

    /// Of two trials of this frame, the one after which this frame and the next code
    /// smaller: each is committed in a copy of the encoder, which then codes `next`
    /// (without looking further). `first` on a tie; a pair whose next frame fails to
    /// code counts as the larger.
    fn look_ahead(
        &self,
        first: (usize, Trial),
        second: (usize, Trial),
        choices: &[Choice],
        next: &[f32],
    ) -> (usize, Trial) {
        let mut sizes = [usize::MAX; 2];
        for (size, (j, t)) in sizes.iter_mut().zip([&first, &second]) {
            let mut ahead = self.clone();
            let now = ahead.commit(*j, t.clone(), choices[*j].1).len();
            if let Ok(then) = ahead.encode_frame(next, None) {
                *size = now + then.len();
            }
        }
        if sizes[1] < sizes[0] {
            second
        } else {
            first
        }
    }

    /// Makes trial `t` (of choice `j`, predicting from `distance` frames back) this
    /// frame's: its state becomes the encoder's; returns the frame's payload.
    fn commit(&mut self, j: usize, mut t: Trial, distance: usize) -> Vec<u8> {
        let sc = &mut self.scratch[j];
        // the winner's temporal share came from an estimate, which
        // misjudges small residuals. Unless the last check found it clearly paying, the
        // frame is also coded without it, and the smaller kept; a share that lost is
        // not tried for a few frames.
        self.temporal_off = self.temporal_off.saturating_sub(1);
        if t.temporal && self.temporal_trusted > 0 {
            self.temporal_trusted -= 1;
        } else if t.temporal {
            let plain = self
                .residual
                .encode(self.traversal, &sc.residuals, &mut sc.buffers, false);
            let saved = plain.payload.len() as f64 - t.payload.len() as f64;
            if saved >= TEMPORAL_TRUST * plain.payload.len() as f64 {
                self.temporal_trusted = TEMPORAL_TRUSTED_FRAMES;
            } else if saved < 0.0 {
                self.temporal_off = TEMPORAL_TRUSTED_FRAMES;
            }
            if plain.payload.len() <= t.payload.len() {
                (t.payload, t.state) = (plain.payload, plain.state);
            }
        }
        std::mem::swap(&mut self.state.cur, &mut sc.cur);
        std::mem::swap(&mut self.state.carry_cur, &mut sc.carry);
        let fixed = self.residual.fixed_bytes();
        let (p, payload, raw_bits) = (t.predictor, t.payload, t.raw_bits);
        self.residual = t.state;
        if let ResidualState::Order0(hist) = &self.residual {
            self.entropy_bits += hist.iter().map(|h| order0_bits(h)).sum::<f64>();
        }
        self.raw_bits += raw_bits;
        self.residual_bits += (payload.len() as u64 - fixed) * 8;
        if let Some(r) = self
            .candidates
            .iter()
            .position(|&c| c == p)
            .and_then(|ci| self.rest.get_mut(ci))
        {
            r.won = self.frame;
        }
        if let Some(c) = self.counts.iter_mut().find(|c| c.0 == p) {
            c.1 += 1;
        }
        self.state.advance();
        self.frame += 1;
        let mut out = Vec::with_capacity(payload.len() + 2);
        if distance > 1 {
            // bit 7: a reference byte follows, distance - 2; the distance is
            // at most the window, so at most 256
            out.push(p.id() | 0x80);
            out.push(u8::try_from(distance - 2).unwrap_or(u8::MAX));
            self.long_term_frames += 1;
            self.farthest_reference = self.farthest_reference.max(distance);
        } else {
            out.push(p.id());
        }
        out.extend_from_slice(&payload);
        out
    }

    pub(super) fn entropy_bits(&self) -> f64 {
        self.entropy_bits + self.raw_bits as f64
    }
}

/// Below this many vertices a frame's trials run on one thread: spawning would cost
/// more than it saves.
const PARALLEL_MIN_VERTICES: usize = 2048;

/// One trial's own buffers: its reconstruction, what it carries to the next frame and
/// its residuals.
#[derive(Clone, Default)]
struct Scratch {
    cur: Vec<f64>,
    carry: Carry,
    residuals: Vec<i32>,
    /// the residual coding's buffers
    buffers: EncodeBuffers,
    /// the magnitudes chosen so far by the rate-distortion optimisation
    rdo_mag: Vec<u16>,
}

/// A trial: a predictor and the distance of its reference (1: the previous frame).
type Choice = (Predictor, usize);

/// What every trial of a frame reads.
struct TrialInputs<'a> {
    traversal: &'a Traversal,
    step: f64,
    origin: [f64; 3],
    input: &'a [f32],
    prev: &'a [f64],
    /// The frame before the previous one (from frame 2 on, where kept) and what it
    /// carried.
    prev2: Option<(&'a [f64], &'a Carry)>,
    carried: &'a Carry,
    /// The older reference some trials predict from.
    long: Option<&'a [f64]>,
    /// The residual coding's state at the frame's start.
    residual: &'a ResidualState,
    /// Code without temporal share.
    temporal_off: bool,
    /// Rate-distortion optimisation: the coder's rate table, its previous-frame
    /// magnitudes and the multiplier.
    rate: Option<(&'a RateTable, &'a [u16], f64)>,
}

/// A coded trial: the payload and the residual coding's state it leaves.
#[derive(Clone)]
struct Trial {
    predictor: Predictor,
    payload: Vec<u8>,
    state: ResidualState,
    raw_bits: u64,
    /// The payload uses a temporal share (chosen by an estimate).
    temporal: bool,
}

/// A trial's first half: predicts and quantises the frame with `(p, distance)` into
/// `sc`; returns the estimated bits of its residuals when asked to `estimate` (NaN
/// otherwise or without the rate table: the trial is then coded).
fn quantise_trial(
    t: &TrialInputs<'_>,
    (p, distance): Choice,
    sc: &mut Scratch,
    estimate: bool,
) -> Result<f64, QuantiseError> {
    // what the previous frame carries describes the previous frame only
    let nothing = Carry::default();
    let (prev, carried) = match (distance, t.long) {
        (2.., Some(frame)) => (frame, &nothing),
        _ => (t.prev, t.carried),
    };
    let params = FrameParams {
        predictor: p,
        step: t.step,
        origin: t.origin,
    };
    sc.cur.resize(t.prev.len(), 0.0);
    let mut rdo = t.rate.map(|(table, prev_mag, lambda)| RdoQuantiser {
        table,
        prev_mag,
        cur_mag: &mut sc.rdo_mag,
        traversal: t.traversal,
        lambda,
        estimating: estimate,
        bits: 0.0,
    });
    frame::quantise_frame(
        &params,
        t.traversal,
        t.input,
        prev,
        if distance == 1 { t.prev2 } else { None },
        carried,
        &mut sc.cur,
        &mut sc.carry,
        &mut sc.residuals,
        rdo.as_mut(),
    )?;
    Ok(match rdo {
        Some(r) if estimate => r.bits,
        _ => f64::NAN,
    })
}

/// A trial's second half: entropy codes the residuals [`quantise_trial`] left in `sc`.
/// (The estimate can misjudge small residuals: the winning trial's temporal share is
/// checked against its coding without one, [`FrameEncoder::encode_frame`].)
fn code_trial(t: &TrialInputs<'_>, (p, _): Choice, sc: &mut Scratch) -> Trial {
    let coded = t
        .residual
        .encode(t.traversal, &sc.residuals, &mut sc.buffers, !t.temporal_off);
    Trial {
        predictor: p,
        payload: coded.payload,
        state: coded.state,
        raw_bits: coded.raw_bits,
        temporal: coded.temporal,
    }
}

/// Where the winning trial's temporal share saved at least this
/// share of the frame against coding it without one, the shares of the next
/// [`TEMPORAL_TRUSTED_FRAMES`] frames are trusted; otherwise each is checked by coding
/// the frame without it as well, and where it lost, the next frames are coded without
/// temporal share. The share comes from an estimate that misjudges small
/// residuals (trusted always, it cost the chicken 0.4% and dance with `mvavg` 2.9%);
/// checked always, the encoder ran up to a quarter slower
/// (`docs/optimization-notes.md`, session 9).
const TEMPORAL_TRUST: f64 = 0.03;

/// How many frames a check's verdict holds ([`TEMPORAL_TRUST`]).
const TEMPORAL_TRUSTED_FRAMES: u32 = 7;

/// How far above the smallest estimate a trial's estimate may be and the trial still
/// be entropy coded (the estimates use the models of the frame's start). Measured at
/// 12 bits: 0 costs the lowpoly cat 5.6%, 0.02 and 0.05 cost at most 0.3% on the
/// shared sequences of 2048 vertices and more (`docs/optimization-notes.md`).
const ESTIMATE_MARGIN: f64 = 0.02;

/// Sends candidates to rest from `frame` on, from their trials' estimates (`(predictor,
/// reference distance, estimate / smallest estimate)`; trials of older references do
/// not count):
/// - one estimated far above the best ([`PRUNE_MARGIN`]) rests for 1, 2, then 4 frames
///   at a time while that goes on;
/// - one that has won no frame for [`STALE_FRAMES`] and whose last `n >=`
///   [`BEHIND_TRIES`] trials were all estimated above the best ([`BEHIND_MARGIN`])
///   rests for `2^(n - BEHIND_TRIES)` frames, at most `2^BEHIND_DOUBLINGS` (on the
///   chicken, `mvavg2` won 1 frame of 400 and trailed by 20-50% in the others).
///
/// A trial that did neither ends the doubling; a frame much larger than the one before
/// wakes every candidate ([`WAKE_JUMP`]).
fn rest_losers(
    rest: &mut [Rest],
    candidates: &[Predictor],
    frame: usize,
    trials: impl Iterator<Item = (Predictor, usize, f64)>,
) {
    for (p, _, ratio) in trials.filter(|t| t.1 == 1) {
        let Some(r) = candidates
            .iter()
            .position(|&c| c == p)
            .and_then(|ci| rest.get_mut(ci))
        else {
            continue;
        };
        // (NaN, no estimate, is not a loss)
        let far = ratio > 1.0 + PRUNE_MARGIN;
        let behind = ratio > 1.0 + BEHIND_MARGIN;
        r.far = if far { r.far.saturating_add(1) } else { 0 };
        r.behind = if behind {
            r.behind.saturating_add(1)
        } else {
            0
        };
        let mut frames = 0usize;
        if far {
            frames = 1 << (r.far - 1).min(PRUNE_DOUBLINGS);
        }
        let stale = frame > r.won + STALE_FRAMES;
        if stale && r.behind >= BEHIND_TRIES {
            frames = frames.max(1 << (r.behind - BEHIND_TRIES).min(BEHIND_DOUBLINGS));
        }
        if frames > 0 {
            r.until = frame + 1 + frames;
        }
    }
}

/// A candidate's rest ([`rest_losers`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Rest {
    /// The frame from which it is tried again.
    until: usize,
    /// Its trials in a row estimated far above the best ([`PRUNE_MARGIN`]).
    far: u32,
    /// Its trials in a row estimated above the best ([`BEHIND_MARGIN`]).
    behind: u32,
    /// The last frame it won.
    won: usize,
}

/// A candidate that won none of the last this many frames is stale: trailing the best
/// by [`BEHIND_MARGIN`] sends it to rest ([`rest_losers`]).
const STALE_FRAMES: usize = 16;

/// How far above the best a stale candidate's estimate is behind.
const BEHIND_MARGIN: f64 = 0.2;

/// How many trials in a row a stale candidate trails before it rests.
const BEHIND_TRIES: u32 = 2;

/// A stale candidate's longest rest is `2^BEHIND_DOUBLINGS` frames.
const BEHIND_DOUBLINGS: u32 = 4;

/// A frame whose payload is more than this share larger than the last frame's wakes
/// every resting candidate. On the chicken at 12 bits, frame 284 coded 7.5 times larger
/// than frame 283 with `mvavg` (2,391 bytes against 319), where `mvrot-fast`, resting
/// as a stale candidate, coded it in 985. Without the wake the chicken's streams were
/// up to 6.4% larger (1.1% on average over 8 to 19 bits).
const WAKE_JUMP: f64 = 0.2;

/// A candidate whose trial is estimated more than this above the best trial is not
/// tried for the next frame; if it loses again when tried, for 2 frames, then 4 (it is
/// always retried within [`PRUNE_DOUBLINGS`] doublings). Measured at 12 bits on the
/// chicken, whose frames switch between mvavg and mvrot-fast: 0.5 costs it 0.05% (0.15%
/// with the context residual coding), 0.25 cost 2.6% with the context coding, and 0.10
/// with up to 16 frames of rest 7.7%; no other shared sequence changed.
const PRUNE_MARGIN: f64 = 0.5;

/// The longest rest is `2^PRUNE_DOUBLINGS` frames.
const PRUNE_DOUBLINGS: u32 = 2;

/// Frames of fewer vertices entropy code every trial (the lowpoly cat, 398 vertices,
/// lost 0.6% to the estimates).
const ESTIMATE_MIN_VERTICES: usize = 2048;

/// Frames of fewer vertices than this look one frame ahead where two trials come close
/// ([`LOOKAHEAD_MARGIN`]): the models a frame leaves shape what the next frames cost,
/// and on a small mesh, whose models learn from few symbols a frame, a trial a little
/// larger can leave the next frames smaller (the lowpoly cat at 12 bits: 3.9% smaller;
/// `docs/results/beyond-the-paper.md`, session 10). Coding them costs little.
const LOOKAHEAD_MAX_VERTICES: usize = 2048;

/// How far above the smallest trial the runner-up may be for a look ahead.
const LOOKAHEAD_MARGIN: f64 = 0.05;

/// `f(choices[j], scratch[j])` for every `j` of `which` (in that order), on up to
/// `threads` threads (this one included); the results do not depend on how many.
/// `None` if a worker thread panicked.
fn on_threads<R: Send>(
    threads: usize,
    which: &[usize],
    choices: &[Choice],
    scratch: &mut [Scratch],
    f: impl Fn(Choice, &mut Scratch) -> R + Sync,
) -> Option<Vec<R>> {
    let mut work: Vec<(usize, Choice, &mut Scratch)> = scratch
        .iter_mut()
        .enumerate()
        .filter(|(j, _)| which.contains(j))
        .map(|(j, sc)| (j, choices[j], sc))
        .collect();
    let workers = threads.min(work.len()).max(1);
    if workers == 1 {
        return Some(work.into_iter().map(|(_, c, sc)| f(c, sc)).collect());
    }
    // dealt round-robin to the workers
    let mut dealt: Vec<Vec<(usize, Choice, &mut Scratch)>> =
        (0..workers).map(|_| Vec::new()).collect();
    for (n, w) in work.drain(..).enumerate() {
        dealt[n % workers].push(w);
    }
    let f = &f;
    let mut all: Vec<(usize, R)> = std::thread::scope(|s| -> Option<Vec<(usize, R)>> {
        let mut mine = dealt.remove(0);
        let handles: Vec<_> = dealt
            .into_iter()
            .map(|w| {
                s.spawn(move || {
                    w.into_iter()
                        .map(|(j, c, sc)| (j, f(c, sc)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut all: Vec<(usize, R)> = mine.drain(..).map(|(j, c, sc)| (j, f(c, sc))).collect();
        for h in handles {
            all.extend(h.join().ok()?);
        }
        Some(all)
    })?;
    all.sort_by_key(|r| r.0);
    Some(all.into_iter().map(|r| r.1).collect())
}

/// `-sum(n_s log2(n_s / n))` over a histogram.
fn order0_bits(h: &[u32]) -> f64 {
    let n: f64 = h.iter().map(|&c| f64::from(c)).sum();
    h.iter()
        .filter(|&&c| c > 0)
        .map(|&c| -f64::from(c) * (f64::from(c) / n).log2())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rests of candidates `[mvavg, mvavg2]` after a trial of each at every frame
    /// from 1 on with the given estimate ratios (`mvavg` always best), and the frames at
    /// which `mvavg2` was tried.
    fn rests(frames: usize, ratio: impl Fn(usize) -> f64) -> (Vec<Rest>, Vec<usize>) {
        let candidates = [Predictor::Mvavg, Predictor::Mvavg2];
        let mut rest = vec![Rest::default(); 2];
        let mut tried = Vec::new();
        for frame in 1..frames {
            let awake = frame >= rest[1].until;
            if awake {
                tried.push(frame);
            }
            let trials = [(Predictor::Mvavg, 1, 1.0)]
                .into_iter()
                .chain(awake.then(|| (Predictor::Mvavg2, 1, ratio(frame))));
            rest_losers(&mut rest, &candidates, frame, trials);
            rest[0].won = frame;
        }
        (rest, tried)
    }

    #[test]
    fn a_stale_candidate_that_trails_rests_longer_and_longer() {
        // 10% behind: never rests
        let (_, tried) = rests(100, |_| 1.1);
        assert_eq!(tried, (1..100).collect::<Vec<_>>());
        // 30% behind from the start: tried every frame until it is stale (frame 17),
        // which it then has trailed in 17 trials in a row: rests of 16 frames
        let (_, tried) = rests(120, |_| 1.3);
        let mut want: Vec<usize> = (1..=17).collect();
        want.extend([34, 51, 68, 85, 102, 119]);
        assert_eq!(tried, want);
        // stale but close until frame 30, then 30% behind: rests of 1, 2, 4, 8, 16
        let (_, tried) = rests(100, |f| if f <= 30 { 1.1 } else { 1.3 });
        let mut want: Vec<usize> = (1..=32).collect();
        want.extend([34, 37, 42, 51, 68, 85]);
        assert_eq!(tried, want);
    }

    #[test]
    fn far_losers_rest_at_most_four_frames_and_winners_never_go_stale() {
        // 60% behind from the start: rests of 1, 2, 4, 4... frames at once
        let (_, tried) = rests(16, |_| 1.6);
        assert_eq!(tried, [1, 3, 6, 11]);
        // a candidate that wins (here: mvavg) is never stale
        let mut rest = vec![Rest::default(); 2];
        let candidates = [Predictor::Mvavg, Predictor::Mvavg2];
        for frame in 1..40 {
            rest_losers(
                &mut rest,
                &candidates,
                frame,
                [(Predictor::Mvavg, 1, 1.3)].into_iter(),
            );
            rest[0].won = frame;
            assert!(rest[0].until <= frame, "{frame}: {:?}", rest[0]);
        }
        // trials of older references and trials without estimate do not count
        let before = rest.clone();
        let trials = [(Predictor::Mvavg, 3, 9.0), (Predictor::Mvavg2, 1, f64::NAN)];
        rest_losers(&mut rest, &candidates, 40, trials.into_iter());
        assert_eq!(rest[0], before[0]);
        assert_eq!(rest[1].until, before[1].until);
    }
}
