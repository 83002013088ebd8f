#!/usr/bin/env bash
# Builds the player page as one self-contained HTML file, web/dist/dynmesh-player.html:
# the WebAssembly decoder, the worker, the page and three.js inlined, no network needed.
# `dynmesh demo` embeds that file (commit it after running this); the test
# crates/dynmesh-cli/tests/web_page.rs says when it is older than its sources (web/SOURCES).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v node >/dev/null || { echo "node not found: install Node.js 20 or later" >&2; exit 1; }
rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
cargo build -q -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm --locked
[ -x js/node_modules/.bin/esbuild ] && [ -d js/node_modules/three ] || (cd js && npm ci --no-audit --no-fund --loglevel=error)
node scripts/build-web.mjs
