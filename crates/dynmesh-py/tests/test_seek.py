"""Format 1.0: key frames, Decoder.seek and indexing, profiles, frame rate."""

import numpy as np
import pytest

import dynmesh

from conftest import default_interval, wave_grid


def moving_grid(frames=23):
    """A 10 x 10 wave grid drifting along x: every frame differs."""
    return wave_grid(n=10, frames=frames)


@pytest.fixture(params=[7, "none"], ids=["interval-7", "interval-none"])
def stream(request):
    """(stream bytes, every frame decoded front to back (F, V, 3), the interval)."""
    positions, faces = moving_grid()
    data = dynmesh.encode(positions, faces, bits=11, keyframe_interval=request.param)
    whole, _ = dynmesh.decode(data)
    return data, whole, request.param


def test_iteration_equals_decode(stream):
    data, whole, _ = stream
    np.testing.assert_array_equal(np.stack(list(dynmesh.Decoder(data))), whole)


def test_keyframe_interval_property(stream):
    data, _, interval = stream
    assert dynmesh.Decoder(data).keyframe_interval == (0 if interval == "none" else interval)


def test_seek_then_iterate_is_bit_identical(stream):
    data, whole, _ = stream
    frames = len(whole)
    dec = dynmesh.Decoder(data)
    # forward, backward, across and within segments, to the ends
    for i in [5, 0, 13, 14, 6, 7, 22, 21, 1, 13, 13]:
        dec.seek(i)
        assert dec.frames_decoded == i
        frame = next(dec)
        assert frame.dtype == np.float32 and frame.shape == whole[i].shape
        assert frame.tobytes() == whole[i].tobytes(), i
        # iteration goes on from there
        rest = list(dec)
        assert len(rest) == frames - i - 1
        if rest:
            assert np.stack(rest).tobytes() == whole[i + 1 :].tobytes(), i
    # after the end, a seek starts again
    dec.seek(3)
    assert np.stack(list(dec)).tobytes() == whole[3:].tobytes()


def test_indexing_is_bit_identical(stream):
    data, whole, _ = stream
    frames = len(whole)
    dec = dynmesh.Decoder(data)
    for i in [0, 8, 3, 22, 7, 14, 15, 0]:
        frame = dec[i]
        assert frame.dtype == np.float32 and frame.shape == whole[i].shape
        assert frame.tobytes() == whole[i].tobytes(), i
        assert dec.frames_decoded == i + 1
    # numpy integers index too
    assert dec[np.int64(9)].tobytes() == whole[9].tobytes()
    # iterating after an index yields the next frame
    dec[10]
    assert next(dec).tobytes() == whole[11].tobytes()
    for i in range(frames):
        assert dec[i].tobytes() == whole[i].tobytes()


def test_negative_indices(stream):
    data, whole, _ = stream
    frames = len(whole)
    dec = dynmesh.Decoder(data)
    for i in [-1, -frames, -8, -15]:
        assert dec[i].tobytes() == whole[i].tobytes(), i
    dec.seek(-2)
    assert dec.frames_decoded == frames - 2
    assert np.stack(list(dec)).tobytes() == whole[-2:].tobytes()


def test_out_of_range_is_an_index_error(stream):
    data, whole, _ = stream
    frames = len(whole)
    dec = dynmesh.Decoder(data)
    for i in [frames, frames + 5, -frames - 1, -1000]:
        with pytest.raises(IndexError):
            dec[i]
        with pytest.raises(IndexError):
            dec.seek(i)
    with pytest.raises(TypeError):
        dec[1.5]
    with pytest.raises(TypeError):
        dec["1"]
    # the decoder still works
    assert dec[4].tobytes() == whole[4].tobytes()


def test_slices(stream):
    data, whole, _ = stream
    dec = dynmesh.Decoder(data)
    for s in [
        slice(None),
        slice(3, 17),
        slice(None, None, 4),
        slice(5, 20, 3),
        slice(-5, None),
        slice(None, None, -1),
        slice(20, 2, -6),
        slice(8, 8),
        slice(100, 200),
    ]:
        got = dec[s]
        expected = whole[s]
        assert got.dtype == np.float32 and got.shape == expected.shape, s
        assert got.tobytes() == expected.tobytes(), s


def test_a_list_is_an_iterable(stream):
    # (a decoder indexes and has a length: list() and for loops still iterate)
    data, whole, _ = stream
    dec = dynmesh.Decoder(data)
    dec.seek(len(whole) - 3)
    assert len(list(dec)) == 3


