"""Reads animated PolyMeshes from Alembic files (the Ogawa container), in pure Python.

No Alembic library is needed: the reader follows the Ogawa layout (groups and data
blocks addressed by 64-bit offsets) and the AbcCoreOgawa layer above it (object headers,
compact property headers, indexed metadata, time samplings), and reads what a vertex
cache needs: a PolyMesh's ``P`` per sample, ``.faceCounts`` and ``.faceIndices``, and
the time sampling of ``P``. HDF5 Alembic files (the format before Ogawa) are refused.

Any malformed input raises :class:`AlembicError` with the file's name and what is
wrong; no input makes the reader read outside the file or allocate more than the
file's size.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from typing import Any, Optional

from ._native import FormatError

__all__ = ["AlembicError", "AlembicMesh", "list_meshes", "read_alembic"]

_DATA_BIT = 1 << 63
# POD types of Alembic (Util/PlainOldDataType.h): id -> (struct code, size)
_PODS = {
    0: ("?", 1),
    1: ("B", 1),
    2: ("b", 1),
    3: ("H", 2),
    4: ("h", 2),
    5: ("I", 4),
    6: ("i", 4),
    7: ("Q", 8),
    8: ("q", 8),
    9: ("e", 2),
    10: ("f", 4),
    11: ("d", 8),
}
_POLYMESH = "AbcGeom_PolyMesh_v1"
_MAX_DEPTH = 256
# the most bytes of positions a file may make the reader allocate
_MAX_OUTPUT = 4 << 30


class AlembicError(FormatError):
    """An Alembic file that cannot be read: the message names the file and the fault."""


@dataclass
class AlembicMesh:
    """One animated PolyMesh: what :func:`read_alembic` returns."""

    #: the object's full name in the archive, such as ``/Bone/BoneShape``
    path: str
    #: (frames, vertices, 3) float32, one frame per sample of ``P``
    positions: Any
    #: one uint32 array per polygon, counter-clockwise (Alembic's clockwise order reversed)
    faces: list
    #: the sample times in seconds
    times: list
    #: frames per second (1 / the time between samples); None for a single sample
    frame_rate: Optional[float]


@dataclass
class _Property:
    name: str
    ptype: int  # 0 compound, 1 scalar, 2 array
    pod: int
    extent: int
    samples: int
    first_changed: int
    last_changed: int
    ts_index: int
    metadata: str
    group: int  # file offset of the property's group


class _Ogawa:
    """The Ogawa container: a tree of groups (lists of child offsets) and data blocks."""

    def __init__(self, path: str, data: bytes):
        self.path = path
        self.data = data
        if len(data) < 16 or data[:5] != b"Ogawa":
            if data[:8] == b"\x89HDF\r\n\x1a\n":
                self.fail(
                    "an HDF5 Alembic file; only Ogawa Alembic files are read (re-export it with Ogawa)"
                )
            self.fail("not an Alembic (Ogawa) file: it does not start with 'Ogawa'")
        if data[5] != 0xFF:
            self.fail("the Ogawa file was not finished by its writer (its frozen flag is not set)")
        version = struct.unpack_from(">H", data, 6)[0]
        if version != 1:
            self.fail(f"Ogawa version {version}, only version 1 is known")
        self.root = self.u64(8)

    def fail(self, what: str) -> "NoReturn":  # type: ignore[name-defined]
        raise AlembicError(f"{self.path}: {what}")

    def u64(self, pos: int) -> int:
        if pos < 0 or pos + 8 > len(self.data):
            self.fail(f"offset {pos} is past the end of the file ({len(self.data)} bytes)")
        return struct.unpack_from("<Q", self.data, pos)[0]

    def children(self, group: int) -> list:
        """The child offsets of the group at ``group`` (0: the empty group)."""
        if group == 0:
            return []
        n = self.u64(group)
        if n > (len(self.data) - group - 8) // 8:
            self.fail(f"the group at offset {group} claims {n} children, more than the file holds")
        return list(struct.unpack_from(f"<{n}Q", self.data, group + 8))

    def group_child(self, group: int, i: int, what: str) -> int:
        kids = self.children(group)
        if i >= len(kids):
            self.fail(f"{what}: the group at offset {group} has {len(kids)} children, not {i + 1}")
        if kids[i] & _DATA_BIT:
            self.fail(f"{what}: expected a group, found a data block")
        return kids[i]

    def block(self, ref: int, what: str) -> bytes:
        """The bytes of the data block a child reference points to."""
        if not ref & _DATA_BIT:
            self.fail(f"{what}: expected a data block, found a group")
        pos = ref & ~_DATA_BIT
        if pos == 0:
            return b""
        size = self.u64(pos)
        if size > len(self.data) - pos - 8:
            self.fail(
                f"{what}: the data block at offset {pos} claims {size} bytes, past the end of the file"
            )
        return self.data[pos + 8 : pos + 8 + size]

    def data_child(self, group: int, i: int, what: str) -> bytes:
        kids = self.children(group)
        if i >= len(kids):
            self.fail(f"{what}: the group at offset {group} has {len(kids)} children, not {i + 1}")
        return self.block(kids[i], what)


class _Reader:
    """Cursor over a header block, failing with the file's name on a short read."""

    def __init__(self, ogawa: _Ogawa, buf: bytes, what: str):
        self.o, self.buf, self.pos, self.what = ogawa, buf, 0, what

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > len(self.buf):
            self.o.fail(f"{self.what} end in the middle of an entry")
        b = self.buf[self.pos : self.pos + n]
        self.pos += n
        return b

    def uint(self, hint: int) -> int:
        code, size = [("<B", 1), ("<H", 2), ("<I", 4)][hint] if hint < 3 else ("<I", 4)
        return struct.unpack(code, self.take(size))[0]

    def done(self) -> bool:
        return self.pos >= len(self.buf)


