#!/usr/bin/env python3
"""dynmesh against the codecs users pick today, on the same sequences and error measure.

Run through `bash bench/peers.sh` (it makes the virtual environment `.venv-bench/`,
installs `bench/requirements.txt` from PyPI and builds dynmesh in release). Not part of
the test suite. `--render-only` writes the report again from the .json beside it,
measuring nothing. The report's decode-speed section comes from `dynmesh-bench --only
decode --all` and is kept as it stands when the report is written again.

Codecs (all measured on the decoded positions, in numpy, with the same KG error):
- dynmesh: the release CLI, `encode --bits B` (the default: frame 0 by multi-parallelogram, then
  auto over mvavg, mvavg2, mvrot-fast) and
  `decode` to PC2, read back here; throughput from `eval --json` (in-memory timings).
- draco: DracoPy, every frame a static mesh (compression level 7, draco_encoder's
  default), positions quantised over the whole sequence's bounding cube (the same grid
  for every frame); connectivity counted once (see CONNECTIVITY below).
- meshopt+zstd (ship-grade, what gltfpack does): triangles in meshopt's vertex-cache order
  (optimizeVertexCache), then vertices in its fetch order (optimizeVertexFetchRemap; the
  vertices no triangle uses follow, so that every vertex is coded), applied to every
  frame and to the index buffer; positions on dynmesh's grid (step = bbox diagonal /
  2^B, origin = bbox min) as 16-bit integers in a stride of 8 bytes (x, y, z, 0, as
  KHR_mesh_quantization stores them), frame deltas (frame f - frame f-1, frame 0 as is)
  wrapped to 16 bits, each frame through meshoptimizer's vertex codec version 1 (level
  2, the default), the concatenation through zstd -19; the index buffer through meshopt's
  index codec + zstd -19, once. Only grids of at most 16 bits.
- meshopt+zstd (int32 deltas), the earlier peer: the same grid and frame deltas as int32
  (12 bytes a vertex) in the input's vertex order, vertex codec version 0 (this
  package's default); the input's index buffer through the index codec + zstd -19, once.
- zstd-19 / xz-9: the same int32 frame deltas, frame-major, xyz interleaved, through
  zstd level 19 and xz preset 9; the int32 triangle list through the same, once.

KG (per-frame centroid, Karni and Gotsman) = 100 ||A - A'|| / ||A - E(A)|| with E(A)
each frame's centroid; kg_temporal uses each vertex's temporal mean instead (FAMC).

bpvf at a target KG: the measured (KG, bpvf) points of a codec, ordered by bits, are
interpolated linearly in log(KG) between the two measured points that bracket the
target; a target outside the measured range is reported as n/a.

CONNECTIVITY: for every codec the connectivity is counted once per sequence. dynmesh:
its CONN chunk. draco: every frame's buffer holds the connectivity again; we subtract,
from every frame but the first, the size of a Draco buffer of frame 0 encoded at
quantisation_bits=1 (the connectivity plus nearly free positions), which slightly
overestimates Draco's connectivity and so favours Draco. meshopt / zstd / xz: their own
coding of the triangle list, once. "geometry" bpvf excludes the connectivity entirely
(for draco: total minus that one estimate).
"""

import argparse
import json
import lzma
import math
import os
import platform
import re
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import zstandard
import DracoPy
import meshoptimizer as mo

ROOT = Path(__file__).resolve().parent.parent
DYNMESH = ROOT / "target" / "release" / "dynmesh"
DATA = ROOT.parent / "shared" / "datasets"
TARGETS = [0.01, 0.03, 0.1, 0.3]
REF_BITS = 12  # throughput is measured here

SEQUENCES = [
    ("chicken_crossing", "chicken_crossing"),
    ("cow_elastic_cowheavy", "cow_elastic_cowheavy"),
    ("dance_briceno", "dance_briceno"),
    ("horse_gallop_sumner", "horse_gallop_sumner/original"),
    ("houdini_vellum_ssdr", "houdini_vellum_ssdr"),
    ("gall_dance", "gall_dance/original"),
    ("gall_dog", "gall_dog/original"),
    ("gall_handstand", "gall_handstand/original"),
]


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def run(args):
    return subprocess.run([str(a) for a in args], check=True, capture_output=True, text=True).stdout


# ---- input ---------------------------------------------------------------------------


