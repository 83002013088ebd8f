"""Many animated meshes to ``.dmc`` at once: on this machine's cores, or on a Dask cluster.

    from dask.distributed import Client
    from dynmesh.batch import encode_tree, format_table

    summary = encode_tree("caches/", "compressed/", client=Client("tcp://scheduler:8786"), bits=12)
    print(format_table(summary))

The inputs are those ``dynmesh encode SRC -o OUTDIR/`` finds (docs/cli.md, "Many inputs"),
USD and Alembic caches included (read here through :func:`dynmesh.pipelines.load`), and
the streams go to the same mirrored paths. Each input is one task; the summary (returned,
and written as JSON to ``OUTDIR/dynmesh-batch.json``) has the command-line tool's fields.
On a cluster every worker must see the sources and the output folder at the same paths
(a shared file system); the client only plans and collects.

``python -m dynmesh batch SRC... -o OUTDIR [--scheduler ADDR]`` is the command line.
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from typing import Any, Callable, Iterable, Optional, Union

from . import _native
from .usd import USD_SUFFIXES

__all__ = ["find_inputs", "encode_one", "encode_tree", "format_table"]

PathLike = Union[str, "os.PathLike[str]"]

# the inputs whose point order alone matters (the command-line tool's default):
# a point cache is applied to the user's own mesh, a glTF primitive holds its faces
_VERTEX_ORDER_SUFFIXES = (".pc2", ".mdd", ".gltf", ".glb")


def find_inputs(
    sources: Union[PathLike, Iterable[PathLike]], exclude: Optional[PathLike] = None
) -> list:
    """The inputs under ``sources`` (a path or several: files or folder trees) as
    ``(input, output relative to the output folder, input bytes)``; ``exclude`` (the
    output folder) is not walked."""
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    roots = [os.fspath(s) for s in sources]
    return _native.find_inputs(roots, None if exclude is None else os.fspath(exclude))


def _load(path: str, mesh: Optional[str], threads: int):
    """(positions, faces, frame rate, timing) of any input."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix in USD_SUFFIXES or suffix == ".abc":
        from .pipelines import load

        a = load(path, mesh)
        return a.positions, a.faces, a.frame_rate, a.timing
    return _native.read(path, mesh, threads=threads, with_timing=True)


def encode_one(
    input: str,
    output: str,
    input_bytes: int = 0,
    mesh: Optional[str] = None,
    threads: int = 0,
    **options: Any,
) -> dict:
    """Reads ``input``, encodes it with ``options`` (those of :func:`dynmesh.encode`),
    decodes it again to measure the error, writes the stream to ``output`` (creating
    its folder) and returns the summary's row. Never raises for a bad input: the row
    has ``status`` "failed" and the ``error``."""
    start = time.perf_counter()
    row: dict = {"input": input, "output": output, "input_bytes": int(input_bytes)}
    try:
        positions, faces, rate, timing = _load(input, mesh, threads)
        opts = dict(options)
        if os.path.splitext(input)[1].lower() in _VERTEX_ORDER_SUFFIXES:
            opts.setdefault("order", "vertices")
        if opts.get("frame_rate") is None:
            opts["frame_rate"] = rate
        if opts.get("timing") is None:
            opts["timing"] = timing
        ev = _native.evaluate(positions, faces, threads=threads, stream=True, **opts)
        data = ev["stream"]
        folder = os.path.dirname(output)
        if folder:
            os.makedirs(folder, exist_ok=True)
        with open(output, "wb") as f:
            f.write(data)
        frames, vertices = ev["frames"], ev["vertices"]
        raw = frames * vertices * 12
        row.update(
            vertices=vertices,
            frames=frames,
            raw_bytes=raw,
            dmc_bytes=len(data),
            ratio=raw / len(data),
            input_ratio=int(input_bytes) / len(data),
            bpvf=ev["bpvf"],
            max_error=ev["max_error"],
            error_bound=ev["error_bound"],
            step=ev["step"],
            status="ok",
        )
    except Exception as e:  # every failure is the row's, the other inputs go on
        msg = " ".join(str(e).split()) or type(e).__name__
        row.update(status="failed", error=msg if input in msg else f"{input}: {msg}")
    row["seconds"] = time.perf_counter() - start
    return row


