#!/usr/bin/env bash
# Sizes of the compressed glTF (DYNMESH_vertex_animation) against the source and the
# morph-target glTF of the same clip, for the Fox in assets/ and every clip of every
# shared glTF data set: `dynmesh encode IN --clip C -o c.glb --bits BITS`, then
# `dynmesh decode c.glb -o m.glb` (the morph-target glTF of the decoded frames, the
# same precision). Prints a Markdown table (docs/results/gltf.md holds its output).
# Usage: bash bench/gltf_sizes.sh [BITS]   (default 12)
set -euo pipefail
cd "$(dirname "$0")/.."
BITS=${1:-12}
D=../shared/datasets
cargo build --release -p dynmesh-cli >/dev/null 2>&1
BIN=target/release/dynmesh
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
size() { stat -c %s "$1"; }
echo "| file | clip | frames | vertices (split / welded) | source | morph-target .glb | compressed .glb | of it, streams | compressed / morph | compressed / source |"
echo "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"
FILES="assets/fox/Fox.glb"
for f in gltf_fox/original/Fox.glb gltf_cesiumman/original/CesiumMan.glb \
    gltf_morphstresstest/original/MorphStressTest.gltf gltf_simpleskin/original/SimpleSkin.gltf \
    gltf_riggedsimple/original/RiggedSimple.glb gltf_horse_rome_blender/original/Horse.glb \
    gltf_flamingo_rome/original/Flamingo.glb gltf_parrot_rome/original/Parrot.glb \
    gltf_stork_rome/original/Stork.glb gltf_brainstem/original/BrainStem.glb \
    gltf_wolf_unknown/original/wolf.glb gltf_robot_expressive/original/RobotExpressive.glb; do
    if [ -f "$D/$f" ]; then FILES="$FILES $D/$f"; else echo "note: $D/$f is absent" >&2; fi
done
for f in $FILES; do
    # a .gltf source's size includes the buffers and images beside it
    src=$(size "$f")
    "$BIN" info "$f" --json >"$TMP/s.json"
    clips=$(python3 -c "import json,sys; print(len(json.load(open(sys.argv[1]))['gltf']['clips']))" "$TMP/s.json")
    for ((c = 0; c < clips; c++)); do
        "$BIN" encode "$f" --clip "$c" --bits "$BITS" -o "$TMP/c.glb" 2>/dev/null
        "$BIN" decode "$TMP/c.glb" -o "$TMP/m.glb" 2>/dev/null
        "$BIN" info "$TMP/c.glb" --json >"$TMP/c.json"
        python3 - "$f" "$src" "$(size "$TMP/m.glb")" "$(size "$TMP/c.glb")" "$TMP/c.json" "$TMP/s.json" "$c" <<'EOF'
import json, sys
f, src, morph, comp = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
c, s = json.load(open(sys.argv[5])), json.load(open(sys.argv[6]))
name = f.split("/")[-1] if f.startswith("assets") else f.split("/")[-3] + "/" + f.split("/")[-1]
streams = sum(t["bytes"] for t in c["gltf"]["streams"])
print(f"| {name} | {s['gltf']['clips'][int(sys.argv[7])]['name'] or sys.argv[7]} | {c['frames']} | {c['baked']['unwelded_vertices']} / {c['vertices']} "
      f"| {src:,} | {morph:,} | {comp:,} | {streams:,} | {comp / morph:.3f} | {comp / src:.3f} |")
EOF
    done
done
