#!/usr/bin/env bash
# Runs every check and test of the workspace; the README's test command and what CI runs.
# Dataset tests read ../shared/datasets (beside the repository): without it they say so and
# skip, except under CI=true, where a missing dataset is a failure. They run in the release
# pass (they are heavy); the debug pass keeps overflow checks on for everything else.
set -euo pipefail
cd "$(dirname "$0")/.."
# each stage is announced with the seconds since this script started
stage() { echo "== $* [${SECONDS}s]"; }
command -v cargo >/dev/null || { echo "cargo not found: install Rust (stable 1.95) with rustup" >&2; exit 1; }
stage "cargo fmt --check"
cargo fmt --all --check
stage "cargo clippy"
cargo clippy --workspace --all-targets --locked --features dynmesh/internals -- -D warnings
# the library as users build it: without the internals feature
cargo clippy -p dynmesh --locked -- -D warnings
stage "cargo test (debug)"
cargo test --workspace --locked --features dynmesh/internals
stage "cargo test (release, with the dataset tests)"
cargo test --workspace --release --locked --features dynmesh/internals
stage "WebAssembly decoder (wasm32-unknown-unknown, node --test js/test/)"
command -v node >/dev/null || { echo "node not found: install Node.js 20 or later" >&2; exit 1; }
rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm --locked
# three.js for the three.js tests (js/package-lock.json), when missing or older than the lock
[ js/node_modules/.package-lock.json -nt js/package-lock.json ] || (cd js && npm ci --silent --no-audit --no-fund)
node --test js/test/
stage "Chromium (scripts/setup-browser.sh, node --test tests/browser/)"
bash scripts/setup-browser.sh
node --test tests/browser/
stage "Python package (scripts/test-python.sh)"
bash scripts/test-python.sh
stage "Blender add-on (scripts/test-blender.sh: installs Debian's blender when missing)"
bash scripts/test-blender.sh
