#!/usr/bin/env bash
# The peer benchmark in one command: makes .venv-bench/ (git-ignored), installs
# bench/requirements.txt from PyPI, builds dynmesh in release, runs bench/peers.py
# (arguments are passed on) and renders the PNG plots of docs/results/.
# Not part of the test suite. About 15 to 30 minutes on 2 shared cores (12.4 and 27.9
# measured, the second under heavy load); `--sequences a,b` and `--runs 1` make it
# shorter, `--render-only` rewrites the report from docs/results/peers.json.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv-bench/bin/python ]; then
  "$PY" -m venv .venv-bench
fi
.venv-bench/bin/pip install --quiet -r bench/requirements.txt
cargo build --release -p dynmesh-cli --locked
.venv-bench/bin/python bench/peers.py "$@"
.venv-bench/bin/python bench/plot.py --peers docs/results/peers.json
