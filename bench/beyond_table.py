"""Ratio of an encoder's geometry bpvf to the paper's auto at equal KG (kg, per-frame
centroid), interpolated linearly in (log KG, bpvf) between measured bits, like peers.md.
Usage: python3 bench/beyond_table.py [DIR] [SUFFIX]; SUFFIX picks NAME.SUFFIX.json
(default, norot or fastest; blend and new are pre-1.0 runs; see bench/beyond.sh)."""
import json, math, sys, glob, os
D = sys.argv[1] if len(sys.argv) > 1 else "docs/results/beyond"
SUFFIX = sys.argv[2] if len(sys.argv) > 2 else "default"
TARGETS = [0.1, 0.03, 0.01]

def curve(rows, pred):
    pts = sorted((r["kg"], r["bpvf_geometry"]) for r in rows if r["predictor"] == pred)
    return pts

def at(pts, kg):
    for (k0, b0), (k1, b1) in zip(pts, pts[1:]):
        if k0 <= kg <= k1:
            t = (math.log(kg) - math.log(k0)) / (math.log(k1) - math.log(k0))
            return b0 + t * (b1 - b0)
    return None

print("| sequence | " + " | ".join(f"KG {t}: paper / new / ratio" for t in TARGETS) + " |")
print("|---|" + "---|" * len(TARGETS))
for p in sorted(glob.glob(os.path.join(D, "*.paper.json"))):
    name = os.path.basename(p)[: -len(".paper.json")]
    paper = json.load(open(p))
    new = json.load(open(p.replace(".paper.", "." + SUFFIX + ".")))
    pp = curve(paper, "auto")
    preds = sorted({r["predictor"] for r in new})
    np_ = curve(new, preds[0])
    cells = []
    for t in TARGETS:
        a, b = at(pp, t), at(np_, t)
        if a is None or b is None:
            cells.append("n/a")
        else:
            cells.append(f"{a:.2f} / {b:.2f} / **{b / a:.3f}**")
    print(f"| {name} | " + " | ".join(cells) + " |")
