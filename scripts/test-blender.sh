#!/usr/bin/env bash
# The Blender stage of scripts/test.sh: installs Debian's blender (3.4, with python3-numpy)
# when missing, puts the add-on (blender/dynmesh_blender) and the dynmesh Python package
# into a throwaway Blender scripts folder, and runs blender/tests/test_addon.py headless.
# Needs the package built for Blender's Python: by default the one scripts/test-python.sh
# built into .venv (when its Python has Blender's major.minor), else a wheel built here
# with maturin for Blender's interpreter (also with BLENDER_BUILD_WHEEL=1). The test's exit
# code is the script's.
set -euo pipefail
cd "$(dirname "$0")/.."
stage() { echo "== $* [${SECONDS}s]"; }
ROOT="$PWD"

if ! command -v blender >/dev/null || ! /usr/bin/python3 -c 'import numpy' 2>/dev/null; then
    stage "apt-get install blender python3-numpy"
    command -v apt-get >/dev/null || { echo "blender not found and no apt-get: install Blender 3.4+ with numpy" >&2; exit 1; }
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends blender python3-numpy >/dev/null
fi
BLENDER_PY=$(blender -b --factory-startup --python-expr \
    'import sys; print("PYVER=%d.%d" % sys.version_info[:2])' 2>/dev/null | sed -n 's/^PYVER=//p')
stage "blender $(blender --version 2>/dev/null | head -1 | cut -d' ' -f2), Python $BLENDER_PY"

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
MODULES="$TMP/scripts/addons/modules" # on sys.path, also with --factory-startup
mkdir -p "$MODULES" "$TMP/out"
ln -s "$ROOT/blender/dynmesh_blender" "$TMP/scripts/addons/dynmesh_blender"

VENV="$ROOT/.venv"
PKG=""
if [ -x "$VENV/bin/python" ]; then
    VENV_PY=$("$VENV/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
    PKG=$("$VENV/bin/python" -c 'import dynmesh, os; print(os.path.dirname(dynmesh.__file__))' 2>/dev/null || true)
    [ "$VENV_PY" = "$BLENDER_PY" ] && [ "${BLENDER_BUILD_WHEEL:-0}" != 1 ] || PKG=""
fi
if [ -n "$PKG" ]; then
    stage "the dynmesh package of .venv ($PKG)"
    cp -r "$PKG" "$MODULES/dynmesh"
else
    stage "maturin build for Blender's Python $BLENDER_PY"
    [ -x "$VENV/bin/maturin" ] || { echo "run scripts/test-python.sh first (it installs maturin into .venv)" >&2; exit 1; }
    PYBIN="/usr/bin/python$BLENDER_PY"
    (cd crates/dynmesh-py && PYO3_PYTHON="$PYBIN" "$VENV/bin/maturin" build --release --locked --quiet \
        -i "$PYBIN" --out "$TMP/wheel")
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
        --target "$MODULES" "$TMP"/wheel/dynmesh-*.whl
fi

stage "blender -b --python blender/tests/test_addon.py"
rc=0
BLENDER_USER_SCRIPTS="$TMP/scripts" DYNMESH_TEST_TMP="$TMP/out" \
    blender -b --factory-startup --python-exit-code 1 --python blender/tests/test_addon.py \
    >"$TMP/blender.log" 2>&1 || rc=$?
grep -v -e '^Blender quit' -e '^Read prefs' -e '^$' "$TMP/blender.log" || true
exit "$rc"
