"""``python -m dynmesh``: USD and Alembic caches (and every input of ``dynmesh.read``) to .dmc and back.

    python -m dynmesh encode cache.usdc -o cache.dmc [--mesh /World/Body] [--bits 12]
    python -m dynmesh encode cache.abc -o cache.dmc
    python -m dynmesh decode cache.dmc -o back.usdc [--prim /Mesh] [--up-axis Z]
    python -m dynmesh meshes cache.usdc
    python -m dynmesh batch caches/ -o compressed/ [--scheduler tcp://HOST:8786] [--bits 12]

Exit status 0 on success, 1 when a file cannot be read or written (the message names it;
for ``batch``, when any input failed), 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Optional, Sequence

from . import _native
from .pipelines import decode_file, encode_file


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m dynmesh",
        description="USD and Alembic caches to dynmesh streams (.dmc) and back.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("encode", help="compress a USD, Alembic or other input to .dmc")
    e.add_argument("input")
    e.add_argument("-o", "--output", required=True)
    e.add_argument(
        "--mesh",
        help="the mesh: a USD prim path or an Alembic object (default: the first animated one)",
    )
    _codec_arguments(e, order_default="full")
    d = sub.add_parser(
        "decode",
        help="decompress .dmc to USD (.usd/.usda/.usdc/.usdz) or any output of dynmesh.write",
    )
    d.add_argument("input")
    d.add_argument("-o", "--output", required=True)
    d.add_argument(
        "--prim", default="/Mesh", help="the mesh's prim path in a USD output (default /Mesh)"
    )
    d.add_argument(
        "--up-axis",
        choices=["Y", "Z"],
        default="Y",
        help="a USD output's up axis (default Y; Z for Blender's scenes)",
    )
    m = sub.add_parser(
        "meshes", help="list the meshes of a USD or Alembic file and their sample counts"
    )
    m.add_argument("input")
    b = sub.add_parser(
        "batch",
        help="compress every input under folders (as `dynmesh encode SRC -o OUTDIR/`), "
        "USD and Alembic included, here or on a Dask cluster",
    )
    b.add_argument("sources", nargs="+", help="files and folder trees")
    b.add_argument("-o", "--output", required=True, help="the output folder (mirrored paths)")
    b.add_argument("--mesh", help="the mesh of every input (as for encode)")
    where = b.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler", help="a Dask scheduler's address (tcp://HOST:8786): one task per input"
    )
    where.add_argument(
        "--local-workers",
        type=int,
        help="start a Dask cluster of N worker processes on this machine",
    )
    b.add_argument("--jobs", type=int, help="without Dask: inputs at once (default: one per core)")
    b.add_argument("--threads", type=int, help="each encoder's threads (default: cores / tasks)")
    b.add_argument("--summary", help="the JSON summary (default OUTPUT/dynmesh-batch.json)")
    _codec_arguments(b, order_default=None)
    return p


def _codec_arguments(p: argparse.ArgumentParser, order_default: Optional[str]) -> None:
    q = p.add_mutually_exclusive_group()
    q.add_argument("--bits", type=int, help="step = bounding-box diagonal / 2^BITS (default 12)")
    q.add_argument("--step", type=float, help="the quantisation step")
    q.add_argument("--lossless", action="store_true", help="raw float32")
    p.add_argument("--profile", choices=["default", "paper"], default="default")
    p.add_argument("--keyframe-interval", help="'none', N frames or Ns seconds (default 5s)")
    p.add_argument(
        "--order",
        choices=["full", "vertices", "none"],
        default=order_default,
        help="default: "
        + (order_default or "vertices for point caches and glTF, full for the others"),
    )
    p.add_argument("--frame-rate", type=float, help="frames per second (default: the source's)")


def _codec_options(args: argparse.Namespace) -> dict:
    options = {"profile": args.profile}
    for key in ("bits", "step", "keyframe_interval", "frame_rate", "order"):
        if getattr(args, key) is not None:
            options[key] = getattr(args, key)
    if args.lossless:
        options["lossless"] = True
    return options


def _batch(args: argparse.Namespace) -> int:
    from .batch import encode_tree, format_table

    options = _codec_options(args)
    kw = dict(mesh=args.mesh, summary=args.summary, threads=args.threads, jobs=args.jobs)
    if args.scheduler or args.local_workers:
        from distributed import Client, LocalCluster

        if args.scheduler:
            client = Client(args.scheduler)
        else:
            cluster = LocalCluster(
                n_workers=args.local_workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
            )
            client = Client(cluster)
        with client:
            summary = encode_tree(args.sources, args.output, client=client, **kw, **options)
    else:
        summary = encode_tree(args.sources, args.output, **kw, **options)
    print(format_table(summary))
    failed = summary["totals"]["failed"]
    if failed:
        print(
            f"error: {failed} of {summary['totals']['inputs']} inputs failed (their errors are in the table)",
            file=sys.stderr,
        )
        return 1
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "batch":
            return _batch(args)
        if args.command == "encode":
            options = _codec_options(args)
            anim, data = encode_file(args.input, args.output, args.mesh, **options)
            f, v = anim.positions.shape[:2]
            rate = f", {anim.frame_rate:g} fps" if anim.frame_rate else ""
            ratio = (
                f" ({os.path.getsize(args.input) / len(data):.1f}x smaller)"
                if os.path.isfile(args.input)
                else ""
            )
            print(
                f"{anim.source}: {f} frames of {v} vertices{rate} -> {args.output}: {len(data)} bytes{ratio}"
            )
        elif args.command == "decode":
            anim = decode_file(args.input, args.output, args.prim, args.up_axis)
            f, v = anim.positions.shape[:2]
            print(f"{args.input}: {f} frames of {v} vertices -> {args.output}")
        else:
            suffix = os.path.splitext(args.input)[1].lower()
            if suffix == ".abc":
                from .alembic import list_meshes
            else:
                from .usd import list_meshes
            for name, samples in list_meshes(args.input):
                print(f"{name}\t{samples} samples")
    except (_native.DynmeshError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except ValueError as e:
        where = f"{args.input}: " if hasattr(args, "input") else ""
        print(f"error: {where}{e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
