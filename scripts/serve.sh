#!/usr/bin/env bash
# The main command: the collaborative session server on the bundled office example.
# Installs the viewer's npm packages (three.js, from viewer/package-lock.json) when they are
# missing, builds in release and prints the URL. Extra arguments go to `provis serve`
# (e.g. `bash scripts/serve.sh --addr 0.0.0.0:8080`, or another scene first).
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -d viewer/node_modules/three ]; then
  if command -v npm >/dev/null; then
    echo "== npm ci (viewer)"
    (cd viewer && npm ci --no-audit --no-fund --omit=dev)
  else
    echo "warning: npm not found; the viewer needs viewer/node_modules (npm ci in viewer/)" >&2
  fi
fi

scene=examples/office.wrl
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then
  scene=$1
  shift
fi
exec cargo run --release --locked -p provis -- serve "$scene" "$@"
