//! Which thread decodes which segments ([`super::parallel`]'s plan): each segment's cost
//! estimated from its frames, then shared out by McNaughton's wrap-around rule, which
//! splits at most one segment between two neighbouring threads.
//!
//! The plan only schedules: whatever it says, every frame is decoded by the same code
//! in the same order within its segment, so the output is the same bit for bit, and a
//! wrong estimate costs time only (the threads that finish first help the others).

use crate::format::bytes::ByteReader;
use crate::format::chunk::FGRP;
use crate::format::frame_group::GroupCursor;
use crate::predict::Predictor;

/// One step of a thread's plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Piece {
    /// A whole segment.
    Whole(usize),
    /// The first frames of a segment (how many), decoded first and then parked for the
    /// thread whose plan ends with the rest (any idle one takes it).
    Prefix(usize, usize),
}

/// A frame's decoding time per vertex relative to `mvavg`'s, by predictor: what the
/// plan weighs a predictive stream's frames by. Measured on one thread (the chicken's
/// and dembones' default streams, the chicken's paper profile): `mvrot-fast` frames
/// take 3.3 times as long as `mvavg` frames, so frame counts alone misjudge segments
/// (the chicken's three segments take 41, 30 and 59 ms).
fn predictor_cost(predictor: Option<Predictor>) -> f64 {
    match predictor {
        Some(Predictor::MvrotFast) => 3.3,
        Some(Predictor::MultiParallelogram) => 3.7,
        Some(Predictor::Parallelogram) => 2.5,
        Some(Predictor::Angle) => 2.3,
        Some(Predictor::Mvavg2) => 1.2,
        _ => 1.0,
    }
}

/// Each segment's frames' estimated costs: `frames[i]` frames from `offsets[i]` in
/// `data`, each weighed by the predictor its payload names (`window`: the stream's
/// reference window, which says how the first byte holds it), or all alike
/// (`predictive` false: grid frames all cost about the same). Where a segment does not
/// read as expected (the decoder will say why), every frame of every segment costs the
/// same.
pub(super) fn frame_costs(
    data: &[u8],
    offsets: &[u64],
    frames: &[usize],
    predictive: bool,
    window: u16,
) -> Vec<Vec<f64>> {
    let alike = || frames.iter().map(|&n| vec![1.0; n]).collect();
    if !predictive {
        return alike();
    }
    let mut costs = Vec::with_capacity(frames.len());
    for (&at, &n) in offsets.iter().zip(frames) {
        match predictors(data, at as usize, n) {
            Some(ids) => costs.push(
                ids.into_iter()
                    .map(|b| {
                        let id = if window > 1 { b & 0x7f } else { b };
                        predictor_cost(Predictor::from_id(id))
                    })
                    .collect(),
            ),
            None => return alike(),
        }
    }
    costs
}

/// The first byte of each of the `n` frames from stream offset `at`, skipping other
/// chunks; `None` where the chunks do not read so. Checksums are not checked (the
/// decoder does, frame by frame): the groups' frames are walked by the decoder's
/// [`GroupCursor`], the chunks' framing skipped by hand.
fn predictors(data: &[u8], at: usize, n: usize) -> Option<Vec<u8>> {
    let mut r = ByteReader::new(data.get(at..)?, at, "a chunk");
    let mut ids = Vec::with_capacity(n);
    while ids.len() < n {
        let start = r.offset();
        let kind = r.take(4).ok()?;
        let len = r.u32().ok()? as usize;
        let payload = r.take(len).ok()?;
        r.take(4).ok()?;
        if kind != FGRP {
            continue;
        }
        let left = (n - ids.len()) as u64;
        let mut group =
            GroupCursor::open(payload, start + 8, r.offset() - start, None, left).ok()?;
        while !group.done() {
            let (from, len) = group.next_frame(payload, start + 8, u64::MAX).ok()?;
            ids.push(*payload.get(from..from + len)?.first()?);
        }
    }
    Some(ids)
}

/// A segment is split only where both pieces take at least `1 / MIN_PIECE` of it.
const MIN_PIECE: f64 = 8.0;

/// The threads' plans for segments of `costs` (each frame's): McNaughton's rule lays the segments end to end in order and cuts the line at
/// `C`, the larger of an even share and the longest segment; a segment cut in two is
/// decoded by the next thread first (its prefix, at the start of its plan) and by this
/// one last (the rest, after its whole segments). The prefix ends before the rest
/// starts, since no segment is longer than `C`.
pub(super) fn plan(costs: &[Vec<f64>], threads: usize) -> Vec<Vec<Piece>> {
    let threads = threads.max(1);
    let totals: Vec<f64> = costs.iter().map(|c| c.iter().sum()).collect();
    let all: f64 = totals.iter().sum();
    let longest = totals.iter().copied().fold(0.0, f64::max);
    let limit = (all / threads as f64).max(longest);
    let mut plans = vec![Vec::new(); threads];
    let (mut w, mut t) = (0, 0.0);
    for (i, (frames, &total)) in costs.iter().zip(&totals).enumerate() {
        if w + 1 == threads || t + total <= limit * (1.0 + 1e-9) {
            plans[w].push(Piece::Whole(i));
            t += total;
            continue;
        }
        // the rest (what fits before `limit`) stays here, the prefix goes to the next
        // thread: the first `f` frames, their cost nearest the prefix's share; not for a
        // piece under an eighth of the segment, which would gain less than the
        // estimate's error (two segments a little apart would split the second)
        let share = total - (limit - t);
        let (mut f, mut sum) = (0, 0.0);
        while f < frames.len() && sum + frames[f] / 2.0 < share {
            sum += frames[f];
            f += 1;
        }
        if share < total / MIN_PIECE {
            f = 0;
        } else if total - share < total / MIN_PIECE {
            f = frames.len();
        }
        if f == 0 {
            plans[w].push(Piece::Whole(i));
            w += 1;
            t = 0.0;
        } else if f == frames.len() {
            w += 1;
            plans[w].push(Piece::Whole(i));
            t = total;
        } else {
            w += 1;
            plans[w].push(Piece::Prefix(i, f));
            t = sum;
        }
    }
    plans
}

