"""USD caches: files written by usd-core read point for point, files dynmesh writes read back by usd-core."""

import os
import subprocess
import sys

import numpy as np
import pytest

import dynmesh
from dynmesh import pipelines
from dynmesh.usd import UsdError, list_meshes, read_usd, write_usd

from conftest import dataset, require, wave_grid

pxr = require("pxr", "usd-core, Pixar's USD")
from pxr import Sdf, Usd, UsdGeom, Vt  # noqa: E402


def usd_core_cache(
    path, positions, faces, *, start=1.0, step=1.0, tcps=24.0, prim="/World/Body", left=False
):
    """A cache written the way DCC exporters write one, with usd-core itself."""
    stage = Usd.Stage.CreateNew(str(path))
    stage.SetTimeCodesPerSecond(tcps)
    stage.SetStartTimeCode(start)
    stage.SetEndTimeCode(start + step * (len(positions) - 1))
    UsdGeom.Xform.Define(stage, "/World")
    static = UsdGeom.Mesh.Define(stage, "/World/Static")
    static.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (1, 0, 0), (0, 1, 0)]))
    static.CreateFaceVertexCountsAttr([3])
    static.CreateFaceVertexIndicesAttr([0, 1, 2])
    mesh = UsdGeom.Mesh.Define(stage, prim)
    counts = [len(f) for f in faces]
    mesh.CreateFaceVertexCountsAttr(counts)
    mesh.CreateFaceVertexIndicesAttr([int(i) for f in faces for i in f])
    if left:
        mesh.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    points = mesh.CreatePointsAttr()
    for i, frame in enumerate(positions):
        points.Set(
            Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(frame, dtype=np.float32)),
            start + step * i,
        )
    stage.GetRootLayer().Save()
    return path


@pytest.mark.parametrize("suffix", [".usda", ".usdc"])
def test_reads_usd_core_files_point_for_point(tmp_path, grid, suffix):
    positions, faces = grid
    path = usd_core_cache(
        tmp_path / f"cache{suffix}", positions, faces, start=5.0, step=0.5, tcps=48.0
    )
    m = read_usd(path)
    assert m.path == "/World/Body"
    np.testing.assert_array_equal(m.positions, positions)
    np.testing.assert_array_equal(np.stack(m.faces), faces)
    assert m.time_codes == [5.0 + 0.5 * i for i in range(len(positions))]
    assert m.time_codes_per_second == 48.0
    assert list_meshes(path) == [("/World/Static", 0), ("/World/Body", len(positions))]
    # a static mesh by its path: one frame
    static = read_usd(path, "/World/Static")
    assert static.positions.shape == (1, 3, 3) and static.time_codes == [0.0]


def test_reads_polygons_and_left_handed_meshes(tmp_path, polygons):
    positions, faces = polygons
    faces = [f for f in faces if len(set(f)) == len(f)]
    path = usd_core_cache(tmp_path / "poly.usda", positions, faces, left=True)
    m = read_usd(path)
    assert [list(f) for f in m.faces] == [list(reversed(f)) for f in faces]
    np.testing.assert_array_equal(m.positions, positions)


def test_dynmesh_files_open_in_usd_core_with_their_time_samples(tmp_path, grid):
    positions, faces = grid
    for suffix in (".usda", ".usdc", ".usdz"):
        path = tmp_path / f"out{suffix}"
        up = "Z" if suffix == ".usdz" else "Y"
        write_usd(
            path,
            positions,
            faces,
            frame_rate=25.0,
            start=3.0,
            step=2.0,
            prim_path="/Anim/Cloth",
            up_axis=up,
        )
        stage = Usd.Stage.Open(str(path))
        assert UsdGeom.GetStageUpAxis(stage) == up
        assert stage.GetTimeCodesPerSecond() == 50.0
        assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (
            3.0,
            3.0 + 2.0 * (len(positions) - 1),
        )
        assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/Anim")
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Anim/Cloth"))
        times = mesh.GetPointsAttr().GetTimeSamples()
        assert times == [3.0 + 2.0 * i for i in range(len(positions))]
        assert list(mesh.GetFaceVertexCountsAttr().Get()) == [3] * len(faces)
        assert list(mesh.GetFaceVertexIndicesAttr().Get()) == faces.reshape(-1).tolist()
        for i, t in enumerate(times):
            got = np.asarray(mesh.GetPointsAttr().Get(t))
            np.testing.assert_array_equal(got, positions[i])
            ext = np.asarray(mesh.GetExtentAttr().Get(t))
            np.testing.assert_array_equal(ext, [positions[i].min(0), positions[i].max(0)])
        if suffix != ".usdz":
            assert (
                open(path, "rb").read(8).startswith(b"#usda" if suffix == ".usda" else b"PXR-USDC")
            )