def read_pc2(path):
    b = Path(path).read_bytes()
    if b[:12] != b"POINTCACHE2\0":
        raise ValueError(f"{path}: not a PC2 file")
    _ver, points = struct.unpack_from("<ii", b, 12)
    samples = struct.unpack_from("<i", b, 28)[0]
    a = np.frombuffer(b, dtype="<f4", offset=32, count=samples * points * 3)
    return a.reshape(samples, points, 3)


def read_obj_triangles(path):
    tris = []
    for line in Path(path).read_text().splitlines():
        if line.startswith("f "):
            idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
            for i in range(1, len(idx) - 1):
                tris.append((idx[0], idx[i], idx[i + 1]))
    t = np.array(tris, dtype=np.uint32).reshape(-1, 3)
    keep = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])
    return t[keep]


def load(rel, tmp, name):
    """Converts any input to PC2 + OBJ with the dynmesh CLI, then reads it."""
    pc2 = Path(tmp) / f"{name}.pc2"
    run([DYNMESH, "convert", DATA / rel, pc2])
    return read_pc2(pc2).astype(np.float32), read_obj_triangles(pc2.with_suffix(".obj"))


# ---- error ----------------------------------------------------------------------------


class Measure:
    def __init__(self, orig):
        a = orig.astype(np.float64)
        self.a = a
        self.spread_frame = ((a - a.mean(axis=1, keepdims=True)) ** 2).sum()
        self.spread_time = ((a - a.mean(axis=0, keepdims=True)) ** 2).sum()

    def __call__(self, dec):
        e2 = ((self.a - dec.astype(np.float64)) ** 2).sum()
        return (
            100.0 * math.sqrt(e2 / self.spread_frame),
            100.0 * math.sqrt(e2 / self.spread_time),
            float(np.abs(self.a - dec).max()),
        )


# ---- the grid shared by dynmesh-style baselines -------------------------------------


def grid(seq, bits):
    lo = seq.reshape(-1, 3).min(axis=0).astype(np.float64)
    hi = seq.reshape(-1, 3).max(axis=0).astype(np.float64)
    diag = float(np.sqrt(((hi - lo) ** 2).sum())) or 1.0
    return lo, diag / 2.0**bits


def to_deltas(seq, bits):
    lo, step = grid(seq, bits)
    q = np.floor((seq.astype(np.float64) - lo) / step + 0.5).astype(np.int32)
    d = q.copy()
    d[1:] -= q[:-1]
    return d, lo, step


def from_deltas(d, lo, step):
    q = np.cumsum(d, axis=0, dtype=np.int64)
    return (lo + q * step).astype(np.float32)


# ---- codecs: each returns (bytes_total, bytes_connectivity, decoded) plus timings ----


def dynmesh_point(name, rel, bits, tmp):
    dmc = Path(tmp) / f"{name}-{bits}.dmc"
    out = Path(tmp) / f"{name}-{bits}-dec.pc2"
    run([DYNMESH, "encode", DATA / rel, "-o", dmc, "--bits", bits])
    info = json.loads(run([DYNMESH, "info", dmc, "--json"]))
    run([DYNMESH, "decode", dmc, "-o", out])
    dec = read_pc2(out)
    return dmc.stat().st_size, info["dmc"]["bytes_connectivity"], dec


def dynmesh_times(rel, bits, runs):
    enc, dec = [], []
    for _ in range(runs):
        r = json.loads(run([DYNMESH, "eval", DATA / rel, "--bits", bits, "--json"]))
        enc.append(r["encode_seconds"])
        dec.append(r["decode_seconds"])
    return statistics.median(enc), statistics.median(dec)


def draco_params(seq, bits):
    lo = seq.reshape(-1, 3).min(axis=0)
    hi = seq.reshape(-1, 3).max(axis=0)
    rng = float((hi - lo).max()) or 1.0
    return lo, rng, rng / ((1 << bits) - 1)


def draco_encode(seq, tris, bits):
    lo, rng, _ = draco_params(seq, bits)
    return [
        DracoPy.encode(
            f,
            tris,
            quantization_bits=bits,
            compression_level=7,
            quantization_range=rng,
            quantization_origin=lo.tolist(),
        )
        for f in seq
    ]


def draco_decode(bufs):
    return [np.asarray(DracoPy.decode(b).points, dtype=np.float32) for b in bufs]


