#!/usr/bin/env bash
# Ships a new weights/cmu.safetensors from a train.py checkpoint, with everything that is
# generated from the shipped file: the training stages (weights/provenance.json), the model
# card (weights/README.md), the Python reference's evaluation (weights/cmu.eval.json, which
# tests/test_eval.cpp compares with the C++ one) and the quick-start picture. With
# --dataset h36m, the Human3.6M model instead: weights/h36m.safetensors, its stages
# (weights/h36m.provenance.json), its card (weights/h36m.md) and weights/h36m.eval.json (no
# picture: Human3.6M's poses stay out of the repository, drawn or not). With --dataset
# h36m-xyz, the Human3.6M positions model: weights/h36m-xyz.safetensors, its stages, its card
# (weights/h36m-xyz.md, from the 256-window, every-window and 8-window position protocols)
# and weights/h36m-xyz.eval.json (the 256-window one, which tests/test_protocols.cpp compares).
#
#   scripts/reship.sh [--dataset cmu|h36m|h36m-xyz] [--new-lineage] CHECKPOINT STAGE.json [STAGE.json ...]
#
# CHECKPOINT: the run's best.pt or best_ema.pt. Each STAGE.json comes from
#   tools/.venv/bin/python -m tools.model_card stage --status RUN/status.json --log RUN/train.log \
#       --title "..." --exported-step N [--exported best|ema] [--init-sha256 SHA] > STAGE.json
# The stages are appended to weights/provenance.json (a fine-tune of the shipped model), or,
# with --new-lineage, replace its stages (a model that does not descend from the shipped
# one, e.g. a run from scratch and its annealed continuation).
# Needs tools/.venv (PyTorch), a built build/motionpred and the data ($CONVMOTION_DATA, default
# ../shared/data/cmu_mocap or ../shared/data/h36m). Nothing is committed; the script ends by
# listing the hand-written docs that still quote the previous model.
set -euo pipefail

replace=0
dataset=cmu
while [ $# -gt 0 ]; do
  case "$1" in
    --new-lineage) replace=1; shift ;;
    --dataset) dataset=${2:-}; shift 2 || true ;;
    *) break ;;
  esac
done
case "$dataset" in
  cmu) card=README.md provenance=provenance.json default_data=cmu_mocap ;;
  h36m) card=h36m.md provenance=h36m.provenance.json default_data=h36m ;;
  h36m-xyz) card=h36m-xyz.md provenance=h36m-xyz.provenance.json default_data=h36m ;;
  *) echo "reship.sh: --dataset $dataset: cmu, h36m or h36m-xyz" >&2; exit 2 ;;
esac
if [ $# -lt 2 ]; then
  sed -n '2,24p' "$0" >&2
  exit 2
fi
# Paths as the caller gave them, before moving to the repository root.
for f in "$@"; do
  [ -f "$f" ] || { echo "reship.sh: $f: not found" >&2; exit 1; }
done
ckpt=$(realpath -- "$1"); shift
stages=()
for f in "$@"; do stages+=("$(realpath -- "$f")"); done
data=$(realpath -m -- "${CONVMOTION_DATA:-$(dirname "$0")/../../shared/data/$default_data}")
cd "$(dirname "$0")/.."
# Relative to the repository, as the evaluations record it: no machine's own path in weights/.
data=$(realpath -m --relative-to=. -- "$data")
py=tools/.venv/bin/python
mp=build/motionpred
for f in "$py" "$mp"; do
  [ -x "$f" ] || { echo "reship.sh: $f: not found (see README.md and tools/README.md)" >&2; exit 1; }
done

w=$dataset.safetensors
old_sha=none
[ -f "weights/$w" ] && old_sha=$(sha256sum "weights/$w" | cut -c1-16)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Everything is written beside the repository first: a failure before the renames at the end
# leaves the shipped files as they were.
$py -m tools.export --checkpoint "$ckpt" --output "$tmp/$w"
$py - "$replace" "$tmp/provenance.json" "weights/$provenance" "$w" "${stages[@]}" <<'PY'
import json, os, sys
replace, out, old, name, paths = sys.argv[1] == "1", sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5:]
stages = [json.load(open(p)) for p in paths]
for p, st in zip(paths, stages):  # what tools/model_card.py reads of a stage
    missing = [k for k in ("title", "command", "iters", "steps", "exported_step", "elapsed_h", "val_history")
               if k not in st]
    if missing:
        sys.exit(f"reship.sh: {p}: not a stage of tools/model_card.py (no {', '.join(missing)})")
if os.path.exists(old):
    d = json.load(open(old))
elif replace:
    d = {"about": f"The training stages of weights/{name}, oldest first; tools/model_card.py renders them "
                  f"into its model card.", "stages": []}
else:
    sys.exit(f"reship.sh: {old}: not found (a first model needs --new-lineage)")
d["stages"] = stages if replace else d["stages"] + stages
with open(out, "w") as f:
    json.dump(d, f, indent=1)
    f.write("\n")
