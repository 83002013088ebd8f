"""``python -m dynmesh``: USD and Alembic caches (and every input of ``dynmesh.read``) to .dmc and back.

    python -m dynmesh encode cache.usdc -o cache.dmc [--mesh /World/Body] [--bits 12]
    python -m dynmesh encode cache.abc -o cache.dmc
    python -m dynmesh decode cache.dmc -o back.usdc [--prim /Mesh] [--up-axis Z]
    python -m dynmesh meshes cache.usdc

Exit status 0 on success, 1 when a file cannot be read or written (the message names it),
2 for bad arguments.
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
    q = e.add_mutually_exclusive_group()
    q.add_argument("--bits", type=int, help="step = bounding-box diagonal / 2^BITS (default 12)")
    q.add_argument("--step", type=float, help="the quantisation step")
    q.add_argument("--lossless", action="store_true", help="raw float32")
    e.add_argument("--profile", choices=["default", "paper"], default="default")
    e.add_argument("--keyframe-interval", help="'none', N frames or Ns seconds (default 5s)")
    e.add_argument("--order", choices=["full", "vertices", "none"], default="full")
    e.add_argument("--frame-rate", type=float, help="frames per second (default: the source's)")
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
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "encode":
            options = {"profile": args.profile, "order": args.order}
            for key in ("bits", "step", "keyframe_interval", "frame_rate"):
                if getattr(args, key) is not None:
                    options[key] = getattr(args, key)
            if args.lossless:
                options["lossless"] = True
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
        print(f"error: {args.input}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
