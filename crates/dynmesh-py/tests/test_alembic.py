"""Alembic (Ogawa) caches: the shared Dem Bones cache, small files written by PyAlembic, malformed files."""

import random
import re
import subprocess
import sys

import numpy as np
import pytest

import dynmesh
from dynmesh import pipelines
from dynmesh.alembic import AlembicError, list_meshes, read_alembic

from conftest import dataset, require


def shared_cache():
    return dataset("dembones_bone_alembic")


def test_shared_cache_matches_the_datasets_conversions():
    folder = shared_cache()
    m = read_alembic(folder / "original" / "Bone_Anim.abc")
    assert m.path == "/Bone/BoneShape"
    assert m.positions.shape == (400, 754, 3) and len(m.faces) == 752
    assert all(len(f) == 4 for f in m.faces)
    assert m.frame_rate == pytest.approx(24.0) and m.times[0] == pytest.approx(1 / 24)
    # the folder's PC2: every frame, point for point
    pc2, _ = dynmesh.read(
        folder / "dembones_bone_alembic.pc2", folder / "dembones_bone_alembic.obj"
    )
    np.testing.assert_array_equal(m.positions, pc2)
    # its OBJ: the faces (reversed from Alembic's clockwise order) fan-triangulated
    tris = [(int(f[0]), int(f[i]), int(f[i + 1])) for f in m.faces for i in range(1, len(f) - 1)]
    obj = [
        tuple(int(x) - 1 for x in line.split()[1:])
        for line in open(folder / "dembones_bone_alembic.obj")
        if line.startswith("f ")
    ]
    assert tris == obj
    assert list_meshes(folder / "original" / "Bone_Anim.abc") == [("/Bone/BoneShape", 400)]


