#!/usr/bin/env bash
# The release build of the three binaries (sitl, companion, train), in one cargo invocation, as
# every script and the tests build them. Cargo unifies dependency features over the packages one
# invocation names, so building them one package at a time compiles most dependencies again for
# each: `-p train` right after this build started again from syn and libc and was still compiling
# tract-core, nalgebra and burn 15 min later (README, "The two commands").
#   scripts/build-release.sh [cargo build options, e.g. --quiet]
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
exec cargo build --release -p sitl -p companion -p train --bins "$@"
