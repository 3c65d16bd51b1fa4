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
echo "== cargo test (release profile)"
# Release, not the test profile: the tests then link the very dependency builds the release
# binaries below use, so a cold run compiles tract, burn and rapier once instead of twice.
cargo test --release --workspace --quiet
echo "== release binaries for the end-to-end tests"
# The one release build every script uses (one cargo invocation: one set of dependency features),
# so the tests never start cargo themselves and nothing is compiled twice.
bash scripts/build-release.sh --quiet
export SITL_BIN="$CARGO_TARGET_DIR/release/sitl"
export COMPANION_BIN="$CARGO_TARGET_DIR/release/companion"
export COMPANION_BENCH_BIN="$CARGO_TARGET_DIR/release/companion-bench"
export TRAIN_BIN="$CARGO_TARGET_DIR/release/train"
echo "== the companion cross-built for aarch64 (the HIL test flies it under qemu-user)"
set +e
aarch64_bin="$(bash scripts/cross-aarch64.sh)"
cross=$?
set -e
case $cross in
  0) export COMPANION_AARCH64_BIN="$aarch64_bin" ;;
  3) echo "test.sh: no aarch64 Rust target here: the aarch64 HIL test will be skipped, saying so" ;;
  *) exit "$cross" ;;
esac
echo "== the shipped model on all four maps (the paper's Table 1; through tract, as the companion)"
"$TRAIN_BIN" eval --model models/d3qn.onnx --trials 20 --seed 7 --out "$CARGO_TARGET_DIR/eval-ci"
echo "== pytest (end-to-end: real processes, real sockets, pymavlink)"
.venv/bin/python -m pytest -q tests