def draco_match(seq, decoded, bits):
    """Puts each original vertex beside its decoded point. Draco reorders (and may merge
    coincident) vertices but codes quantised positions losslessly, so a vertex's decoded
    point is the one in its quantisation cell (vertices sharing a cell decode to the same
    point, so any of them will do). The cell is computed as Draco does, in float32
    (`(v - origin) * (max_quantized / range)`, rounded half up); a vertex whose cell is
    not found is looked for in the 26 neighbouring cells, and counted as unmatched if
    absent there too (then the nearest decoded point in key order stands in)."""
    lo, rng, step = draco_params(seq, bits)
    inv = np.float32(((1 << bits) - 1) / np.float32(rng))
    m = np.int64((1 << bits) + 3)
    out = np.empty_like(seq)
    bad = 0
    shifts = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)], dtype=np.int64)
    for f, (orig, dec) in enumerate(zip(seq, decoded)):
        x = (orig.astype(np.float32) - lo.astype(np.float32)) * inv
        qo = np.floor(x + np.float32(0.5)).astype(np.int64)
        qd = np.rint((dec.astype(np.float64) - lo) / step).astype(np.int64)
        kd = (qd[:, 0] * m + qd[:, 1]) * m + qd[:, 2]
        order = np.argsort(kd, kind="stable")
        ks = kd[order]

        def find(q):
            k = (q[:, 0] * m + q[:, 1]) * m + q[:, 2]
            pos = np.minimum(np.searchsorted(ks, k), len(ks) - 1)
            return pos, ks[pos] == k

        pos, hit = find(qo)
        if not hit.all():
            miss = np.nonzero(~hit)[0]
            for sh in shifts:
                if len(miss) == 0:
                    break
                p2, h2 = find(qo[miss] + sh)
                pos[miss[h2]] = p2[h2]
                miss = miss[~h2]
            bad += len(miss)
        out[f] = dec[order[pos]]
    return out, bad


def draco_connectivity_bytes(seq, tris):
    return len(draco_encode(seq[:1], tris, 1)[0])


ZSTD_LEVEL = 19


def meshopt_frames(frames, vertex_size, version):
    """Each frame through meshopt's vertex codec, the concatenation through zstd."""
    mo.encode_vertex_version(version)
    parts = []
    for f in frames:
        b = mo.encode_vertex_buffer(np.ascontiguousarray(f), f.shape[0], vertex_size)
        parts.append(struct.pack("<I", len(b)) + b)
    return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(b"".join(parts))


def meshopt_unframes(z, frames, v, vertex_size, dtype):
    raw = zstandard.ZstdDecompressor().decompress(z)
    n_comp = vertex_size // np.dtype(dtype).itemsize
    d = np.empty((frames, v, n_comp), dtype=dtype)
    off = 0
    for f in range(frames):
        (n,) = struct.unpack_from("<I", raw, off)
        off += 4
        # decode as the default float32 and reinterpret: decode_vertex_buffer(...,
        # dtype=...) allocates one element a vertex, not vertex_size bytes, and so
        # corrupts the heap (meshoptimizer 0.2.30a0)
        out = mo.decode_vertex_buffer(v, vertex_size, raw[off : off + n])
        d[f] = np.ascontiguousarray(out).view(dtype).reshape(v, n_comp)
        off += n
    return d


def meshopt_encode(seq, tris, bits):
    d, lo, step = to_deltas(seq, bits)
    return meshopt_frames(d, 12, 0), (lo, step, d.shape)


def meshopt_decode(z, meta):
    lo, step, shape = meta
    frames, v, _ = shape
    return from_deltas(meshopt_unframes(z, frames, v, 12, np.int32), lo, step)


def ship_order(tris, v):
    """meshopt's vertex-cache order of the triangles, then its vertex-fetch order:
    (remap with remap[old] = new, the index buffer renumbered)."""
    idx = np.ascontiguousarray(tris.ravel(), dtype=np.uint32)
    opt = np.empty_like(idx)
    mo.optimize_vertex_cache(opt, idx, idx.size, v)
    remap = np.full(v, 0xFFFFFFFF, dtype=np.uint32)
    used = mo.optimize_vertex_fetch_remap(remap, opt, opt.size, v)
    unused = remap == 0xFFFFFFFF
    remap[unused] = np.arange(used, used + int(unused.sum()), dtype=np.uint32)
    return remap.astype(np.int64), remap[opt].astype(np.uint32)