def test_keyframes_cost_bytes():
    positions, faces = moving_grid()
    none = dynmesh.encode(positions, faces, keyframe_interval="none")
    every = dynmesh.encode(positions, faces, keyframe_interval=1)
    seven = dynmesh.encode(positions, faces, keyframe_interval=7)
    assert len(every) > len(seven) > len(none)
    r_none = dynmesh.evaluate(positions, faces, keyframe_interval="none")
    r_every = dynmesh.evaluate(positions, faces, keyframe_interval=1)
    r_seven = dynmesh.evaluate(positions, faces, keyframe_interval="7")
    assert (r_none["key_frames"], r_none["keyframe_interval"]) == (1, 0)
    assert (r_every["key_frames"], r_every["keyframe_interval"]) == (23, 1)
    assert (r_seven["key_frames"], r_seven["keyframe_interval"]) == (4, 7)
    assert r_every["bytes"] == len(every) and r_none["bytes"] == len(none)
    # every key frame is coded spatially
    assert r_every["predictor_counts"] == {"multi-parallelogram": 23}
    # 0 is "none"
    assert dynmesh.encode(positions, faces, keyframe_interval=0) == none
    # all decode within the bound
    for data in (none, every, seven):
        back, _ = dynmesh.decode(data)
        assert np.abs(back.astype(np.float64) - positions).max() <= r_none["error_bound"] * (1 + 1e-6)


