#!/usr/bin/env bash
# Beyond the paper: the paper profile (angle + mvavg per frame, order-0 residual coding)
# against dynmesh's encoders, per sequence, without key frames (as the paper codes a
# sequence); JSON rows into docs/results/beyond/:
#   NAME.paper.json    the paper's auto, v1 residuals, frame 0 by the gate's parallelogram
#   NAME.default.json  the default encoder (auto over mvavg, mvavg2, mvrot-fast, frame 0 by
#                      multi-parallelogram, rANS residuals with temporal and neighbour shifts,
#                      rate-distortion optimised, long-term references)
#   NAME.norot.json    the default without mvrot-fast (auto over mvavg, mvavg2): what the
#                      default would give up for decoding speed
#   NAME.fastest.json  mvavg alone, no RDO, previous frame only: the configuration with the
#                      cheapest predictor and search
# (NAME.blend.json and NAME.new.json are pre-1.0 runs of codings that format 1.0 dropped.)
# Usage: bash bench/beyond.sh [BITS]; then python3 bench/beyond_table.py [DIR] [SUFFIX]
set -euo pipefail
cd "$(dirname "$0")/.."
BITS=${1:-8..19}
D=../shared/datasets
OUT=${OUT:-docs/results/beyond}
mkdir -p "$OUT"
cargo build --release -p dynmesh-cli >/dev/null 2>&1
for s in chicken_crossing cow_elastic_cowheavy dance_briceno horse_gallop_sumner/original \
    houdini_vellum_ssdr gall_dance/original gall_dog/original gall_handstand/original \
    dembones_bone_alembic lowpoly_cat_run/original/animation walking_cat_depraz/original/OBJ; do
    name=${s%%/*}
    sweep() { target/release/dynmesh sweep "$D/$s" --bits "$BITS" --no-noise --json --name "$name" --keyframe-interval none "$@" 2>/dev/null; }
    sweep --predictors auto --auto-set angle,mvavg --residual-coding v1 --spatial parallelogram >"$OUT/$name.paper.json"
    sweep --predictors auto >"$OUT/$name.default.json"
    sweep --predictors auto --auto-set mvavg,mvavg2 >"$OUT/$name.norot.json"
    sweep --predictors mvavg --no-rdo --reference-window 1 >"$OUT/$name.fastest.json"
    echo "$name done"
done