def rotated_to_min(indices):
    """The triangles, each rotated to start at its smallest index (meshopt's index codec
    keeps the triangles' order and winding, not their first corner)."""
    t = indices.reshape(-1, 3)
    first = t.argmin(axis=1)
    rows = np.arange(len(t))[:, None]
    return t[rows, (first[:, None] + np.arange(3)) % 3]


def meshopt_ship_encode(seq, tris, bits):
    frames, v, _ = seq.shape
    lo, step = grid(seq, bits)
    q = np.floor((seq.astype(np.float64) - lo) / step + 0.5).astype(np.int64)
    if q.min() < 0 or q.max() > 0xFFFF:
        raise ValueError(f"{bits} bits: grid coordinates outside 16 bits")
    remap, indices = ship_order(tris, v)
    p = np.zeros((frames, v, 4), dtype=np.uint16)
    p[:, remap, :3] = q
    d = p.copy()
    d[1:] -= p[:-1]  # wraps modulo 2^16
    ib = mo.encode_index_buffer(indices, indices.size, v)
    zi = zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(ib)
    return meshopt_frames(d, 8, 1), zi, (lo, step, frames, v, remap, indices.size)


def meshopt_ship_decode(z, zi, meta):
    """The frames in the input's vertex order (un-permuted for the error measure) and
    the decoded index buffer."""
    lo, step, frames, v, remap, n_idx = meta
    ib = zstandard.ZstdDecompressor().decompress(zi)
    indices = mo.decode_index_buffer(n_idx, 4, ib)
    p = np.cumsum(meshopt_unframes(z, frames, v, 8, np.uint16), axis=0, dtype=np.uint16)
    return (lo + p[:, remap, :3] * step).astype(np.float32), indices


def meshopt_connectivity_bytes(tris, v):
    ib = mo.encode_index_buffer(tris.ravel().astype(np.uint32), tris.size, v)
    return len(zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(ib))


def generic_encode(seq, bits, which):
    d, lo, step = to_deltas(seq, bits)
    raw = d.tobytes()
    if which == "zstd":
        z = zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(raw)
    else:
        z = lzma.compress(raw, preset=9)
    return z, (lo, step, d.shape)


def generic_decode(z, meta, which):
    lo, step, shape = meta
    raw = zstandard.ZstdDecompressor().decompress(z) if which == "zstd" else lzma.decompress(z)
    return from_deltas(np.frombuffer(raw, dtype=np.int32).reshape(shape), lo, step)


def generic_connectivity_bytes(tris, which):
    raw = tris.astype(np.int32).tobytes()
    if which == "zstd":
        return len(zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(raw))
    return len(lzma.compress(raw, preset=9))


# ---- one sequence ---------------------------------------------------------------------


def timed(fn, runs):
    ts, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return out, statistics.median(ts)


def interpolate(points, target):
    """points: (kg, bpvf) ordered by bits (kg decreasing)."""
    pts = sorted(points, key=lambda p: -p[0])
    for (k0, b0), (k1, b1) in zip(pts, pts[1:]):
        if k0 >= target >= k1 and k0 > 0 and k1 > 0:
            if k0 == k1:
                return min(b0, b1)
            t = (math.log(target) - math.log(k0)) / (math.log(k1) - math.log(k0))
            return b0 + t * (b1 - b0)
    return None


