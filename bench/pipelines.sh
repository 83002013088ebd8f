#!/usr/bin/env bash
# Sizes of the caches of docs/results/pipelines.md: the shared Alembic cache (Dem Bones)
# and USD caches made from the chicken (usd-core, .usdc and .usda), each as the source
# file, the source compressed by zstd -19 and by xz -9, and as .dmc at 12 bits through
# `python -m dynmesh encode`. Needs .venv from scripts/test-python.sh, zstd and xz.
# Usage: bash bench/pipelines.sh  (prints the Markdown table)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
D=../shared/datasets
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cp "$D/dembones_bone_alembic/original/Bone_Anim.abc" "$T/bone.abc"
"$PY" - "$T" <<'EOF'
import sys, dynmesh
from dynmesh.usd import write_usd
p, f = dynmesh.read("../shared/datasets/chicken_crossing")
for s in ("usdc", "usda"):
    write_usd(f"{sys.argv[1]}/chicken.{s}", p, f, frame_rate=24.0, start=1.0)
EOF
echo "| cache | frames x vertices | source | zstd -19 | xz -9 | .dmc, 12 bits | source / .dmc |"
echo "|---|---|---:|---:|---:|---:|---:|"
for f in bone.abc chicken.usdc chicken.usda; do
    src="$T/$f"
    out=$("$PY" -m dynmesh encode "$src" -o "$T/$f.dmc" --bits 12)
    shape=$(echo "$out" | sed -n 's/.*: \([0-9]*\) frames of \([0-9]*\) vertices.*/\1 x \2/p')
    s=$(stat -c %s "$src")
    z=$(zstd -19 -q -c "$src" | wc -c)
    x=$(xz -9 -c "$src" | wc -c)
    d=$(stat -c %s "$T/$f.dmc")
    printf '| %s | %s | %d | %d | %d | %d | %.0f |\n' "$f" "$shape" "$s" "$z" "$x" "$d" "$(echo "$s / $d" | bc -l)"
done
