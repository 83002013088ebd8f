#!/usr/bin/env bash
# Installs what the browser tests (tests/browser/) and the browser bench (bench/web/) need:
# Debian's chromium at /usr/bin/chromium (apt-get, only when it is missing; needs root) and
# the npm packages pinned in tests/browser/package-lock.json (playwright-core, which drives
# that chromium; it downloads no browser of its own) and bench/web/package-lock.json.
# Idempotent: a second run does nothing and prints nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x /usr/bin/chromium ]; then
    command -v apt-get >/dev/null || { echo "/usr/bin/chromium not found and no apt-get: install Chromium" >&2; exit 1; }
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    echo "installing Debian's chromium (apt-get)"
    # wait for another apt-get or dpkg to finish instead of failing on its lock
    apt=(apt-get -o DPkg::Lock::Timeout=900 -qq)
    $SUDO "${apt[@]}" update
    DEBIAN_FRONTEND=noninteractive $SUDO "${apt[@]}" install -y chromium >/dev/null
fi
command -v npm >/dev/null || { echo "npm not found: install Node.js 20 or later" >&2; exit 1; }
# npm ci in each folder whose node_modules is missing or older than its lock file
for dir in tests/browser bench/web; do
    [ -f "$dir/package-lock.json" ] || continue
    stamp="$dir/node_modules/.package-lock.json"
    if [ ! -f "$stamp" ] || [ "$dir/package-lock.json" -nt "$stamp" ]; then
        (cd "$dir" && npm ci --silent --no-audit --no-fund)
    fi
done
