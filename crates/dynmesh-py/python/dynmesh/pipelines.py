"""Animated meshes from the tools animators use: USD and Alembic caches in, ``.dmc`` out and back.

:func:`load` reads any input (``.usd``/``.usda``/``.usdc``/``.usdz`` through usd-core,
``.abc`` through the pure-Python Ogawa reader, everything else through
:func:`dynmesh.read`) into an :class:`Animation`; :func:`save` writes one (USD through
usd-core, everything else through :func:`dynmesh.write`). ``python -m dynmesh`` is the
command line over them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Optional

from . import _native
from .usd import USD_SUFFIXES

__all__ = ["Animation", "load", "save", "encode_file", "decode_file"]


@dataclass
class Animation:
    """Frames of one mesh with their timing."""

    positions: Any  # (frames, vertices, 3) float32
    faces: Any  # (faces, 3) uint32 or a list of polygons
    frame_rate: Optional[float] = None  # frames per second
    timing: Optional[tuple] = None  # (start, step) in frames of the host application
    source: str = ""  # what was read: the file and the mesh in it


def _suffix(path: str) -> str:
    return os.path.splitext(path)[1].lower()


def load(path: "os.PathLike[str] | str", mesh: Optional[str] = None) -> Animation:
    """Reads an animated mesh from a USD, Alembic or any file :func:`dynmesh.read` takes.

    ``mesh`` chooses the mesh: a prim path in USD, an object's full name in Alembic,
    the mesh file of a ``.pc2``/``.mdd`` point cache otherwise.
    """
    path = os.fspath(path)
    suffix = _suffix(path)
    if suffix in USD_SUFFIXES:
        from .usd import read_usd, uniform_timing

        m = read_usd(path, mesh)
        rate, timing = uniform_timing(path, m.time_codes, m.time_codes_per_second)
        return Animation(m.positions, m.faces, rate, timing, f"{path} {m.path}")
    if suffix == ".abc":
        from .alembic import read_alembic

        a = read_alembic(path, mesh)
        timing = None
        if a.frame_rate is not None:
            timing = (a.times[0] * a.frame_rate, 1.0)
        return Animation(a.positions, a.faces, a.frame_rate, timing, f"{path} {a.path}")
    positions, faces = _native.read(path, mesh)
    rate = timing = None
    if suffix == ".dmc":
        with open(path, "rb") as f:
            d = _native.Decoder(f.read())
        rate, timing = d.frame_rate, d.timing
    return Animation(positions, faces, rate, timing, path)


def save(
    path: "os.PathLike[str] | str", anim: Animation, prim_path: str = "/Mesh", up_axis: str = "Y"
) -> None:
    """Writes an animation: USD (with its timing; ``prim_path`` and ``up_axis`` as
    :func:`dynmesh.usd.write_usd` takes them) by suffix, else as :func:`dynmesh.write` does."""
    path = os.fspath(path)
    if _suffix(path) in USD_SUFFIXES:
        from .usd import write_usd

        start, step = anim.timing if anim.timing else (0.0, 1.0)
        write_usd(
            path,
            anim.positions,
            anim.faces,
            frame_rate=anim.frame_rate,
            start=start,
            step=step,
            prim_path=prim_path,
            up_axis=up_axis,
        )
    else:
        _native.write(path, anim.positions, anim.faces)


def encode_file(
    src: "os.PathLike[str] | str",
    dst: "os.PathLike[str] | str",
    mesh: Optional[str] = None,
    **options: Any,
) -> tuple:
    """Reads ``src`` with :func:`load`, encodes it with ``options`` (those of
    :func:`dynmesh.encode`; the source's frame rate and timing unless given) and writes
    the stream to ``dst``. Returns ``(animation, stream bytes)``."""
    anim = load(src, mesh)
    options.setdefault("frame_rate", anim.frame_rate)
    options.setdefault("timing", anim.timing)
    data = _native.encode(anim.positions, anim.faces, **options)
    with open(os.fspath(dst), "wb") as f:
        f.write(data)
    return anim, data


def decode_file(
    src: "os.PathLike[str] | str",
    dst: "os.PathLike[str] | str",
    prim_path: str = "/Mesh",
    up_axis: str = "Y",
) -> Animation:
    """Decodes the stream ``src`` and writes it to ``dst`` with :func:`save`."""
    src = os.fspath(src)
    try:
        with open(src, "rb") as f:
            data = f.read()
    except OSError as e:
        raise _native.FormatError(f"{src}: cannot read: {e.strerror or e}") from e
    try:
        d = _native.Decoder(data)
        positions, faces = _native.decode(data)
    except _native.DecodeError as e:
        raise _native.DecodeError(f"{src}: {e}") from e
    anim = Animation(positions, faces, d.frame_rate, d.timing, src)
    save(dst, anim, prim_path, up_axis)
    return anim
