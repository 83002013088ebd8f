"""encode / decode / Decoder / evaluate / topology on generated meshes."""

import threading

import numpy as np
import pytest

import dynmesh

from conftest import default_interval, wave_grid


#: The version field of a format 1.0 stream (after the 8-byte signature).
VERSION_1_0 = b"\x00\x01"


def bound(step, positions, rdo=True):
    """The codec's error bound plus float32 rounding of the reconstruction: one step by
    default (rate-distortion optimised quantisation), step/2 with rdo=False."""
    return (step if rdo else step / 2) + np.abs(positions).max() * np.finfo(np.float32).eps * 2


def test_round_trip_within_one_step(grid):
    positions, faces = grid
    data = dynmesh.encode(positions, faces, bits=12)
    assert isinstance(data, bytes)
    assert len(data) < positions.nbytes / 2
    back, back_faces = dynmesh.decode(data)
    assert back.dtype == np.float32 and back.shape == positions.shape
    assert back.flags.c_contiguous
    assert back_faces.dtype == np.uint32 and back_faces.shape == faces.shape
    np.testing.assert_array_equal(back_faces, faces)
    step = dynmesh.Decoder(data).step
    diag = np.linalg.norm(positions.reshape(-1, 3).max(0) - positions.reshape(-1, 3).min(0))
    assert step == pytest.approx(diag / 2**12, rel=1e-6)
    assert np.abs(back - positions).max() <= bound(step, positions)


def test_default_is_bits_12(grid):
    positions, faces = grid
    assert dynmesh.encode(positions, faces) == dynmesh.encode(positions, faces, bits=12)


def test_explicit_step(grid):
    positions, faces = grid
    back, _ = dynmesh.decode(dynmesh.encode(positions, faces, step=0.01))
    assert np.abs(back - positions).max() <= bound(0.01, positions)
    assert dynmesh.Decoder(dynmesh.encode(positions, faces, step=0.01)).step == 0.01


def test_lossless_is_bit_exact(grid):
    positions, faces = grid
    data = dynmesh.encode(positions, faces, lossless=True)
    back, _ = dynmesh.decode(data)
    assert back.tobytes() == positions.tobytes()
    dec = dynmesh.Decoder(data)
    assert dec.lossless and dec.step == 0.0


def test_float64_input_is_converted_to_float32():
    p32, faces = wave_grid(dtype=np.float32)
    p64, _ = wave_grid(dtype=np.float64)
    assert p64.dtype == np.float64
    # float64 rounds to the same float32 values, so the streams are identical
    assert dynmesh.encode(p64, faces) == dynmesh.encode(p32, faces)
    back, _ = dynmesh.decode(dynmesh.encode(p64, faces, lossless=True))
    assert back.dtype == np.float32
    np.testing.assert_array_equal(back, p64.astype(np.float32))


def test_strided_and_list_inputs(grid):
    positions, faces = grid
    expected = dynmesh.encode(positions, faces)
    wide = np.zeros(positions.shape[:2] + (6,), dtype=np.float32)
    wide[:, :, ::2] = positions
    strided = wide[:, :, ::2]
    assert not strided.flags.c_contiguous
    assert dynmesh.encode(strided, faces) == expected
    fortran = np.asfortranarray(positions)
    assert dynmesh.encode(fortran, faces) == expected
    assert dynmesh.encode(fortran.astype(np.float64, order="F"), faces) == expected
    assert dynmesh.encode(positions, np.asfortranarray(faces)) == expected
    assert dynmesh.encode(positions.tolist(), faces.tolist()) == expected


@pytest.mark.parametrize("dtype", [np.int32, np.int64, np.uint32, np.uint16, np.int8])
def test_face_dtypes(dtype):
    positions, faces = wave_grid(n=5, frames=3)
    expected = dynmesh.encode(positions, faces)
    assert dynmesh.encode(positions, faces.astype(dtype)) == expected
    assert dynmesh.encode(positions, [np.asarray(f, dtype) for f in faces]) == expected


