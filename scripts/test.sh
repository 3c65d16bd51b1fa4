#!/usr/bin/env bash
# The whole test suite: set-up, formatting, lints, the Rust tests, then the Python end-to-end tests
# (real sitl / companion processes driven by pymavlink). Run from anywhere: `scripts/test.sh`.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
# Builds go to a cache outside the clone, so a fresh clone rebuilds incrementally.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"

bash scripts/bootstrap.sh

echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy"
cargo clippy --workspace --all-targets --quiet -- -D warnings
echo "== cargo test"
cargo test --workspace --quiet
echo "== pytest (end-to-end: real processes, real sockets, pymavlink)"
.venv/bin/python -m pytest -q tests
