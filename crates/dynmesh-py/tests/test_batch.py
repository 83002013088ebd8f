"""dynmesh.batch: a folder tree (PC2, OBJ frames, glTF, USD and a broken cache) compressed
on a Dask cluster of two worker processes, and on this machine by ``python -m dynmesh batch``."""

import json
import os

import numpy as np
import pytest

import dynmesh
from dynmesh.__main__ import main
from dynmesh.batch import encode_tree, find_inputs, format_table

from conftest import wave_grid

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def make_tree(root):
    """src/ with chars/walk.pc2 (+ walk.obj), chars/wave/ (OBJ frames), props/flag.glb,
    props/cloth.usda, props/broken.pc2 (its mesh has 3 vertices), notes.txt; and what
    each input holds."""
    src = root / "src"
    (src / "chars").mkdir(parents=True)
    (src / "props").mkdir()
    walk = wave_grid(n=6, frames=7)
    wave = wave_grid(n=5, frames=9)
    cloth = wave_grid(n=4, frames=5)
    dynmesh.write(src / "chars" / "walk.pc2", *walk)
    dynmesh.write(src / "chars" / "wave", *wave, format="obj")
    dynmesh.write(src / "props" / "flag.glb", *walk)
    from dynmesh.usd import write_usd

    write_usd(src / "props" / "cloth.usda", *cloth, frame_rate=24.0)
    dynmesh.write(src / "props" / "broken.pc2", *walk)
    (src / "props" / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (src / "notes.txt").write_text("not a mesh\n")
    expect = {
        "chars/walk.pc2": ("chars/walk.dmc", walk[0]),
        "chars/wave": ("chars/wave.dmc", wave[0]),
        "props/flag.glb": ("props/flag.dmc", walk[0]),
        "props/cloth.usda": ("props/cloth.dmc", cloth[0]),
    }
    return src, expect


def check_summary(summary, src, dst, expect):
    rows = {os.path.relpath(r["input"], src): r for r in summary["files"]}
    assert set(rows) == set(expect) | {"props/broken.pc2"}
    broken = rows["props/broken.pc2"]
    assert broken["status"] == "failed"
    assert "broken.pc2" in broken["error"] and "3 vertices" in broken["error"]
    assert not (dst / "props" / "broken.dmc").exists()
    for rel, (out, positions) in expect.items():
        r = rows[rel]
        assert r["status"] == "ok", r
        data = (dst / out).read_bytes()
        assert r["dmc_bytes"] == len(data)
        f, v = positions.shape[:2]
        assert (r["frames"], r["vertices"], r["raw_bytes"]) == (f, v, f * v * 12)
        assert r["ratio"] == pytest.approx(f * v * 12 / len(data))
        decoded, _ = dynmesh.decode(data)
        err = float(np.abs(decoded - positions).max())
        assert r["max_error"] == pytest.approx(err, rel=1e-6)
        assert 0 < err <= r["error_bound"] * 1.0001
    t = summary["totals"]
    assert (t["inputs"], t["ok"], t["failed"]) == (5, 4, 1)
    assert t["dmc_bytes"] == sum(rows[k]["dmc_bytes"] for k in expect)
    on_disk = json.loads((dst / "dynmesh-batch.json").read_text())
    assert on_disk["totals"] == t
    return {rel: (dst / out).read_bytes() for rel, (out, _) in expect.items()}


def test_a_tree_on_two_dask_workers(tmp_path, client):
    src, expect = make_tree(tmp_path)
    dst = tmp_path / "out"
    lines = []
    with distributed.get_task_stream(client) as ts:
        summary = encode_tree(str(src), str(dst), client=client, bits=10, progress=lines.append)
    # both workers took inputs
    assert len({t["worker"] for t in ts.data}) == 2
    assert len(lines) == 5 and lines[-1].startswith("[5/5] 100% of ")
    streams = check_summary(summary, src, dst, expect)

    # the same job without Dask, from the command line: the same streams and table shape
    dst2 = tmp_path / "local"
    code = main(["batch", str(src), "-o", str(dst2), "--bits", "10", "--jobs", "2"])
    assert code == 1  # one input failed
    local = json.loads((dst2 / "dynmesh-batch.json").read_text())
    assert check_summary(local, src, dst2, expect) == streams
    table = format_table(local)
    assert table.splitlines()[-1].endswith("4 ok, 1 failed")
    assert sum(line.endswith("  ok") for line in table.splitlines()) == 4


def test_find_inputs_is_the_command_line_tools(tmp_path):
    src, expect = make_tree(tmp_path)
    plan = find_inputs(src)
    got = {os.path.relpath(i, src): o for i, o, _ in plan}
    want = {k: v[0] for k, v in expect.items()}
    want["props/broken.pc2"] = "props/broken.dmc"
    assert got == want
    (tmp_path / "empty").mkdir()
    with pytest.raises(dynmesh.FormatError, match="no inputs"):
        encode_tree(tmp_path / "empty", tmp_path / "o")


def test_the_command_line_starts_its_own_cluster(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    positions, faces = wave_grid(n=5, frames=6)
    dynmesh.write(src / "a.pc2", positions, faces)
    dynmesh.write(src / "b.pc2", positions[::-1].copy(), faces)
    dst = tmp_path / "out"
    assert main(["batch", str(src), "-o", str(dst), "--local-workers", "2", "--bits", "11"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].split()[:3] == ["input", "frames", "vertices"]
    assert table[-1].endswith("2 ok, 0 failed")
    summary = json.loads((dst / "dynmesh-batch.json").read_text())
    assert summary["jobs"] == 2
    for name in ("a", "b"):
        decoded, _ = dynmesh.decode((dst / f"{name}.dmc").read_bytes())
        want = positions if name == "a" else positions[::-1]
        assert np.abs(decoded - want).max() <= summary["files"][0]["error_bound"] * 1.0001


def test_a_task_that_dies_is_a_failed_row():
    from dynmesh.batch import _result

    class Died:
        def result(self):
            raise RuntimeError("worker killed")

    row = _result(Died(), ("in/a.pc2", "out/a.dmc", 7))
    assert row["status"] == "failed" and row["input_bytes"] == 7
    assert row["error"] == "in/a.pc2: the task failed: RuntimeError: worker killed"
