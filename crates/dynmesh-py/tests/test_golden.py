"""The golden streams (testdata/golden/<version>/): every file that holds its own faces
decodes, one-shot and frame by frame through Decoder, to the hash its manifest pins
(64-bit FNV-1a, defined in crates/dynmesh/tests/golden.rs), among them format 1.1's fast
profile (grid coding) files. Files of external connectivity (with a .faces sidecar) need
their container's faces, which the Python API does not take: they are checked to be
refused."""

import json

import numpy as np
import pytest

import dynmesh

from conftest import REPO

GOLDEN = REPO / "testdata" / "golden"


def fnv1a(data):
    """64-bit FNV-1a of bytes, as 16 hex digits."""
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def golden_hash(positions, faces):
    """The hash's byte string: vertex, frame and face counts, every face's size and
    indices, every coordinate's f32 bits, each a u32 little-endian."""
    faces = list(faces)
    words = [positions.shape[1], positions.shape[0], len(faces)]
    for f in faces:
        words.append(len(f))
        words.extend(int(i) for i in f)
    head = np.asarray(words, dtype="<u4").tobytes()
    return fnv1a(head + np.ascontiguousarray(positions, dtype="<f4").tobytes())


def files():
    out = []
    for manifest in sorted(GOLDEN.glob("*/manifest.json")):
        for entry in json.loads(manifest.read_text())["files"]:
            path = manifest.parent / entry["name"]
            external = path.with_suffix(".faces").exists()
            out.append((f"{manifest.parent.name}/{entry['name']}", path, entry["hash"], external))
    return out


FILES = files()


def test_every_folder_is_read():
    names = [n for n, _, _, _ in FILES]
    assert any(n.startswith("1.0/") for n in names)
    fast = [n for n, _, _, external in FILES if n.startswith("1.1/fast_") and not external]
    assert len(fast) >= 12, fast


@pytest.mark.parametrize("name,path,pinned,external", FILES, ids=[f[0] for f in FILES])
def test_golden_stream_decodes_to_its_pinned_hash(name, path, pinned, external):
    data = path.read_bytes()
    if external:
        with pytest.raises(dynmesh.DecodeError, match="with_connectivity"):
            dynmesh.decode(data)
        return
    positions, faces = dynmesh.decode(data)
    assert golden_hash(positions, faces) == pinned, name
    # frame by frame, and seeking back to frame 0, give the same bits
    d = dynmesh.Decoder(data)
    frames = np.stack(list(d))
    assert frames.tobytes() == positions.tobytes(), name
    assert d[0].tobytes() == positions[0].tobytes(), name
    assert d[len(d) - 1].tobytes() == positions[-1].tobytes(), name
