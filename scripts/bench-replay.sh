#!/usr/bin/env bash
# The benchmark of issue #4 (BENCHMARKS.md, "Incremental updates"): `provis replay` of a
# chair, the desk lamp (an emitter) and the door, 30 steps each, on the office example,
# then on office3 (../shared/scenes/mgf/office3, shared data; skipped when absent).
# Each step is timed against a from-scratch solve of the same configuration (same run).
#
#   bash scripts/bench-replay.sh [EXTRA PROVIS REPLAY OPTIONS…]      e.g. --json
#
# Environment: OFFICE_ACCURACY (default 3e-3, the session's), OFFICE3_ACCURACY (default:
# the engine's, 1e-4), OFFICE3_STEPS (default 30). On office3 the steps run without a
# from-scratch reference (one is ~35 s); one referenced step per object follows.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p provis
bin=./target/release/provis
for f in chair lamp door; do
  echo "== office example: $f"
  nice "$bin" replay examples/office.wrl "examples/replay/office-$f.json" \
    --accuracy "${OFFICE_ACCURACY:-3e-3}" --budget 100ms "$@"
done
office3=../shared/scenes/mgf/office3/office.mgf
if [ ! -f "$office3" ]; then
  echo "skipped: office3: $office3 not found (shared data beside the repository)"
  exit 0
fi
accuracy=()
if [ -n "${OFFICE3_ACCURACY:-}" ]; then accuracy=(--accuracy "$OFFICE3_ACCURACY"); fi
for f in chair lamp drawer; do
  echo "== office3: $f (office3 has no door: its top drawer slides out instead)"
  nice "$bin" replay "$office3" "examples/replay/office3-$f.json" --no-reference \
    --steps "${OFFICE3_STEPS:-30}" --budget 50ms "${accuracy[@]}" "$@"
  echo "== office3: $f, first step against a from-scratch solve"
  nice "$bin" replay "$office3" "examples/replay/office3-$f.json" \
    --steps 1 --budget 50ms "${accuracy[@]}" "$@"
done
