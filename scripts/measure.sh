#!/usr/bin/env bash
# Every figure the README and the model card give for one candidate, in one go, through tract (as
# the companion flies it): the paper's Table 1 (20 trials on the four maps, seed 7), maps a-c over
# 100 trials (seed 8), the validation suite (scripts/suite.sh, seed 13), each with a clean camera
# and with invalid pixels. A candidate is an ONNX model or `--policy reactive`. Results go under
# runs/measure/NAME/ (one directory per table, each with eval.json, table.md and the pictures).
#
#   scripts/measure.sh models/d3qn.onnx
#   scripts/measure.sh --policy reactive
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
T="$CARGO_TARGET_DIR/release/train"
[[ -x $T ]] || scripts/build-release.sh
INVALID=0.1,0.2,0.2,0.02
case ${1:-} in
  --policy)
    [[ ${2:-} == reactive ]] || { echo "measure.sh: --policy takes reactive" >&2; exit 2; }
    who=(--policy reactive) name=reactive suite=(--policy reactive) ;;
  "") echo "usage: scripts/measure.sh MODEL.onnx | --policy reactive" >&2; exit 2 ;;
  *)
    [[ -f $1 ]] || { echo "measure.sh: no model $1" >&2; exit 2; }
    who=(--model "$1") name=$(echo "${1%.onnx}" | tr '/' '-') suite=("$1") ;;
esac
out=runs/measure/$name
mkdir -p "$out"
abc=maps/map_a.toml,maps/map_b.toml,maps/map_c.toml
for camera in clean invalid; do
  holes=()
  [[ $camera == invalid ]] && holes=(--invalid "$INVALID")
  echo "== $name, $camera camera: Table 1 (20 trials, seed 7)"
  "$T" eval "${who[@]}" --trials 20 --seed 7 "${holes[@]}" --out "$out/table1-$camera" | sed -n '/^| Environment/,/^$/p'
  echo "== $name, $camera camera: maps a-c (100 trials, seed 8)"
  "$T" eval "${who[@]}" --maps "$abc" --trials 100 --seed 8 "${holes[@]}" --out "$out/abc-$camera" | sed -n '/^| Environment/,/^$/p'
done
echo "== $name: the validation suite, clean camera, then invalid pixels"
scripts/suite.sh "${suite[@]}" | tail -n 5
INVALID=$INVALID scripts/suite.sh "${suite[@]}" | tail -n 5