def test_polygons_round_trip(polygons):
    positions, faces = polygons
    data = dynmesh.encode(positions, faces, step=0.001)
    back, back_faces = dynmesh.decode(data)
    assert isinstance(back_faces, list)
    assert [f.dtype for f in back_faces] == [np.uint32] * len(faces)
    assert [f.tolist() for f in back_faces] == faces
    assert np.abs(back - positions).max() <= bound(0.001, positions)


def test_quad_array(grid):
    positions, _ = grid
    n = 12
    idx = np.arange(n * n).reshape(n, n)
    quads = np.stack(
        [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()], 1
    )
    back, back_faces = dynmesh.decode(dynmesh.encode(positions, quads))
    assert isinstance(back_faces, list) and len(back_faces) == len(quads)
    np.testing.assert_array_equal(np.stack(back_faces), quads)


def test_no_faces_is_a_point_cloud():
    positions = np.random.default_rng(1).random((4, 6, 3), dtype=np.float32)
    back, faces = dynmesh.decode(dynmesh.encode(positions, np.zeros((0, 3), np.int64)))
    assert faces.shape == (0, 3)
    back2, _ = dynmesh.decode(dynmesh.encode(positions, []))
    np.testing.assert_array_equal(back, back2)


@pytest.mark.parametrize("predictor", ["auto", *dynmesh.PREDICTORS])
def test_every_predictor(grid, predictor):
    positions, faces = grid
    data = dynmesh.encode(positions, faces, bits=10, predictor=predictor)
    back, _ = dynmesh.decode(data)
    assert np.abs(back - positions).max() <= bound(dynmesh.Decoder(data).step, positions)


def test_predictor_options(grid):
    positions, faces = grid
    a = dynmesh.encode(positions, faces, predictor="auto", predictors=["mvavg"])
    b = dynmesh.encode(positions, faces, predictor="auto", predictors=("mvavg", "elp"))
    c = dynmesh.encode(positions, faces, spatial="average")
    assert a and b and c
    dec = dynmesh.Decoder(a)
    next(dec)
    next(dec)
    assert dec.last_predictor == "mvavg"


def test_streaming_decoder_equals_decode(grid):
    positions, faces = grid
    data = dynmesh.encode(positions, faces, bits=11)
    whole, whole_faces = dynmesh.decode(data)
    dec = dynmesh.Decoder(data)
    assert len(dec) == dec.frame_count == positions.shape[0]
    assert dec.vertex_count == positions.shape[1]
    np.testing.assert_array_equal(dec.faces, whole_faces)
    assert dec.frames_decoded == 0
    frames = list(dec)
    assert dec.frames_decoded == len(frames) == positions.shape[0]
    for f in frames:
        assert f.shape == (positions.shape[1], 3) and f.dtype == np.float32
    np.testing.assert_array_equal(np.stack(frames), whole)
    assert list(dec) == []  # an iterator: one pass
    assert "Decoder" in repr(dec)


def test_decoder_accepts_bytearray_and_memoryview(grid):
    positions, faces = grid
    data = dynmesh.encode(positions, faces)
    whole, _ = dynmesh.decode(data)
    for view in (bytearray(data), memoryview(data)):
        np.testing.assert_array_equal(dynmesh.decode(view)[0], whole)
        np.testing.assert_array_equal(np.stack(list(dynmesh.Decoder(view))), whole)


