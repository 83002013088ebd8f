"""read / write: every format the command-line tool reads and writes."""

from pathlib import Path

import numpy as np
import pytest

import dynmesh

# (format name, target inside tmp_path): directories of frames, point caches, .dmc
FORMATS = [
    ("obj", "frames_obj"),
    ("off", "frames_off"),
    ("ply", "frames_ply"),
    ("ply-binary", "frames_plyb"),
    ("ply-ascii", "frames_plya"),
    ("pc2", "anim.pc2"),
    ("mdd", "anim.mdd"),
    ("dmc", "anim.dmc"),
    (None, "guessed_dir"),
    (None, "guessed.pc2"),
    (None, "guessed.mdd"),
    (None, "guessed.dmc"),
]


def same_faces(a, b):
    if isinstance(b, list):
        return [list(map(int, f)) for f in a] == [f.tolist() for f in b]
    return np.array_equal(np.asarray(a), b)


@pytest.mark.parametrize("fmt,target", FORMATS)
def test_write_read_round_trip_polygons(tmp_path, polygons, fmt, target):
    positions, faces = polygons
    path = tmp_path / target
    dynmesh.write(path, positions, faces, format=fmt)
    assert path.exists()
    back, back_faces = dynmesh.read(path)
    assert back.dtype == np.float32
    assert back.tobytes() == positions.tobytes()  # bit-identical, every format
    assert same_faces(faces, back_faces)


@pytest.mark.parametrize("fmt,target", FORMATS[:8])
def test_write_read_round_trip_triangles(tmp_path, grid, fmt, target):
    positions, faces = grid
    path = str(tmp_path / target)  # str paths as well as pathlib
    dynmesh.write(path, positions, faces, format=fmt)
    back, back_faces = dynmesh.read(path)
    assert back.tobytes() == positions.tobytes()
    assert back_faces.dtype == np.uint32
    np.testing.assert_array_equal(back_faces, faces)


def test_frame_directory_layout_and_single_mesh(tmp_path, grid):
    positions, faces = grid
    dynmesh.write(tmp_path / "frames", positions, faces, format="obj")
    files = sorted(p.name for p in (tmp_path / "frames").iterdir())
    assert len(files) == positions.shape[0] and all(f.endswith(".obj") for f in files)
    one, one_faces = dynmesh.read(tmp_path / "frames" / files[0])
    assert one.shape == (1,) + positions.shape[1:]
    np.testing.assert_array_equal(one_faces, faces)


def test_point_cache_mesh_argument_and_folder(tmp_path, grid):
    positions, faces = grid
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    dynmesh.write(tmp_path / "a" / "anim.mdd", positions, faces)
    assert (tmp_path / "a" / "anim.obj").exists()  # the faces, beside the cache
    mesh = tmp_path / "faces.obj"
    (tmp_path / "a" / "anim.obj").rename(mesh)
    with pytest.raises(dynmesh.FormatError):
        dynmesh.read(tmp_path / "a" / "anim.mdd")
    back, back_faces = dynmesh.read(tmp_path / "a" / "anim.mdd", mesh=mesh)
    assert back.tobytes() == positions.tobytes()
    dynmesh.write(tmp_path / "b" / "anim.pc2", positions, faces)
    back, _ = dynmesh.read(tmp_path / "b")  # a folder holding NAME.pc2 + NAME.obj
    assert back.tobytes() == positions.tobytes()


def test_dmc_file_is_lossless_and_matches_decode(tmp_path, grid):
    positions, faces = grid
    dynmesh.write(tmp_path / "x.dmc", positions, faces)
    data = Path(tmp_path / "x.dmc").read_bytes()
    assert dynmesh.Decoder(data).lossless
    lossy = tmp_path / "lossy.dmc"
    lossy.write_bytes(dynmesh.encode(positions, faces, bits=8))
    a, _ = dynmesh.read(lossy)
    b, _ = dynmesh.decode(lossy.read_bytes())
    np.testing.assert_array_equal(a, b)
