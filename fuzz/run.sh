#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 30) each, seeding the corpora from the
# golden streams and small fixtures, with a fixed libFuzzer seed (FUZZ_SEED, default 1) so
# that CI runs are repeatable. Needs the nightly toolchain and cargo-fuzz (installed
# from crates.io when missing). Usage: fuzz/run.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
# each stage is announced with the seconds since this script started
stage() { echo "== $* [${SECONDS}s]"; }
seconds=${1:-30}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(decode decode_split seek roundtrip read_obj read_off read_ply read_pc2 read_mdd read_gltf)
fi
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked --version 0.13.2
corpus=fuzz/corpus
mkdir -p "$corpus"
seed() { # seed DIR FILES...
  local dir=$corpus/$1; shift
  mkdir -p "$dir"
  for f in "$@"; do [ -f "$f" ] && cp -n "$f" "$dir/" || true; done
}
# every version folder's golden streams (1.0, 1.1, ...)
seed decode testdata/golden/*/*.dmc
seed decode_split testdata/golden/*/*.dmc
seed seek testdata/golden/*/*.dmc
seed read_obj testdata/fixtures/*.obj
seed read_off testdata/fixtures/*.off
seed read_ply testdata/fixtures/*.ply
seed read_pc2 testdata/fixtures/*.pc2
seed read_mdd testdata/fixtures/*.mdd
seed read_gltf testdata/gltf/*.gltf assets/fox/Fox.glb
stage "cargo fuzz build"
cargo +nightly fuzz build
for t in "${targets[@]}"; do
  mkdir -p "$corpus/$t"
  stage "fuzz $t for ${seconds}s"
  cargo +nightly fuzz run "$t" "$corpus/$t" -- -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 2>&1 \
    | grep -E "^(#[0-9]+.*DONE|Done [0-9]+ runs|==[0-9]+== ERROR|SUMMARY|artifact_prefix|Test unit written)" || true
  if [ -n "$(find fuzz/artifacts/"$t" -type f \( -name 'crash-*' -o -name 'oom-*' -o -name 'timeout-*' \) 2>/dev/null)" ]; then
    echo "fuzz target $t found a failing input: see fuzz/artifacts/$t" >&2
    exit 1
  fi
done