def test_shared_cache_to_dmc_and_back_with_one_command_each(tmp_path):
    src = shared_cache() / "original" / "Bone_Anim.abc"
    dmc, back = tmp_path / "bone.dmc", tmp_path / "bone.usda"
    r = subprocess.run(
        [sys.executable, "-m", "dynmesh", "encode", str(src), "-o", str(dmc)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "/Bone/BoneShape: 400 frames of 754 vertices, 24 fps" in r.stdout
    d = dynmesh.Decoder(dmc.read_bytes())
    assert d.timing == (1.0, 1.0) and d.frame_rate == pytest.approx(24.0)
    positions, faces = dynmesh.decode(dmc.read_bytes())
    m = read_alembic(src)
    assert [list(f) for f in faces] == [list(f) for f in m.faces]
    assert np.abs(positions - m.positions).max() <= d.step * 1.001
    require("pxr", "usd-core, for the USD output")
    r = subprocess.run(
        [sys.executable, "-m", "dynmesh", "decode", str(dmc), "-o", str(back)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    anim = pipelines.load(back)
    assert anim.timing == (1.0, 1.0) and anim.frame_rate == pytest.approx(24.0)
    np.testing.assert_array_equal(anim.positions, positions)




def write_abc(path, frames, faces, *, tpc=1 / 30, start=0.5, name="body", acyclic_times=None):
    """A PolyMesh under an Xform, written by PyAlembic (the Alembic library's own writer)."""
    require("alembic3d", "PyAlembic, the writer of the small test files")
    import imath
    from alembic3d.Abc import OArchive
    from alembic3d.AbcCoreAbstract import TimeSampling, TimeSamplingType, TimeVector
    from alembic3d.AbcGeom import OPolyMesh, OPolyMeshSchemaSample, OXform

    archive = OArchive(str(path))
    if acyclic_times is None:
        ts = TimeSampling(tpc, start)
    else:
        times = TimeVector()
        times.extend(acyclic_times)
        acyclic = TimeSamplingType(
            TimeSamplingType.AcyclicNumSamples(), TimeSamplingType.AcyclicTimePerCycle()
        )
        ts = TimeSampling(acyclic, times)
    index = archive.addTimeSampling(ts)
    OPolyMesh(archive.getTop(), "static")  # a PolyMesh without samples comes first
    mesh = OPolyMesh(OXform(archive.getTop(), "rig"), name, index)
    schema = mesh.getSchema()
    corners = [i for f in faces for i in f]
    for frame in frames:
        p = imath.V3fArray(len(frame))
        for i, (x, y, z) in enumerate(frame.tolist()):
            p[i] = imath.V3f(x, y, z)
        idx, cnt = imath.IntArray(len(corners)), imath.IntArray(len(faces))
        for i, c in enumerate(corners):
            idx[i] = c
        for i, f in enumerate(faces):
            cnt[i] = len(f)
        schema.set(OPolyMeshSchemaSample(p, idx, cnt))
    del schema, mesh, archive  # closing the archive writes it


def tiny(frames=6):
    rng = np.random.default_rng(3)
    base = rng.uniform(-1, 1, size=(7, 3)).astype(np.float32)
    positions = np.stack([base + np.float32(0.05 * f) * base[::-1] for f in range(frames)])
    faces = [[0, 1, 2, 3], [2, 4, 5], [3, 2, 5, 6, 1]]
    return positions, faces


def test_reads_pyalembic_files_point_for_point(tmp_path):
    positions, faces = tiny()
    write_abc(tmp_path / "t.abc", positions, faces)
    m = read_alembic(tmp_path / "t.abc")
    assert m.path == "/rig/body"
    np.testing.assert_array_equal(m.positions, positions)
    assert [list(f) for f in m.faces] == [f[::-1] for f in faces]
    assert m.times == pytest.approx([0.5 + i / 30 for i in range(6)])
    assert m.frame_rate == pytest.approx(30.0)
    assert list_meshes(tmp_path / "t.abc") == [("/static", 0), ("/rig/body", 6)]
    anim = pipelines.load(tmp_path / "t.abc")
    assert anim.timing == pytest.approx((15.0, 1.0))
    # one sample, asked for by name
    write_abc(tmp_path / "one.abc", positions[:1], faces, name="still")
    one = read_alembic(tmp_path / "one.abc", "/rig/still")
    assert one.positions.shape == (1, 7, 3) and one.frame_rate is None


def test_repeated_samples(tmp_path):
    # Alembic stores a sample equal to the one before once: at the start, in the middle, at the end
    positions, faces = tiny(8)
    for order in ([0, 0, 2, 3, 3, 3], [0, 1, 1, 3, 3, 5, 6, 6], [0, 0, 0, 0], [4, 1, 2, 3]):
        write_abc(tmp_path / "r.abc", positions[order], faces)
        np.testing.assert_array_equal(read_alembic(tmp_path / "r.abc").positions, positions[order])


def test_acyclic_times_must_be_even(tmp_path):
    positions, faces = tiny(4)
    write_abc(tmp_path / "even.abc", positions, faces, acyclic_times=[1.0, 1.5, 2.0, 2.5])
    assert read_alembic(tmp_path / "even.abc").frame_rate == pytest.approx(2.0)
    write_abc(tmp_path / "uneven.abc", positions, faces, acyclic_times=[1.0, 1.5, 2.0, 4.0])
    with pytest.raises(
        AlembicError, match=r"uneven.abc: /rig/body/P: the samples are not evenly spaced"
    ):
        read_alembic(tmp_path / "uneven.abc")


def test_errors_name_the_file_and_the_fault(tmp_path):
    positions, faces = tiny()
    path = tmp_path / "t.abc"
    write_abc(path, positions, faces)
    data = path.read_bytes()
    cases = {
        b"not alembic at all": "not an Alembic (Ogawa) file",
        b"\x89HDF\r\n\x1a\n" + bytes(16): "an HDF5 Alembic file",
        data[:5] + b"\x00" + data[6:]: "not finished by its writer",
        data[:200]: "past the end of the file",
    }
    for i, (content, message) in enumerate(cases.items()):
        bad = tmp_path / f"bad{i}.abc"
        bad.write_bytes(content)
        with pytest.raises(AlembicError, match=f"bad{i}.abc: .*{re.escape(message)}"):
            read_alembic(bad)
    with pytest.raises(
        AlembicError, match="t.abc: no PolyMesh /nope; the PolyMeshes are /static, /rig/body"
    ):
        read_alembic(path, "/nope")
    with pytest.raises(AlembicError, match="missing.abc: cannot read"):
        read_alembic(tmp_path / "missing.abc")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "dynmesh",
            "encode",
            str(tmp_path / "bad0.abc"),
            "-o",
            str(tmp_path / "x.dmc"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1 and "bad0.abc: not an Alembic (Ogawa) file" in r.stderr


def test_mangled_files_give_alembic_errors_only(tmp_path):
    """A fuzz pass in miniature: cut and corrupted copies of a real file never raise
    anything but AlembicError (and never hang or allocate without bound)."""
    positions, faces = tiny()
    path = tmp_path / "t.abc"
    write_abc(path, positions, faces)
    data = path.read_bytes()
    rng = random.Random(30)
    bad = tmp_path / "mangled.abc"
    outcomes = {"read": 0, "refused": 0}
    for trial in range(400):
        b = bytearray(data)
        if trial % 4 == 0:
            b = b[: rng.randrange(len(b))]
        else:
            for _ in range(rng.randint(1, 8)):
                b[rng.randrange(16, len(b))] = rng.randrange(256)
        bad.write_bytes(bytes(b))
        try:
            read_alembic(bad)
            outcomes["read"] += 1
        except AlembicError as e:
            assert str(e).startswith(f"{bad}: "), str(e)
            outcomes["refused"] += 1
    assert outcomes["refused"] > 100 and outcomes["read"] > 10, outcomes
