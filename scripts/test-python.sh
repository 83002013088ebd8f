#!/usr/bin/env bash
# The Python stage of scripts/test.sh: lints the bindings crate (crates/dynmesh-py, outside
# the Cargo workspace), builds the `dynmesh` Python package into a virtual environment at
# .venv (created when missing; from PyPI: maturin, pytest, numpy, matplotlib, usd-core
# (Pixar's USD, for the USD pipeline) and alembic3d (PyAlembic, used by the tests only, to
# write small Alembic files for the reader to check)), and runs its pytest suite, including
# the dataset tests on ../shared/datasets (skipped when absent, a failure under CI=true).
# pytest's exit code is the script's.
set -euo pipefail
cd "$(dirname "$0")/.."
# each stage is announced with the seconds since this script started
stage() { echo "== $* [${SECONDS}s]"; }
ROOT="$PWD"
PY="${PYTHON:-python3}"
command -v "$PY" >/dev/null || { echo "$PY not found: install Python 3 (3.9 or newer, with venv)" >&2; exit 1; }
command -v cargo >/dev/null || { echo "cargo not found: install Rust (stable 1.95) with rustup" >&2; exit 1; }

VENV="$ROOT/.venv"
if [ ! -x "$VENV/bin/python" ]; then
    stage "creating $VENV"
    "$PY" -m venv "$VENV"
fi
stage "pip install maturin pytest numpy matplotlib usd-core alembic3d"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "maturin>=1.9,<2" "pytest>=7" "numpy>=1.21" "matplotlib>=3.5" "usd-core==26.11" "alembic3d==1.8.12.1"

# build everything against the venv's interpreter (PyO3's build script reads this)
export PYO3_PYTHON="$VENV/bin/python"
MANIFEST=crates/dynmesh-py/Cargo.toml
stage "cargo fmt --check (dynmesh-py)"
cargo fmt --manifest-path "$MANIFEST" --check
stage "cargo clippy (dynmesh-py)"
cargo clippy --manifest-path "$MANIFEST" --all-targets --locked -- -D warnings
stage "maturin develop --release (into .venv)"
(
    cd crates/dynmesh-py
    VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" "$VENV/bin/maturin" develop --release --locked --quiet
)
stage "pytest (dynmesh-py)"
# exit code 5 (no tests collected) fails the stage like any other failure
cd crates/dynmesh-py
exec "$VENV/bin/python" -m pytest tests -ra
