#!/usr/bin/env bash
# Beyond the paper (issue 8): the paper's auto (angle + mvavg per frame, v1 residual
# coding) against the new encoder, per sequence; JSON rows into docs/results/beyond/.
# Usage: bash bench/beyond.sh [BITS] [NEW_PREDICTORS]
set -euo pipefail
cd "$(dirname "$0")/.."
BITS=${1:-8..19}
NEW=${2:-blend}
D=../shared/datasets
OUT=docs/results/beyond
mkdir -p "$OUT"
cargo build --release -p dynmesh-cli >/dev/null 2>&1
for s in chicken_crossing cow_elastic_cowheavy dance_briceno horse_gallop_sumner/original \
    houdini_vellum_ssdr gall_dance/original gall_dog/original gall_handstand/original \
    dembones_bone_alembic lowpoly_cat_run/original/animation walking_cat_depraz/original/OBJ; do
    name=${s%%/*}
    target/release/dynmesh sweep "$D/$s" --bits "$BITS" --predictors auto --auto-set angle,mvavg \
        --residual-coding v1 --no-noise --json --name "$name" >"$OUT/$name.paper.json" 2>/dev/null
    target/release/dynmesh sweep "$D/$s" --bits "$BITS" --predictors "$NEW" --auto-set blend,mvavg \
        --residual-coding context --no-noise --json --name "$name" >"$OUT/$name.new.json" 2>/dev/null
    echo "$name done"
done
