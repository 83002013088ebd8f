"""Type stubs of the dynmesh package (the native module and the Python helpers)."""

import os
from typing import Any, Iterable, Iterator, Literal, Optional, Sequence, SupportsIndex, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

#: The key-frame interval ``keyframe_interval=None`` gives, as a string ("5s": seconds).
DEFAULT_KEYFRAME_INTERVAL: str
#: The frame rate key-frame intervals in seconds assume without ``frame_rate`` (30.0).
DEFAULT_FRAME_RATE: float

#: The predictor names ``encode`` accepts besides ``"auto"``.
PREDICTORS: tuple[str, ...]

PredictorName = Literal[
    "auto", "mvrot-fast", "mvavg", "mvavg2", "angle", "elp", "parallelogram", "multi-parallelogram", "average"
]
SpatialName = Literal["multi-parallelogram", "parallelogram", "average"]
ResidualCodingName = Literal["rans-temporal", "v1"]
ProfileName = Literal["default", "paper"]
#: A key-frame interval: "none", a number of frames (0: none), or "N" / "Ns" / "0.5s".
KeyframeIntervalArg = Union[int, str]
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
    profile: ProfileName = "default",
    predictor: PredictorName = "auto",
    predictors: Optional[Sequence[str]] = None,
    spatial: Optional[SpatialName] = None,
    rdo: Optional[bool] = None,
    reference_window: Optional[int] = None,
    residual_coding: Optional[ResidualCodingName] = None,
    lookahead: Optional[bool] = None,
    keyframe_interval: Optional[KeyframeIntervalArg] = None,
    index: bool = True,
    frame_rate: Optional[float] = None,
    order: str = "full",
    timing: Optional[tuple[float, float]] = None,
) -> bytes:
    """Compresses an animated mesh into a dynmesh stream (format 1.0).

    At most one of bits (default 12), step and lossless. ``profile`` is "default"
    (auto over mvavg, mvavg2 and mvrot-fast, multi-parallelogram key frames, rANS
    residuals with shifts, rate-distortion optimisation, long-term references,
    look-ahead) or "paper" (the paper's setup: auto over angle and mvavg,
    parallelogram key frames, the order-0 "v1" residual coding, nearest-index
    rounding, the previous frame only). The options that default to None take the
    profile's value; any other value overrides it. With the default profile every
    decoded coordinate is within one step of the input; with ``rdo=False`` or the
    paper's profile within step/2 (plus float32 rounding in both cases).
    ``keyframe_interval``: None (``DEFAULT_KEYFRAME_INTERVAL``), "none", a number
    of frames or "Ns" seconds at ``frame_rate`` (``DEFAULT_FRAME_RATE`` when None);
    each key frame starts a segment that ``Decoder.seek`` jumps to. ``index=False``
    leaves out the seek index (written only when there are several key frames). ``frame_rate`` (frames per second) is stored in the stream, and so is
    ``timing`` = (start, step), frame 0's time and the time between frames in frames
    of the host application (``Decoder.timing``). Raises
    ValueError, TypeError or EncodeError.
    """

def decode(data: BytesLike) -> tuple[npt.NDArray[np.float32], FacesOut]:
    """Decodes a stream into (positions (F, V, 3) float32, faces). Raises DecodeError."""

class Decoder(Iterator[npt.NDArray[np.float32]]):
    """Streaming decoder: iterating yields one (V, 3) float32 array per frame.

    ``seek(i)`` makes the next iteration yield frame i; ``decoder[i]`` returns frame i
    ((V, 3) float32) and ``decoder[a:b:c]`` the frames selected ((n, V, 3) float32),
    decoded from the key frame at or before them: the same bits as iterating.
    Negative indices count from the end; out of range is an IndexError.
    """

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
    @property
    def frame_rate(self) -> Optional[float]:
        """The playback rate in frames per second stored in the stream, or None."""
    @property
    def keyframe_interval(self) -> int:
        """Frames from one key frame to the next (0: frame 0 is the only key frame)."""
    def seek(self, i: int) -> None:
        """Makes the next iteration yield frame ``i`` (negative: from the end).

        Raises IndexError when out of range, DecodeError when the stream is bad.
        """
    @overload
    def __getitem__(self, i: SupportsIndex) -> npt.NDArray[np.float32]: ...
    @overload
    def __getitem__(self, i: slice) -> npt.NDArray[np.float32]: ...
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
    profile: ProfileName = "default",
    predictor: PredictorName = "auto",
    predictors: Optional[Sequence[str]] = None,
    spatial: Optional[SpatialName] = None,
    rdo: Optional[bool] = None,
    reference_window: Optional[int] = None,
    residual_coding: Optional[ResidualCodingName] = None,
    lookahead: Optional[bool] = None,
    keyframe_interval: Optional[KeyframeIntervalArg] = None,
    index: bool = True,
    frame_rate: Optional[float] = None,
    order: str = "full",
) -> dict[str, Any]:
    """Encodes and decodes in memory; the metrics of ``dynmesh eval --json`` as a dict.

    Among them ``"error_bound"``: every coordinate decodes within this of its input
    (before float32 rounding): the step with rdo, step/2 with ``rdo=False``, 0 when
    lossless; ``"key_frames"``, ``"keyframe_interval"`` (frames, 0 for none) and
    ``"bytes_index"`` (the seek index).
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
    profile: ProfileName = "default",
    auto_predictors: Optional[Sequence[str]] = None,
    spatial: Optional[SpatialName] = None,
    rdo: Optional[bool] = None,
    **options: Any,
) -> list[dict[str, Any]]:
    """``evaluate`` for every predictor and bit depth; each dict gains predictor and bits.

    Other keywords go to ``evaluate`` as they are.
    """

def plot_rd(
    results: Iterable[dict[str, Any]],
    ax: Optional[Any] = None,
    x: str = "kg",
    y: str = "bpvf",
) -> Any:
    """Rate-distortion curves, one per predictor, on matplotlib axes (returned)."""
