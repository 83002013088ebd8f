"""The order table of docs/results/order.md from bench/order.sh's JSON."""
import json
import pathlib
import sys

root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "docs/results/order")
print("| sequence | triangles | F | connectivity bits/triangle: full / vertices / none | total bpvf: full / vertices / none | vertices ÷ full (total) |")
print("|---|---|---|---|---|---|")
for path in sorted(root.glob("*.jsonl")):
    rows = {r["order"]: r for r in map(json.loads, path.read_text().splitlines())}
    t = rows["full"]["triangles"]
    conn = " / ".join(f"{rows[o]['bytes_connectivity'] * 8 / t:.2f}" for o in ["full", "vertices", "none"])
    bpvf = " / ".join(f"{rows[o]['bpvf']:.3f}" for o in ["full", "vertices", "none"])
    ratio = rows["vertices"]["bytes"] / rows["full"]["bytes"]
    print(f"| {path.stem} | {t} | {rows['full']['frames']} | {conn} | {bpvf} | {ratio:.3f} |")
