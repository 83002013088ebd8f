"""Type stubs of the dynmesh package (the native module and the Python helpers)."""

import os
from typing import Any, Iterable, Iterator, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: The predictor names ``encode`` accepts besides ``"auto"``.
PREDICTORS: tuple[str, ...]

PredictorName = Literal[
    "auto", "mvrot-fast", "mvrot", "mvavg", "mvavg2", "angle", "elp", "parallelogram", "multi-parallelogram", "average", "blend"
]
SpatialName = Literal["multi-parallelogram", "parallelogram", "average"]
ResidualCodingName = Literal["rans-temporal", "rans-neighbour", "rans", "context", "v1"]
FormatName = Literal["obj", "off", "ply", "ply-binary", "ply-ascii", "pc2", "mdd", "dmc"]

#: Positions: (frames, vertices, 3), float32 or float64.
Positions = npt.NDArray[Union[np.float32, np.float64]]
#: Faces given to dynmesh: an (faces, k) integer array or a list of polygons.
FacesIn = Union[npt.NDArray[np.integer[Any]], Sequence[Union[Sequence[int], npt.NDArray[np.integer[Any]]]]]
#: Faces returned by dynmesh: (faces, 3) uint32 when all are triangles, else a list of
#: 1-D uint32 arrays.
FacesOut = Union[npt.NDArray[np.uint32], list[npt.NDArray[np.uint32]]]
PathLike = Union[str, os.PathLike[str]]
BytesLike = Union[bytes, bytearray, memoryview]

class DynmeshError(Exception):
    """Base class of the errors dynmesh raises (besides ValueError and TypeError)."""

class DecodeError(DynmeshError):
    """A stream could not be decoded (not dynmesh, truncated, corrupt, malformed, too large)."""

class EncodeError(DynmeshError):
    """A valid sequence could not be encoded with these options."""

class FormatError(DynmeshError):
    """A file could not be read or written (the message names the file and place)."""

def encode(
    positions: Positions,
    faces: FacesIn,
    *,
    bits: Optional[int] = None,
    step: Optional[float] = None,
    lossless: bool = False,
    predictor: PredictorName = "auto",
    predictors: Optional[Sequence[str]] = ("mvavg", "mvavg2", "mvrot-fast"),
    spatial: SpatialName = "multi-parallelogram",
    rdo: bool = True,
    reference_window: int = 0,
    residual_coding: ResidualCodingName = "rans-temporal",
    lookahead: bool = True,
    frame_groups: bool = True,
) -> bytes:
    """Compresses an animated mesh into a dynmesh stream.

    At most one of bits (default 12), step and lossless. By default every decoded
    coordinate is within one step of the input (rate-distortion optimisation: the
    encoder may take a residual's index one step towards zero where that saves more
    bits than it costs in squared error); with ``rdo=False`` within step/2 (plus
    float32 rounding in both cases). ``residual_coding`` picks the residuals' entropy
    coding: the default ``"rans-temporal"`` is bitstream version 10's,
    ``"rans-neighbour"`` that of versions 4 to 9. ``lookahead`` (the default)
    lets "auto" code the next frame after each of a small frame's two closest trials
    and keep the smaller pair; ``False`` chooses frame by frame. ``frame_groups`` (the
    default) puts the frames in FGRP chunks of up to 16 KiB (bitstream version 11);
    ``False`` writes one FRAM chunk per frame, as version 10 and earlier (the paper's
    ``"v1"`` and lossless streams always do). Raises ValueError, TypeError or
    EncodeError.
    """

def decode(data: BytesLike) -> tuple[npt.NDArray[np.float32], FacesOut]:
    """Decodes a stream into (positions (F, V, 3) float32, faces). Raises DecodeError."""

class Decoder(Iterator[npt.NDArray[np.float32]]):
    """Streaming decoder: iterating yields one (V, 3) float32 array per frame."""

    def __init__(self, data: BytesLike) -> None: ...
    @property
    def vertex_count(self) -> int:
        """Vertices per frame."""
    @property
    def frame_count(self) -> int:
        """Frames in the stream."""
    @property
    def frames_decoded(self) -> int:
        """Frames decoded so far."""
    @property
    def faces(self) -> FacesOut:
        """The faces, as ``decode`` returns them."""
    @property
    def step(self) -> float:
        """The quantisation step (0.0 when lossless)."""
    @property
    def lossless(self) -> bool:
        """True for a raw float32 stream."""
    @property
    def timing(self) -> Optional[tuple[float, float]]:
        """(start, step) of the frames, when the source had timing."""
    @property
    def last_predictor(self) -> Optional[str]:
        """The predictor of the last decoded frame."""
    def __len__(self) -> int: ...
    def __iter__(self) -> "Decoder": ...
    def __next__(self) -> npt.NDArray[np.float32]: ...

def evaluate(
    positions: Positions,
    faces: FacesIn,
    *,
    bits: Optional[int] = None,
    step: Optional[float] = None,
    lossless: bool = False,
    predictor: PredictorName = "auto",
    predictors: Optional[Sequence[str]] = ("mvavg", "mvavg2", "mvrot-fast"),
    spatial: SpatialName = "multi-parallelogram",
    rdo: bool = True,
    reference_window: int = 0,
    residual_coding: ResidualCodingName = "rans-temporal",
    lookahead: bool = True,
    frame_groups: bool = True,
) -> dict[str, Any]:
    """Encodes and decodes in memory; the metrics of ``dynmesh eval --json`` as a dict.

    Among them ``"error_bound"``: every coordinate decodes within this of its input
    (before float32 rounding): the step with rdo, step/2 with ``rdo=False``, 0 when
    lossless.
    """

def read(path: PathLike, mesh: Optional[PathLike] = None) -> tuple[npt.NDArray[np.float32], FacesOut]:
    """Reads frames directories, .pc2/.mdd (+ mesh), single meshes and .dmc streams."""

def write(
    path: PathLike,
    positions: Positions,
    faces: FacesIn,
    format: Optional[FormatName] = None,
) -> None:
    """Writes frame directories (obj/off/ply), .pc2/.mdd (+ OBJ) or a lossless .dmc."""

def topology(faces: FacesIn, vertex_count: int) -> dict[str, int]:
    """Counts of the connectivity (edges, boundary, components, ...)."""

def sweep(
    positions: Positions,
    faces: FacesIn,
    bits: Iterable[int] = ...,
    predictors: Sequence[str] = ("auto", "mvavg", "angle"),
    *,
    auto_predictors: Sequence[str] = ("mvavg", "mvavg2", "mvrot-fast"),
    spatial: SpatialName = "multi-parallelogram",
    rdo: bool = True,
) -> list[dict[str, Any]]:
    """``evaluate`` for every predictor and bit depth; each dict gains predictor and bits."""

def plot_rd(
    results: Iterable[dict[str, Any]],
    ax: Optional[Any] = None,
    x: str = "kg",
    y: str = "bpvf",
) -> Any:
    """Rate-distortion curves, one per predictor, on matplotlib axes (returned)."""
