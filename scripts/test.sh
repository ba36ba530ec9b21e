#!/usr/bin/env bash
# Runs every test of Provis on a fresh machine: formatting, lints, unit, property,
# integration and corpus tests. Tests that need the shared data (../shared/corpus,
# ../shared/scenes) print "skipped: …" when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings

echo "== cargo test"
cargo test --workspace --locked

echo "== viewer e2e"
bash scripts/e2e.sh
