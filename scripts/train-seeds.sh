#!/usr/bin/env bash
# Trains one D3QN recipe with several seeds, two runs at a time (one per core of this 2-core
# machine), each `train run --config CONFIG --seed S --exp-name distilled_sS --runs-dir RUN_DIR`
# with its log in RUN_DIR/seedS.log. A seed whose run has finished (summary.json) is kept, so a
# rerun after an interruption trains only what is missing. The runs use a copy of the release
# binary, RUN_DIR/bin/train, so a rebuild during the hour does not change the runs under way; the
# callers (train-best-seed.sh, train-distilled.sh) go on with the same copy.
#   scripts/train-seeds.sh CONFIG RUN_DIR SEED...
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
(( $# >= 3 )) || { echo "usage: scripts/train-seeds.sh CONFIG RUN_DIR SEED..." >&2; exit 2; }
config=$1 out_dir=$2
shift 2
[[ -f $config ]] || { echo "train-seeds.sh: no config $config" >&2; exit 2; }
scripts/build-release.sh
mkdir -p "$out_dir/bin"
T="$out_dir/bin/train"
cp "$CARGO_TARGET_DIR/release/train" "$T"

train_seed() {
  local seed=$1
  "$T" run --config "$config" --seed "$seed" --exp-name "distilled_s$seed" --runs-dir "$out_dir" \
    --quiet > "$out_dir/seed$seed.log" 2>&1
  echo "seed $seed done: $(ls -d "$out_dir"/distilled_s"$seed"__*)"
}

running=0
for seed in "$@"; do
  if ls -d "$out_dir"/distilled_s"$seed"__*/summary.json > /dev/null 2>&1; then
    echo "seed $seed already trained"
    continue
  fi
  echo "training seed $seed (log: $out_dir/seed$seed.log)"
  train_seed "$seed" &
  running=$((running + 1))
  if (( running == 2 )); then
    wait -n
    running=$((running - 1))
  fi
done
wait