PY
if [ "$dataset" = cmu ]; then
  # The pose prior TrackerForecaster fits with (docs/FORMAT.md), over the frames the model was
  # trained on: walking_extra's too where a stage drew windows from them.
  extra=$($py -c 'import json, sys; print(any(s.get("extra_walking") for s in json.load(open(sys.argv[1]))["stages"]))' \
    "$tmp/provenance.json")
  $py -m tools.pose_prior --weights "$tmp/$w" --data "$data" --output "$tmp/$w" \
    $([ "$extra" = True ] && echo --extra-walking)
fi
if [ "$dataset" = h36m-xyz ]; then
  # A positions model is measured by the position protocols (docs/EVALUATION.md, "Positions
  # models"); the Python reference and the clean-room check take the 256 windows.
  for p in 256 all srnn; do $mp eval -m "$tmp/$w" -d "$data" --windows $p --json > "$tmp/xyz_$p.json"; done
  $py -m tools.eval_fixture positions --model "$tmp/$w" --h36m-data "$data" --windows 256 --out "$tmp/$dataset.eval.json"
  $py -m tools.cleanroom_eval --model "$tmp/$w" --data "$data" --windows 256 --motionpred "$mp"
  cpp_eval=$tmp/xyz_256.json keys="model_mpjpe zero_velocity_mpjpe" tol=1e-6 relative=1
else
  $mp eval -m "$tmp/$w" -d "$data" --json > "$tmp/eval8.json"
  $mp eval -m "$tmp/$w" -d "$data" --windows 64 --json > "$tmp/eval64.json"
  $py -m tools.eval_fixture eval --model "$tmp/$w" --data "$data" --out "$tmp/$dataset.eval.json"
  if [ "$dataset" = cmu ]; then  # the clean-room implementation covers the CMU protocol
    $py -m tools.cleanroom_eval --model "$tmp/$w" --data "$data" --motionpred "$mp"
  fi
  cpp_eval=$tmp/eval8.json keys="model zero_velocity" tol=1e-4 relative=0
fi
# The C++ and Python evaluations agree (what tests/test_eval.cpp and tests/test_protocols.cpp
# will check of the shipped pair: radians to 1e-4, millimetres to 1e-6 of the value where it is over 1).
$py - "$cpp_eval" "$tmp/$dataset.eval.json" "$keys" "$tol" "$relative" <<'PY'
import json, sys
cpp, ref = (json.load(open(p)) for p in sys.argv[1:3])
keys, tol, relative = sys.argv[3].split(), float(sys.argv[4]), sys.argv[5] == "1"
worst = 0.0
for name, entry in ref["actions"].items():
    if entry == "absent":
        if cpp["actions"][name] != "absent":
            sys.exit(f"reship.sh: {name}: absent in Python, evaluated in C++")
        continue
    for key in keys:
        for ms, v in entry[key].items():
            d = abs(cpp["actions"][name][key][ms] - v) / (max(1.0, abs(v)) if relative else 1.0)
            if not d <= tol:
                sys.exit(f"reship.sh: {name} {key} at {ms} ms: C++ {cpp['actions'][name][key][ms]}, Python {v}")
            worst = max(worst, d)
print(f"C++ and Python evaluations agree to {worst:.2g}")
PY

# The evaluations name the file they read: the shipped path, not the temporary one.
for f in "$tmp"/*.json; do sed -i "s#$tmp/$w#weights/$w#g" "$f"; done
# The card reads the weights only for their sha256 and size; the picture's title, only the file name.
if [ "$dataset" = h36m-xyz ]; then
  $py -m tools.model_card --weights "$tmp/$w" --provenance "$tmp/provenance.json" --positions "$tmp/xyz_256.json" \
    --positions "$tmp/xyz_all.json" --positions "$tmp/xyz_srnn.json" --out "$tmp/$card"
else
  $py -m tools.model_card --weights "$tmp/$w" --eval "$tmp/eval8.json" --eval64 "$tmp/eval64.json" \
    --provenance "$tmp/provenance.json" --out "$tmp/$card"
fi
targets=("weights/$w" "weights/$provenance" "weights/$dataset.eval.json" "weights/$card")
sources=("$w" provenance.json "$dataset.eval.json" "$card")
if [ "$dataset" = cmu ]; then
  $mp render -m "$tmp/$w" -i data/samples/walking_1.txt --every 2 --start 100 --continuation \
    -o "$tmp/quickstart-walking.png"
  targets+=(docs/images/quickstart-walking.png)
  sources+=(quickstart-walking.png)
fi

# Into place: first beside each target, then one rename each.
for i in "${!targets[@]}"; do cp "$tmp/${sources[$i]}" "${targets[$i]}.new"; done
for i in "${!targets[@]}"; do mv -f "${targets[$i]}.new" "${targets[$i]}"; done

echo "reship.sh: shipped $(sha256sum "weights/$w" | cut -c1-16)… (was $old_sha…)"
if [ "$old_sha" != none ]; then
  echo "reship.sh: hand-written files that quote the previous model (its sha256 or figures) need a look:"
  grep -rl -e "$old_sha" README.md docs/ weights/ tools/*.py tests/*.cpp 2>/dev/null |
    grep -v -e "^weights/$card\$" -e "^weights/$provenance\$" || true
fi
echo "  and every figure of the shipped model in README.md, docs/TRAINING.md and docs/EVALUATION.md"
