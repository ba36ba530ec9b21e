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
# viper's NATS transport is behind a feature: lint it too.
cargo clippy -p viper --all-targets --features nats --locked -- -D warnings

echo "== cargo test"
cargo test --workspace --locked

# The NATS transport against a real nats-server (Debian's; .ci/run installs it). Without one
# these tests print "skipped: nats-server not found", except under CI=true, where they fail.
echo "== cargo test -p viper --features nats"
cargo test -p viper --features nats --locked

echo "== viewer e2e"
bash scripts/e2e.sh
