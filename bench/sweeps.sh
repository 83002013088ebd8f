#!/usr/bin/env bash
# The paper's figures (docs/results/): `dynmesh sweep` on chicken, cow, dance and horse
# gallop, CSV + SVG (x = KG per-frame centroid) + SVG with the FAMC KG (the paper's scale,
# chicken only), then the PNGs with matplotlib from the benchmark's virtual environment
# (made by bench/peers.sh; skipped when it is absent). About 3 minutes on 2 cores.
# The paper's setup: its residual coding (v1), which rounds every residual to the
# nearest index (no rate-distortion optimisation), as when the figures were made.
set -euo pipefail
cd "$(dirname "$0")/.."
D=${DATASETS:-../shared/datasets}
cargo build --release -p dynmesh-cli --locked
B=target/release/dynmesh
R=docs/results
$B sweep "$D/chicken_crossing" --name chicken_crossing --bits 6..16 --residual-coding v1 --auto-set angle,mvavg \
  --csv $R/chicken_crossing.csv --plot $R/chicken_crossing.svg > $R/chicken_crossing.txt
$B sweep "$D/chicken_crossing" --name chicken_crossing --bits 6..16 --residual-coding v1 --auto-set angle,mvavg \
  --no-noise --kg kg_temporal \
  --plot $R/chicken_crossing-kg_temporal.svg > /dev/null
for pair in cow_elastic_cowheavy:cow_elastic_cowheavy dance_briceno:dance_briceno \
  horse_gallop_sumner:horse_gallop_sumner/original; do
  n=${pair%%:*}
  $B sweep "$D/${pair#*:}" --name "$n" --bits 6..16 --residual-coding v1 --auto-set angle,mvavg --csv $R/$n.csv --plot $R/$n.svg > $R/$n.txt
done
if [ -x .venv-bench/bin/python ]; then
  for n in chicken_crossing cow_elastic_cowheavy dance_briceno horse_gallop_sumner; do
    .venv-bench/bin/python bench/plot.py $R/$n.csv
  done
  .venv-bench/bin/python bench/plot.py $R/chicken_crossing.csv --kg kg_temporal
else
  echo "no .venv-bench: run bash bench/peers.sh once for the PNGs" >&2
fi
