#!/usr/bin/env bash
# The shipped model, models/d3qn.onnx, from step 0 in one command (models/README.md): the D3QN
# recipe train/configs/d3qn-oracle-mixed-families.toml trained with seeds 1 and 2 (two runs at a
# time, ≈ 22 min on this 2-core machine), and of the two networks the runs chose for themselves
# (`checkpoint_best`, on their 18 selection worlds), the one with the higher selection score,
# exported to OUT (default runs/best-seed/d3qn.onnx). Maps a-c and the validation suite take no
# part in either choice. Deterministic from the seeds on one binary; `scripts/measure.sh OUT`
# then gives every figure of the model card.
#
#   scripts/train-best-seed.sh [OUT.onnx]
#   SEEDS="1 2 3" scripts/train-best-seed.sh         # best of three
#   CONFIG=train/configs/d3qn-oracle-mixed.toml RUN_DIR=runs/best-seed-mixed scripts/train-best-seed.sh
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
out_dir="${RUN_DIR:-runs/best-seed}"
OUT="${1:-$out_dir/d3qn.onnx}"
CONFIG="${CONFIG:-train/configs/d3qn-oracle-mixed-families.toml}"
read -r -a SEEDS <<< "${SEEDS:-1 2}"
scripts/train-seeds.sh "$CONFIG" "$out_dir" "${SEEDS[@]}"
T="$out_dir/bin/train"

# checkpoint_best/state.json's best_score: the mean success over the selection worlds plus mean
# steps / 10⁶ (train::d3qn::keep_if_best). Ties go to the first seed listed.
runs=()
for seed in "${SEEDS[@]}"; do
  runs+=("$(ls -d "$out_dir"/distilled_s"$seed"__* | tail -n 1)")
done
best_run=$(python3 - "${runs[@]}" <<'PY'
import json, sys
best = None
for run in sys.argv[1:]:
    state = json.load(open(f"{run}/checkpoint_best/state.json"))
    print(f"{run}: checkpoint_best at step {state['global_step']}, selection score {state['best_score']}", file=sys.stderr)
    if best is None or state["best_score"] > best[1]:
        best = (run, state["best_score"])
print(best[0])
PY
)
echo "chosen: $best_run"
"$T" export "$best_run/checkpoint_best" -o "$OUT"
echo "wrote $OUT"