def bench_sequence(name, rel, args, tmp):
    seq, tris = load(rel, tmp, name)
    frames, v, _ = seq.shape
    vf = frames * v
    measure = Measure(seq)
    log(f"== {name}: {v} vertices, {frames} frames, {len(tris)} triangles")
    rows = []  # dicts: codec, bits, bytes, bytes_conn, kg, kg_temporal, max_error

    def add(codec, bits, total, conn, dec, extra=None):
        kg, kgt, mx = measure(dec)
        r = dict(
            sequence=name,
            codec=codec,
            bits=bits,
            bytes=total,
            bytes_connectivity=conn,
            bpvf=8.0 * total / vf,
            bpvf_geometry=8.0 * (total - conn) / vf,
            kg=kg,
            kg_temporal=kgt,
            max_error=mx,
        )
        if extra:
            r.update(extra)
        rows.append(r)
        log(f"  {codec:<13} {bits:>2} bits: {r['bpvf']:7.3f} bpvf ({r['bpvf_geometry']:.3f} geometry), kg {kg:.4f}")

    # dynmesh first, over a wide range, to find the bits that bracket the targets
    bits_all = list(range(args.min_bits, args.max_bits + 1))
    dm = {}
    for b in bits_all:
        total, conn, dec = dynmesh_point(name, rel, b, tmp)
        dm[b] = (total, conn, dec)
        kg = measure(dec)[0]
        add("dynmesh", b, total, conn, dec)
        if kg < min(TARGETS) / 2:
            break
    kgs = {r["bits"]: r["kg"] for r in rows}
    lo_b = max([b for b in kgs if kgs[b] > max(TARGETS)] or [min(kgs)])
    hi_b = max(kgs)
    window = list(range(lo_b, hi_b + 1))
    log(f"  peers over bits {window[0]}..{window[-1]}")

    c_draco = draco_connectivity_bytes(seq, tris)
    c_meshopt = meshopt_connectivity_bytes(tris, v)
    c_zstd = generic_connectivity_bytes(tris, "zstd")
    c_xz = generic_connectivity_bytes(tris, "xz")
    # Draco's step (largest extent / (2^B - 1)) is finer than dynmesh's at equal B
    for b in [window[0] - 1] + window:
        bufs = draco_encode(seq, tris, b)
        dec, bad = draco_match(seq, draco_decode(bufs), b)
        total = sum(len(x) for x in bufs) - (frames - 1) * c_draco
        add("draco", b, total, c_draco, dec, {"unmatched": bad})
    for b in window:
        if b <= 16:
            z, zi, meta = meshopt_ship_encode(seq, tris, b)
            dec, indices = meshopt_ship_decode(z, zi, meta)
            if not np.array_equal(rotated_to_min(indices), rotated_to_min(ship_order(tris, v)[1])):
                raise RuntimeError(f"{name}: meshopt's index codec did not round-trip")
            add(SHIP, b, len(z) + len(zi), len(zi), dec)
        z, meta = meshopt_encode(seq, tris, b)
        add(INT32, b, len(z) + c_meshopt, c_meshopt, meshopt_decode(z, meta))
        for which, c in (("zstd", c_zstd), ("xz", c_xz)):
            z, meta = generic_encode(seq, b, which)
            add(f"{which}-{'19' if which == 'zstd' else '9'}", b, len(z) + c, c, generic_decode(z, meta, which))

    # throughput at REF_BITS, each codec timed in turn in this run (medians)
    runs = args.runs
    tput = {}
    e, d = dynmesh_times(rel, REF_BITS, runs)
    tput["dynmesh"] = (vf / e, vf / d)
    bufs, e = timed(lambda: draco_encode(seq, tris, REF_BITS), runs)
    _, d = timed(lambda: draco_decode(bufs), runs)
    tput["draco"] = (vf / e, vf / d)
    (z, zi, meta), e = timed(lambda: meshopt_ship_encode(seq, tris, REF_BITS), runs)
    _, d = timed(lambda: meshopt_ship_decode(z, zi, meta), runs)
    tput[SHIP] = (vf / e, vf / d)
    (z, meta), e = timed(lambda: meshopt_encode(seq, tris, REF_BITS), runs)
    _, d = timed(lambda: meshopt_decode(z, meta), runs)
    tput[INT32] = (vf / e, vf / d)
    for which, label in (("zstd", "zstd-19"), ("xz", "xz-9")):
        (z, meta), e = timed(lambda: generic_encode(seq, REF_BITS, which), runs)
        _, d = timed(lambda: generic_decode(z, meta, which), runs)
        tput[label] = (vf / e, vf / d)
    return dict(name=name, vertices=v, frames=frames, triangles=len(tris), rows=rows, throughput=tput)


# ---- report ---------------------------------------------------------------------------

SHIP = "meshopt+zstd"
INT32 = "meshopt+zstd (int32 deltas)"
CODECS = ["dynmesh", "draco", SHIP, INT32, "zstd-19", "xz-9"]


def fmt(x, p=2):
    return "n/a" if x is None else f"{x:.{p}f}"


def interpolated(res, key):
    """codec -> its bpvf (`key`) at each target KG, None where not bracketed."""
    table = {}
    for c in CODECS:
        pts = [(r["kg"], r[key]) for r in res["rows"] if r["codec"] == c]
        table[c] = [interpolate(pts, t) for t in TARGETS]
    return table


