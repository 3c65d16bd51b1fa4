#!/usr/bin/env bash
# The shipped model, models/d3qn.onnx, from step 0 in one command (models/README.md;
# docs/training.md, "Distilling into the chosen network"): one network distilled from two seeds
# of one D3QN recipe:
#   1. the D3QN recipe train/configs/d3qn-oracle-mixed.toml with seeds 1 and 2, two runs at a
#      time (each ≈ 22-26 min on one core of this 2-core machine);
#   2. the teacher: one ONNX ensemble of every run's last four snapshots (90k-120k), Q averaged;
#   3. one network distilled from it (`train distill`, 5 DAgger rounds), started from the first
#      seed's `checkpoint_best` (the network that run chose for itself);
#   4. that network exported to OUT (default runs/distilled/d3qn.onnx).
# Results under runs/distilled/ (41 min here; about 75 with SEEDS="1 2 3"). Runs are
# deterministic from their seeds on one binary. `scripts/measure.sh OUT` then gives every figure
# of the model card.
#
#   scripts/train-distilled.sh [OUT.onnx]
#   CONFIG=train/configs/d3qn-oracle-mixed-guided.toml RUN_DIR=runs/distilled-guided \
#     scripts/train-distilled.sh      # the same on GUIDED's velocity semantics
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
out_dir="${RUN_DIR:-runs/distilled}"
OUT="${1:-$out_dir/d3qn.onnx}"
CONFIG="${CONFIG:-train/configs/d3qn-oracle-mixed.toml}"
# SEEDS="1 2 3" scripts/train-distilled.sh distils three seeds instead.
read -r -a SEEDS <<< "${SEEDS:-1 2}"
TAIL=(90000 100000 110000 120000)
scripts/train-seeds.sh "$CONFIG" "$out_dir" "${SEEDS[@]}"
T="$out_dir/bin/train"

members=()
for seed in "${SEEDS[@]}"; do
  run=$(ls -d "$out_dir"/distilled_s"$seed"__* | tail -n 1)
  for step in "${TAIL[@]}"; do
    members+=("$run/snapshots/step-$step")
  done
done
"$T" export "${members[@]}" -o "$out_dir/teacher.onnx"

first=$(ls -d "$out_dir"/distilled_s"${SEEDS[0]}"__* | tail -n 1)
"$T" distill --teacher "$out_dir/teacher.onnx" --init "$first/checkpoint_best" --config "$CONFIG" \
  --rounds 5 -o "$out_dir/student" | tee "$out_dir/distill.log"
"$T" export "$out_dir/student" -o "$OUT"
echo "wrote $OUT"