#[cfg(test)]
mod tests {
    use super::*;

    fn alike(frames: &[usize]) -> Vec<Vec<f64>> {
        frames.iter().map(|&n| vec![1.0; n]).collect()
    }

    #[test]
    fn three_segments_on_two_threads_split_the_middle_one_by_cost() {
        // the line 0 | 1 | 2 cut halfway: thread 0 decodes 0 and then the rest of 1,
        // thread 1 the first part of 1 and then 2; with equal segments half of 1, with
        // the chicken's default stream (41, 30 and 59 ms) the cut at 65 ms leaves 24 of
        // segment 1's 30 ms on thread 0 and puts its first 6 ms (27 frames) on thread 1
        let chicken = vec![
            vec![41.0 / 134.0; 134],
            vec![30.0 / 134.0; 134],
            vec![59.0 / 132.0; 132],
        ];
        for (costs, prefix) in [(alike(&[10, 10, 10]), 5), (chicken, 27)] {
            assert_eq!(
                plan(&costs, 2),
                vec![
                    vec![Piece::Whole(0)],
                    vec![Piece::Prefix(1, prefix), Piece::Whole(2)]
                ]
            );
        }
    }

    #[test]
    fn whole_segments_where_they_divide_evenly_or_are_too_few() {
        assert_eq!(
            plan(&alike(&[10, 10]), 2),
            vec![vec![Piece::Whole(0)], vec![Piece::Whole(1)]]
        );
        // a segment never spans more than two threads; idle ones help
        assert_eq!(
            plan(&alike(&[10, 10]), 4),
            vec![vec![Piece::Whole(0)], vec![Piece::Whole(1)], vec![], vec![]]
        );
        assert_eq!(
            plan(&alike(&[10, 3]), 1),
            vec![vec![Piece::Whole(0), Piece::Whole(1)]]
        );
        // the second a little longer: not split for the last of its frames
        assert_eq!(
            plan(&[vec![1.0; 100], vec![1.01; 100]], 2),
            vec![vec![Piece::Whole(0)], vec![Piece::Whole(1)]]
        );
    }

    #[test]
    fn every_frame_is_planned_once_and_prefixes_end_before_their_rest() {
        for threads in 1..6 {
            for frames in [vec![7], vec![5, 5, 5, 5, 3], vec![9, 1, 8, 2, 7, 3, 6]] {
                let costs = alike(&frames);
                let plans = plan(&costs, threads);
                let mut seen = vec![0; frames.len()];
                for (w, p) in plans.iter().enumerate() {
                    for (k, piece) in p.iter().enumerate() {
                        match *piece {
                            Piece::Whole(i) => seen[i] += 2,
                            Piece::Prefix(i, f) => {
                                assert!(k == 0 && w > 0 && f > 0 && f < frames[i]);
                                // the rest goes on the thread before, after its wholes
                                assert!(plans[w - 1].iter().all(|q| *q != Piece::Whole(i)));
                                seen[i] += 2;
                            }
                        }
                    }
                }
                assert!(
                    seen.iter().all(|&s| s == 2),
                    "{threads} threads, {frames:?}"
                );
            }
        }
    }

    #[test]
    fn predictors_are_read_from_the_frame_groups() {
        let seq = crate::Sequence::from_frames(
            crate::Connectivity::from_triangles(&[[0, 1, 2], [0, 2, 3]]),
            &(0..9)
                .map(|t| {
                    let z = t as f32 * 0.1;
                    vec![0.0, 0.0, z, 1.0, 0.0, z * z, 1.0, 1.0, 0.0, 0.0, 1.0, -z]
                })
                .collect::<Vec<_>>(),
        )
        .unwrap();
        let options = crate::EncodeOptions {
            keyframe_interval: crate::KeyframeInterval::Frames(4),
            ..crate::EncodeOptions::default()
        };
        let bytes = crate::encode(&seq, &options).unwrap();
        let dec = super::super::Decoder::new(&bytes, &Default::default()).unwrap();
        let offsets = dec.index().unwrap();
        let h = dec.header();
        let costs = frame_costs(&bytes, &offsets, &[4, 4, 1], true, h.reference_window);
        // each segment's key frame is multi-parallelogram
        assert!(costs.iter().all(|c| c[0] == 3.7), "{costs:?}");
        assert_eq!(
            costs.iter().map(Vec::len).collect::<Vec<_>>(),
            vec![4, 4, 1]
        );
        // a stream that does not read so: all alike
        let cut = &bytes[..offsets[1] as usize + 20];
        assert_eq!(
            frame_costs(cut, &offsets, &[4, 4, 1], true, 1),
            alike(&[4, 4, 1])
        );
    }
}