# The decode-speed section of the report comes from `dynmesh-bench --only decode` (Rust),
# not from this script: it is kept, as it stands between these markers, when the report
# is written again.
DECODE_BEGIN = "<!-- decode speed: from dynmesh-bench, kept by bench/peers.py -->"
DECODE_END = "<!-- end of decode speed -->"


def kept_decode_section(out):
    text = out.read_text() if out.exists() else ""
    if DECODE_BEGIN in text and DECODE_END in text:
        return text[text.index(DECODE_BEGIN) : text.index(DECODE_END) + len(DECODE_END)] + "\n"
    return (
        f"{DECODE_BEGIN}\n(Decode speed against ship-grade meshopt+zstd: run "
        f"`cargo run --release -p dynmesh-bench -- --only decode --all` and put its table here.)\n{DECODE_END}\n"
    )


def report(results, args, seconds, decode_section):
    lines = []
    cpu = "unknown"
    try:
        for l in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if l.startswith("Model name"):
                cpu = l.split(":", 1)[1].strip()
    except OSError:
        pass
    lines.append("# dynmesh against the codecs users pick today\n")
    lines.append("## What holds now\n")
    lines.append(
        "dynmesh's size over ship-grade meshopt+zstd's at equal KG (total bpvf, connectivity "
        "included; below 1: dynmesh is smaller; n/a: 16-bit positions do not reach that KG):\n"
    )
    lines.append("| sequence | " + " | ".join(f"KG {t}" for t in TARGETS) + " |")
    lines.append("|" + "---|" * (1 + len(TARGETS)))
    for res in results:
        table = interpolated(res, "bpvf")
        cells = [
            None if d is None or m is None else d / m for d, m in zip(table["dynmesh"], table[SHIP])
        ]
        lines.append(f"| {res['name']} | " + " | ".join(fmt(x) for x in cells) + " |")
    lines.append("")
    lines.append(decode_section)
    lines.append("\n## How it was measured\n")
    lines.append(
        f"Machine: {os.cpu_count()} cores ({cpu}), shared with other work while this ran; "
        f"Python {platform.python_version()}, DracoPy {pkg_version('DracoPy')}, "
        f"meshoptimizer {pkg_version('meshoptimizer')}, zstandard {pkg_version('zstandard')}, "
        f"numpy {np.__version__}. Whole run: {seconds / 60:.1f} minutes.\n"
    )
    lines.append(f"Command: `{args.command_line}`\n")
    lines.append(
        "Error: KG with each frame's centroid removed (Karni and Gotsman), computed here in numpy "
        "on every codec's decoded positions. bpvf at a target KG is interpolated linearly in "
        "log(KG) between the two measured points (one per quantisation bits value) that "
        "bracket it; n/a when no measured pair brackets it. Connectivity is counted once per "
        "sequence for every codec (see `bench/peers.py`, CONNECTIVITY). dynmesh is the default "
        "encoder (frame 0 by multi-parallelogram, then auto over mvavg, mvavg2 and mvrot-fast per "
        "frame). meshopt+zstd is ship-grade, as gltfpack codes meshes: vertex-cache and vertex-fetch "
        "order, 16-bit positions in a stride of 8 bytes, frame deltas wrapped to 16 bits, "
        "meshopt's vertex codec version 1, zstd -19, the index buffer by meshopt's index codec + "
        "zstd -19; meshopt+zstd (int32 deltas) is the earlier configuration (input order, int32 "
        "deltas, vertex codec version 0). Ratio = dynmesh / best peer "
        "at that KG (below 1: dynmesh is smaller).\n"
    )
    for kind, key in (("total", "bpvf"), ("geometry only", "bpvf_geometry")):
        lines.append(f"\n## bpvf ({kind}) needed to reach KG 0.01 / 0.03 / 0.1 / 0.3\n")
        head = "| sequence | codec | " + " | ".join(f"KG {t}" for t in TARGETS) + " |"
        lines.append(head)
        lines.append("|" + "---|" * (2 + len(TARGETS)))
        for res in results:
            best = {}
            table = interpolated(res, key)
            for i, _ in enumerate(TARGETS):
                peers = [table[c][i] for c in CODECS[1:] if table[c][i] is not None]
                best[i] = min(peers) if peers else None
            for c in CODECS:
                cells = " | ".join(fmt(x) for x in table[c])
                lines.append(f"| {res['name']} | {c} | {cells} |")
            ratio = []
            for i, _ in enumerate(TARGETS):
                d = table["dynmesh"][i]
                ratio.append(None if d is None or not best[i] else d / best[i])
            lines.append(f"| {res['name']} | **dynmesh / best peer** | " + " | ".join(fmt(x) for x in ratio) + " |")
    lines.append(f"\n## Throughput at {REF_BITS} bits (million vertex-frames per second, medians of {args.runs} runs)\n")
    lines.append(
        "dynmesh: in-memory encode / decode timed inside `dynmesh eval` (Rust, one thread). "
        "Peers: timed in this Python process around the library calls, including the grid "
        "quantisation and frame deltas (numpy), the vertex reordering (ship-grade meshopt: "
        "its encode includes the two optimisers, its decode the index buffer and the inverse "
        "permutation) and, for Draco, one call per frame. Each codec is timed in turn, not "
        "interleaved, so machine load hits them unevenly: for decode speed, the Rust table "
        "above (codecs interleaved, no Python) is the one to use. Draco runs "
        "at 12 quantisation bits over the bounding cube, the others at dynmesh's 12-bit step.\n"
    )
    lines.append("| sequence | vertex-frames | " + " | ".join(f"{c} enc / dec" for c in CODECS) + " |")
    lines.append("|" + "---|" * (2 + len(CODECS)))
    for res in results:
        vf = res["vertices"] * res["frames"]
        cells = " | ".join(
            f"{res['throughput'][c][0] / 1e6:.2f} / {res['throughput'][c][1] / 1e6:.2f}" for c in CODECS
        )
        lines.append(f"| {res['name']} | {vf} | {cells} |")
    bad = [(r["sequence"], r["bits"], r["unmatched"]) for res in results for r in res["rows"] if r.get("unmatched")]
    lines.append(
        "\nDraco decoded points matched to original vertices by quantisation cell: "
        + ("all matched." if not bad else f"unmatched vertices (sequence, bits, count): {bad}")
    )
    lines.append("\nAll measured points are in `peers.json` beside this file.\n")
    return "\n".join(lines) + "\n"