def test_keyframe_interval_in_seconds_uses_the_frame_rate():
    positions, faces = moving_grid()
    # 30 fps without a frame rate: 0.2 s is at most 6 frames (the 23 in 6, 6, 6 and 5)
    r = dynmesh.evaluate(positions, faces, keyframe_interval="0.2s")
    assert (r["keyframe_interval"], r["key_frames"]) == (6, 4)
    # at 50 fps at most 10, spread evenly: 8, 8 and 7
    r = dynmesh.evaluate(positions, faces, keyframe_interval="0.2s", frame_rate=50.0)
    assert (r["keyframe_interval"], r["key_frames"]) == (8, 3)
    # the default (a number of seconds) at 2 fps and at 30 fps
    assert dynmesh.DEFAULT_KEYFRAME_INTERVAL.endswith("s") and dynmesh.DEFAULT_FRAME_RATE == 30.0
    r = dynmesh.evaluate(positions, faces, frame_rate=2)
    # (at most 10 frames at 2 fps: the 23 frames in segments of 8, 8 and 7)
    k = default_interval(2, frames=23)
    assert (r["keyframe_interval"], r["key_frames"]) == (k, -(-23 // k)) == (8, 3)
    assert r["key_frames"] > 1
    assert dynmesh.Decoder(dynmesh.encode(positions, faces)).keyframe_interval == default_interval()
    one_second = dynmesh.encode(positions, faces, keyframe_interval="1s", frame_rate=24)
    assert dynmesh.Decoder(one_second).keyframe_interval == 24


def test_index_costs_bytes_and_decodes_the_same():
    positions, faces = moving_grid()
    with_index = dynmesh.encode(positions, faces, keyframe_interval=5)
    without = dynmesh.encode(positions, faces, keyframe_interval=5, index=False)
    assert len(without) < len(with_index)
    r = dynmesh.evaluate(positions, faces, keyframe_interval=5)
    r_no = dynmesh.evaluate(positions, faces, keyframe_interval=5, index=False)
    assert r["bytes_index"] == len(with_index) - len(without) and r_no["bytes_index"] == 0
    whole, _ = dynmesh.decode(with_index)
    np.testing.assert_array_equal(dynmesh.decode(without)[0], whole)
    # seeking without the index reads the chunks front to back: the same frames
    dec = dynmesh.Decoder(without)
    for i in [17, 3, 22, 10]:
        assert dec[i].tobytes() == whole[i].tobytes()


def test_frame_rate_round_trip():
    positions, faces = moving_grid(frames=5)
    assert dynmesh.Decoder(dynmesh.encode(positions, faces)).frame_rate is None
    for fps in (24.0, 29.97, 60):
        dec = dynmesh.Decoder(dynmesh.encode(positions, faces, frame_rate=fps))
        assert dec.frame_rate == pytest.approx(fps, rel=1e-6)
        assert dec.frame_rate == float(np.float32(fps))
    lossless = dynmesh.encode(positions, faces, lossless=True, frame_rate=25)
    assert dynmesh.Decoder(lossless).frame_rate == 25.0
    # the frame rate changes no frame
    np.testing.assert_array_equal(
        dynmesh.decode(dynmesh.encode(positions, faces, frame_rate=24))[0],
        dynmesh.decode(dynmesh.encode(positions, faces))[0],
    )


def test_fast_profile_round_trip_within_a_step():
    positions, faces = moving_grid()
    data = dynmesh.encode(positions, faces, bits=10, profile="fast")
    # format 1.1 (the grid coding)
    assert data[8:10] == bytes([0x01, 0x01])
    back, back_faces = dynmesh.decode(data)
    step = dynmesh.Decoder(data).step
    rounding = np.abs(positions).max() * np.finfo(np.float32).eps * 2
    # rate-distortion optimised (the default): within one step
    assert np.abs(back - positions).max() <= step + rounding
    r = dynmesh.evaluate(positions, faces, bits=10, profile="fast")
    assert r["bytes"] == len(data) and r["error_bound"] == step
    # rdo=False: the nearest residuals, within half a step
    nearest = dynmesh.encode(positions, faces, bits=10, profile="fast", rdo=False)
    assert np.abs(dynmesh.decode(nearest)[0] - positions).max() <= step / 2 + rounding
    off = dynmesh.evaluate(positions, faces, bits=10, profile="fast", rdo=False)
    assert off["bytes"] == len(nearest) and off["error_bound"] == step / 2
    # seeking gives the frames of front-to-back decoding
    d = dynmesh.Decoder(data)
    np.testing.assert_array_equal(d[len(back) - 1], back[-1])
    np.testing.assert_array_equal(d[0], back[0])


def test_paper_profile_round_trip_within_half_a_step():
    positions, faces = moving_grid()
    data = dynmesh.encode(positions, faces, bits=10, profile="paper")
    back, _ = dynmesh.decode(data)
    step = dynmesh.Decoder(data).step
    rounding = np.abs(positions).max() * np.finfo(np.float32).eps * 2
    assert np.abs(back - positions).max() <= step / 2 + rounding
    r = dynmesh.evaluate(positions, faces, bits=10, profile="paper")
    assert r["bytes"] == len(data)
    assert r["error_bound"] == step / 2 and r["reference_window"] == 1
    assert set(r["predictor_counts"]) <= {"parallelogram", "angle", "mvavg"}
    assert r["predictor_counts"].get("parallelogram") == 1
    # the paper's setup is its own stream, and every option given overrides it
    assert data != dynmesh.encode(positions, faces, bits=10)
    explicit = dict(
        predictors=["mvavg", "angle"],
        spatial="parallelogram",
        residual_coding="v1",
        rdo=False,
        reference_window=1,
        lookahead=False,
    )
    assert dynmesh.encode(positions, faces, bits=10, **explicit) == data
    assert dynmesh.encode(positions, faces, bits=10, profile="paper", **explicit) == data
    rdo = dynmesh.evaluate(
        positions, faces, bits=10, profile="paper", residual_coding="rans-temporal", rdo=True
    )
    assert rdo["error_bound"] == step
    spatial = dynmesh.evaluate(positions, faces, bits=10, profile="paper", spatial="average")
    assert spatial["predictor_counts"].get("average") == 1
    # None keeps the profile's value
    nones = dict(
        predictors=None,
        spatial=None,
        rdo=None,
        reference_window=None,
        residual_coding=None,
        lookahead=None,
    )
    assert dynmesh.encode(positions, faces, bits=10, profile="paper", **nones) == data
    assert dynmesh.encode(positions, faces, bits=10, profile="default", **nones) == dynmesh.encode(
        positions, faces, bits=10
    )


def test_paper_profile_seeks():
    positions, faces = moving_grid()
    data = dynmesh.encode(positions, faces, profile="paper", keyframe_interval=4)
    whole, _ = dynmesh.decode(data)
    dec = dynmesh.Decoder(data)
    for i in [21, 2, 9, 8, 0]:
        assert dec[i].tobytes() == whole[i].tobytes()


def test_sweep_passes_the_profile_and_options():
    positions, faces = moving_grid(frames=6)
    (r,) = dynmesh.sweep(
        positions, faces, bits=[9], predictors=["auto"], profile="paper", keyframe_interval=3
    )
    expected = dynmesh.evaluate(positions, faces, bits=9, profile="paper", keyframe_interval=3)
    assert r["bytes"] == expected["bytes"] and r["key_frames"] == 2
    assert r["predictor"] == "auto" and r["bits"] == 9


def test_order_levels():
    """order="vertices" keeps the vertex order (the same positions, losslessly) and the
    faces as a set; "none" renumbers; a bad name is a ValueError."""
    n = 9
    faces = np.array(
        [[y * n + x, y * n + x + 1, (y + 1) * n + x + 1] for y in range(n - 1) for x in range(n - 1)]
        + [[y * n + x, (y + 1) * n + x + 1, (y + 1) * n + x] for y in range(n - 1) for x in range(n - 1)],
        dtype=np.uint32,
    )[::-1].copy()
    t = np.arange(3, dtype=np.float32)[:, None]
    xy = np.array([[x, y] for y in range(n) for x in range(n)], dtype=np.float32)
    pos = np.stack([np.broadcast_to(xy[:, 0], (3, n * n)), np.broadcast_to(xy[:, 1], (3, n * n)), np.sin(xy[:, 0] + t)], axis=-1).astype(np.float32)
    sizes = {}
    for order in ["full", "vertices", "none"]:
        data = dynmesh.encode(pos, faces, lossless=True, order=order)
        sizes[order] = len(data)
        back, back_faces = dynmesh.decode(data)
        if order != "none":
            assert np.array_equal(back, pos)
        if order == "full":
            assert np.array_equal(back_faces, faces)
        else:
            as_set = lambda f: sorted(tuple(sorted(r)) for r in np.asarray(f).tolist())
            if order == "vertices":
                assert as_set(back_faces) == as_set(faces)
    assert sizes["vertices"] < sizes["full"]
    ev = dynmesh.evaluate(pos, faces, bits=10, order="none")
    assert ev["kg"] < 1.0
    with pytest.raises(ValueError):
        dynmesh.encode(pos, faces, order="reorder")
