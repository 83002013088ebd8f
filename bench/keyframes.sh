#!/usr/bin/env bash
# What key frames cost: every shared sequence encoded with the default at 12 bits with a
# key frame every 1, 2, 5 and 10 seconds (at the clip's frame rate, 30 fps where it has
# none) and without key frames; one JSON line per encode into docs/results/keyframes/.
# Usage: bash bench/keyframes.sh [BITS]; then python3 bench/keyframes_table.py
set -euo pipefail
cd "$(dirname "$0")/.."
BITS=${1:-12}
D=../shared/datasets
OUT=docs/results/keyframes
mkdir -p "$OUT"
cargo build --release -p dynmesh-cli >/dev/null 2>&1
for s in chicken_crossing cow_elastic_cowheavy dance_briceno horse_gallop_sumner/original \
    houdini_vellum_ssdr gall_dance/original gall_dog/original gall_handstand/original \
    dembones_bone_alembic lowpoly_cat_run/original/animation walking_cat_depraz/original/OBJ; do
    name=${s%%/*}
    : >"$OUT/$name.jsonl"
    for k in none 1s 2s 5s 10s; do
        target/release/dynmesh eval "$D/$s" --bits "$BITS" --keyframe-interval "$k" --order full --json 2>/dev/null |
            python3 -c "import json,sys; d=json.load(sys.stdin); d['interval']='$k'; d['name']='$name'; print(json.dumps(d))" >>"$OUT/$name.jsonl"
    done
    echo "$name done"
done