def test_decoder_on_a_cut_stream_yields_complete_frames_then_raises(grid):
    positions, faces = grid
    # a key frame every 2 frames: each starts a frame group, so the frames of the
    # groups before the cut come out
    data = dynmesh.encode(positions, faces, keyframe_interval=2)
    cut = data[: len(data) * 2 // 3]
    dec = dynmesh.Decoder(cut)
    got = []
    with pytest.raises(dynmesh.DecodeError, match="truncated"):
        for frame in dec:
            got.append(frame)
    assert 0 < len(got) < positions.shape[0]
    whole, _ = dynmesh.decode(data)
    np.testing.assert_array_equal(np.stack(got), whole[: len(got)])
    # the default (a key frame every few seconds, over 10 frames at 30 fps): here one
    # group holds them all
    assert default_interval() >= positions.shape[0]
    grouped = dynmesh.encode(positions, faces)
    dec = dynmesh.Decoder(grouped[: len(grouped) * 2 // 3])
    with pytest.raises(dynmesh.DecodeError, match="truncated"):
        assert next(iter(dec)) is None


CLI_EVAL_KEYS = {
    "vertices", "frames", "triangles", "bytes", "bytes_connectivity", "bytes_frames",
    "bpvf", "bpvf_geometry", "kg", "kg_temporal", "max_error", "max_error_rel", "rmse_rel",
    "step", "error_bound", "encode_seconds", "decode_seconds", "encode_vertex_frames_per_second",
    "decode_vertex_frames_per_second", "predictor_counts", "residual_bits",
    "residual_entropy_bits", "coder_overhead", "reference_window", "long_term_frames",
    "quantised_trials", "bytes_index", "key_frames", "keyframe_interval",
}  # fmt: skip


def test_evaluate_keys_and_values(grid):
    positions, faces = grid
    r = dynmesh.evaluate(positions, faces, bits=12)
    assert set(r) == CLI_EVAL_KEYS
    frames, vertices = positions.shape[:2]
    assert (r["vertices"], r["frames"], r["triangles"]) == (vertices, frames, len(faces))
    assert r["bytes"] == len(dynmesh.encode(positions, faces, bits=12))
    assert r["bpvf"] == pytest.approx(r["bytes"] * 8 / (vertices * frames))
    assert r["bytes_frames"] + r["bytes_connectivity"] < r["bytes"]
    assert 0 < r["max_error"] <= bound(r["step"], positions)
    assert r["error_bound"] == r["step"]  # rdo is on by default
    assert 0 < r["kg"] < 1 and 0 < r["rmse_rel"] <= r["max_error_rel"]
    assert sum(r["predictor_counts"].values()) == frames
    assert set(r["predictor_counts"]) <= {"multi-parallelogram", "mvavg", "mvavg2", "mvrot-fast"}
    # auto tries several predictors a frame (the first frame one)
    assert frames < r["quantised_trials"] <= 1 + 5 * (frames - 1)
    # 10 frames at 30 fps: the default interval (seconds) leaves frame 0 alone
    assert (r["key_frames"], r["keyframe_interval"]) == (1, default_interval())
    assert r["keyframe_interval"] >= frames
    assert r["bytes_index"] == 0  # (one segment: no seek index)
    lossless = dynmesh.evaluate(positions, faces, lossless=True)
    assert lossless["max_error"] == lossless["step"] == lossless["error_bound"] == 0


def test_long_term_references_on_a_looping_clip():
    # the wave repeats every 4 frames while the grid drifts: frames 4.. predict from
    # four frames back (bitstream version 5)
    positions, faces = wave_grid(n=12, frames=10)
    for f in range(10):
        positions[f] = wave_grid(n=12, frames=f % 4 + 1)[0][f % 4]
        positions[f, :, 0] += 0.01 * f
    looped = dynmesh.evaluate(positions, faces, bits=12)
    assert looped["reference_window"] >= 4 and looped["long_term_frames"] > 0
    plain = dynmesh.evaluate(positions, faces, bits=12, reference_window=1)
    assert plain["reference_window"] == 1 and plain["long_term_frames"] == 0
    assert looped["bytes"] < plain["bytes"]
    # every stream is format 1.0, whatever the options
    data = dynmesh.encode(
        positions, faces, bits=12, predictors=["angle", "mvavg"], spatial="parallelogram"
    )
    assert data[8:10] == VERSION_1_0
    back, _ = dynmesh.decode(data)
    assert np.abs(back.astype(np.float64) - positions).max() <= looped["error_bound"] * (1 + 1e-6)
    assert dynmesh.encode(positions, faces, bits=12)[8:10] == VERSION_1_0
    with pytest.raises(ValueError, match="256"):
        dynmesh.encode(positions, faces, reference_window=300)


def test_residual_codings_round_trip():
    positions, faces = wave_grid(n=10, frames=6)
    for name in ("rans-temporal", "v1"):
        data = dynmesh.encode(positions, faces, bits=12, residual_coding=name)
        assert data[8:10] == VERSION_1_0, name
        back, _ = dynmesh.decode(data)
        bound = dynmesh.evaluate(positions, faces, bits=12, residual_coding=name)["error_bound"]
        assert np.abs(back.astype(np.float64) - positions).max() <= bound * (1 + 1e-6), name
    # the codings of pre-1.0 streams are gone
    for gone in ("huffman", "rans-neighbour", "rans", "context"):
        with pytest.raises(ValueError, match="rans-temporal or v1"):
            dynmesh.encode(positions, faces, residual_coding=gone)


def test_rdo_off_rounds_to_the_nearest_step(grid):
    positions, faces = grid
    off = dynmesh.encode(positions, faces, bits=12, rdo=False)
    on = dynmesh.encode(positions, faces, bits=12, rdo=True)
    assert on == dynmesh.encode(positions, faces, bits=12)  # rdo=True is the default
    step = dynmesh.Decoder(off).step
    assert dynmesh.Decoder(on).step == step  # the same quantisation, other indices
    back, _ = dynmesh.decode(off)
    assert np.abs(back - positions).max() <= bound(step, positions, rdo=False)
    back_on, _ = dynmesh.decode(on)
    assert np.abs(back_on - positions).max() <= bound(step, positions)
    # rdo trades error for bits: here 1907 bytes against 1991
    assert len(on) <= len(off)
    r_off = dynmesh.evaluate(positions, faces, bits=12, rdo=False)
    r_on = dynmesh.evaluate(positions, faces, bits=12)
    assert r_off["step"] == r_on["step"] == step
    assert r_off["error_bound"] == step / 2
    assert r_on["error_bound"] == step
    assert (r_off["bytes"], r_on["bytes"]) == (len(off), len(on))
    assert 0 < r_off["max_error"] <= bound(step, positions, rdo=False)
    swept = dynmesh.sweep(positions, faces, bits=[12], predictors=["auto"], rdo=False)
    assert swept[0]["bytes"] == len(off) and swept[0]["error_bound"] == step / 2
    # lossless ignores rdo
    assert dynmesh.encode(positions, faces, lossless=True, rdo=False) == dynmesh.encode(
        positions, faces, lossless=True
    )


def test_topology(polygons):
    _, faces = polygons
    t = dynmesh.topology(faces, 8)
    assert t == {
        "vertices": 8, "faces": 6, "triangles": 9, "polygons": 2, "edges": t["edges"],
        "boundary_edges": t["boundary_edges"], "non_manifold_edges": t["non_manifold_edges"],
        "components": 1, "unreferenced_vertices": 1, "degenerate_faces": 1,
        "duplicate_faces": 1,
    }  # fmt: skip
    grid_faces = wave_grid(n=4)[1]
    g = dynmesh.topology(grid_faces, 16)
    assert (g["edges"], g["boundary_edges"], g["non_manifold_edges"]) == (33, 12, 0)
    with pytest.raises(ValueError, match="vertex 6"):
        dynmesh.topology(faces, 6)


def test_threads_share_the_codec(grid):
    # encode and decode release the GIL; concurrent calls must give the same results
    positions, faces = grid
    expected = dynmesh.encode(positions, faces)
    out = [None] * 4

    def work(i):
        out[i] = dynmesh.decode(dynmesh.encode(positions, faces))[0]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    whole, _ = dynmesh.decode(expected)
    for o in out:
        np.testing.assert_array_equal(o, whole)