def _human(n: int) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.{2 if unit == 'GiB' else 1}f} {unit}"
    return f"{n} B"


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02}:{s % 60:02}" if s >= 3600 else f"{s // 60}:{s % 60:02}"


def _threads_per_task(client: Any) -> int:
    """Encoder threads per task on a Dask cluster: the cores of a worker's machine over
    the Dask threads on it, the smallest over the machines (at least 1)."""
    workers = client.scheduler_info().get("workers", {})
    cores = client.run(os.cpu_count)
    per_host: dict = {}
    for addr, w in workers.items():
        host = w.get("host", addr)
        n, c = per_host.get(host, (0, 1))
        per_host[host] = (n + int(w.get("nthreads", 1)), max(c, int(cores.get(addr) or 1)))
    return max(1, min((c // max(n, 1) for n, c in per_host.values()), default=1))


def _result(future: Any, task: tuple) -> dict:
    """A task's row; a task that died with its worker (killed, out of memory) is a
    failed row too."""
    try:
        return future.result()
    except Exception as e:
        return {
            "input": task[0],
            "output": task[1],
            "input_bytes": task[2],
            "status": "failed",
            "error": f"{task[0]}: the task failed: {type(e).__name__}: {e}",
            "seconds": 0.0,
        }


def encode_tree(
    sources: Union[PathLike, Iterable[PathLike]],
    dst: PathLike,
    client: Any = None,
    *,
    mesh: Optional[str] = None,
    summary: Optional[PathLike] = None,
    threads: Optional[int] = None,
    jobs: Optional[int] = None,
    progress: Optional[Callable[[str], None]] = None,
    **options: Any,
) -> dict:
    """Compresses every input under ``sources`` into ``dst`` (mirrored paths, ``.dmc``).

    ``client``: a ``dask.distributed.Client`` (one task per input, on its workers), or
    None for this machine (``jobs`` inputs at once, default one per core, in threads:
    the codec releases the GIL). ``threads``: each encoder's threads (default: the
    cores over the tasks sharing them). ``options``: those of :func:`dynmesh.encode`,
    for every input; ``mesh`` likewise. ``progress`` gets a line per finished input
    (default: printed to stderr). Returns the summary (also written as JSON to
    ``summary``, default ``dst/dynmesh-batch.json``): ``files`` (a row per input, in
    the order they were found), ``totals``; a failed input is a row with its error.
    """
    dst = os.fspath(dst)
    plan = find_inputs(sources, exclude=dst if os.path.isdir(dst) else None)
    if not plan:
        raise _native.FormatError(f"no inputs under {sources} (docs/cli.md: what counts as an input)")
    os.makedirs(dst, exist_ok=True)
    say = progress if progress is not None else (lambda line: print(line, file=sys.stderr, flush=True))
    cores = os.cpu_count() or 1
    if client is None:
        jobs = max(1, min(jobs or cores, len(plan)))
        per_task = threads if threads else max(1, cores // jobs)
    else:
        jobs = sum(client.nthreads().values())
        per_task = threads if threads else _threads_per_task(client)
    # a worker's current folder may not be ours: it gets absolute paths
    where = os.path.abspath if client is not None else (lambda p: p)
    tasks = [(where(i), where(os.path.join(dst, o)), b) for i, o, b in plan]
    total = sum(b for _, _, b in plan) or 1
    rows: list = [None] * len(plan)
    start = time.perf_counter()
    done_bytes = 0

    def finished(k: int, row: dict) -> None:
        nonlocal done_bytes
        # the paths as given, not as the workers saw them
        row["input"], row["output"] = plan[k][0], os.path.join(dst, plan[k][1])
        if "error" in row:
            row["error"] = row["error"].replace(tasks[k][0], plan[k][0])
        rows[k] = row
        done = sum(r is not None for r in rows)
        done_bytes += plan[k][2]
        frac = done_bytes / total
        elapsed = time.perf_counter() - start
        left = elapsed * (1 - frac) / frac if frac > 0 else 0.0
        what = (
            f"{row['input']} -> {row['output']} {row['ratio']:.1f}x"
            if row["status"] == "ok"
            else f"FAILED {row['error']}"
        )
        w = len(str(len(plan)))
        say(f"[{done:>{w}}/{len(plan)}] {frac * 100:3.0f}% of {_human(total)}, {_clock(left)} left: {what}")

    # largest first, so that the last tasks to finish are small ones
    order = sorted(range(len(plan)), key=lambda k: -plan[k][2])
    kwargs = dict(options, mesh=mesh, threads=per_task)
    if client is None:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(encode_one, *tasks[k], **kwargs): k for k in order}
            for f in as_completed(futures):
                finished(futures[f], _result(f, tasks[futures[f]]))
    else:
        from distributed import as_completed as dask_completed

        submitted = {}
        for k in order:
            f = client.submit(encode_one, *tasks[k], pure=False, **kwargs)
            submitted[f.key] = (k, f)
        for f in dask_completed([f for _, f in submitted.values()]):
            k = submitted[f.key][0]
            finished(k, _result(f, tasks[k]))
    ok = [r for r in rows if r["status"] == "ok"]
    dmc = sum(r["dmc_bytes"] for r in ok)
    raw = sum(r["raw_bytes"] for r in ok)
    inp = sum(r["input_bytes"] for r in ok)
    result = {
        "jobs": jobs,
        "threads_per_job": per_task,
        "files": rows,
        "totals": {
            "inputs": len(rows),
            "ok": len(ok),
            "failed": len(rows) - len(ok),
            "input_bytes": inp,
            "raw_bytes": raw,
            "dmc_bytes": dmc,
            "ratio": raw / dmc if dmc else 0.0,
            "input_ratio": inp / dmc if dmc else 0.0,
            "seconds": time.perf_counter() - start,
        },
    }
    path = os.fspath(summary) if summary is not None else os.path.join(dst, "dynmesh-batch.json")
    with open(path, "w") as f:
        json.dump(result, f, indent=2, sort_keys=True)
        f.write("\n")
    return result


def format_table(summary: dict) -> str:
    """The summary as the command-line tool prints it: a row per input, then the totals."""
    rows, t = summary["files"], summary["totals"]
    width = min(max([5] + [len(r["input"]) for r in rows]), 60)
    head = ("frames", "vertices", "input", "raw", "dmc", "ratio", "bpvf", "max error", "bound", "seconds")
    widths = (7, 8, 10, 10, 10, 7, 7, 10, 10, 7)
    lines = [f"{'input':<{width}} " + " ".join(f"{h:>{w}}" for h, w in zip(head, widths)) + "  status"]
    for r in rows:
        name = r["input"] if len(r["input"]) <= width else "…" + r["input"][1 - width :]
        if r["status"] == "ok":
            cells = (
                f"{r['frames']:>7} {r['vertices']:>8} {_human(r['input_bytes']):>10} "
                f"{_human(r['raw_bytes']):>10} {_human(r['dmc_bytes']):>10} {r['ratio']:>6.1f}x "
                f"{r['bpvf']:>7.3f} {r['max_error']:>10.3e} {r['error_bound']:>10.3e}"
            )
            lines.append(f"{name:<{width}} {cells} {r['seconds']:>7.2f}  ok")
        else:
            lines.append(f"{name:<{width}} {'':>87} {r['seconds']:>7.2f}  failed: {r['error']}")
    lines.append(
        f"{'total':<{width}} {'':>7} {'':>8} {_human(t['input_bytes']):>10} {_human(t['raw_bytes']):>10} "
        f"{_human(t['dmc_bytes']):>10} {t['ratio']:>6.1f}x {'':>7} {'':>10} {'':>10} {t['seconds']:>7.2f}  "
        f"{t['ok']} ok, {t['failed']} failed"
    )
    return "\n".join(lines)
