"""dynmesh: compression of animated triangle meshes, numpy in, numpy out.

An animated mesh is F frames of V vertex positions over one fixed set of faces. dynmesh
stores the faces once and codes the motion frame by frame with connectivity-guided
predictive coding (Stefanoski and Ostermann, 2006), in streams of format 1.0. By
default every decoded coordinate is within one quantisation step of the input
(rate-distortion optimisation: the encoder may take a residual's index one step towards
zero where that saves more bits than it costs in squared error); with ``rdo=False`` or
``profile="paper"`` (the paper's own setup) within ``step/2`` (plus float32 rounding in
both cases). :func:`evaluate` reports the bound as ``"error_bound"``.

A key frame (every :data:`DEFAULT_KEYFRAME_INTERVAL` by default, a number of seconds
such as ``"5s"`` at ``frame_rate``, :data:`DEFAULT_FRAME_RATE` = 30 fps when none is
given; or as ``keyframe_interval`` says) starts a segment decoded on its own:
:meth:`Decoder.seek` and ``decoder[i]`` decode from the key frame at or before frame i.

Positions are ndarrays of shape (frames, vertices, 3), float32 or float64 (converted to
float32); faces are an (faces, 3) integer ndarray or a list of polygons. Decoded faces
come back as an (faces, 3) uint32 ndarray when every face is a triangle, else as a list
of 1-D uint32 arrays.

Functions: :func:`encode`, :func:`decode`, :class:`Decoder` (streaming),
:func:`evaluate`, :func:`sweep`, :func:`plot_rd` (needs matplotlib: ``dynmesh[plot]``),
:func:`read`, :func:`write`, :func:`topology`. Errors: :class:`DynmeshError` and its
subclasses :class:`DecodeError`, :class:`EncodeError`, :class:`FormatError`; bad
arguments raise ``ValueError`` or ``TypeError``.

Caches of other tools (docs/pipelines.md): :mod:`dynmesh.usd` (USD through usd-core,
``dynmesh[usd]``), :mod:`dynmesh.alembic` (Ogawa Alembic, pure Python),
:mod:`dynmesh.pipelines` (any of them to ``.dmc`` and back) and ``python -m dynmesh``.
"""

from __future__ import annotations

from typing import Any, Iterable, Optional, Sequence

from ._native import (
    DEFAULT_FRAME_RATE,
    DEFAULT_KEYFRAME_INTERVAL,
    DecodeError,
    Decoder,
    DynmeshError,
    EncodeError,
    FormatError,
    __version__,
    decode,
    encode,
    evaluate,
    read,
    topology,
    write,
)

__all__ = [
    "DEFAULT_FRAME_RATE",
    "DEFAULT_KEYFRAME_INTERVAL",
    "DecodeError",
    "Decoder",
    "DynmeshError",
    "EncodeError",
    "FormatError",
    "PREDICTORS",
    "__version__",
    "decode",
    "encode",
    "evaluate",
    "plot_rd",
    "read",
    "sweep",
    "topology",
    "write",
]

#: The predictor names ``encode`` accepts (besides ``"auto"``).
PREDICTORS = (
    "mvrot-fast",
    "mvavg",
    "mvavg2",
    "angle",
    "elp",
    "parallelogram",
    "multi-parallelogram",
    "average",
)

_LABELS = {
    "kg": "KG error (%)",
    "kg_temporal": "KG error, temporal mean (%)",
    "bpvf": "bits per vertex per frame",
    "bpvf_geometry": "bits per vertex per frame (geometry)",
    "max_error": "max coordinate error",
    "max_error_rel": "max vertex error / bbox diagonal",
    "rmse_rel": "RMS vertex error / bbox diagonal",
    "bytes": "bytes",
    "step": "quantisation step",
    "bits": "bits",
}


def sweep(
    positions: Any,
    faces: Any,
    bits: Iterable[int] = range(6, 17),
    predictors: Sequence[str] = ("auto", "mvavg", "angle"),
    *,
    profile: str = "default",
    auto_predictors: Optional[Sequence[str]] = None,
    spatial: Optional[str] = None,
    rdo: Optional[bool] = None,
    **options: Any,
) -> list[dict[str, Any]]:
    """Evaluates every predictor at every bit depth, for rate-distortion curves.

    Calls :func:`evaluate` for each pair of a name of ``predictors`` (``"auto"`` or
    one of :data:`PREDICTORS`) and a value of ``bits``, and returns the result dicts
    in that order, each with two more keys: ``"predictor"`` (the name: the label
    :func:`plot_rd` groups by) and ``"bits"``. ``profile`` is the encoder profile
    (``"default"`` or ``"paper"``); ``auto_predictors`` the candidate set of
    ``"auto"``, ``spatial`` the key-frame predictor and ``rdo`` rate-distortion
    optimised quantisation, each None for the profile's; any other keyword
    (``keyframe_interval``, ``frame_rate``, ``residual_coding``, ...) goes to
    :func:`evaluate` as it is.

    The positions are converted to a C-contiguous float32 array once, up front.
    """
    import numpy as np

    if isinstance(predictors, str):
        raise TypeError("predictors must be a list of names, not a string")
    positions = np.ascontiguousarray(positions, dtype=np.float32)
    bits = [int(b) for b in bits]
    results = []
    for name in predictors:
        for b in bits:
            r = evaluate(
                positions,
                faces,
                bits=b,
                profile=profile,
                predictor=name,
                predictors=None if auto_predictors is None else list(auto_predictors),
                spatial=spatial,
                rdo=rdo,
                **options,
            )
            r["predictor"] = name
            r["bits"] = b
            results.append(r)
    return results


def plot_rd(
    results: Iterable[dict[str, Any]],
    ax: Optional[Any] = None,
    x: str = "kg",
    y: str = "bpvf",
) -> Any:
    """Draws rate-distortion curves with matplotlib and returns the axes.

    ``results`` are :func:`evaluate` dicts (for instance from :func:`sweep`); they are
    grouped into one curve per ``"predictor"`` key (results without one form a curve
    labelled ``"dynmesh"``), each sorted by ``x``. ``x`` and ``y`` name any numeric
    key: by default the KG error (log scale when positive) against bits per vertex per
    frame. When ``ax`` is
    None a new figure is made with ``matplotlib.pyplot``.

    matplotlib is imported only here; install it with ``pip install dynmesh[plot]``.
    """
    results = list(results)
    if not results:
        raise ValueError("plot_rd needs at least one result")
    for key in (x, y):
        missing = [i for i, r in enumerate(results) if key not in r]
        if missing:
            raise KeyError(f"result {missing[0]} has no key {key!r}")
    if ax is None:
        try:
            import matplotlib.pyplot as plt
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError(
                "plot_rd needs matplotlib: pip install 'dynmesh[plot]'"
            ) from e
        _, ax = plt.subplots()
    curves: dict[str, list[tuple[float, float]]] = {}
    for r in results:
        label = str(r.get("predictor", "dynmesh"))
        curves.setdefault(label, []).append((float(r[x]), float(r[y])))
    for label, points in curves.items():
        points.sort()
        ax.plot([p[0] for p in points], [p[1] for p in points], marker="o", label=label)
    # errors span decades: a log scale reads better when every value is positive
    if all(p[0] > 0 for pts in curves.values() for p in pts):
        ax.set_xscale("log")
    ax.set_xlabel(_LABELS.get(x, x))
    ax.set_ylabel(_LABELS.get(y, y))
    ax.set_title("dynmesh rate-distortion")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax
