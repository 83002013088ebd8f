#!/usr/bin/env bash
# Beyond the paper (issue 8): the paper's auto (angle + mvavg per frame, v1 residual
# coding) against dynmesh's encoders, per sequence; JSON rows into docs/results/beyond/:
#   NAME.paper.json    the paper's auto, v1 residuals, frame 0 by the gate's parallelogram
#   NAME.default.json  the default encoder (auto over mvavg, mvavg2, mvrot-fast, frame 0 by
#                      multi-parallelogram, rANS residuals with temporal and neighbour shifts,
#                      rate-distortion optimised, long-term references)
#   NAME.blend.json    blend, rANS residuals, rate-distortion optimised
#   NAME.new.json      blend, context residuals, rounding to the nearest index (idea 2)
#   NAME.norot.json    the default without mvrot-fast (auto over mvavg, mvavg2): what the
#                      default would give up for decoding speed (session 15)
#   NAME.fastest.json  mvavg alone, rans residuals, no RDO, previous frame only: the
#                      configuration with the cheapest entropy stage and predictor
# Usage: bash bench/beyond.sh [BITS]; then python3 bench/beyond_table.py [SUFFIX]
set -euo pipefail
cd "$(dirname "$0")/.."
BITS=${1:-8..19}
D=../shared/datasets
OUT=docs/results/beyond
mkdir -p "$OUT"
cargo build --release -p dynmesh-cli >/dev/null 2>&1
for s in chicken_crossing cow_elastic_cowheavy dance_briceno horse_gallop_sumner/original \
    houdini_vellum_ssdr gall_dance/original gall_dog/original gall_handstand/original \
    dembones_bone_alembic lowpoly_cat_run/original/animation walking_cat_depraz/original/OBJ; do
    name=${s%%/*}
    sweep() { target/release/dynmesh sweep "$D/$s" --bits "$BITS" --no-noise --json --name "$name" "$@" 2>/dev/null; }
    sweep --predictors auto --auto-set angle,mvavg --residual-coding v1 --spatial parallelogram >"$OUT/$name.paper.json"
    sweep --predictors auto >"$OUT/$name.default.json"
    sweep --predictors blend >"$OUT/$name.blend.json"
    sweep --predictors blend --residual-coding context --no-rdo >"$OUT/$name.new.json"
    sweep --predictors auto --auto-set mvavg,mvavg2 >"$OUT/$name.norot.json"
    sweep --predictors mvavg --residual-coding rans --no-rdo --reference-window 1 \
        >"$OUT/$name.fastest.json"
    echo "$name done"
done
