"""The key-frame cost table of docs/results/keyframes.md from bench/keyframes.sh's JSON."""
import json
import pathlib
import sys

root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "docs/results/keyframes")
intervals = ["none", "1s", "2s", "5s", "10s"]
print("| sequence | V | F | bytes without key frames | 1 s | 2 s | 5 s | 10 s |")
print("|---|---|---|---|---|---|---|---|")
ratios = {k: [] for k in intervals}
for path in sorted(root.glob("*.jsonl")):
    rows = {r["interval"]: r for r in map(json.loads, path.read_text().splitlines())}
    base = rows["none"]["bytes"]
    cells = []
    for k in intervals[1:]:
        r = rows[k]["bytes"] / base
        ratios[k].append(r)
        cells.append(f"{r:.3f}")
    print(f"| {path.stem} | {rows['none']['vertices']} | {rows['none']['frames']} | {base:,} | " + " | ".join(cells) + " |")
med = lambda xs: sorted(xs)[len(xs) // 2]
print("| median | | | | " + " | ".join(f"{med(ratios[k]):.3f}" for k in intervals[1:]) + " |")