def test_usd_to_dmc_and_back_with_one_command_each(tmp_path):
    positions, faces = wave_grid(n=10, frames=12)
    src = usd_core_cache(tmp_path / "cache.usdc", positions, faces, start=101.0, tcps=30.0)
    dmc, back = tmp_path / "cache.dmc", tmp_path / "back.usdc"
    run = lambda *a: subprocess.run(
        [sys.executable, "-m", "dynmesh", *a], capture_output=True, text=True
    )
    r = run("encode", str(src), "-o", str(dmc), "--bits", "14")
    assert r.returncode == 0, r.stderr
    assert "12 frames of 100 vertices, 30 fps" in r.stdout
    d = dynmesh.Decoder(dmc.read_bytes())
    assert d.frame_rate == 30.0 and d.timing == (101.0, 1.0)
    with pytest.raises(ValueError, match=r"timing must be \(start, step\)"):
        dynmesh.encode(positions, faces, timing=(0.0, 0.0))
    r = run("decode", str(dmc), "-o", str(back))
    assert r.returncode == 0, r.stderr
    stage = Usd.Stage.Open(str(back))
    assert stage.GetTimeCodesPerSecond() == 30.0 and stage.GetStartTimeCode() == 101.0
    m = read_usd(back)
    assert m.path == "/Mesh" and m.time_codes == [101.0 + i for i in range(12)]
    assert np.abs(m.positions - positions).max() <= d.step * 1.001
    np.testing.assert_array_equal(np.stack(m.faces), faces)
    r = run("meshes", str(src))
    assert r.stdout.splitlines() == ["/World/Static\t0 samples", "/World/Body\t12 samples"]


def test_bad_usd_files_name_the_file_and_the_fault(tmp_path, grid):
    positions, faces = grid
    garbage = tmp_path / "garbage.usdc"
    garbage.write_bytes(b"PXR-USDC" + bytes(range(200)))
    with pytest.raises(UsdError, match="garbage.usdc: not a readable USD file"):
        read_usd(garbage)
    text = tmp_path / "bad.usda"
    text.write_text('#usda 1.0\ndef Mesh "M" { point3f[] points.timeSamples = { 1: [(0, 0')
    with pytest.raises(UsdError, match="bad.usda: not a readable USD file"):
        read_usd(text)
    with pytest.raises(UsdError, match="missing.usd: no such file"):
        read_usd(tmp_path / "missing.usd")
    path = usd_core_cache(tmp_path / "c.usda", positions, faces)
    with pytest.raises(
        UsdError, match=r"c.usda: no mesh at /Nope \(the meshes: /World/Static, /World/Body\)"
    ):
        read_usd(path, "/Nope")
    static = tmp_path / "static.usda"
    stage = Usd.Stage.CreateNew(str(static))
    UsdGeom.Mesh.Define(stage, "/M").CreatePointsAttr([(0, 0, 0)])
    stage.GetRootLayer().Save()
    with pytest.raises(UsdError, match="static.usda: no mesh with time-sampled points"):
        read_usd(static)
    # indices past the points, and a vertex count that changes
    stage = Usd.Stage.Open(str(path))
    UsdGeom.Mesh(stage.GetPrimAtPath("/World/Body")).GetFaceVertexIndicesAttr().Set(
        [0, 1, 999] * len(faces)
    )
    stage.GetRootLayer().Save()
    with pytest.raises(UsdError, match="/World/Body: faceVertexIndices refers to a point outside"):
        read_usd(path)
    stage = Usd.Stage.Open(str(path))
    UsdGeom.Mesh(stage.GetPrimAtPath("/World/Body")).GetPointsAttr().Set(
        Vt.Vec3fArray([(0, 0, 0)] * 5), 3.0
    )
    stage.GetRootLayer().Save()
    with pytest.raises(UsdError, match="5 points at time 3.0"):
        read_usd(path)
    r = subprocess.run(
        [sys.executable, "-m", "dynmesh", "encode", str(garbage), "-o", str(tmp_path / "x.dmc")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1 and "garbage.usdc: not a readable USD file" in r.stderr


def test_chicken_as_a_usd_cache(tmp_path):
    positions, faces = dynmesh.read(dataset("chicken_crossing"))
    src = tmp_path / "chicken.usdc"
    write_usd(src, positions, faces, frame_rate=24.0, start=1.0)
    anim, data = pipelines.encode_file(src, tmp_path / "chicken.dmc", bits=12)
    np.testing.assert_array_equal(anim.positions, positions)
    back = pipelines.decode_file(tmp_path / "chicken.dmc", tmp_path / "back.usdz")
    m = read_usd(tmp_path / "back.usdz")
    assert m.time_codes[0] == 1.0 and len(m.time_codes) == 400
    step = dynmesh.Decoder(data).step
    assert np.abs(m.positions - positions).max() <= step * 1.001
    np.testing.assert_array_equal(m.positions, back.positions)
    assert os.path.getsize(src) > 10 * len(data)
