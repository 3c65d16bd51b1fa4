#!/usr/bin/env bash
# Cross-builds the companion for an aarch64 onboard computer (Raspberry Pi 4/5, Jetson) and prints
# the binary's path on the last line of stdout. Installs what it needs, once: the Rust target,
# Debian's cross linker (gcc-aarch64-linux-gnu, with the arm64 C library) and qemu-user, which the
# HIL test runs the binary under (tests/test_hil_flight.py). The linker and runner are set in
# .cargo/config.toml. Exit 3 (and a message) when the Rust target cannot be installed.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
target=aarch64-unknown-linux-gnu

if ! rustup target list --installed | grep -qx "$target"; then
  echo "cross-aarch64: installing the Rust target $target" >&2
  if ! rustup target add "$target" >&2; then
    echo "cross-aarch64: rustup could not install $target (offline?)" >&2
    exit 3
  fi
fi
need_apt=()
command -v aarch64-linux-gnu-gcc >/dev/null || need_apt+=(gcc-aarch64-linux-gnu libc6-dev-arm64-cross)
command -v qemu-aarch64 >/dev/null || need_apt+=(qemu-user)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "cross-aarch64: installing Debian packages: ${need_apt[*]}" >&2
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq >&2
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi
cargo build --release --quiet -p companion --bin companion --target "$target" >&2
echo "$CARGO_TARGET_DIR/$target/release/companion"
