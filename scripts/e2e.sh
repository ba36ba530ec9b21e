#!/usr/bin/env bash
# The viewer's end-to-end test in a real browser (issue #5): builds `provis`, then runs
# viewer/test/e2e.mjs, which starts `provis serve examples/office.wrl` and drives two users
# in Debian's Chromium (WebGL on SwiftShader) with playwright-core.
#
# Needs Node.js >= 20, npm, and /usr/bin/chromium (apt-get install -y chromium). Without
# them it prints "skipped: …" and succeeds, except under CI (CI=true), where it fails.
set -euo pipefail
cd "$(dirname "$0")/.."

CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
export CHROMIUM

cannot_run() {
  if [ "${CI:-}" = "true" ]; then
    echo "e2e: FAILED: $1 (CI must run the browser test: .ci/run installs what it needs)" >&2
    exit 1
  fi
  echo "skipped: viewer e2e: $1"
  exit 0
}

command -v node >/dev/null 2>&1 || cannot_run "no node (Node.js >= 20)"
node_major="$(node -p 'process.versions.node.split(".")[0]')"
[ "$node_major" -ge 20 ] || cannot_run "node $(node --version) is older than 20 (playwright-core needs 20)"
[ -x "$CHROMIUM" ] || cannot_run "no Chromium at $CHROMIUM (apt-get install -y chromium)"
if [ ! -f viewer/node_modules/three/build/three.module.js ] || [ ! -d viewer/node_modules/playwright-core ]; then
  command -v npm >/dev/null 2>&1 || cannot_run "no npm to install viewer/node_modules"
  echo "== npm ci (viewer)"
  (cd viewer && npm ci --no-audit --no-fund)
fi

echo "== cargo build -p provis"
cargo build -p provis --locked

echo "== viewer unit tests (node --test)"
node --test viewer/test/unit.test.mjs

echo "== viewer e2e (Chromium)"
# The binary just built (a CARGO_TARGET_DIR of the caller's is honoured).
export PROVIS_BIN="${PROVIS_BIN:-${CARGO_TARGET_DIR:-target}/debug/provis}"
node viewer/test/e2e.mjs
