#!/usr/bin/env bash
# The main job: fly the shipped D3QN policy on the default map in the SITL, end to end (see
# scripts/fly.py --help): builds sitl and companion, arms, takes off, hands over to the companion,
# flies 250 policy steps with live status, lands and writes runs/fly-<time>/trajectory.png.
#   scripts/fly.sh [--map maps/map_a.toml] [--model models/d3qn.onnx] [--steps 250] [--speedup 1]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
bash "$root/scripts/bootstrap.sh"
exec "$root/.venv/bin/python" "$root/scripts/fly.py" "$@"