class _Archive:
    def __init__(self, path: str):
        self.path = path
        try:
            with open(path, "rb") as f:
                data = f.read()
        except OSError as e:
            raise AlembicError(f"{path}: cannot read: {e.strerror or e}") from e
        self.o = _Ogawa(path, data)
        root = self.o.root
        kids = self.o.children(root)
        if len(kids) < 6:
            self.o.fail(
                f"the archive's root group has {len(kids)} children, an Alembic archive has 6"
            )
        self.top = self.o.group_child(root, 2, "the top object")
        self.metadata = self._indexed_metadata(self.o.data_child(root, 5, "the indexed metadata"))
        self.time_samplings = self._time_samplings(
            self.o.data_child(root, 4, "the time samplings")
        )

    def _indexed_metadata(self, buf: bytes) -> list:
        out = [""]
        r = _Reader(self.o, buf, "the indexed metadata")
        while not r.done():
            n = r.uint(0)
            out.append(r.take(n).decode("utf-8", "replace"))
        return out

    def _time_samplings(self, buf: bytes) -> list:
        out = []
        r = _Reader(self.o, buf, "the time samplings")
        while not r.done():
            _max_sample = r.uint(2)
            tpc = struct.unpack("<d", r.take(8))[0]
            n = r.uint(2)
            times = list(struct.unpack(f"<{n}d", r.take(8 * n)))
            if n == 0:
                self.o.fail("a time sampling with no sample times")
            out.append((tpc, times))
        return out

    def time_of(self, ts_index: int, sample: int) -> float:
        """The time in seconds of ``sample`` under time sampling ``ts_index``."""
        if ts_index == 0 and not self.time_samplings:
            return float(sample)
        if ts_index >= len(self.time_samplings):
            self.o.fail(
                f"time sampling {ts_index} does not exist ({len(self.time_samplings)} in the file)"
            )
        tpc, times = self.time_samplings[ts_index]
        n = len(times)
        if tpc >= 1e300 or n > 1 and tpc <= 0:  # acyclic: the times are listed
            if sample >= n:
                self.o.fail(f"sample {sample} of an acyclic time sampling of {n} times")
            return times[sample]
        return times[sample % n] + (sample // n) * tpc

    # --- objects and properties -------------------------------------------------------

    def objects(self, group: int, name: str, depth: int = 0, seen: Optional[set] = None):
        """Yields (full name, metadata, group) of every object below ``group``."""
        seen = set() if seen is None else seen
        if depth > _MAX_DEPTH:
            self.o.fail("objects nested deeper than 256 levels")
        if group in seen:
            self.o.fail(
                f"the object {name} is its own descendant, or shares its group with another object"
            )
        seen.add(group)
        kids = self.o.children(group)
        if len(kids) < 1:
            return
        headers = self._object_headers(
            self.o.block(kids[-1], f"the child headers of {name or '/'}")
        )
        child_groups = kids[1:-1]
        if len(headers) != len(child_groups):
            self.o.fail(
                f"{name or '/'} lists {len(headers)} children but holds {len(child_groups)}"
            )
        for (child, meta), ref in zip(headers, child_groups):
            if ref & _DATA_BIT:
                self.o.fail(f"the object {name}/{child} is a data block, not a group")
            full = f"{name}/{child}"
            yield full, meta, ref
            yield from self.objects(ref, full, depth + 1, seen)

    def _object_headers(self, buf: bytes) -> list:
        # the last 32 bytes are two hashes (the object's data and its children's)
        body = buf[:-32] if len(buf) >= 32 else b""
        r = _Reader(self.o, body, "the object headers")
        out = []
        while not r.done():
            name = r.take(r.uint(2)).decode("utf-8", "replace")
            out.append((name, self._metadata(r, r.uint(0))))
        return out

    def _metadata(self, r: _Reader, index: int, hint: int = 2) -> str:
        if index == 0xFF:
            return r.take(r.uint(hint)).decode("utf-8", "replace")
        if index >= len(self.metadata):
            self.o.fail(f"metadata index {index} (the file has {len(self.metadata)})")
        return self.metadata[index]

    def properties(self, group: int, what: str) -> dict:
        """The properties of the compound property at ``group``, by name."""
        kids = self.o.children(group)
        if not kids:
            return {}
        r = _Reader(
            self.o,
            self.o.block(kids[-1], f"the property headers of {what}"),
            f"the property headers of {what}",
        )
        out = {}
        i = 0
        while not r.done():
            info = r.uint(2)
            ptype, hint = info & 0x3, (info >> 2) & 0x3
            pod = extent = samples = first = last = ts = 0
            if ptype != 0:
                pod, extent = (info >> 4) & 0xF, (info >> 12) & 0xFF
                samples = r.uint(hint)
                if info & 0x200:
                    first, last = r.uint(hint), r.uint(hint)
                elif info & 0x800:
                    first, last = 0, 0
                else:
                    first, last = 1, samples - 1
                if info & 0x100:
                    ts = r.uint(hint)
            name = r.take(r.uint(hint)).decode("utf-8", "replace")
            meta = self._metadata(r, (info >> 20) & 0xFF, hint)
            if i >= len(kids) - 1:
                self.o.fail(f"{what} has more property headers than properties")
            ref = kids[i]
            if ref & _DATA_BIT:
                self.o.fail(f"the property {what}/{name} is a data block, not a group")
            out[name] = _Property(name, ptype, pod, extent, samples, first, last, ts, meta, ref)
            i += 1
        return out

    def array_sample(self, prop: _Property, index: int, what: str) -> tuple:
        """The raw bytes and element count of sample ``index`` of an array property."""
        if prop.ptype != 2:
            self.o.fail(f"{what} is not an array property")
        if prop.pod not in _PODS:
            self.o.fail(f"{what} has POD type {prop.pod}, not a number")
        if index >= prop.samples:
            self.o.fail(f"{what} has {prop.samples} samples, not {index + 1}")
        if prop.first_changed > prop.last_changed + 1 or prop.last_changed >= prop.samples:
            self.o.fail(
                f"{what}: changed samples {prop.first_changed}..{prop.last_changed} of {prop.samples}"
            )
        # samples before the first change are sample 0, after the last change the last
        # stored one; the stored samples start at the first change
        if index < prop.first_changed or prop.last_changed == 0:
            stored = 0
        else:
            stored = min(index, prop.last_changed) - prop.first_changed + 1
        kids = self.o.children(prop.group)
        if 2 * stored >= len(kids):
            self.o.fail(f"{what}: sample {stored} is not stored ({len(kids) // 2} samples are)")
        raw = self.o.block(kids[2 * stored], f"{what}, sample {stored}")
        if not raw:
            return b"", 0
        if len(raw) < 16:
            self.o.fail(f"{what}, sample {stored}: {len(raw)} bytes, shorter than its 16-byte key")
        body = raw[16:]  # a 16-byte hash of the sample comes first
        item = _PODS[prop.pod][1] * max(prop.extent, 1)
        if len(body) % item:
            self.o.fail(
                f"{what}, sample {stored}: {len(body)} bytes, not a whole number of {item}-byte values"
            )
        return body, len(body) // item


def _polymeshes(archive: _Archive):
    for name, meta, group in archive.objects(archive.top, ""):
        if f"schema={_POLYMESH}" in meta.split(";"):
            yield name, group


def list_meshes(path: "os.PathLike[str] | str") -> list:
    """The full names of the PolyMeshes in an Alembic file, with their sample counts."""
    archive = _Archive(os.fspath(path))
    out = []
    for name, group in _polymeshes(archive):
        geom = _geom(archive, name, group)
        p = geom.get("P")
        out.append((name, p.samples if p else 0))
    return out


def _geom(archive: _Archive, name: str, group: int) -> dict:
    props = archive.properties(archive.o.group_child(group, 0, f"the properties of {name}"), name)
    g = props.get(".geom")
    if g is None or g.ptype != 0:
        archive.o.fail(f"the PolyMesh {name} has no .geom compound property")
    return archive.properties(g.group, f"{name}/.geom")


def read_alembic(path: "os.PathLike[str] | str", mesh: Optional[str] = None) -> AlembicMesh:
    """Reads one PolyMesh of an Ogawa Alembic file, every sample of ``P``.

    ``mesh`` is the object's full name (``/Bone/BoneShape``); by default the first
    PolyMesh whose ``P`` has more than one sample, else the first PolyMesh. The
    samples must be uniformly spaced in time and the faces the same in every sample.
    Raises :class:`AlembicError` (a :class:`dynmesh.FormatError`).
    """
    import numpy as np

    path = os.fspath(path)
    archive = _Archive(path)
    meshes = list(_polymeshes(archive))
    if not meshes:
        archive.o.fail("no PolyMesh in the archive")
    if mesh is not None:
        want = "/" + mesh.strip("/")
        found = [m for m in meshes if m[0] == want]
        if not found:
            archive.o.fail(
                f"no PolyMesh {want}; the PolyMeshes are {', '.join(m[0] for m in meshes)}"
            )
        name, group = found[0]
        geom = _geom(archive, name, group)
    else:
        name, group = meshes[0]
        geom = _geom(archive, name, group)
        for n, g in meshes:
            gp = _geom(archive, n, g)
            if "P" in gp and gp["P"].samples > 1:
                name, group, geom = n, g, gp
                break
    for key in ("P", ".faceCounts", ".faceIndices"):
        if key not in geom:
            archive.o.fail(f"the PolyMesh {name} has no {key} property")
    p, counts_p, indices_p = geom["P"], geom[".faceCounts"], geom[".faceIndices"]
    if p.pod not in (10, 11) or p.extent != 3:
        archive.o.fail(f"{name}/P is not an array of 3 floats (POD {p.pod}, extent {p.extent})")
    for q in (counts_p, indices_p):
        if q.pod not in (5, 6) or q.extent not in (0, 1):
            archive.o.fail(f"{name}/{q.name} is not an array of 32-bit integers")
    if p.samples == 0:
        archive.o.fail(f"{name}/P has no samples")

    def ints(q: _Property, i: int):
        raw, n = archive.array_sample(q, min(i, q.samples - 1), f"{name}/{q.name}")
        return np.frombuffer(raw, dtype="<i4" if q.pod == 6 else "<u4", count=n).astype(np.int64)

    counts, indices = ints(counts_p, 0), ints(indices_p, 0)
    for q in (counts_p, indices_p):
        if q.last_changed > 0:
            for i in range(1, q.samples):
                if not np.array_equal(ints(q, i), ints(q, 0)):
                    archive.o.fail(
                        f"{name}: the faces change at sample {i}; dynmesh needs fixed connectivity"
                    )
    if counts.size == 0:
        archive.o.fail(f"{name} has no faces")
    if (counts < 3).any():
        archive.o.fail(f"{name}: a face with {int(counts.min())} corners (faces need 3 or more)")
    if int(counts.sum()) != indices.size:
        archive.o.fail(
            f"{name}: .faceCounts add up to {int(counts.sum())} corners, .faceIndices has {indices.size}"
        )

    dtype = "<f4" if p.pod == 10 else "<f8"
    _, points = archive.array_sample(p, 0, f"{name}/P")
    if p.samples * points * 12 > _MAX_OUTPUT:
        archive.o.fail(
            f"{name}/P claims {p.samples} samples of {points} points, over {_MAX_OUTPUT >> 30} GiB decoded"
        )
    frames = []
    for i in range(p.samples):
        raw, n = archive.array_sample(p, i, f"{name}/P")
        if frames and n != frames[0].shape[0]:
            archive.o.fail(
                f"{name}/P: sample {i} has {n} points, sample 0 has {frames[0].shape[0]}"
            )
        frames.append(np.frombuffer(raw, dtype=dtype, count=3 * n).reshape(n, 3))
    positions = np.ascontiguousarray(np.stack(frames).astype(np.float32))
    v = positions.shape[1]
    if v == 0:
        archive.o.fail(f"{name}/P has no points")
    if indices.min() < 0 or indices.max() >= v:
        archive.o.fail(
            f"{name}: a face index {int(indices.max() if indices.max() >= v else indices.min())} outside the {v} points"
        )
    if not np.isfinite(positions).all():
        archive.o.fail(f"{name}/P holds a NaN or infinite coordinate")
    # Alembic's faces are clockwise: reversed here, counter-clockwise as dynmesh keeps them
    corners = indices.astype(np.uint32)
    ends = np.cumsum(counts)
    faces = [corners[e - c : e][::-1].copy() for c, e in zip(counts.tolist(), ends.tolist())]
    times = [archive.time_of(p.ts_index, i) for i in range(p.samples)]
    rate = None
    if len(times) > 1:
        steps = np.diff(np.asarray(times))
        step = float(steps.mean())
        if step <= 0 or np.abs(steps - step).max() > 1e-6 * max(step, 1e-9) + 1e-9:
            archive.o.fail(
                f"{name}/P: the samples are not evenly spaced in time ({steps.min()} to {steps.max()} s apart)"
            )
        rate = 1.0 / step
    return AlembicMesh(name, positions, faces, times, rate)
