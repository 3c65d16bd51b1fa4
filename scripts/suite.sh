#!/usr/bin/env bash
# Flies candidates over the validation suite, maps/validation/ (seven layout families, eight rooms
# each, kept fixed and never trained on: maps/validation/README.md), TRIALS trials per room from a
# fixed seed, through `train eval`; prints one table: a row per candidate, completed/total trials
# per family and over all rooms, mean steps per trial, the share of steps flown at 0.8 m/s, and
# how long the evaluation took. A candidate is an ONNX model (flown through tract, as the
# companion), `--policy reactive`, the classical baseline, or `--policy oracle`, the privileged
# planner that teaches (it sees the map). Results: runs/suite/NAME/.
#
#   scripts/suite.sh --policy reactive models/d3qn.onnx
#   TRIALS=20 SEED=13 scripts/suite.sh runs/NAME/model.onnx
#   INVALID=0.1,0.2,0.2,0.02 scripts/suite.sh ...   # with invalid pixels (train eval --invalid)
#   GUIDED=1 scripts/suite.sh ...   # velocity held as GUIDED holds it (train eval --guided-velocity)
#   GUIDED=accel scripts/suite.sh ...   # and the turn's acceleration sent (--guided-accel), as the
#                                       # companion flies through GUIDED
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/depthnav-target}"
T="$CARGO_TARGET_DIR/release/train"
[[ -x $T ]] || scripts/build-release.sh
DEFAULT_TRIALS=20
DEFAULT_SEED=13
TRIALS="${TRIALS:-$DEFAULT_TRIALS}"
SEED="${SEED:-$DEFAULT_SEED}"
# The default settings' results go in runs/suite/NAME, others' in NAME-tTRIALS-sSEED[-invalid].
suffix=
[[ $TRIALS == "$DEFAULT_TRIALS" && $SEED == "$DEFAULT_SEED" ]] || suffix="-t$TRIALS-s$SEED"
invalid=()
if [[ -n ${INVALID:-} ]]; then
  invalid=(--invalid "$INVALID")
  suffix+="-invalid"
fi
guided=()
if [[ ${GUIDED:-} == accel ]]; then
  guided=(--guided-velocity --guided-accel)
  suffix+="-guided-accel"
elif [[ -n ${GUIDED:-} ]]; then
  guided=(--guided-velocity)
  suffix+="-guided"
fi
shopt -s nullglob
files=(maps/validation/*.toml)
(( ${#files[@]} > 0 )) || { echo "suite.sh: no maps in maps/validation/" >&2; exit 1; }
maps=$(IFS=,; echo "${files[*]}")

# The candidates: `--policy reactive`, or model files.
candidates=()
while (( $# > 0 )); do
  case $1 in
    --policy)
      [[ ${2:-} == reactive || ${2:-} == oracle ]] || { echo "suite.sh: --policy takes reactive or oracle" >&2; exit 2; }
      candidates+=("--policy=$2")
      shift 2
      ;;
    *)
      [[ -f $1 ]] || { echo "suite.sh: no model file $1" >&2; exit 2; }
      candidates+=("$1")
      shift
      ;;
  esac
done
(( ${#candidates[@]} > 0 )) || { echo "usage: scripts/suite.sh [--policy reactive|oracle | MODEL.onnx ...]" >&2; exit 2; }

results=()
for candidate in "${candidates[@]}"; do
  if [[ $candidate == --policy=* ]]; then
    name=${candidate#--policy=}
    what=(--policy "$name")
  else
    # models/d3qn.onnx → models-d3qn, runs/A/model.onnx → runs-A-model.
    name=${candidate%.onnx}
    name=${name#./}
    name=${name//\//-}
    what=(--model "$candidate")
  fi
  out="runs/suite/$name$suffix"
  mkdir -p "$out"
  echo "suite.sh: $name → $out" >&2
  "$T" eval "${what[@]}" --maps "$maps" --trials "$TRIALS" --seed "$SEED" \
    "${invalid[@]}" "${guided[@]}" --out "$out" > "$out/eval.log"
  results+=("$name$suffix=$out/eval.json")
done

python3 - "${results[@]}" <<'PY'
import json, os, re, sys

# Column order: sitl::map::families::Family::ALL; any other family after them.
order = ["aisles", "offices", "crowd", "colonnade", "hall", "l-shaped", "two-room"]
rows = []
for arg in sys.argv[1:]:
    name, path = arg.split("=", 1)
    data = json.load(open(path))
    families = {}
    for m in data["maps"]:
        family = re.sub(r"-\d+$", "", os.path.basename(m["file"]).removesuffix(".toml"))
        families.setdefault(family, []).append(m)
        if family not in order:
            order.append(family)
    rows.append((name, data, families))
cols = [f for f in order if any(f in r[2] for r in rows)]
header = ["candidate"] + cols + ["all", "mean steps", "at 0.8 m/s", "eval min"]
table = []
for name, data, families in rows:
    cells = [name]
    for f in cols:
        ms = families.get(f, [])
        cells.append(f'{sum(m["complete"] for m in ms)}/{sum(m["total"] for m in ms)}' if ms else "—")
    ms = data["maps"]
    trials = sum(m["total"] for m in ms)
    steps = sum(m["average_steps"] * m["total"] for m in ms)
    fast = sum(m["fast_share"] * m["average_steps"] * m["total"] for m in ms)
    cells.append(f'{sum(m["complete"] for m in ms)}/{trials}')
    cells.append(f"{steps / max(trials, 1):.0f}")
    cells.append(f"{100 * fast / max(steps, 1):.0f}%")
    cells.append(f'{data["wall_s"] / 60:.1f}')
    table.append(cells)
widths = [max(len(r[i]) for r in [header] + table) for i in range(len(header))]
line = lambda cells: "| " + " | ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths))) + " |"
print(line(header))
print("|" + "|".join("-" * (w + 2) if i == 0 else "-" * (w + 1) + ":" for i, w in enumerate(widths)) + "|")
for cells in table:
    print(line(cells))
first = rows[0][1]
print(f'\n{len(first["maps"])} rooms, {first["trials"]} trials each, heading seed {first["seed"]}, '
      f'invalid pixels {first["invalid_pixels"]}; completed = {first["max_steps"]} steps without a collision')
PY
