#!/usr/bin/env python3
"""PNG versions of the plots: the sweep CSVs of `dynmesh sweep` (the same curves as its
SVG) and, when docs/results/peers.json exists, the peer rate-distortion curves.

    .venv-bench/bin/python bench/plot.py docs/results/chicken_crossing.csv [...] [--kg kg|kg_temporal] [--rate geometry|total]

Each CSV gives FILE.png beside it (suffix `-kg_temporal` / `-total` when not the default).
The sweep's SVG is drawn by hand in Rust; PNG needs a rasteriser, and matplotlib (in the
benchmark's virtual environment) keeps the Rust tool free of heavy dependencies.
"""

import argparse
import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MARKERS = ["o", "s", "^", "D", "o", "x", "v", "P"]


def sweep_png(path, kg, rate):
    rows = list(csv.DictReader(open(path)))
    if not rows:
        return None
    name = rows[0]["sequence"]
    fig, ax = plt.subplots(figsize=(8.6, 5.6), dpi=110)
    names = []
    for r in rows:
        if r["predictor"] not in names:
            names.append(r["predictor"])
    ykey = "bpvf_geometry" if rate == "geometry" else "bpvf"
    for i, n in enumerate(names):
        pts = sorted((int(r["bits"]), float(r[kg]), float(r[ykey])) for r in rows if r["predictor"] == n)
        ax.plot(
            [p[1] for p in pts],
            [p[2] for p in pts],
            marker=MARKERS[i % len(MARKERS)],
            mfc="white" if i == 4 else None,
            label="auto (per frame)" if n == "auto" else n,
        )
    ax.set_xscale("log")
    ax.grid(True, which="both", color="#e4e4e4")
    ax.set_xlabel(
        "KG error (per-frame centroid), %" if kg == "kg" else "KG error (per-vertex temporal mean, as FAMC), %"
    )
    ax.set_ylabel(
        "geometry bpvf (bits per vertex per frame, connectivity excluded)"
        if rate == "geometry"
        else "total bpvf (bits per vertex per frame)"
    )
    bits = sorted({int(r["bits"]) for r in rows})
    ax.set_title(f"Rate–distortion, {name} (--bits {bits[0]}..{bits[-1]}, step = diagonal / 2^bits)")
    ax.set_ylim(bottom=0)
    ax.legend()
    fig.tight_layout()
    suffix = ("" if kg == "kg" else "-kg_temporal") + ("" if rate == "geometry" else "-total")
    out = Path(path).with_name(Path(path).stem + suffix + ".png")
    fig.savefig(out)
    plt.close(fig)
    return out


def peers_png(path):
    data = json.load(open(path))
    n = len(data)
    cols = 4
    rows_n = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 3.6 * rows_n), dpi=100, squeeze=False)
    for ax, res in zip(axes.ravel(), data):
        codecs = []
        for r in res["rows"]:
            if r["codec"] not in codecs:
                codecs.append(r["codec"])
        for i, c in enumerate(codecs):
            pts = sorted((r["bits"], r["kg"], r["bpvf_geometry"]) for r in res["rows"] if r["codec"] == c)
            ax.plot([p[1] for p in pts], [p[2] for p in pts], marker=MARKERS[i], ms=4, label=c)
        ax.set_xscale("log")
        ax.set_xlim(0.003, 1.0)
        ax.set_ylim(bottom=0)
        ax.grid(True, which="both", color="#e4e4e4")
        ax.set_title(f"{res['name']} ({res['vertices']} v, {res['frames']} f)", fontsize=10)
        ax.set_xlabel("KG (per-frame centroid), %", fontsize=8)
        ax.set_ylabel("geometry bpvf", fontsize=8)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    out = Path(path).with_suffix(".png")
    fig.savefig(out)
    plt.close(fig)
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("csv", nargs="*")
    p.add_argument("--kg", default="kg", choices=["kg", "kg_temporal"])
    p.add_argument("--rate", default="geometry", choices=["geometry", "total"])
    p.add_argument("--peers", help="peers.json to plot")
    a = p.parse_args()
    for c in a.csv:
        print("wrote", sweep_png(c, a.kg, a.rate))
    if a.peers and Path(a.peers).exists():
        print("wrote", peers_png(a.peers))


if __name__ == "__main__":
    main()
