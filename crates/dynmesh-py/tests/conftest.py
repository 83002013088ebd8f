"""Fixtures: a small generated animation, and the shared data sets."""

import os
from pathlib import Path

import numpy as np
import pytest

#: The repository root (this file is crates/dynmesh-py/tests/conftest.py).
REPO = Path(__file__).resolve().parents[3]
#: The third-party data sets beside the repository (never copied into it).
DATASETS = REPO.parent / "shared" / "datasets"


def wave_grid(n=12, frames=10, dtype=np.float32):
    """An n x n grid of vertices, two triangles per cell, animated by a travelling wave.

    Returns (positions (frames, n*n, 3), faces (2*(n-1)^2, 3) int64).
    """
    u, v = np.meshgrid(np.linspace(0.0, 1.0, n), np.linspace(0.0, 1.0, n), indexing="ij")
    positions = np.empty((frames, n * n, 3), dtype=np.float64)
    for f in range(frames):
        t = 0.3 * f
        positions[f, :, 0] = u.ravel() + 0.01 * f
        positions[f, :, 1] = v.ravel()
        positions[f, :, 2] = 0.1 * np.sin(6.0 * u.ravel() + t) * np.cos(4.0 * v.ravel() - t)
    idx = np.arange(n * n).reshape(n, n)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return positions.astype(dtype), faces.astype(np.int64)


def default_interval(frame_rate=None, frames=None):
    """The default key-frame interval in frames at ``frame_rate`` (0: frame 0 only), for
    a clip of ``frames`` frames: seconds are a longest interval, spread evenly (the
    fewest segments of at most that many frames, of equal length but the last)."""
    import dynmesh

    text = dynmesh.DEFAULT_KEYFRAME_INTERVAL
    if text == "none":
        return 0
    if text.endswith("s"):
        fps = dynmesh.DEFAULT_FRAME_RATE if frame_rate is None else frame_rate
        most = max(1, round(float(text[:-1]) * fps))
        if frames is None or frames <= most:
            return most
        return -(-frames // -(-frames // most))
    return int(text)


@pytest.fixture
def grid():
    """(positions float32 (10, 144, 3), faces int64 (242, 3))."""
    return wave_grid()


@pytest.fixture
def polygons():
    """A 3-frame, 8-vertex animation with a triangle, a quad, a pentagon, a degenerate
    face, a duplicate face and an unreferenced vertex (7)."""
    faces = [[0, 1, 2], [0, 2, 3, 4], [1, 2, 3, 4, 5], [5, 5, 6], [0, 1, 2], [6, 4, 3]]
    rng = np.random.default_rng(7)
    positions = rng.uniform(-1.0, 1.0, size=(3, 8, 3)).astype(np.float32)
    return positions, faces


def dataset(name):
    """The path of a shared data set, or a skip (a failure under CI=true) when absent."""
    path = DATASETS / name
    if not path.exists():
        message = f"data set {name} not found at {path}"
        if os.environ.get("CI") == "true":
            pytest.fail(message + " (CI=true: data sets are required)")
        pytest.skip(message)
    return path


def require(module, why):
    """Imports an optional test dependency, or skips the module (a failure under CI=true,
    where scripts/test-python.sh has installed it)."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        message = f"{module} is not installed ({why}): {e}"
        if os.environ.get("CI") == "true":
            pytest.fail(message + " (CI=true: scripts/test-python.sh installs it)", pytrace=False)
        pytest.skip(message, allow_module_level=True)
