"""Real data from ../shared/datasets (skipped when absent, a failure under CI=true)."""

import numpy as np

import dynmesh

from conftest import dataset, default_interval


def test_chicken_crossing_bits_12():
    positions, faces = dynmesh.read(dataset("chicken_crossing"))
    assert positions.shape == (400, 3030, 3)
    assert faces.dtype == np.uint32 and faces.shape[1] == 3
    data = dynmesh.encode(positions, faces, bits=12)
    back, back_faces = dynmesh.decode(data)
    np.testing.assert_array_equal(back_faces, faces)
    step = dynmesh.Decoder(data).step
    lo, hi = positions.reshape(-1, 3).min(0), positions.reshape(-1, 3).max(0)
    diag = float(np.linalg.norm(hi.astype(np.float64) - lo))
    assert abs(step - diag / 4096) <= 1e-9 * diag
    err = np.abs(back.astype(np.float64) - positions).max()
    rounding = np.abs(positions).max() * np.finfo(np.float32).eps * 2
    # rate-distortion optimised quantisation (the default): within one step
    assert err <= step + rounding
    # format 1.0
    assert data[8:10] == b"\x00\x01"
    # the default's key frames: every DEFAULT_KEYFRAME_INTERVAL (no frame rate: 30 fps)
    r = dynmesh.evaluate(positions, faces, bits=12)
    assert r["bytes"] == len(data)
    assert r["max_error"] == err and r["error_bound"] == step
    k = default_interval(frames=400)
    assert r["keyframe_interval"] == dynmesh.Decoder(data).keyframe_interval == k
    assert r["key_frames"] == -(-400 // k) == r["predictor_counts"]["multi-parallelogram"]
    # the README's "Results so far" row for the default (frame 0 by multi-parallelogram,
    # auto over mvavg, mvavg2 and mvrot-fast per frame, rANS residuals with temporal and
    # neighbour shifts, degree-driven compressed connectivity, rdo, long-term
    # references) at 12 bits, with frame 0 the only key frame: the figures of the
    # pre-1.0 streams (bitstream version 0.11)
    none = dynmesh.evaluate(positions, faces, bits=12, keyframe_interval="none")
    # (1.76 and 1.69 with one FRAM chunk per frame, before frame groups: session 11;
    # 1.74 and 1.67 before stale candidates rested, session 13)
    assert round(none["bpvf"], 2) == 1.73 and round(none["bpvf_geometry"], 2) == 1.66
    assert (none["key_frames"], none["keyframe_interval"], none["bytes_index"]) == (1, 0, 0)
    # (11 of its frames predict from older frames; 193 use mvrot-fast)
    assert none["predictor_counts"]["mvrot-fast"] == 193
    assert none["predictor_counts"]["multi-parallelogram"] == 1
    assert round(none["kg"], 3) == 0.407 and round(none["kg_temporal"], 4) == 0.0652
    assert none["reference_window"] == 8 and none["long_term_frames"] == 11
    # key frames at most 5 s apart (150 frames at 30 fps), spread evenly: 3 segments of
    # 134, 134 and 132 frames, 0.08 bpvf more (0.10 with segments of 150, 150 and 100)
    five = dynmesh.evaluate(positions, faces, bits=12, keyframe_interval="5s")
    assert five["bytes"] == dynmesh.evaluate(positions, faces, bits=12, keyframe_interval=134)["bytes"]
    assert (five["key_frames"], five["keyframe_interval"], five["bytes_index"]) == (3, 134, 29)
    assert round(five["bpvf"], 2) == 1.81 and round(five["bpvf_geometry"], 2) == 1.75
    every_150 = dynmesh.evaluate(positions, faces, bits=12, keyframe_interval=150)
    assert round(every_150["bpvf"], 2) == 1.83 and round(every_150["bpvf_geometry"], 2) == 1.76
    assert round(five["kg"], 3) == 0.406
    assert five["predictor_counts"]["multi-parallelogram"] == 3
    # rdo=False rounds every residual to the nearest index (within step/2): the
    # `--no-rdo` figures (the default residual coding, rounding to the nearest index)
    off = dynmesh.evaluate(positions, faces, bits=12, rdo=False, keyframe_interval="none")
    # (geometry 2.8641 -> 2.8662, kg 0.3494 -> 0.3495 with the encoder's neighbour-share
    # search, session 10; geometry 2.87 -> 2.84 with frame groups, session 11)
    assert round(off["bpvf"], 2) == 2.91 and round(off["bpvf_geometry"], 2) == 2.84
    assert round(off["kg"], 3) == 0.350 and round(off["kg_temporal"], 4) == 0.0560
    assert off["error_bound"] == step / 2
    assert off["max_error"] <= step / 2 + rounding
    # seeking gives the same frames as decoding front to back
    dec = dynmesh.Decoder(data)
    for f in (399, 150, 151, 0, 299, 42):
        np.testing.assert_array_equal(dec[f], back[f])
    # the streaming decoder gives the same frames
    dec = dynmesh.Decoder(data)
    for f, frame in enumerate(dec):
        if f % 97 == 0:
            np.testing.assert_array_equal(frame, back[f])
    assert dec.frames_decoded == 400


def test_lowpoly_cat_looks_ahead():
    # 398 vertices: auto looks one frame ahead where two trials come close; at 12 bits
    # that codes the cat 3.9% smaller in geometry (docs/results/beyond-the-paper.md)
    positions, faces = dynmesh.read(dataset("lowpoly_cat_run/original/animation"))
    assert positions.shape[1] == 398
    ahead = dynmesh.evaluate(positions, faces, bits=12)
    greedy = dynmesh.evaluate(positions, faces, bits=12, lookahead=False)
    assert ahead["bytes"] < 0.97 * greedy["bytes"]
    assert ahead["error_bound"] == greedy["error_bound"]
    # the same stream format: both decode within the same bound
    for look in (True, False):
        data = dynmesh.encode(positions, faces, bits=12, lookahead=look)
        back, _ = dynmesh.decode(data)
        assert np.abs(back.astype(np.float64) - positions).max() <= ahead["error_bound"] * (1 + 1e-6)
