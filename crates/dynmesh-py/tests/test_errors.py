"""Errors: Python exceptions carrying the Rust messages; never a panic."""

import numpy as np
import pytest

import dynmesh


def test_exception_hierarchy():
    for cls in (dynmesh.DecodeError, dynmesh.EncodeError, dynmesh.FormatError):
        assert issubclass(cls, dynmesh.DynmeshError)
        assert cls.__module__ == "dynmesh"
    assert issubclass(dynmesh.DynmeshError, Exception)


def test_bad_bytes_raise_decode_error_with_the_message(grid):
    with pytest.raises(dynmesh.DecodeError, match="not a dynmesh stream"):
        dynmesh.decode(b"definitely not a mesh")
    with pytest.raises(dynmesh.DecodeError, match="not a dynmesh stream"):
        dynmesh.Decoder(b"definitely not a mesh")
    data = dynmesh.encode(*grid)
    with pytest.raises(dynmesh.DecodeError, match="truncated"):
        dynmesh.decode(data[:-3])
    with pytest.raises(dynmesh.DecodeError, match="truncated"):
        dynmesh.decode(data[:4])
    corrupt = bytearray(data)
    corrupt[len(data) // 2] ^= 0x55
    with pytest.raises(dynmesh.DecodeError, match="checksum|malformed"):
        dynmesh.decode(bytes(corrupt))
    with pytest.raises(dynmesh.DynmeshError):
        dynmesh.decode(b"")


def test_every_cut_and_flip_is_an_error_not_a_crash(grid):
    positions, faces = grid
    data = dynmesh.encode(positions[:3], faces)
    for cut in range(0, len(data), 7):
        with pytest.raises(dynmesh.DecodeError):
            dynmesh.decode(data[:cut])
    for i in range(0, len(data), 5):
        b = bytearray(data)
        b[i] ^= 0xFF
        try:
            dynmesh.decode(bytes(b))
        except dynmesh.DecodeError:
            pass


def test_non_bytes_data_is_a_type_error():
    for bad in ("text", 12, None, [1, 2, 3]):
        with pytest.raises(TypeError):
            dynmesh.decode(bad)
        with pytest.raises(TypeError):
            dynmesh.Decoder(bad)


def test_wrong_shapes_are_value_errors(grid):
    positions, faces = grid
    with pytest.raises(ValueError, match=r"shape \(frames, vertices, 3\), got \(144, 3\)"):
        dynmesh.encode(positions[0], faces)
    with pytest.raises(ValueError, match="shape"):
        dynmesh.encode(positions[:, :, :2], faces)
    with pytest.raises(ValueError, match="no frame"):
        dynmesh.encode(positions[:0], faces)
    with pytest.raises(ValueError, match="shape"):
        dynmesh.encode(positions, faces.ravel())
    with pytest.raises(ValueError, match="polygon must be a 1-D array"):
        dynmesh.encode(positions, [faces])


def test_wrong_dtypes_and_types_are_type_errors(grid):
    positions, faces = grid
    with pytest.raises(TypeError, match="float32 or float64"):
        dynmesh.encode(positions.astype(np.int32), faces)
    with pytest.raises(TypeError, match="float32 or float64"):
        dynmesh.encode(positions.astype(np.float16), faces)
    with pytest.raises(TypeError, match="integers"):
        dynmesh.encode(positions, faces.astype(np.float64))
    with pytest.raises(TypeError, match="face 0"):
        dynmesh.encode(positions, [[0.5, 1, 2]])
    with pytest.raises(TypeError):
        dynmesh.encode(positions, 5)
    with pytest.raises(TypeError):
        dynmesh.encode(positions, "faces")
    with pytest.raises(TypeError):
        dynmesh.encode(positions, faces, predictors="angle")


def test_invalid_sequences_are_value_errors_with_the_codec_message(grid):
    positions, faces = grid
    bad = faces.copy()
    bad[5, 1] = 144
    with pytest.raises(ValueError, match="face 5"):
        dynmesh.encode(positions, bad)
    with pytest.raises(ValueError, match="not in 0..2"):
        dynmesh.encode(positions, -faces)
    with pytest.raises(ValueError, match="three corners|corners"):
        dynmesh.encode(positions, [[0, 1]])
    nan = positions.copy()
    nan[2, 7, 1] = np.nan
    with pytest.raises(ValueError, match="frame 2.*vertex 7|vertex 7.*frame 2"):
        dynmesh.encode(nan, faces)
    with pytest.raises(ValueError):
        dynmesh.encode(positions.astype(np.float64) * 1e300, faces)  # inf in float32


def test_invalid_options_are_value_errors(grid):
    positions, faces = grid
    for kwargs in (
        {"bits": 10, "step": 0.1},
        {"bits": 10, "lossless": True},
        {"bits": 0},
        {"bits": 31},
        {"bits": -3},
        {"step": 0.0},
        {"step": float("nan")},
        {"predictor": "magic"},
        {"predictors": []},
        {"predictors": ["angle", "nope"]},
        {"spatial": "angle"},
        # (gone with format 1.0)
        {"predictor": "blend"},
        {"predictor": "mvrot"},
        {"predictors": ["mvavg", "mvrot"]},
        {"residual_coding": "rans-neighbour"},
        {"profile": "turbo"},
        {"keyframe_interval": -1},
        {"keyframe_interval": "2x"},
        {"keyframe_interval": "-2s"},
        {"keyframe_interval": "0s"},
        {"keyframe_interval": 2**32},
        {"frame_rate": 0.0},
        {"frame_rate": -24.0},
        {"frame_rate": float("nan")},
        {"frame_rate": float("inf")},
    ):
        with pytest.raises(ValueError):
            dynmesh.encode(positions, faces, **kwargs)
        with pytest.raises(ValueError):
            dynmesh.evaluate(positions, faces, **kwargs)
    for kwargs in ({"keyframe_interval": 1.5}, {"keyframe_interval": True}, {"frame_groups": False}):
        with pytest.raises(TypeError):
            dynmesh.encode(positions, faces, **kwargs)


def test_encode_error_when_the_step_cannot_code_the_sequence(grid):
    positions, faces = grid
    with pytest.raises(dynmesh.EncodeError, match="too small"):
        dynmesh.encode(positions * 1000, faces, step=1e-9)


def test_file_errors(tmp_path, grid):
    with pytest.raises(dynmesh.FormatError, match="missing"):
        dynmesh.read(tmp_path / "missing.obj")
    with pytest.raises(dynmesh.FormatError, match="missing.dmc"):
        dynmesh.read(tmp_path / "missing.dmc")
    (tmp_path / "bad.dmc").write_bytes(b"DMC?garbage")
    with pytest.raises(dynmesh.DecodeError, match="bad.dmc"):
        dynmesh.read(tmp_path / "bad.dmc")
    (tmp_path / "bad.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    with pytest.raises(dynmesh.FormatError, match="bad.off"):
        dynmesh.read(tmp_path / "bad.off")
    positions, faces = grid
    with pytest.raises(ValueError, match="unknown output format"):
        dynmesh.write(tmp_path / "x", positions, faces, format="xyz")
    with pytest.raises(ValueError, match="cannot tell"):
        dynmesh.write(tmp_path / "x.obj", positions, faces)
    (tmp_path / "file").write_text("")
    with pytest.raises(dynmesh.FormatError):
        dynmesh.write(tmp_path / "file" / "x.pc2", positions, faces)
