"""Reads and writes animated UsdGeomMeshes (time-sampled ``points``) with Pixar's ``usd-core``.

``usd-core`` (PyPI, the reference implementation: ``pip install 'dynmesh[usd]'``) is
imported only when these functions run. Files are ``.usda``, ``.usdc``, ``.usd`` (either)
and ``.usdz``.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from typing import Any, Optional, Sequence

from ._native import FormatError

__all__ = ["UsdError", "UsdMesh", "list_meshes", "read_usd", "write_usd", "USD_SUFFIXES"]

#: the file name endings read and written as USD
USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")


class UsdError(FormatError):
    """A USD file that cannot be read or written: the message names the file and the fault."""


@dataclass
class UsdMesh:
    """One animated mesh: what :func:`read_usd` returns."""

    #: the prim's path, such as ``/World/Chicken``
    path: str
    #: (frames, vertices, 3) float32: ``points`` at each time sample, in the mesh's own space
    positions: Any
    #: one uint32 array per polygon, counter-clockwise (reversed from a leftHanded mesh)
    faces: list
    #: the time codes of the samples
    time_codes: list
    #: the stage's timeCodesPerSecond
    time_codes_per_second: float


def _pxr(path: str):
    try:
        from pxr import Sdf, Usd, UsdGeom, UsdUtils, Vt  # noqa: F401
    except ImportError as e:
        raise UsdError(
            f"{path}: reading and writing USD needs usd-core: pip install 'dynmesh[usd]' ({e})"
        ) from e
    import pxr

    return pxr


def _open(path: str):
    pxr = _pxr(path)
    if not os.path.isfile(path):
        raise UsdError(f"{path}: no such file")
    try:
        stage = pxr.Usd.Stage.Open(path)
    except Exception as e:  # pxr raises Tf.ErrorException with the parser's message
        msg = " ".join(str(e).split())
        raise UsdError(f"{path}: not a readable USD file: {msg}") from e
    if stage is None:
        raise UsdError(f"{path}: not a readable USD file")
    return pxr, stage


def _meshes(pxr, stage) -> list:
    return [p for p in stage.Traverse() if p.IsA(pxr.UsdGeom.Mesh)]


def list_meshes(path: "os.PathLike[str] | str") -> list:
    """The paths of the meshes of a USD file, with the number of time samples of their points."""
    path = os.fspath(path)
    pxr, stage = _open(path)
    return [
        (str(p.GetPath()), pxr.UsdGeom.Mesh(p).GetPointsAttr().GetNumTimeSamples())
        for p in _meshes(pxr, stage)
    ]


def read_usd(path: "os.PathLike[str] | str", mesh: Optional[str] = None) -> UsdMesh:
    """Reads one mesh of a USD file: ``points`` at every time sample.

    ``mesh`` is a prim path (``/World/Chicken``); by default the first mesh (in
    traversal order) whose points have two or more time samples. A mesh with no time
    samples gives one frame (its default value). ``faceVertexCounts`` and
    ``faceVertexIndices`` must not change over time and the points' count must be the
    same at every sample. Raises :class:`UsdError` (a :class:`dynmesh.FormatError`).
    """
    import numpy as np

    path = os.fspath(path)
    pxr, stage = _open(path)
    UsdGeom = pxr.UsdGeom
    meshes = _meshes(pxr, stage)
    if mesh is not None:
        try:
            prim = stage.GetPrimAtPath(mesh)
        except Exception as e:
            raise UsdError(f"{path}: {mesh!r} is not a prim path ({e})") from e
        if not prim or not prim.IsA(UsdGeom.Mesh):
            names = ", ".join(str(p.GetPath()) for p in meshes) or "none"
            raise UsdError(f"{path}: no mesh at {mesh} (the meshes: {names})")
    else:
        animated = [p for p in meshes if UsdGeom.Mesh(p).GetPointsAttr().GetNumTimeSamples() >= 2]
        if not animated:
            names = ", ".join(str(p.GetPath()) for p in meshes) or "none"
            raise UsdError(
                f"{path}: no mesh with time-sampled points (the meshes: {names}); name one with --mesh"
            )
        prim = animated[0]
    where = f"{path}: {prim.GetPath()}"
    geom = UsdGeom.Mesh(prim)
    attr = geom.GetPointsAttr()
    times = list(attr.GetTimeSamples())
    samples = times if times else [pxr.Usd.TimeCode.Default()]
    t0 = samples[0]

    def ints(a, what: str):
        value = a.Get(t0)
        if value is None:
            raise UsdError(f"{where} has no {what}")
        out = np.asarray(value, dtype=np.int64).reshape(-1)
        for t in a.GetTimeSamples():
            if not np.array_equal(np.asarray(a.Get(t), dtype=np.int64).reshape(-1), out):
                raise UsdError(
                    f"{where}: {what} changes at time {t}; dynmesh needs fixed connectivity"
                )
        return out

    counts = ints(geom.GetFaceVertexCountsAttr(), "faceVertexCounts")
    indices = ints(geom.GetFaceVertexIndicesAttr(), "faceVertexIndices")
    frames = []
    for t in samples:
        value = attr.Get(t)
        if value is None:
            raise UsdError(f"{where} has no points" + ("" if t == t0 else f" at time {t}"))
        frame = np.asarray(value, dtype=np.float32).reshape(-1, 3)
        if frames and frame.shape != frames[0].shape:
            raise UsdError(
                f"{where}: {frame.shape[0]} points at time {t}, {frames[0].shape[0]} at time {t0}"
            )
        frames.append(frame)
    positions = np.ascontiguousarray(np.stack(frames))
    v = positions.shape[1]
    if v == 0 or counts.size == 0:
        raise UsdError(f"{where} has no points or no faces")
    if (counts < 3).any():
        raise UsdError(
            f"{where}: a face with {int(counts.min())} corners in faceVertexCounts (faces need 3 or more)"
        )
    if int(counts.sum()) != indices.size:
        raise UsdError(
            f"{where}: faceVertexCounts add up to {int(counts.sum())}, faceVertexIndices has {indices.size}"
        )
    if indices.min() < 0 or indices.max() >= v:
        raise UsdError(f"{where}: faceVertexIndices refers to a point outside the {v} points")
    if not np.isfinite(positions).all():
        raise UsdError(f"{where}: the points hold a NaN or infinite coordinate")
    corners = indices.astype(np.uint32)
    ends = np.cumsum(counts)
    left = geom.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded
    faces = [corners[e - c : e] for c, e in zip(counts.tolist(), ends.tolist())]
    faces = [f[::-1].copy() if left else f.copy() for f in faces]
    codes = [float(t) for t in times] if times else [0.0]
    return UsdMesh(
        str(prim.GetPath()), positions, faces, codes, float(stage.GetTimeCodesPerSecond())
    )


def uniform_timing(path: str, codes: Sequence[float], tcps: float) -> tuple:
    """``(frame_rate, (start, step))`` of evenly spaced time codes; UsdError if uneven."""
    import numpy as np

    if len(codes) < 2:
        return (tcps, (codes[0] if codes else 0.0, 1.0))
    steps = np.diff(np.asarray(codes, dtype=np.float64))
    step = float(steps.mean())
    if step <= 0 or float(np.abs(steps - step).max()) > 1e-6 * step:
        raise UsdError(
            f"{path}: the time samples are not evenly spaced ({steps.min()} to {steps.max()} time codes apart)"
        )
    return (tcps / step, (float(codes[0]), step))


def write_usd(
    path: "os.PathLike[str] | str",
    positions: Any,
    faces: Any,
    *,
    frame_rate: Optional[float] = None,
    start: float = 0.0,
    step: float = 1.0,
    prim_path: str = "/Mesh",
    up_axis: str = "Y",
) -> None:
    """Writes an animated UsdGeomMesh: ``points`` and ``extent`` at time codes ``start + i * step``.

    ``frame_rate`` (frames per second, 24 when None) sets timeCodesPerSecond (and
    framesPerSecond) to ``frame_rate * step``; startTimeCode and endTimeCode are the
    first and last sample. The mesh is the stage's default prim's descendant at
    ``prim_path`` with ``subdivisionScheme = "none"``; ``up_axis`` is the stage's
    (``"Y"`` or ``"Z"``: Blender's scenes are Z-up). The format follows the suffix:
    ``.usda`` text, ``.usdc`` and ``.usd`` binary, ``.usdz`` a package of one ``.usdc``.
    Raises :class:`UsdError`.
    """
    import numpy as np

    path = os.fspath(path)
    pxr = _pxr(path)
    Sdf, Usd, UsdGeom, Vt = pxr.Sdf, pxr.Usd, pxr.UsdGeom, pxr.Vt
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in USD_SUFFIXES:
        raise UsdError(f"{path}: a USD file name ends in {', '.join(USD_SUFFIXES)}")
    positions = np.ascontiguousarray(positions, dtype=np.float32)
    if positions.ndim != 3 or positions.shape[2] != 3:
        raise ValueError(f"positions must be (frames, vertices, 3), not {positions.shape}")
    if isinstance(faces, np.ndarray) and faces.ndim == 2:
        counts = np.full(faces.shape[0], faces.shape[1], dtype=np.int32)
        indices = faces.astype(np.int32).reshape(-1)
    else:
        counts = np.array([len(f) for f in faces], dtype=np.int32)
        indices = (
            np.concatenate([np.asarray(f, dtype=np.int32) for f in faces])
            if len(faces)
            else np.zeros(0, np.int32)
        )
    if up_axis not in ("Y", "Z"):
        raise ValueError(f"up_axis must be 'Y' or 'Z', not {up_axis!r}")
    fps = 24.0 if frame_rate is None else float(frame_rate)
    tcps = fps * step
    if not Sdf.Path.IsValidPathString(prim_path) or not prim_path.startswith("/"):
        raise UsdError(f"{path}: {prim_path!r} is not an absolute prim path")
    with tempfile.TemporaryDirectory() as tmp:
        target = os.path.join(tmp, "mesh.usdc") if suffix == ".usdz" else path
        try:
            layer = Sdf.Layer.CreateNew(
                target, args={"format": "usda"} if suffix == ".usda" else {"format": "usdc"}
            )
            stage = Usd.Stage.Open(layer)
        except Exception as e:
            raise UsdError(f"{path}: cannot create: {' '.join(str(e).split())}") from e
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if up_axis == "Y" else UsdGeom.Tokens.z)
        stage.SetTimeCodesPerSecond(tcps)
        stage.SetFramesPerSecond(tcps)
        stage.SetStartTimeCode(start)
        stage.SetEndTimeCode(start + step * (positions.shape[0] - 1))
        root = Sdf.Path(prim_path).GetPrefixes()[0]
        mesh = UsdGeom.Mesh.Define(stage, prim_path)
        stage.SetDefaultPrim(stage.GetPrimAtPath(root))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(counts))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(indices))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        points = mesh.CreatePointsAttr()
        extent = mesh.CreateExtentAttr()
        for i, frame in enumerate(positions):
            t = Usd.TimeCode(start + step * i)
            points.Set(Vt.Vec3fArray.FromNumpy(frame), t)
            box = (
                np.stack([frame.min(axis=0), frame.max(axis=0)])
                if frame.size
                else np.zeros((2, 3), np.float32)
            )
            extent.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(box)), t)
        try:
            layer.Save()
            if suffix == ".usdz":
                if not pxr.UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(target), path):
                    raise UsdError(f"{path}: usd-core could not write the package")
        except UsdError:
            raise
        except Exception as e:
            raise UsdError(f"{path}: cannot write: {' '.join(str(e).split())}") from e
