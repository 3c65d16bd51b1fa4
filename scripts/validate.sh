#!/usr/bin/env bash
# Validates training candidates on the training map and held-out random rooms (never the unseen
# maps a, b, c), the way the shipped model was chosen: each candidate is exported to ONNX and
# flown through tract, 20 trials per map from a fixed seed; prints one table row per candidate.
# A candidate is one checkpoint directory, or several joined by "+": their Q-mean ensemble
# (`train export CK1 CK2 …`), whose results go under runs/ensembles/.
#
#   scripts/validate.sh CHECKPOINT_DIR...        e.g. runs/NAME/snapshots/step-*
#   scripts/validate.sh runs/A/snapshots/step-1700000+runs/B/snapshots/step-1725000
#   ROOMS="2001 2002" TRIALS=20 SEED=11 scripts/validate.sh ...
#   ROOMS="2001 hall:2001 offices:2001" scripts/validate.sh ...   # family rooms too (not the suite's seeds)
#   INVALID=0.1,0.2,0.2,0.02 scripts/validate.sh ...   # with invalid pixels (train eval --invalid)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
T="$CARGO_TARGET_DIR/release/train"
[[ -x $T ]] || scripts/build-release.sh
DEFAULT_ROOMS="2001 2002 2003 2004 2005 2006 2007 2008 2009 2010"
DEFAULT_SEED=11
ROOMS="${ROOMS:-$DEFAULT_ROOMS}"
TRIALS="${TRIALS:-20}"
SEED="${SEED:-$DEFAULT_SEED}"
# The default set's results go in NAME.validation, another's in NAME.validation-FIRST-LAST-sSEED.
suffix=.validation
[[ $ROOMS == "$DEFAULT_ROOMS" && $SEED == "$DEFAULT_SEED" ]] ||
  suffix+="-${ROOMS%% *}-${ROOMS##* }-s$SEED"
invalid=()
if [[ -n ${INVALID:-} ]]; then
  invalid=(--invalid "$INVALID")
  suffix+="-invalid"
fi
maps="maps/train.toml"
# A number is a random room (room:N); FAMILY:SEED is a layout family's room (e.g. hall:2001).
for r in $ROOMS; do
  if [[ $r == *:* ]]; then maps+=",$r"; else maps+=",room:$r"; fi
done
printf '%-48s %9s %12s %11s\n' candidate train rooms "room steps"
for candidate in "$@"; do
  IFS=+ read -r -a members <<< "$candidate"
  if (( ${#members[@]} == 1 )); then
    out="$candidate$suffix"
  else
    # runs/P1/snapshots/step-1700000 → P1-1700000, other directories by their name; joined by "+".
    name=$(printf '%s\n' "${members[@]}" | sed -E 's#^(.*/)?([^/]+)/snapshots/step-#\2-#; s#^.*/##' | paste -sd+)
    out="runs/ensembles/$name$suffix"
  fi
  mkdir -p "$out"
  "$T" export "${members[@]}" -o "$out/model.onnx" > /dev/null
  "$T" eval --model "$out/model.onnx" --maps "$maps" --trials "$TRIALS" --seed "$SEED" \
    "${invalid[@]}" --out "$out" > "$out/eval.log"
  python3 - "$candidate" "$out/eval.json" <<'PY'
import json, sys
maps = json.load(open(sys.argv[2]))["maps"]
train, rooms = maps[0], maps[1:]
done = sum(m["complete"] for m in rooms)
total = sum(m["total"] for m in rooms)
steps = sum(m["average_steps"] for m in rooms) / len(rooms)
print(f'{sys.argv[1]:<48} {train["complete"]:>4}/{train["total"]:<4} {done:>5}/{total:<6} {steps:>11.0f}')
PY
done
