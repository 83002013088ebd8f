#!/usr/bin/env bash
# What restoring the input's order costs: every shared sequence with the default at 12
# bits and --order full, vertices and none; one JSON line per encode into
# docs/results/order/. Usage: bash bench/order.sh; then python3 bench/order_table.py
set -euo pipefail
cd "$(dirname "$0")/.."
D=../shared/datasets
OUT=docs/results/order
mkdir -p "$OUT"
cargo build --release -p dynmesh-cli >/dev/null 2>&1
for s in chicken_crossing cow_elastic_cowheavy dance_briceno horse_gallop_sumner/original \
    houdini_vellum_ssdr gall_dance/original gall_dog/original gall_handstand/original \
    dembones_bone_alembic lowpoly_cat_run/original/animation walking_cat_depraz/original/OBJ; do
    name=${s%%/*}
    : >"$OUT/$name.jsonl"
    for o in full vertices none; do
        target/release/dynmesh eval "$D/$s" --bits 12 --order "$o" --json 2>/dev/null |
            python3 -c "import json,sys; d=json.load(sys.stdin); d['order']='$o'; d['name']='$name'; print(json.dumps(d))" >>"$OUT/$name.jsonl"
    done
    echo "$name done"
done