def pkg_version(name):
    try:
        from importlib.metadata import version

        return version(name)
    except Exception:  # noqa: BLE001
        return "?"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sequences", default=",".join(n for n, _ in SEQUENCES))
    p.add_argument("--runs", type=int, default=3, help="timing runs (median)")
    p.add_argument("--min-bits", type=int, default=6)
    p.add_argument("--max-bits", type=int, default=20)
    p.add_argument("--out", default=str(ROOT / "docs" / "results" / "peers.md"))
    p.add_argument(
        "--render-only",
        action="store_true",
        help="measure nothing: write the report again from the .json beside --out",
    )
    args = p.parse_args()
    out = Path(args.out)
    if args.render_only:
        previous = out.read_text() if out.exists() else ""
        minutes = re.search(r"Whole run: ([0-9.]+) minutes", previous)
        command = re.search(r"Command: `([^`]*)`", previous)
        args.command_line = command.group(1) if command else "bash bench/peers.sh"
        results = json.loads(out.with_suffix(".json").read_text())
        seconds = 60 * float(minutes.group(1)) if minutes else float("nan")
        out.write_text(report(results, args, seconds, kept_decode_section(out)))
        log(f"wrote {out} from {out.with_suffix('.json')}")
        return
    args.command_line = "bash bench/peers.sh" + "".join(f" {a}" for a in sys.argv[1:])
    wanted = args.sequences.split(",")
    start = time.perf_counter()
    results = []
    with tempfile.TemporaryDirectory(prefix="dynmesh-peers-") as tmp:
        for name, rel in SEQUENCES:
            if name in wanted:
                if not (DATA / rel).exists():
                    log(f"{DATA / rel} is absent: skipping {name}")
                    continue
                results.append(bench_sequence(name, rel, args, tmp))
    seconds = time.perf_counter() - start
    out.write_text(report(results, args, seconds, kept_decode_section(out)))
    with open(out.with_suffix(".json"), "w") as f:
        json.dump(
            [{k: v for k, v in r.items()} for r in results],
            f,
            indent=1,
            default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o),
        )
    log(f"wrote {out} and {out.with_suffix('.json')} in {seconds / 60:.1f} minutes")


if __name__ == "__main__":
    main()
